#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <set>
#include <vector>

#include "terrain/error/hausdorff.h"
#include "terrain/error/vertical_error.h"
#include "terrain/ingest/ingest.h"
#include "terrain/mesh/mesh_io.h"
#include "terrain/simplify/greedy.h"
#include "terrain/simplify/qem.h"
#include "terrain/triangulate/delaunay.h"
#include "tests/error/test_meshes.h"

using namespace terrain;

namespace {

using Method = SimplifyResult (*)(ProgressiveMesh&, size_t);
SimplifyResult qem(ProgressiveMesh& pm, size_t target) { return simplify_qem(pm, target); }

const Mesh& bunny() {
    static const Mesh m = read_mesh(TERRAIN_TEST_DATA "/bunny.off");
    return m;
}
const Mesh& cow() {
    static const Mesh m = read_mesh(TERRAIN_TEST_DATA "/cgal_cow.off");
    return m;
}
const Mesh& blanca() {
    static const Mesh m = terrain::testing::ascii_grid_tin(TERRAIN_SAMPLES "/blanca.asc", 100, 100);
    return m;
}

// Metro's budget (10 x the larger face count) in Release; the sanitizer build, 4-5x slower, uses
// 100k samples per direction (on the bunny at 1000 faces: 0.936 % instead of 0.933 %).
SamplingOptions budget() {
    SamplingOptions o;
#ifdef TERRAIN_SANITIZED_BUILD
    o.samples_target = 100000;
#endif
    return o;
}

// Simplifies a copy to `target` faces and checks the structural promises; returns the result mesh.
Mesh simplify_checked(const Mesh& input, SurfaceKind kind, Method method, size_t target, bool expect_exact = true) {
    ProgressiveMesh pm(input, kind);
    const size_t leaves = pm.node_count();
    const SimplifyResult r = method(pm, target);
    EXPECT_EQ(r.input_faces, input.face_count());
    EXPECT_EQ(r.target_faces, target);
    EXPECT_EQ(r.output_faces, pm.face_count());
    EXPECT_EQ(r.exact, expect_exact) << r.note;
    if (expect_exact) {
        EXPECT_EQ(pm.face_count(), target) << r.note;
    }
    // Every collapse is in the forest.
    EXPECT_EQ(pm.node_count(), leaves + r.collapses);
    EXPECT_LE(r.expansions, 1u);
    const Mesh out = pm.current_mesh();
    EXPECT_EQ(out.face_count(), pm.face_count());
    EXPECT_EQ(validate_manifold(out), "");
    EXPECT_EQ(euler_characteristic(out), euler_characteristic(input));
    return out;
}

}  // namespace

TEST(Simplify, QemBunnyAt1000MatchesMetroFigure) {
    const Mesh out = simplify_checked(bunny(), SurfaceKind::general, qem, 1000);
    const HausdorffResult h = hausdorff(bunny(), out, budget());
    // Metro 4.07 gives 0.949 % of the diagonal for endpoint-placement QEM (meshoptimizer) at 1000.
    EXPECT_GT(h.hausdorff_pct, 0.855);
    EXPECT_LT(h.hausdorff_pct, 1.045);
    // Kept vertices are original vertices: no new positions.
    std::vector<Vec3> sorted_in = bunny().positions;
    auto less = [](const Vec3& a, const Vec3& b) { return a.x != b.x ? a.x < b.x : a.y != b.y ? a.y < b.y : a.z < b.z; };
    std::sort(sorted_in.begin(), sorted_in.end(), less);
    for (const Vec3& p : out.positions) EXPECT_TRUE(std::binary_search(sorted_in.begin(), sorted_in.end(), p, less));
}

TEST(Simplify, ShortestEdgeIsWorseThanQemOnBunny) {
    const Mesh by_qem = simplify_checked(bunny(), SurfaceKind::general, qem, 1000);
    const Mesh shortest = simplify_checked(bunny(), SurfaceKind::general, simplify_shortest_edge, 1000);
    const double e_qem = hausdorff(bunny(), by_qem, budget()).hausdorff;
    const double e_short = hausdorff(bunny(), shortest, budget()).hausdorff;
    EXPECT_GT(e_short, 1.2 * e_qem);
}

// The cow with the star of one vertex removed: a general mesh with a border (a hole of one ring).
Mesh cow_with_hole() {
    Mesh m = cow();
    const uint32_t v = 100;
    std::vector<Triangle> kept;
    for (const Triangle& t : m.triangles)
        if (t[0] != v && t[1] != v && t[2] != v) kept.push_back(t);
    m.triangles = kept;
    return compact(m);
}

TEST(Simplify, ExactFaceCountsOnCowAndBunny) {
    const Mesh holed = cow_with_hole();
    ASSERT_EQ(validate_manifold(holed), "");
    ASSERT_EQ(euler_characteristic(holed), 1);
    for (Method m : {Method(qem), Method(simplify_shortest_edge)}) {
        simplify_checked(cow(), SurfaceKind::general, m, 580);
        simplify_checked(bunny(), SurfaceKind::general, m, 6964);
        // With a border an odd difference is reachable: the last collapse is a border one.
        simplify_checked(holed, SurfaceKind::general, m, 581);
        simplify_checked(holed, SurfaceKind::general, m, 580);
    }
}

TEST(Simplify, ClosedMeshOddTargetStopsOneAbove) {
    // The cow and this bunny are closed: every collapse removes two faces, so 581 and 6963 cannot be
    // reached; the run stops at 582 / 6964, the nearest count that keeps at least the requested
    // detail, and says why.
    for (const Mesh* mesh : {&cow(), &bunny()}) {
        const size_t target = mesh == &cow() ? 581 : 6963;
        ProgressiveMesh pm(*mesh, SurfaceKind::general);
        const SimplifyResult r = simplify_qem(pm, target);
        EXPECT_FALSE(r.exact);
        EXPECT_EQ(r.output_faces, target + 1);
        EXPECT_NE(r.note.find("pairs"), std::string::npos);
    }
    // A target at or above the input changes nothing.
    ProgressiveMesh same(cow(), SurfaceKind::general);
    const SimplifyResult s = simplify_shortest_edge(same, cow().face_count());
    EXPECT_TRUE(s.exact);
    EXPECT_EQ(s.collapses, 0u);
}

// The sample DEM as the CLI triangulates it: WGS 84 posts in a local ENU frame, where its rows and
// columns are arcs, so no border post is exactly on the chord of its neighbours. Simplified, the
// border loses most of its posts (held exactly, it kept every one: 1,196 of the 1,786 vertices'
// worth at 1 %), and every original border post stays within the tolerance of the new border.
TEST(Simplify, CurvedGridBorderIsSimplifiedWithinTheTolerance) {
    IngestOptions io;
    io.z_units = "ft";
    const IngestResult r = ingest(TERRAIN_SAMPLES "/blanca.asc", io);
    TriangulateOptions to;
    to.post_spacing = r.post_spacing_m;
    to.grid_width = r.raster_width;
    to.grid_cells = &r.raster_cells;
    const Mesh tin = triangulate(r.enu, to);
    ASSERT_GE(tin.face_count(), 2u * 299 * 299);
    const double tol = border_tolerance_xy(tin);
    EXPECT_GT(tol, 0.05);  // 1e-3 of a 73.5 m or 92.1 m post spacing
    EXPECT_LT(tol, 0.1);
    // border edges: directed edges without their reverse
    auto border_edges = [](const Mesh& m) {
        std::set<std::pair<uint32_t, uint32_t>> all, border;
        for (const Triangle& t : m.triangles)
            for (int k = 0; k < 3; ++k) all.insert({t[k], t[(k + 1) % 3]});
        for (const auto& [a, b] : all)
            if (!all.count({b, a})) border.insert({a, b});
        return border;
    };
    std::set<uint32_t> posts;
    for (const auto& [a, b] : border_edges(tin)) posts.insert(a);
    ASSERT_EQ(posts.size(), 4u * 299);
    for (size_t target : {size_t(1786), size_t(3572)}) {
        const Mesh out = simplify_checked(tin, SurfaceKind::terrain, Method(qem), target);
        const auto border = border_edges(out);
        EXPECT_LT(border.size() * 4, posts.size()) << target;
        // every original border post within the tolerance of the simplified border (brute force)
        double worst = 0;
        for (uint32_t v : posts) {
            const Vec3 p = tin.positions[v];
            double best = INFINITY;
            for (const auto& [a, b] : border) {
                const Vec3 u = out.positions[a], w = out.positions[b];
                const double dx = w.x - u.x, dy = w.y - u.y;
                const double t = std::clamp(((p.x - u.x) * dx + (p.y - u.y) * dy) / (dx * dx + dy * dy), 0.0, 1.0);
                best = std::min(best, std::hypot(p.x - u.x - t * dx, p.y - u.y - t * dy));
            }
            worst = std::max(worst, best);
        }
        EXPECT_LE(worst, tol * (1 + 1e-9)) << target;
        EXPECT_GT(worst, 0) << target;  // the border did move: the test sees curved borders
        const VerticalError v = vertical_error(tin, out);
        EXPECT_EQ(v.posts_outside, 0u);
        EXPECT_EQ(v.posts, tin.vertex_count());
        EXPECT_EQ(v.flipped_triangles, 0u);
    }
}

TEST(Simplify, TerrainTinExactCountNoFlipNoPostOutside) {
    const Mesh& tin = blanca();
    ASSERT_EQ(tin.face_count(), 2u * 99 * 99);
    ASSERT_EQ(count_non_ccw_xy(tin), 0u);
    double vmax[2] = {0, 0};
    int i = 0;
    for (Method m : {Method(qem), Method(simplify_shortest_edge)}) {
        for (size_t target : {size_t(2001), size_t(400)}) {
            const Mesh out = simplify_checked(tin, SurfaceKind::terrain, m, target);
            EXPECT_EQ(count_non_ccw_xy(out), 0u);
            const VerticalError v = vertical_error(tin, out);
            EXPECT_EQ(v.posts_outside, 0u);
            EXPECT_EQ(v.flipped_triangles, 0u);
            EXPECT_EQ(v.posts, tin.vertex_count());
            EXPECT_GE(v.max, v.max_at_posts);
            if (target == 2001) {
                vmax[i] = v.max;
                // The vertical error bounds the 3D one from above.
                const HausdorffResult h = hausdorff(tin, out, budget());
                EXPECT_LE(h.hausdorff, v.max * (1 + 1e-9));
            }
        }
        ++i;
    }
    EXPECT_LT(vmax[0], vmax[1]);  // QEM beats shortest edge at the posts' max error
}

TEST(Simplify, QuadricOfAPlaneIsSquaredDistanceTimesWeight) {
    Quadric q;
    q.add_plane({0, 0, 1}, -2, 3);  // z = 2, weight 3
    EXPECT_DOUBLE_EQ(q.evaluate({5, -1, 2}), 0);
    EXPECT_DOUBLE_EQ(q.evaluate({5, -1, 4}), 3 * 4);
    // A single triangle: every corner lies on its plane and on its border planes.
    const Mesh tri = terrain::testing::unit_square(1);
    const auto qs = vertex_quadrics(tri, SurfaceKind::general);
    for (size_t v = 0; v < 4; ++v) EXPECT_NEAR(qs[v].evaluate(tri.positions[v]), 0, 1e-12);
    // Moving a corner off the border line costs the border penalty.
    EXPECT_GT(qs[0].evaluate({0.5, -0.5, 1}), 10.0);
}

// Terrain border planes hold the border edge and its horizontal normal: they charge a border
// corner for leaving the border's height profile, where Garland's upright plane charges it for
// leaving the border's line in xy (which on terrain the border rule bounds).
TEST(Simplify, TerrainBorderPlanesHoldTheBorderHeightProfile) {
    const Mesh sq = terrain::testing::unit_square(1);
    const auto general = vertex_quadrics(sq, SurfaceKind::general), tin = vertex_quadrics(sq, SurfaceKind::terrain);
    for (size_t v = 0; v < 4; ++v) EXPECT_NEAR(tin[v].evaluate(sq.positions[v]), 0, 1e-12);
    const Vec3 up{0, 0, 2}, out{0, -1, 1};  // corner 0 raised by 1; moved 1 out across its border
    // raised: only the face plane (weight: the area, 1/2 per face) in Garland's form; the two border
    // planes (weight 100 x length^2) as well on terrain
    EXPECT_NEAR(general[0].evaluate(up), 0.5 + 0.5, 1e-9);
    EXPECT_NEAR(tin[0].evaluate(up), 0.5 + 0.5 + 100 + 100, 1e-9);
    // moved out of the square in the data's plane: free on terrain (both border planes are z = 1
    // here), one border penalty in Garland's form (the upright plane y = 0 of the edge it leaves)
    EXPECT_NEAR(tin[0].evaluate(out), 0, 1e-9);
    EXPECT_NEAR(general[0].evaluate(out), 100, 1e-9);
}

namespace {

// A hashed cost per directed edge: both directions of an edge differ and, as floats, some edges tie,
// so the order is the cost's and the tie rule's alone.
struct HashCost : CollapseCost {
    double cost(const ProgressiveMesh&, uint32_t from, uint32_t to) override {
        uint64_t x = ((uint64_t(from) << 32) | to) * 0x9e3779b97f4a7c15ULL;
        x ^= x >> 29;
        x *= 0xbf58476d1ce4e5b9ULL;
        x ^= x >> 32;
        return double(x >> 40) * 0x1.0p-24;  // 24 bits: ties happen
    }
    void collapsed(const ProgressiveMesh&, uint32_t, uint32_t, uint32_t) override {}
};

// A hashed cost of the moving node's id and the kept node's position: it sees the target through
// its position only (by_target_position), as QEM and shortest edge do, so the driver skips the
// costs a collapse cannot change; as floats some edges tie.
struct PositionHashCost : CollapseCost {
    double cost(const ProgressiveMesh& pm, uint32_t from, uint32_t to) override {
        const Vec3 p = pm.position(to);
        uint64_t x = from;
        for (double c : {p.x, p.y, p.z}) {
            uint64_t bits;
            std::memcpy(&bits, &c, sizeof bits);
            x = (x ^ bits) * 0x9e3779b97f4a7c15ULL;
            x ^= x >> 31;
        }
        return double(x >> 40) * 0x1.0p-24;
    }
    void collapsed(const ProgressiveMesh&, uint32_t, uint32_t, uint32_t) override {}
    bool by_target_position() const override { return true; }
};

struct ReferenceRun {
    size_t refusals = 0, end_game = 0;
};

// The driver's rule by brute force: every step scans every directed edge for the cheapest one not
// refused (float cost, then lower moved id, then the kept node's lower position leaf). A refused
// edge stays refused until the moving node's one-ring changes; with one face left an interior edge
// is skipped until the next rescan; with nothing left every refusal is lifted once.
ReferenceRun reference_greedy(ProgressiveMesh& pm, size_t goal, CollapseCost& cost) {
    ReferenceRun run;
    std::map<uint32_t, std::vector<std::pair<uint32_t, bool>>> refused;  // node -> (target, end game)
    auto is_refused = [&](uint32_t v, uint32_t n) {
        auto it = refused.find(v);
        if (it == refused.end()) return false;
        for (const auto& r : it->second)
            if (r.first == n) return true;
        return false;
    };
    std::vector<uint32_t> ring;
    bool rescanned = false;
    while (pm.face_count() > goal) {
        bool found = false;
        float best = 0;
        uint32_t bf = kNone, bt = kNone;
        for (uint32_t v : pm.visible_nodes()) {
            pm.neighbours(v, ring);
            for (uint32_t n : ring) {
                if (is_refused(v, n)) continue;
                const float c = float(cost.cost(pm, v, n));
                const auto leaf = [&](uint32_t x) { return pm.node(x).position_leaf; };
                if (!found || c < best || (c == best && (v < bf || (v == bf && leaf(n) < leaf(bt)))))
                    found = true, best = c, bf = v, bt = n;
            }
        }
        if (!found) {
            if (rescanned) break;
            refused.clear();
            rescanned = true;
            continue;
        }
        const size_t left = pm.face_count() - goal;
        if (left == 1 && !pm.is_boundary_edge(bf, bt)) {
            refused[bf].push_back({bt, true});
            ++run.end_game;
            continue;
        }
        const uint32_t node = pm.collapse(bf, bt);
        if (node == kNone) {
            refused[bf].push_back({bt, false});
            ++run.refusals;
            continue;
        }
        rescanned = false;
        refused.erase(bf);
        refused.erase(bt);
        pm.neighbours(node, ring);
        for (uint32_t n : ring) {
            auto it = refused.find(n);
            if (it == refused.end()) continue;
            auto& list = it->second;
            list.erase(std::remove_if(list.begin(), list.end(), [](const auto& r) { return !r.second; }), list.end());
        }
    }
    return run;
}

}  // namespace

TEST(Simplify, GreedyTakesTheCheapestUnrefusedEdgeEveryTime) {
    // The heap of per-node bests must make the same collapses, in the same order, as a scan of every
    // directed edge before each one: the forests must be identical node by node. Both kinds of cost
    // model: one keyed by the nodes' ids, and one that sees the target's position only, for which
    // the driver leaves out the costs a collapse cannot lower.
    const Mesh tin = terrain::testing::ascii_grid_tin(TERRAIN_SAMPLES "/blanca.asc", 30, 30);
    struct Case {
        const Mesh* mesh;
        SurfaceKind kind;
        size_t target;
    };
    const Mesh holed = cow_with_hole();
    size_t refusals = 0, end_game = 0;
    HashCost by_ids;
    PositionHashCost by_position;
    for (CollapseCost* cost : {static_cast<CollapseCost*>(&by_ids), static_cast<CollapseCost*>(&by_position)}) {
        SCOPED_TRACE(cost == &by_ids ? "cost by ids" : "cost by target position");
        for (const Case& c : {Case{&tin, SurfaceKind::terrain, 101}, Case{&tin, SurfaceKind::terrain, 100},
                              Case{&holed, SurfaceKind::general, 581}}) {
            ProgressiveMesh heap_pm(*c.mesh, c.kind), scan_pm(*c.mesh, c.kind);
            const SimplifyResult r = greedy_simplify(heap_pm, c.target, *cost);
            ASSERT_EQ(r.expansions, 0u) << "the reference has no undo of a border collapse";
            const ReferenceRun ref = reference_greedy(scan_pm, c.target, *cost);
            refusals += ref.refusals;
            end_game += ref.end_game;
            EXPECT_EQ(heap_pm.face_count(), scan_pm.face_count());
            ASSERT_EQ(heap_pm.node_count(), scan_pm.node_count());
            for (uint32_t id = uint32_t(c.mesh->positions.size()); id < heap_pm.node_count(); ++id) {
                const size_t collapse = id - c.mesh->positions.size();
                ASSERT_EQ(heap_pm.node(id).child, scan_pm.node(id).child) << "collapse " << collapse;
                ASSERT_EQ(heap_pm.node(id).position_leaf, scan_pm.node(id).position_leaf);
            }
        }
    }
    // The cases reach both kinds of skipped edge.
    EXPECT_GT(refusals, 100u);
    EXPECT_GT(end_game, 0u);
}
