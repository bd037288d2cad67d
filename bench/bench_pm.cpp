// Benchmarks of the collapse-tree progressive mesh (terrain/pm):
//  - collapses and expansions per second on the Stanford bunny, simplified to 1% by shortest-edge
//    flavoured random collapses, expanded back in reverse order and in random order (a refused
//    split force-expanded at once, as refine() does);
//  - selective refinement: refine(box, 0) of a box holding the same number of original vertices on
//    two terrain TINs about 10x apart in size (blanca.asc 300x300, and its bilinear 3x upsampling,
//    898x898), each first simplified to 1%. The cost should follow the box, not the mesh.
// Data: TERRAIN_SHARED_DATA (../shared/data) or, failing that, TERRAIN_TEST_DATA / samples.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <memory>
#include <optional>
#include <random>
#include <stdexcept>

#include "terrain/mesh/mesh_io.h"
#include "terrain/pm/progressive_mesh.h"

using namespace terrain;

namespace {

std::string data_file(const std::string& shared_rel, const std::string& test_rel) {
    const char* env = std::getenv("TERRAIN_SHARED_DATA");
    for (const std::string& p : {env ? std::string(env) + "/" + shared_rel : std::string(),
                                 std::string(TERRAIN_SHARED_DATA) + "/" + shared_rel,
                                 std::string(TERRAIN_TEST_DATA) + "/" + test_rel}) {
        if (p.empty()) continue;
        if (std::ifstream(p)) return p;
    }
    throw std::runtime_error("benchmark data not found: " + shared_rel);
}

// ---------------------------------------------------------------- bunny: collapse / expand rates

struct BunnyState {
    std::unique_ptr<ProgressiveMesh> full;    // the original
    std::unique_ptr<ProgressiveMesh> coarse;  // after the recorded collapses
    std::vector<std::pair<uint32_t, uint32_t>> sequence;
};

const BunnyState& bunny() {
    static BunnyState s = [] {
        BunnyState b;
        b.full = std::make_unique<ProgressiveMesh>(read_mesh(data_file("mesh/bunny.off", "bunny.off")), SurfaceKind::general);
        ProgressiveMesh pm = *b.full;
        std::mt19937_64 rng(17);
        std::vector<uint32_t> nb;
        const size_t target = pm.visible_count() / 100;
        size_t misses = 0;
        while (pm.visible_count() > target && misses < 2000000) {
            const auto& vis = pm.visible_nodes();
            const uint32_t v = vis[rng() % vis.size()];
            pm.neighbours(v, nb);
            // shortest edge among a few random candidates at v
            uint32_t best = kNone;
            double best_d = INFINITY;
            for (uint32_t u : nb) {
                const Vec3 d = pm.position(u) - pm.position(v);
                if (dot(d, d) < best_d && pm.why_not_collapse(v, u).empty()) best_d = dot(d, d), best = u;
            }
            if (best == kNone || pm.collapse(v, best) == kNone) {
                ++misses;
                continue;
            }
            b.sequence.emplace_back(v, best);
        }
        b.coarse = std::make_unique<ProgressiveMesh>(pm);
        return b;
    }();
    return s;
}

void BM_BunnyCollapse(benchmark::State& state) {
    const BunnyState& b = bunny();
    size_t ops = 0;
    std::optional<ProgressiveMesh> copy;  // destroyed and made again outside the timing
    for (auto _ : state) {
        state.PauseTiming();
        copy.emplace(*b.full);
        ProgressiveMesh& pm = *copy;
        state.ResumeTiming();
        for (const auto& [from, to] : b.sequence) ops += pm.collapse(from, to) != kNone;
        benchmark::DoNotOptimize(pm.face_count());
    }
    state.SetItemsProcessed(int64_t(ops));
    state.counters["collapses"] = double(b.sequence.size());
    state.counters["faces_left"] = double(b.coarse->face_count());
}
BENCHMARK(BM_BunnyCollapse)->Unit(benchmark::kMillisecond);

void BM_BunnyExpandReverse(benchmark::State& state) {
    const BunnyState& b = bunny();
    size_t ops = 0;
    std::optional<ProgressiveMesh> copy;
    for (auto _ : state) {
        state.PauseTiming();
        copy.emplace(*b.coarse);
        ProgressiveMesh& pm = *copy;
        state.ResumeTiming();
        for (uint32_t id = uint32_t(pm.node_count()); id-- > pm.original().vertex_count();)
            ops += pm.expand(id);
        benchmark::DoNotOptimize(pm.face_count());
    }
    state.SetItemsProcessed(int64_t(ops));
}
BENCHMARK(BM_BunnyExpandReverse)->Unit(benchmark::kMillisecond);

void BM_BunnyExpandRandomOrder(benchmark::State& state) {
    const BunnyState& b = bunny();
    size_t ops = 0, forced = 0, not_restored = 0;
    std::mt19937_64 rng(5);
    std::vector<uint32_t> todo;
    std::optional<ProgressiveMesh> copy;
    for (auto _ : state) {
        state.PauseTiming();
        copy.emplace(*b.coarse);
        ProgressiveMesh& pm = *copy;
        const size_t visible_before = pm.visible_nodes().size();
        state.ResumeTiming();
        // Random visible collapse points, each expanded, or force-expanded (its blocking neighbours
        // first, as refine() does) when refused, until every tree is open; the collapse points a
        // force_expand opened on the way are picked up by the next round. Items: expansions, those
        // inside force_expand included (each adds one visible node).
        for (int round = 0; round < 100; ++round) {
            todo.clear();
            for (uint32_t v : pm.visible_nodes())
                if (!pm.is_leaf(v)) todo.push_back(v);
            if (todo.empty()) break;
            while (!todo.empty()) {
                const size_t i = rng() % todo.size();
                const uint32_t p = todo[i];
                todo[i] = todo.back(), todo.pop_back();
                if (!pm.is_visible(p)) continue;  // opened by a force_expand
                if (!pm.expand(p)) {
                    ++forced;
                    if (!pm.force_expand(p)) continue;
                }
                for (uint32_t c : pm.node(p).child)
                    if (!pm.is_leaf(c) && pm.is_visible(c)) todo.push_back(c);
            }
        }
        ops += pm.visible_nodes().size() - visible_before;
        not_restored += pm.face_count() != pm.original().face_count();
        benchmark::DoNotOptimize(pm.face_count());
    }
    state.SetItemsProcessed(int64_t(ops));
    state.counters["forced_per_run"] = double(forced) / double(state.iterations());
    state.counters["not_restored"] = double(not_restored);
}
BENCHMARK(BM_BunnyExpandRandomOrder)->Unit(benchmark::kMillisecond);

// ---------------------------------------------------------------- terrain: refine cost vs mesh size

struct Grid {
    int cols = 0, rows = 0;
    double sx = 1, sy = 1;
    std::vector<double> z;  // row 0 = south
};

Grid read_asc(const std::string& path) {
    std::ifstream f(path);
    if (!f) throw std::runtime_error("cannot open " + path);
    std::string key;
    double ncols = 0, nrows = 0, yll = 0, cell = 0, v = 0;
    for (int i = 0; i < 6; ++i) {
        f >> key >> v;
        for (auto& ch : key) ch = char(std::tolower(ch));
        if (key == "ncols") ncols = v;
        if (key == "nrows") nrows = v;
        if (key == "yllcorner") yll = v;
        if (key == "cellsize") cell = v;
    }
    Grid g;
    g.cols = int(ncols), g.rows = int(nrows);
    g.z.resize(size_t(g.cols) * g.rows);
    for (int r = g.rows - 1; r >= 0; --r)
        for (int c = 0; c < g.cols; ++c) f >> g.z[size_t(r) * g.cols + c];
    if (!f) throw std::runtime_error("short grid " + path);
    const double lat = (yll + nrows * cell / 2) * M_PI / 180;
    g.sx = cell * std::cos(lat) * 111320, g.sy = cell * 110574;
    return g;
}

Grid upsample(const Grid& g, int k) {  // bilinear, k-1 new posts between two old ones
    Grid u;
    u.cols = (g.cols - 1) * k + 1, u.rows = (g.rows - 1) * k + 1;
    u.sx = g.sx / k, u.sy = g.sy / k;
    u.z.resize(size_t(u.cols) * u.rows);
    for (int r = 0; r < u.rows; ++r)
        for (int c = 0; c < u.cols; ++c) {
            const int r0 = std::min(r / k, g.rows - 2), c0 = std::min(c / k, g.cols - 2);
            const double fr = double(r - r0 * k) / k, fc = double(c - c0 * k) / k;
            auto at = [&](int rr, int cc) { return g.z[size_t(rr) * g.cols + cc]; };
            u.z[size_t(r) * u.cols + c] = (1 - fr) * ((1 - fc) * at(r0, c0) + fc * at(r0, c0 + 1)) +
                                          fr * ((1 - fc) * at(r0 + 1, c0) + fc * at(r0 + 1, c0 + 1));
        }
    return u;
}

Mesh tin(const Grid& g) {
    Mesh m;
    m.positions.reserve(g.z.size());
    for (int r = 0; r < g.rows; ++r)
        for (int c = 0; c < g.cols; ++c) m.positions.push_back({c * g.sx, r * g.sy, g.z[size_t(r) * g.cols + c]});
    for (int r = 0; r + 1 < g.rows; ++r)
        for (int c = 0; c + 1 < g.cols; ++c) {
            const uint32_t a = uint32_t(r * g.cols + c), n = uint32_t(g.cols);
            m.triangles.push_back({a, a + 1, a + n + 1});
            m.triangles.push_back({a, a + n + 1, a + n});
        }
    return m;
}

struct TerrainState {
    std::unique_ptr<ProgressiveMesh> pm;
    XYBox box{};
    size_t in_box = 0;
};

// The terrain simplified to 1% by random legal collapses; the box in the middle holds `box_vertices`.
TerrainState make_terrain(int upsampling, size_t box_vertices) {
    Grid g = read_asc(data_file("dem/blanca.asc", "../samples/blanca.asc"));
    if (upsampling > 1) g = upsample(g, upsampling);
    TerrainState s;
    s.pm = std::make_unique<ProgressiveMesh>(tin(g), SurfaceKind::terrain);
    ProgressiveMesh& pm = *s.pm;
    std::mt19937_64 rng(3);
    std::vector<uint32_t> nb;
    const size_t target = pm.visible_count() / 100;
    size_t attempts = 0;
    while (pm.visible_count() > target && attempts < 200 * pm.original().vertex_count()) {
        ++attempts;
        const auto& vis = pm.visible_nodes();
        const uint32_t v = vis[rng() % vis.size()];
        pm.neighbours(v, nb);
        if (!nb.empty()) pm.collapse(v, nb[rng() % nb.size()]);
    }
    const double w = (g.cols - 1) * g.sx, h = (g.rows - 1) * g.sy;
    const double frac = std::sqrt(double(box_vertices) / double(pm.original().vertex_count()));
    s.box = {w * (0.5 - frac / 2), h * (0.5 - frac / 2), w * (0.5 + frac / 2), h * (0.5 + frac / 2)};
    for (const Vec3& p : pm.original().positions)
        s.in_box += p.x >= s.box.min_x && p.x <= s.box.max_x && p.y >= s.box.min_y && p.y <= s.box.max_y;
    return s;
}

// which: 0 small, 1 large (9x the vertices); compacted: the forest renumbered by compact() (as
// the service's saved and loaded meshes are), else in collapse order.
TerrainState& terrain(int which, bool compacted) {
    // the box holds 1% of the SMALL grid's vertices (900) in both, so the two runs do the same work
    static TerrainState small = make_terrain(1, 900);
    static TerrainState large = make_terrain(3, 900);
    static TerrainState small_c, large_c;
    TerrainState& s = which == 0 ? small : large;
    if (!compacted) return s;
    TerrainState& c = which == 0 ? small_c : large_c;
    if (!c.pm) {
        c = {std::make_unique<ProgressiveMesh>(*s.pm), s.box, s.in_box};
        c.pm->compact();
    }
    return c;
}

void BM_TerrainRefineBox(benchmark::State& state) {
    TerrainState& t = terrain(int(state.range(0)), state.range(1) != 0);
    ProgressiveMesh& pm = *t.pm;
    const size_t faces = pm.face_count();
    size_t ops = 0, fine_faces = 0, not_restored = 0;
    // Every iteration refines the same coarse mesh: the journal's exact undo (outside the timing)
    // puts it back. coarsen() would not: after a refine it cannot always re-collapse every node
    // that force_expand opened, and the next iteration would start from a finer mesh.
    std::vector<ProgressiveMesh::Change> journal;
    pm.set_journal(&journal);
    for (auto _ : state) {
        ops += pm.refine(t.box, 0);
        state.PauseTiming();
        fine_faces = pm.face_count();
        pm.undo(journal, 0);
        not_restored += pm.face_count() != faces;
        state.ResumeTiming();
    }
    pm.set_journal(nullptr);
    state.counters["refined_faces"] = double(fine_faces);
    state.counters["not_restored"] = double(not_restored);
    state.SetItemsProcessed(int64_t(ops));
    state.counters["mesh_vertices"] = double(pm.original().vertex_count());
    state.counters["coarse_faces"] = double(faces);
    state.counters["box_vertices"] = double(t.in_box);
    state.counters["expansions"] = double(ops) / double(state.iterations());
}
// args: data set (0 small, 1 large), forest compacted (0 no, 1 yes); the four side by side
BENCHMARK(BM_TerrainRefineBox)->Args({0, 0})->Args({1, 0})->Args({0, 1})->Args({1, 1})->Unit(benchmark::kMicrosecond);

// Construction of the progressive mesh (manifold validation, stars, region grid) of the 3x
// upsampled blanca TIN (806 k vertices, 1.6 M triangles), per input triangle: every build pays it.
void BM_TerrainConstruct(benchmark::State& state) {
    static const Mesh m = tin(upsample(read_asc(data_file("dem/blanca.asc", "../samples/blanca.asc")), 3));
    for (auto _ : state) {
        ProgressiveMesh pm(m, SurfaceKind::terrain);
        benchmark::DoNotOptimize(pm.face_count());
    }
    state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(m.face_count()));
}
BENCHMARK(BM_TerrainConstruct)->Unit(benchmark::kMillisecond);

}  // namespace

