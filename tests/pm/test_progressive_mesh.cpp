// Property and scenario tests of the collapse-tree progressive mesh (paper sections III.A-C).
// Every check of the current mesh uses the independent validators of terrain/mesh/mesh.h.
#include <gtest/gtest.h>
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <sstream>

#include "terrain/mesh/mesh.h"
#include "terrain/mesh/mesh_io.h"
#include "terrain/pm/progressive_mesh.h"
#include "terrain/pm/region_mesh.h"

using namespace terrain;

namespace {

// ESRI ASCII grid window -> TIN (two counter-clockwise triangles per cell), metres from degrees.
Mesh asc_window(const std::string& path, int row0, int col0, int rows, int cols) {
    std::ifstream f(path);
    if (!f) throw std::runtime_error("cannot open " + path);
    std::string key;
    double ncols = 0, nrows = 0, xll = 0, yll = 0, cell = 0, nodata = 0;
    for (int i = 0; i < 6; ++i) {
        double v;
        f >> key >> v;
        for (auto& ch : key) ch = char(std::tolower(ch));
        if (key == "ncols") ncols = v;
        else if (key == "nrows") nrows = v;
        else if (key == "xllcorner") xll = v;
        else if (key == "yllcorner") yll = v;
        else if (key == "cellsize") cell = v;
        else if (key == "nodata_value") nodata = v;
    }
    (void)xll, (void)nodata;
    const int nc = int(ncols), nr = int(nrows);
    std::vector<double> z(size_t(nc) * nr);
    for (double& v : z) f >> v;
    if (!f) throw std::runtime_error("short grid " + path);
    const double lat = (yll + nr * cell / 2) * M_PI / 180;
    const double sx = cell * std::cos(lat) * 111320, sy = cell * 110574;
    Mesh m;
    for (int r = 0; r < rows; ++r)      // r counted from the south edge of the window
        for (int c = 0; c < cols; ++c) {
            const int file_row = row0 + rows - 1 - r;  // file rows run north to south
            m.positions.push_back({c * sx, r * sy, z[size_t(file_row) * nc + col0 + c]});
        }
    auto id = [&](int r, int c) { return uint32_t(r * cols + c); };
    for (int r = 0; r + 1 < rows; ++r)
        for (int c = 0; c + 1 < cols; ++c) {
            m.triangles.push_back({id(r, c), id(r, c + 1), id(r + 1, c + 1)});
            m.triangles.push_back({id(r, c), id(r + 1, c + 1), id(r + 1, c)});
        }
    return m;
}

Mesh blanca(int n) { return asc_window(TERRAIN_SAMPLES "/blanca.asc", 100, 120, n, n); }

// A planar-ish grid with vertex id r*n+c at (c, r).
Mesh grid(int n) {
    Mesh m;
    for (int r = 0; r < n; ++r)
        for (int c = 0; c < n; ++c) m.positions.push_back({double(c), double(r), 0.05 * c * r});
    for (int r = 0; r + 1 < n; ++r)
        for (int c = 0; c + 1 < n; ++c) {
            const uint32_t a = r * n + c;
            m.triangles.push_back({a, a + 1, a + n + 1});
            m.triangles.push_back({a, a + n + 1, a + n});
        }
    return m;
}

// grid(n) with each triangle removed with chance 1/one_in: holes, borders and pinched vertices.
Mesh holed_grid(int n, int one_in, std::mt19937_64& rng) {
    Mesh g = grid(n);
    std::vector<Triangle> kept;
    for (const Triangle& t : g.triangles)
        if (rng() % one_in != 0) kept.push_back(t);
    g.triangles = kept;
    return g;
}

Triangle canonical(Triangle t) {  // rotation with the smallest index first: keeps orientation
    const int i = int(std::min_element(t.begin(), t.end()) - t.begin());
    return {t[i], t[(i + 1) % 3], t[(i + 2) % 3]};
}

std::vector<Triangle> canonical_set(const std::vector<Triangle>& ts) {
    std::vector<Triangle> out;
    for (const Triangle& t : ts) out.push_back(canonical(t));
    std::sort(out.begin(), out.end());
    return out;
}

// The current triangles in node ids.
std::vector<Triangle> current_set(const ProgressiveMesh& pm) {
    std::vector<Triangle> ts;
    for (uint32_t t = 0; t < pm.original().triangles.size(); ++t)
        if (pm.is_alive(t)) ts.push_back(pm.current_triangle(t));
    return canonical_set(ts);
}

// Independent checks of the current mesh. Returns "" or the first problem.
std::string check_current(const ProgressiveMesh& pm, long chi0) {
    const Mesh m = pm.current_mesh();
    const std::string bad = validate_manifold(m);
    if (!bad.empty()) return bad;
    if (euler_characteristic(m) != chi0)
        return "euler characteristic " + std::to_string(euler_characteristic(m)) + " != " + std::to_string(chi0);
    if (m.face_count() != pm.face_count()) return "face_count disagrees";
    if (m.vertex_count() != pm.visible_count()) return "visible_count disagrees";
    for (const Triangle& t : m.triangles) {
        const Vec3 n = face_normal(m, t);
        if (!(dot(n, n) > 0)) return "degenerate face";
    }
    if (pm.kind() == SurfaceKind::terrain) {
        if (count_non_ccw_xy(m) != 0) return "triangle not counter-clockwise in xy";
        // the covered xy domain never changes: no post falls outside, no overlap
        auto area = [](const Mesh& mm) {
            double a = 0;
            for (const Triangle& t : mm.triangles)
                a += signed_area2_xy(mm.positions[t[0]], mm.positions[t[1]], mm.positions[t[2]]);
            return a;
        };
        const double a0 = area(pm.original()), a1 = area(m);
        if (std::abs(a1 - a0) > 1e-9 * a0) return "covered area changed: " + std::to_string(a1) + " vs " + std::to_string(a0);
    }
    return "";
}

uint32_t random_visible(const ProgressiveMesh& pm, std::mt19937_64& rng) {
    const auto& vis = pm.visible_nodes();
    return vis[rng() % vis.size()];
}

// A random visible collapse point that is not the newest node (out of order); kNone if none found.
uint32_t random_collapse_point(const ProgressiveMesh& pm, std::mt19937_64& rng) {
    const auto& vis = pm.visible_nodes();
    uint32_t newest = 0;
    for (int k = 0; k < 64; ++k) {
        const uint32_t v = vis[rng() % vis.size()];
        if (!pm.is_leaf(v) && v + 1 != pm.node_count()) return v;
        newest = std::max(newest, v);
    }
    return kNone;
}

// One random legal-or-not collapse attempt; checks that a refused collapse changes nothing.
bool try_random_collapse(ProgressiveMesh& pm, std::mt19937_64& rng, std::vector<uint32_t>& nb) {
    const uint32_t v = random_visible(pm, rng);
    pm.neighbours(v, nb);
    if (nb.empty()) return false;
    const uint32_t to = nb[rng() % nb.size()];
    const std::string why = pm.why_not_collapse(v, to);
    const size_t faces = pm.face_count(), nodes = pm.node_count();
    const uint32_t q = pm.collapse(v, to);
    EXPECT_EQ(q == kNone, !why.empty()) << why;
    if (q == kNone) {
        EXPECT_EQ(pm.face_count(), faces);
        EXPECT_EQ(pm.node_count(), nodes);
        EXPECT_TRUE(pm.is_visible(v) && pm.is_visible(to));
        return false;
    }
    EXPECT_FALSE(pm.is_visible(v));
    EXPECT_TRUE(pm.is_visible(q));
    EXPECT_EQ(pm.node(q).child[0], v);
    EXPECT_EQ(pm.node(q).child[1], to);
    return true;
}

// Expands everything (force_expand over the visible collapse points until none is left).
size_t expand_all(ProgressiveMesh& pm) {
    for (int round = 0; round < 1000; ++round) {
        std::vector<uint32_t> todo;
        for (uint32_t v : pm.visible_nodes())
            if (!pm.is_leaf(v)) todo.push_back(v);
        if (todo.empty()) return 0;
        std::sort(todo.rbegin(), todo.rend());
        bool progress = false;
        for (uint32_t v : todo)
            if (pm.is_visible(v) && pm.force_expand(v)) progress = true;
        if (!progress) {
            for (uint32_t v : todo)
                if (pm.is_visible(v)) std::fprintf(stderr, "stuck %u: %s\n", v, pm.why_not_expand(v).c_str());
            return todo.size();
        }
    }
    return 1;
}

struct RandomRun {
    int collapses;      // first phase: collapses only
    int mixed;          // second phase: collapses, out-of-order expansions, force expansions
    int check_every;
};

void random_run(ProgressiveMesh& pm, uint64_t seed, RandomRun run) {
    const long chi0 = euler_characteristic(pm.original());
    const auto original = canonical_set(pm.original().triangles);
    std::mt19937_64 rng(seed);
    std::vector<uint32_t> nb;
    int made = 0, refused = 0, expanded = 0, forced = 0, forced_blocked = 0, step = 0;
    for (int i = 0; i < run.collapses; ++i, ++step) {
        if (try_random_collapse(pm, rng, nb)) ++made;
        else ++refused;
        if (step % run.check_every == 0) {
            ASSERT_EQ(check_current(pm, chi0), "") << "step " << step;
        }
    }
    for (int i = 0; i < run.mixed; ++i, ++step) {
        const uint64_t r = rng() % 100;
        if (r < 50) {
            made += try_random_collapse(pm, rng, nb);
        } else {
            const uint32_t p = random_collapse_point(pm, rng);
            if (p == kNone) continue;
            const size_t faces = pm.face_count();
            if (r < 85) {
                const std::string why = pm.why_not_expand(p);
                const bool ok = pm.expand(p);
                ASSERT_EQ(ok, why.empty()) << why;
                if (ok) {
                    ++expanded;
                    const size_t sides = (pm.node(p).side[1] == kNone) ? 1 : 2;
                    EXPECT_EQ(pm.face_count(), faces + sides);
                    EXPECT_TRUE(pm.is_visible(pm.node(p).child[0]) && pm.is_visible(pm.node(p).child[1]));
                } else {
                    EXPECT_EQ(pm.face_count(), faces);
                }
            } else {
                const bool blocked = !pm.why_not_expand(p).empty();
                const size_t vis = pm.visible_count();
                const bool ok = pm.force_expand(p);
                forced += ok;
                if (blocked && ok) ++forced_blocked;
                if (ok) {
                    EXPECT_FALSE(pm.is_visible(p));
                } else {  // a failed force_expand changes nothing
                    EXPECT_EQ(pm.face_count(), faces);
                    EXPECT_EQ(pm.visible_count(), vis);
                    EXPECT_TRUE(pm.is_visible(p));
                }
            }
        }
        if (step % run.check_every == 0) {
            ASSERT_EQ(check_current(pm, chi0), "") << "step " << step;
        }
    }
    ASSERT_EQ(check_current(pm, chi0), "");
    std::fprintf(stderr, "collapses %d, expansions %d, force_expands %d (%d of them past a refused expand)\n", made,
                 expanded, forced, forced_blocked);
    if (run.mixed > 0) {
        EXPECT_GT(forced_blocked, 0) << "force_expand was never needed: the test does not exercise it";
    }
    EXPECT_GT(made, run.collapses / 3);
    if (run.mixed > 0) {
        EXPECT_GT(expanded + forced, run.mixed / 20);
    }
    EXPECT_LT(pm.face_count(), pm.original().face_count());
    ASSERT_EQ(expand_all(pm), 0u) << "collapse points left that could not be expanded";
    ASSERT_EQ(check_current(pm, chi0), "");
    EXPECT_EQ(pm.visible_count(), compact(pm.original()).vertex_count());
    EXPECT_EQ(current_set(pm), original);
    (void)refused;
}

}  // namespace

// ---------------------------------------------------------------- random property tests

TEST(ProgressiveMesh, RandomOpsCow) {
    ProgressiveMesh pm(read_mesh(TERRAIN_TEST_DATA "/cgal_cow.off"), SurfaceKind::general);
    random_run(pm, 1234, {2000, 3000, 20});
}

TEST(ProgressiveMesh, RandomOpsHorizonsBordered) {
    const Mesh h = read_mesh(TERRAIN_TEST_DATA "/cgal_horizons.off");
    ASSERT_EQ(validate_manifold(h), "");
    ProgressiveMesh pm(h, SurfaceKind::general);
    random_run(pm, 99, {1000, 2000, 6});
}

TEST(ProgressiveMesh, RandomOpsBunny) {
    ProgressiveMesh pm(read_mesh(TERRAIN_TEST_DATA "/bunny.off"), SurfaceKind::general);
    random_run(pm, 7, {20000, 6000, 6500});
}

TEST(ProgressiveMesh, RandomOpsTerrainTin) {
    ProgressiveMesh pm(blanca(60), SurfaceKind::terrain);
    random_run(pm, 2024, {3000, 3000, 25});
}

TEST(ProgressiveMesh, RandomOpsTerrainTinDeep) {
    // simplified to a few percent, then heavy out-of-order traffic
    ProgressiveMesh pm(blanca(40), SurfaceKind::terrain);
    random_run(pm, 5, {8000, 4000, 10});
}

// ---------------------------------------------------------------- the paper's Fig. 4

TEST(ProgressiveMesh, PaperFig4OutOfOrderExpansion) {
    // 5x5 grid, id = row*5 + col. e1 = 12 -> 13 makes q1; e2 = 17 -> 18 has the triangle
    // (12, 18, 17), now (q1, 18, 17), on its edge: q1 is a relevant vertex of q2.
    ProgressiveMesh pm(grid(5), SurfaceKind::terrain);
    const auto original = canonical_set(pm.original().triangles);
    const long chi0 = euler_characteristic(pm.original());
    const uint32_t q1 = pm.collapse(12, 13);
    ASSERT_NE(q1, kNone);
    ASSERT_EQ(check_current(pm, chi0), "");
    ASSERT_EQ(pm.why_not_collapse(17, 18), "");
    const uint32_t q2 = pm.collapse(17, 18);
    ASSERT_NE(q2, kNone);
    ASSERT_EQ(check_current(pm, chi0), "");
    EXPECT_EQ(pm.face_count(), 32u - 4u);
    // one side triangle of q2 is the original (12, 18, 17); its third corner traces back to q1
    bool q1_relevant = false;
    for (uint32_t s : pm.node(q2).side) {
        if (s == kNone) continue;
        const Triangle o = pm.original().triangles[s];
        for (uint32_t v : o)
            if (v != 17 && v != 18 && pm.representative(v) == q1) q1_relevant = true;
    }
    EXPECT_TRUE(q1_relevant);
    // expand q1 first (out of order): its relevant vertex 18 is inside q2 now (case (1))
    ASSERT_EQ(pm.why_not_expand(q1), "");
    ASSERT_TRUE(pm.expand(q1));
    ASSERT_EQ(check_current(pm, chi0), "");
    EXPECT_TRUE(pm.is_visible(12) && pm.is_visible(13) && pm.is_visible(q2));
    // the triangle that carried q1 for q2 now carries 12 (case (2): the half linked to q2's side)
    bool found = false;
    for (uint32_t t = 0; t < pm.original().triangles.size(); ++t)
        if (pm.is_alive(t)) {
            const auto c = canonical(pm.current_triangle(t));
            if (c == canonical({11, 12, q2})) found = true;
        }
    EXPECT_TRUE(found);
    ASSERT_TRUE(pm.expand(q2));
    ASSERT_EQ(check_current(pm, chi0), "");
    EXPECT_EQ(current_set(pm), original);
    EXPECT_EQ(pm.face_count(), 32u);
}

// ---------------------------------------------------------------- illegal operations

namespace {
Mesh fan_with_dent() {
    // centre 0, ring 1..6; ring vertex 3 dents towards the centre so that moving 0 onto 1 flips (0,3,4)
    Mesh m;
    m.positions = {{0, 0, 0}, {2, 0, 0}, {2, 2, 0}, {0.3, 0.5, 0}, {-1, 1, 0}, {-1, -1, 0}, {1, -1, 0}};
    m.triangles = {{0, 1, 2}, {0, 2, 3}, {0, 3, 4}, {0, 4, 5}, {0, 5, 6}, {0, 6, 1}};
    return m;
}
Mesh tetrahedron() {
    Mesh m;
    m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    m.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
    return m;
}
Mesh bipyramid() {  // two tetrahedra glued on the triangle 0 1 2 (which is not a face)
    Mesh m;
    m.positions = {{1, 0, 0}, {-0.5, 0.8, 0}, {-0.5, -0.8, 0}, {0, 0, 1}, {0, 0, -1}};
    m.triangles = {{0, 1, 3}, {1, 2, 3}, {2, 0, 3}, {1, 0, 4}, {2, 1, 4}, {0, 2, 4}};
    return m;
}
void expect_refused(ProgressiveMesh& pm, uint32_t from, uint32_t to, const std::string& reason) {
    const auto before = current_set(pm);
    const size_t nodes = pm.node_count();
    const std::string why = pm.why_not_collapse(from, to);
    EXPECT_NE(why.find(reason), std::string::npos) << "got '" << why << "'";
    EXPECT_EQ(pm.collapse(from, to), kNone);
    EXPECT_EQ(current_set(pm), before);
    EXPECT_EQ(pm.node_count(), nodes);
    EXPECT_TRUE(pm.is_visible(from) && pm.is_visible(to));
}
}  // namespace

TEST(ProgressiveMesh, IllegalCollapsesAreRefusedWithAReason) {
    {
        ProgressiveMesh pm(fan_with_dent(), SurfaceKind::terrain);
        expect_refused(pm, 2, 5, "not adjacent");
        expect_refused(pm, 0, 1, "flips triangle");
        expect_refused(pm, 1, 0, "border vertex");  // a border corner may not leave the border
        EXPECT_EQ(pm.why_not_collapse(0, 5), "");
    }
    {
        ProgressiveMesh pm(tetrahedron(), SurfaceKind::general);
        for (uint32_t a = 0; a < 4; ++a)
            for (uint32_t b = 0; b < 4; ++b)
                if (a != b) expect_refused(pm, a, b, "duplicate face");
    }
    {
        ProgressiveMesh pm(bipyramid(), SurfaceKind::general);
        expect_refused(pm, 0, 1, "link condition");
        expect_refused(pm, 2, 1, "link condition");
        EXPECT_EQ(pm.why_not_collapse(3, 0), "");  // pole onto the equator is fine
        // and once 3 is gone, the remaining tetrahedron refuses everything
        ASSERT_NE(pm.collapse(3, 0), kNone);
        EXPECT_EQ(check_current(pm, 2), "");
        EXPECT_NE(pm.why_not_collapse(4, 1), "");
    }
    {
        ProgressiveMesh pm(grid(5), SurfaceKind::terrain);
        expect_refused(pm, 0, 1, "border vertex not on a straight border");  // corner
        EXPECT_EQ(pm.why_not_collapse(1, 2), "");                           // straight bottom edge
        expect_refused(pm, 1, 6, "border vertex would leave the border");
        const uint32_t q = pm.collapse(12, 13);
        ASSERT_NE(q, kNone);
        EXPECT_EQ(pm.why_not_collapse(12, 7), "not visible");
        EXPECT_EQ(pm.why_not_expand(12), "not visible");
        EXPECT_EQ(pm.why_not_expand(7), "leaf");
        EXPECT_FALSE(pm.expand(7));
    }
}

// The collapse check judges the new fan around the collapse point from counts of the two
// one-rings (progressive_mesh.cpp). Against the resulting mesh itself, built here: its faces must
// pass validate_manifold (each edge at most twice with opposite orientations, no face twice) and
// the kept vertex must have at most one open fan (neighbours minus triangles <= 1). Meshes: grids
// with random triangles removed, so that pinched vertices (several fans), holes and lone triangles
// occur, and two tetrahedra glued at a vertex, whose every collapse repeats a face.
TEST(ProgressiveMesh, CollapseFanCheckAgreesWithTheResultingMesh) {
    const auto fan_fault = [](const std::string& why) {
        return why == "duplicate face" || why == "non-manifold vertex" || why == "non-manifold edge";
    };
    // true when collapsing from onto to leaves a manifold mesh with one fan at `to`
    const auto result_ok = [](const ProgressiveMesh& pm, uint32_t from, uint32_t to) {
        Mesh m;
        std::vector<uint32_t> id(pm.node_count(), kNone);
        for (uint32_t v : pm.visible_nodes()) id[v] = uint32_t(m.positions.size()), m.positions.push_back(pm.position(v));
        for (uint32_t t = 0; t < pm.original().triangles.size(); ++t) {
            if (!pm.is_alive(t)) continue;
            Triangle c = pm.current_triangle(t);
            for (uint32_t& x : c) x = id[x == from ? to : x];
            if (c[0] != c[1] && c[1] != c[2] && c[0] != c[2]) m.triangles.push_back(c);
        }
        if (!validate_manifold(m).empty()) return false;
        std::set<uint32_t> ring;
        int tris = 0;
        for (const Triangle& c : m.triangles)
            if (std::find(c.begin(), c.end(), id[to]) != c.end()) {
                ++tris;
                for (uint32_t x : c)
                    if (x != id[to]) ring.insert(x);
            }
        return int(ring.size()) - tris <= 1;
    };
    std::vector<Mesh> meshes;
    std::mt19937_64 rng(11);
    for (int k = 0; k < 6; ++k) meshes.push_back(holed_grid(9, 5, rng));
    {
        Mesh two;  // tetrahedra sharing vertex 0
        two.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {-1, 0, 0}, {0, -1, 0}, {0, 0, -1}};
        two.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}, {0, 5, 4}, {0, 4, 6}, {0, 6, 5}, {4, 5, 6}};
        meshes.push_back(two);
    }
    std::map<std::string, int> seen;
    for (const Mesh& mesh : meshes) {
        ASSERT_EQ(validate_manifold(mesh), "");
        ProgressiveMesh pm(mesh, SurfaceKind::general);
        for (int step = 0; step < 60 && pm.face_count() > 2; ++step) {
            // every directed edge of the current mesh
            std::vector<std::pair<uint32_t, uint32_t>> edges;
            for (uint32_t t = 0; t < pm.original().triangles.size(); ++t)
                if (pm.is_alive(t)) {
                    const Triangle c = pm.current_triangle(t);
                    for (int i = 0; i < 3; ++i) edges.push_back({c[i], c[(i + 1) % 3]}), edges.push_back({c[(i + 1) % 3], c[i]});
                }
            std::vector<std::pair<uint32_t, uint32_t>> legal;
            for (const auto& [a, b] : edges) {
                const std::string why = pm.why_not_collapse(a, b);
                if (why == "" || why == "flips triangle" || fan_fault(why)) {
                    EXPECT_EQ(result_ok(pm, a, b), !fan_fault(why)) << a << " -> " << b << ": '" << why << "'";
                    ++seen[why];
                }
                if (why.empty()) legal.push_back({a, b});
            }
            if (legal.empty()) break;
            const auto [a, b] = legal[rng() % legal.size()];
            ASSERT_NE(pm.collapse(a, b), kNone);
            ASSERT_EQ(validate_manifold(pm.current_mesh()), "");
        }
    }
    // both faults and legal collapses occurred
    EXPECT_GT(seen["non-manifold vertex"], 0);
    EXPECT_GT(seen["duplicate face"], 0);
    EXPECT_GT(seen[""], 0);
}

// collapse(from, to, &ring) gives the new node's one-ring from the check's walks: exactly what
// neighbours(node) finds, each neighbour once, the first `kept` from to's old one-ring and the rest
// from from's alone. Random legal collapses on meshes with holes and pinched vertices (grids with
// random triangles removed, both surface kinds: terrain adds the border rule) and on the cow.
TEST(ProgressiveMesh, CollapseRingIsTheNewNodesOneRing) {
    std::vector<std::pair<Mesh, SurfaceKind>> cases;
    std::mt19937_64 rng(5);
    for (int k = 0; k < 6; ++k) cases.push_back({holed_grid(12, 6, rng), k % 2 ? SurfaceKind::terrain : SurfaceKind::general});
    cases.push_back({read_mesh(TERRAIN_TEST_DATA "/cgal_cow.off"), SurfaceKind::general});
    size_t checked = 0, kept_total = 0, moved_total = 0, shrunk = 0;
    for (const auto& [mesh, kind] : cases) {
        ProgressiveMesh pm(mesh, kind);
        std::vector<uint32_t> ring_to, ring_from, now;
        CollapseRing ring;
        for (int step = 0; step < 1500 && pm.face_count() > 4; ++step) {
            const auto& vis = pm.visible_nodes();
            const uint32_t from = vis[rng() % vis.size()];
            pm.neighbours(from, ring_from);
            if (ring_from.empty()) continue;
            const uint32_t to = ring_from[rng() % ring_from.size()];
            pm.neighbours(to, ring_to);
            const size_t before = ring_from.size() + ring_to.size(), faces = pm.face_count();
            const uint32_t node = pm.collapse(from, to, &ring);
            if (node == kNone) continue;
            pm.neighbours(node, now);
            ASSERT_LE(ring.kept, ring.nodes.size());
            EXPECT_EQ(std::set<uint32_t>(ring.nodes.begin(), ring.nodes.end()), std::set<uint32_t>(now.begin(), now.end()));
            EXPECT_EQ(ring.nodes.size(), now.size());  // no neighbour twice
            const std::set<uint32_t> old_to(ring_to.begin(), ring_to.end());
            for (size_t i = 0; i < ring.nodes.size(); ++i)
                EXPECT_EQ(old_to.count(ring.nodes[i]) == 1, i < ring.kept) << "neighbour " << ring.nodes[i];
            kept_total += ring.kept;
            moved_total += ring.nodes.size() - ring.kept;
            // the union of the two rings less from, to and the common neighbours (the third
            // corners, one per removed face), unless a third corner left the ring
            const size_t thirds = faces - pm.face_count();
            EXPECT_LE(ring.nodes.size() + 2 + thirds, before);
            shrunk += ring.nodes.size() + 2 + thirds < before;
            ++checked;
        }
    }
    // the walks saw many collapses, with both parts of the ring and third corners that left it
    EXPECT_GT(checked, 1000u);
    EXPECT_GT(kept_total, 0u);
    EXPECT_GT(moved_total, 0u);
    EXPECT_GT(shrunk, 0u);
}

// A terrain border may lose a post when every original border post between the new border edge's
// ends lies within border_tolerance_xy() of it (1e-3 of the median border edge: 1e-3 here), the
// posts removed before included. Bottom row of grid(5): posts 1 and 2 pushed outwards (to -y) by
// 1.2 and 0.8 tolerances.
TEST(ProgressiveMesh, BorderPostsGoWithinTheToleranceOfTheChordTheyLeave) {
    Mesh m = grid(5);
    const double tol = border_tolerance_xy(m);
    ASSERT_DOUBLE_EQ(tol, 1e-3);
    m.positions[1].y = -1.2 * tol;
    m.positions[2].y = -0.8 * tol;
    {
        // 2 alone, between 1 and 3: 0.2 tol off the chord 1-3
        ProgressiveMesh pm(m, SurfaceKind::terrain);
        EXPECT_EQ(pm.why_not_collapse(2, 3), "");
    }
    ProgressiveMesh pm(m, SurfaceKind::terrain);
    // 1, between 0 and 2: 0.8 tol off the chord 0-2
    EXPECT_EQ(pm.why_not_collapse(1, 0), "");
    const uint32_t q = pm.collapse(1, 0);
    ASSERT_NE(q, kNone);
    // now 2 stands between q (at post 0) and 3: itself 0.8 tol off the chord 0-3, but post 1,
    // gone already, 1.2 tol: refused
    expect_refused(pm, 2, 3, "border vertex not on a straight border");
    // the corner still may not go, whatever the tolerance
    expect_refused(pm, 4, 3, "border vertex not on a straight border");
    // once 1 is back, 2 may go again
    ASSERT_TRUE(pm.expand(q));
    EXPECT_EQ(pm.why_not_collapse(2, 3), "");
    // a bump beyond the tolerance stays
    Mesh bump = grid(5);
    bump.positions[3].y = -1.01e-3;
    ProgressiveMesh pb(bump, SurfaceKind::terrain);
    expect_refused(pb, 3, 2, "border vertex not on a straight border");
    expect_refused(pb, 3, 4, "border vertex not on a straight border");
    EXPECT_EQ(pb.why_not_collapse(2, 1), "");  // 2 is half the bump off the chord 1-3
}

// ---------------------------------------------------------------- selective refinement

namespace {
size_t simplify_randomly(ProgressiveMesh& pm, size_t target_vertices, uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::vector<uint32_t> nb;
    size_t attempts = 0;
    while (pm.visible_count() > target_vertices && attempts < 100 * pm.original().vertex_count()) {
        ++attempts;
        const uint32_t v = random_visible(pm, rng);
        pm.neighbours(v, nb);
        if (!nb.empty()) pm.collapse(v, nb[rng() % nb.size()]);
    }
    return pm.visible_count();
}
bool inside(const XYBox& b, Vec3 p) { return p.x >= b.min_x && p.x <= b.max_x && p.y >= b.min_y && p.y <= b.max_y; }
}  // namespace

// compacted: the forest renumbered by compact() (as a saved and loaded one is) before the cycles
static void refine_box_cycles(bool compacted) {
    ProgressiveMesh pm(blanca(80), SurfaceKind::terrain);
    const Mesh& o = pm.original();
    const long chi0 = euler_characteristic(o);
    simplify_randomly(pm, o.vertex_count() / 25, 11);
    if (compacted) pm.compact();
    ASSERT_EQ(check_current(pm, chi0), "");
    const size_t coarse_faces = pm.face_count();
    const size_t nodes = pm.node_count();
    const Box3 bb = o.bounds();
    const double w = bb.max.x - bb.min.x, h = bb.max.y - bb.min.y;
    const XYBox box{bb.min.x + 0.4 * w, bb.min.y + 0.3 * h, bb.min.x + 0.6 * w, bb.min.y + 0.5 * h};
    const XYBox margin{box.min_x - 0.1 * w, box.min_y - 0.1 * h, box.max_x + 0.1 * w, box.max_y + 0.1 * h};

    for (int cycle = 0; cycle < 3; ++cycle) {
        const size_t ops = pm.refine(box, 0);
        EXPECT_GT(ops, 0u);
        ASSERT_EQ(check_current(pm, chi0), "");
        // every original triangle inside the box is alive with its original corners
        size_t inside_tris = 0;
        for (uint32_t t = 0; t < o.triangles.size(); ++t) {
            const Triangle& ot = o.triangles[t];
            if (!inside(box, o.positions[ot[0]]) || !inside(box, o.positions[ot[1]]) || !inside(box, o.positions[ot[2]]))
                continue;
            ++inside_tris;
            ASSERT_TRUE(pm.is_alive(t)) << "triangle " << t;
            EXPECT_EQ(pm.current_triangle(t), (std::array<uint32_t, 3>{ot[0], ot[1], ot[2]}));
        }
        EXPECT_GT(inside_tris, 400u);
        // outside the box (grown by a margin) the mesh stays coarse
        size_t vis_out = 0, orig_out = 0;
        for (uint32_t v : pm.visible_nodes()) vis_out += !inside(margin, pm.position(v));
        for (const Vec3& p : o.positions) orig_out += !inside(margin, p);
        EXPECT_LT(vis_out * 5, orig_out) << vis_out << " of " << orig_out;
        // max_error > 0 leaves the region coarser than max_error 0 did, but refines it
        const size_t back = pm.coarsen(box, 1e30);
        EXPECT_GT(back, 0u);
        ASSERT_EQ(check_current(pm, chi0), "");
        EXPECT_EQ(pm.face_count(), coarse_faces) << "cycle " << cycle;
        EXPECT_EQ(pm.node_count(), nodes) << "coarsen must re-use the node ids";
    }
    // an error bound: refining to max_error e leaves no visible tree in the box above e
    const double e = 5.0;
    pm.refine(box, e);
    ASSERT_EQ(check_current(pm, chi0), "");
    for (uint32_t v : std::vector<uint32_t>(pm.visible_nodes()))
        if (!pm.is_leaf(v) && pm.node(v).leaf_box.intersects(box)) {
            EXPECT_LE(pm.collapse_error(v), e);
        }
}

TEST(ProgressiveMesh, RefineBoxToZeroErrorRestoresOriginalInside) { refine_box_cycles(false); }
TEST(ProgressiveMesh, RefineBoxToZeroErrorRestoresOriginalInsideCompacted) { refine_box_cycles(true); }

TEST(ProgressiveMesh, CollapseErrorMeasuresLeavesAgainstTheStar) {
    // a flat grid with one raised interior vertex: collapsing it costs exactly its height
    Mesh m = grid(5);
    for (Vec3& p : m.positions) p.z = 0;
    m.positions[12].z = 3;
    ProgressiveMesh pm(m, SurfaceKind::terrain);
    const uint32_t q = pm.collapse(12, 13);
    ASSERT_NE(q, kNone);
    EXPECT_DOUBLE_EQ(pm.collapse_error(q), 3.0);
    EXPECT_EQ(pm.collapse_error(7), 0.0);
    ProgressiveMesh pg(m, SurfaceKind::general);
    const uint32_t g = pg.collapse(12, 13);
    ASSERT_NE(g, kNone);
    EXPECT_DOUBLE_EQ(pg.collapse_error(g), 3.0);  // the plane z = 0 lies below the raised vertex
}

// ---------------------------------------------------------------- persistence

namespace {
std::string temp_path(const std::string& name) { return testing::TempDir() + "/" + name; }
std::vector<char> read_all(const std::string& p) {
    std::ifstream f(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}
void write_all(const std::string& p, const std::vector<char>& b) {
    std::ofstream f(p, std::ios::binary | std::ios::trunc);
    f.write(b.data(), std::streamsize(b.size()));
}
std::string load_error(const std::string& p) {
    try {
        ProgressiveMesh::load(p);
    } catch (const std::runtime_error& e) {
        return e.what();
    }
    return "";
}
}  // namespace

TEST(ProgressiveMesh, SaveLoadRoundTripAndCorruptFiles) {
    ProgressiveMesh pm(read_mesh(TERRAIN_TEST_DATA "/cgal_cow.off"), SurfaceKind::general);
    std::mt19937_64 rng(3);
    std::vector<uint32_t> nb;
    for (int i = 0; i < 2000; ++i) try_random_collapse(pm, rng, nb);
    for (int i = 0; i < 200; ++i) {
        const uint32_t p = random_collapse_point(pm, rng);
        if (p != kNone) pm.force_expand(p);
    }
    // save() writes the forest in compact()'s order; compacted first, the ids must match exactly
    pm.compact();
    const std::string path = temp_path("pm_roundtrip.tlpm");
    pm.save(path);
    ProgressiveMesh back = ProgressiveMesh::load(path);
    std::vector<uint32_t> va, vb;
    const Mesh ma = pm.current_mesh(&va), mb = back.current_mesh(&vb);
    EXPECT_EQ(va, vb);
    ASSERT_EQ(ma.triangles, mb.triangles);
    ASSERT_EQ(ma.positions.size(), mb.positions.size());
    for (size_t i = 0; i < ma.positions.size(); ++i) EXPECT_EQ(ma.positions[i].z, mb.positions[i].z);
    ASSERT_EQ(pm.node_count(), back.node_count());
    for (uint32_t i = 0; i < pm.node_count(); ++i) {
        const CollapseNode &a = pm.node(i), &b = back.node(i);
        ASSERT_EQ(a.parent, b.parent);
        ASSERT_EQ(a.child, b.child);
        ASSERT_EQ(a.side, b.side);
        ASSERT_EQ(pm.relevant(i), back.relevant(i));
        ASSERT_EQ(a.position_leaf, b.position_leaf);
        ASSERT_EQ(a.leaf_box.min_x, b.leaf_box.min_x);
        ASSERT_EQ(back.is_visible(i), pm.is_visible(i));
    }
    EXPECT_EQ(back.face_count(), pm.face_count());
    // the loaded mesh keeps working: everything expands back to the original
    EXPECT_EQ(expand_all(back), 0u);
    EXPECT_EQ(current_set(back), canonical_set(back.original().triangles));

    const std::vector<char> bytes = read_all(path);
    const std::string bad = temp_path("pm_bad.tlpm");
    write_all(bad, std::vector<char>(bytes.begin(), bytes.begin() + bytes.size() / 2));
    EXPECT_NE(load_error(bad).find("truncated progressive mesh file"), std::string::npos) << load_error(bad);
    write_all(bad, std::vector<char>(bytes.begin(), bytes.begin() + 10));
    EXPECT_NE(load_error(bad).find("truncated"), std::string::npos) << load_error(bad);
    std::vector<char> flipped = bytes;
    flipped[bytes.size() / 3] ^= 0x10;
    write_all(bad, flipped);
    EXPECT_NE(load_error(bad).find("bad checksum"), std::string::npos) << load_error(bad);
    std::vector<char> magic = bytes;
    magic[0] = 'X';
    write_all(bad, magic);
    EXPECT_NE(load_error(bad).find("bad magic"), std::string::npos) << load_error(bad);
    std::vector<char> version = bytes;
    version[4] = 9;
    write_all(bad, version);
    EXPECT_NE(load_error(bad).find("version"), std::string::npos) << load_error(bad);
    EXPECT_NE(load_error(temp_path("does_not_exist.tlpm")).find("cannot open"), std::string::npos);
    // a well-formed file (good checksum) whose cut is not a cut: make an invisible leaf visible
    {
        const size_t nv = pm.original().vertex_count(), nt = pm.original().triangles.size(), nn = pm.node_count();
        uint32_t hidden = kNone;
        for (uint32_t v = 0; v < nv && hidden == kNone; ++v)
            if (!pm.is_visible(v)) hidden = v;
        ASSERT_NE(hidden, kNone);
        std::vector<char> cut = bytes;
        const size_t vis_at = 24 + nv * 24 + nt * 12 + nn * 68;
        ASSERT_EQ(vis_at + nn + 4, cut.size());
        cut[vis_at + hidden] = 1;
        const uint32_t crc = uint32_t(crc32(0L, reinterpret_cast<const Bytef*>(cut.data()), uInt(cut.size() - 4)));
        std::memcpy(cut.data() + cut.size() - 4, &crc, 4);
        write_all(bad, cut);
        EXPECT_NE(load_error(bad).find("inconsistent cut"), std::string::npos) << load_error(bad);
    }
    // a node whose record names a side triangle its collapse did not remove (here another node's):
    // its expansion could not be taken back, so the loader refuses it
    {
        const size_t nv = pm.original().vertex_count(), nt = pm.original().triangles.size();
        uint32_t a = kNone, b = kNone;
        for (uint32_t id = uint32_t(nv); id < pm.node_count() && b == kNone; ++id)
            if (pm.node(id).side[0] != kNone) (a == kNone ? a : b) = id;
        ASSERT_NE(b, kNone);
        std::vector<char> side = bytes;
        const uint32_t other = pm.node(b).side[0];
        std::memcpy(side.data() + 24 + nv * 24 + nt * 12 + size_t(a) * 68 + 16, &other, 4);
        const uint32_t crc = uint32_t(crc32(0L, reinterpret_cast<const Bytef*>(side.data()), uInt(side.size() - 4)));
        std::memcpy(side.data() + side.size() - 4, &crc, 4);
        write_all(bad, side);
        EXPECT_NE(load_error(bad).find("is not one its collapse removed"), std::string::npos) << load_error(bad);
    }
    // a relevant vertex out of range
    {
        const size_t nv = pm.original().vertex_count(), nt = pm.original().triangles.size();
        std::vector<char> rel = bytes;
        const uint32_t far = uint32_t(nv);
        std::memcpy(rel.data() + 24 + nv * 24 + nt * 12 + nv * 68 + 60, &far, 4);  // the first collapse node
        const uint32_t crc = uint32_t(crc32(0L, reinterpret_cast<const Bytef*>(rel.data()), uInt(rel.size() - 4)));
        std::memcpy(rel.data() + rel.size() - 4, &crc, 4);
        write_all(bad, rel);
        EXPECT_NE(load_error(bad).find("relevant vertex out of range"), std::string::npos) << load_error(bad);
    }
    // a collapse node whose leaf box is not the union of its children's (check_expand picks a
    // child by the boxes, region queries select by them)
    {
        const size_t nv = pm.original().vertex_count(), nt = pm.original().triangles.size();
        std::vector<char> box = bytes;
        const size_t at = 24 + nv * 24 + nt * 12 + nv * 68 + 28;  // the first collapse node's min_x
        double min_x = 0, max_x = 0;
        std::memcpy(&min_x, box.data() + at, 8);
        std::memcpy(&max_x, box.data() + at + 16, 8);
        ASSERT_LT(min_x, max_x);
        const double narrower = 0.5 * (min_x + max_x);
        std::memcpy(box.data() + at + 16, &narrower, 8);
        const uint32_t crc = uint32_t(crc32(0L, reinterpret_cast<const Bytef*>(box.data()), uInt(box.size() - 4)));
        std::memcpy(box.data() + box.size() - 4, &crc, 4);
        write_all(bad, box);
        EXPECT_NE(load_error(bad).find("bad leaf box"), std::string::npos) << load_error(bad);
    }
    // A version-1 file (no relevant-vertex records) still loads: the same forest and cut, nodes
    // without a record, and it still expands back to the original.
    {
        const size_t nv = pm.original().vertex_count(), nt = pm.original().triangles.size(), nn = pm.node_count();
        const size_t nodes_at = 24 + nv * 24 + nt * 12;
        std::vector<char> v1(bytes.begin(), bytes.begin() + nodes_at);
        for (size_t i = 0; i < nn; ++i)
            v1.insert(v1.end(), bytes.begin() + nodes_at + i * 68, bytes.begin() + nodes_at + i * 68 + 60);
        v1.insert(v1.end(), bytes.begin() + nodes_at + nn * 68, bytes.end());
        v1[4] = 1;
        const uint32_t crc = uint32_t(crc32(0L, reinterpret_cast<const Bytef*>(v1.data()), uInt(v1.size() - 4)));
        std::memcpy(v1.data() + v1.size() - 4, &crc, 4);
        write_all(bad, v1);
        ProgressiveMesh old = ProgressiveMesh::load(bad);
        ASSERT_EQ(old.node_count(), nn);
        for (uint32_t i = 0; i < nn; ++i) {
            ASSERT_EQ(old.relevant(i), (std::array<uint32_t, 2>{kNone, kNone}));
            ASSERT_EQ(old.node(i).child, pm.node(i).child);
            ASSERT_EQ(old.is_visible(i), pm.is_visible(i));
        }
        EXPECT_EQ(current_set(old), current_set(pm));
        EXPECT_EQ(expand_all(old), 0u);
        EXPECT_EQ(current_set(old), canonical_set(old.original().triangles));
    }
    std::remove(path.c_str());
    std::remove(bad.c_str());
}

// Exact reverse order: each split revives its side triangles in the shape they died in, and every
// other triangle it moves back into a shape it had, so every recorded collapse is undone in turn
// (newest first) and the original comes back. Checked against the original triangles' normals
// instead (the annealer's stricter rule), some of these splits are refused on both meshes: many
// collapses turn a triangle a little each, and a triangle that dies turned past 90 degrees from
// its original would revive "flipped" against it.
TEST(ProgressiveMesh, EveryCollapseExpandsAgainInExactReverseOrder) {
    for (const char* file : {"/cgal_cow.off", "/bunny.off"}) {
        SCOPED_TRACE(file);
        ProgressiveMesh pm(read_mesh(std::string(TERRAIN_TEST_DATA) + file), SurfaceKind::general);
        const size_t nv = pm.original().vertex_count();
        simplify_randomly(pm, nv / 50, 17);
        const size_t nn = pm.node_count();
        ASSERT_GT(nn, nv + nv / 2);
        ProgressiveMesh strict = pm;
        strict.set_sides_face_originals(true);
        size_t refused = 0, strict_refused = 0;
        for (uint32_t id = uint32_t(nn); id-- > nv;) {
            ASSERT_TRUE(pm.is_visible(id)) << id;
            if (!pm.expand(id)) ++refused;
            if (strict.is_visible(id) && !strict.expand(id)) ++strict_refused;
        }
        EXPECT_EQ(refused, 0u);
        EXPECT_EQ(current_set(pm), canonical_set(pm.original().triangles));
        EXPECT_GT(strict_refused, 0u);
    }
}

// Per original triangle: alive, and its current corners as the original vertices whose positions
// they carry. The same under any renumbering of the forest.
std::vector<std::array<uint32_t, 4>> cut_by_leaves(const ProgressiveMesh& pm) {
    std::vector<std::array<uint32_t, 4>> out;
    for (uint32_t t = 0; t < pm.original().triangles.size(); ++t) {
        const auto c = pm.current_triangle(t);
        out.push_back(pm.is_alive(t) ? std::array<uint32_t, 4>{1, pm.node(c[0]).position_leaf, pm.node(c[1]).position_leaf,
                                                                pm.node(c[2]).position_leaf}
                                     : std::array<uint32_t, 4>{0, 0, 0, 0});
    }
    return out;
}

TEST(ProgressiveMesh, CompactRenumbersEachTreeInPostOrderAndKeepsTheMesh) {
    ProgressiveMesh pm(blanca(60), SurfaceKind::terrain);
    const Mesh& o = pm.original();
    const long chi0 = euler_characteristic(o);
    const uint32_t nv = uint32_t(o.vertex_count());
    // collapses, out-of-order expansions, more collapses: undone nodes whose children collapse
    // again elsewhere are dead, and compact() drops them
    simplify_randomly(pm, nv / 10, 5);
    std::mt19937_64 rng(8);
    for (int i = 0; i < 150; ++i)
        if (const uint32_t p = random_collapse_point(pm, rng); p != kNone) pm.force_expand(p);
    simplify_randomly(pm, nv / 20, 6);
    const auto before = cut_by_leaves(pm);
    const size_t faces = pm.face_count(), visible = pm.visible_count(), nodes_before = pm.node_count();
    const std::string path = temp_path("pm_compact.tlpm");
    pm.save(path);  // written in compact()'s order, so the loaded mesh is what compact() must give
    const ProgressiveMesh loaded = ProgressiveMesh::load(path);
    std::remove(path.c_str());

    pm.compact();
    EXPECT_LT(pm.node_count(), nodes_before) << "this history leaves dead nodes";
    EXPECT_EQ(cut_by_leaves(pm), before);
    EXPECT_EQ(pm.face_count(), faces);
    EXPECT_EQ(pm.visible_count(), visible);
    ASSERT_EQ(check_current(pm, chi0), "");
    ASSERT_EQ(pm.node_count(), loaded.node_count());
    for (uint32_t id = 0; id < pm.node_count(); ++id) {
        ASSERT_EQ(pm.node(id).parent, loaded.node(id).parent) << id;
        ASSERT_EQ(pm.node(id).child, loaded.node(id).child) << id;
        ASSERT_EQ(pm.is_visible(id), loaded.is_visible(id)) << id;
    }
    // leaves keep their ids; every tree's collapse nodes are consecutive, in post-order: child[0]'s
    // subtree, then child[1]'s, then the node
    std::vector<uint32_t> inner(pm.node_count(), 0);  // collapse nodes in the subtree
    for (uint32_t id = 0; id < nv; ++id) ASSERT_EQ(pm.node(id).position_leaf, id);
    for (uint32_t id = nv; id < pm.node_count(); ++id) {
        const auto c = pm.node(id).child;
        ASSERT_LT(c[0], id);
        ASSERT_LT(c[1], id);
        inner[id] = 1 + inner[c[0]] + inner[c[1]];
        if (!pm.is_leaf(c[1])) {
            ASSERT_EQ(c[1], id - 1);
        }
        if (!pm.is_leaf(c[0])) {
            ASSERT_EQ(c[0], id - 1 - inner[c[1]]);
        }
    }
    // the trees follow each other: each root ends the run its subtree fills
    uint32_t next = nv;
    for (uint32_t id = nv; id < pm.node_count(); ++id)
        if (pm.node(id).parent == kNone) {
            ASSERT_EQ(id + 1 - inner[id], next) << "root " << id;
            next = id + 1;
        }
    EXPECT_EQ(next, pm.node_count());
    // compacting again changes nothing
    ProgressiveMesh again = pm;
    again.compact();
    for (uint32_t id = 0; id < pm.node_count(); ++id) ASSERT_EQ(again.node(id).parent, pm.node(id).parent);
    // it keeps working: a box refined to 0 is the original inside it, and everything expands back
    std::vector<ProgressiveMesh::Change> journal;
    pm.set_journal(&journal);
    EXPECT_THROW(pm.compact(), std::logic_error);
    pm.set_journal(nullptr);
    const Box3 bb = o.bounds();
    const XYBox box{bb.min.x + 0.3 * (bb.max.x - bb.min.x), bb.min.y + 0.3 * (bb.max.y - bb.min.y),
                    bb.min.x + 0.6 * (bb.max.x - bb.min.x), bb.min.y + 0.6 * (bb.max.y - bb.min.y)};
    EXPECT_GT(pm.refine(box, 0), 0u);
    ASSERT_EQ(check_current(pm, chi0), "");
    for (uint32_t t = 0; t < o.triangles.size(); ++t) {
        const Triangle& ot = o.triangles[t];
        if (inside(box, o.positions[ot[0]]) && inside(box, o.positions[ot[1]]) && inside(box, o.positions[ot[2]])) {
            ASSERT_EQ(pm.current_triangle(t), (std::array<uint32_t, 3>{ot[0], ot[1], ot[2]})) << t;
        }
    }
    EXPECT_EQ(expand_all(pm), 0u);
    EXPECT_EQ(current_set(pm), canonical_set(o.triangles));
}

// ---------------------------------------------------------------- journal, undo, region reads

namespace {
// Whether triangle abc meets the rectangle (separating axes: the rectangle's two, the triangle's three).
bool triangle_meets_box(Vec3 a, Vec3 b, Vec3 c, const XYBox& r) {
    if (std::max({a.x, b.x, c.x}) < r.min_x || std::min({a.x, b.x, c.x}) > r.max_x ||
        std::max({a.y, b.y, c.y}) < r.min_y || std::min({a.y, b.y, c.y}) > r.max_y)
        return false;
    const Vec3 corners[4] = {{r.min_x, r.min_y, 0}, {r.max_x, r.min_y, 0}, {r.max_x, r.max_y, 0}, {r.min_x, r.max_y, 0}};
    const Vec3 t[3] = {a, b, c};
    const double s = signed_area2_xy(a, b, c) > 0 ? 1 : -1;
    for (int k = 0; k < 3; ++k) {
        bool all_out = true;
        for (const Vec3& q : corners) all_out = all_out && s * signed_area2_xy(t[k], t[(k + 1) % 3], q) < 0;
        if (all_out) return false;
    }
    return true;
}

std::set<std::array<uint32_t, 3>> alive_set(const ProgressiveMesh& pm) {
    std::set<std::array<uint32_t, 3>> s;
    for (uint32_t t = 0; t < pm.original().triangles.size(); ++t)
        if (pm.is_alive(t)) s.insert(pm.current_triangle(t));
    return s;
}
}  // namespace

TEST(ProgressiveMesh, JournalBoundsEveryChangeAndUndoRestoresTheCut) {
    ProgressiveMesh pm(blanca(60), SurfaceKind::terrain);
    const long chi0 = euler_characteristic(pm.original());
    simplify_randomly(pm, pm.original().vertex_count() / 20, 5);
    const Box3 bb = pm.original().bounds();
    const double w = bb.max.x - bb.min.x, h = bb.max.y - bb.min.y;
    std::mt19937_64 rng(9);
    std::uniform_real_distribution<double> u(0, 1);
    for (int round = 0; round < 6; ++round) {
        const auto before = alive_set(pm);
        const size_t faces = pm.face_count(), nodes = pm.node_count();
        std::vector<ProgressiveMesh::Change> journal;
        pm.set_journal(&journal);
        const double x = bb.min.x + u(rng) * 0.8 * w, y = bb.min.y + u(rng) * 0.8 * h;
        const XYBox box{x, y, x + 0.15 * w, y + 0.15 * h};
        pm.refine(box, round % 2 ? 0 : 2.0);
        if (round % 3 == 2) pm.coarsen(box, 1e30);  // collapses journaled too
        pm.set_journal(nullptr);
        ASSERT_FALSE(journal.empty());
        ASSERT_EQ(check_current(pm, chi0), "");

        // Every triangle that differs from before lies inside the union of the journal's areas.
        XYBox area{INFINITY, INFINITY, -INFINITY, -INFINITY};
        for (const auto& c : journal)
            area = {std::min(area.min_x, c.area.min_x), std::min(area.min_y, c.area.min_y),
                    std::max(area.max_x, c.area.max_x), std::max(area.max_y, c.area.max_y)};
        const auto after = alive_set(pm);
        size_t changed = 0;
        auto check_inside = [&](const std::array<uint32_t, 3>& t) {
            ++changed;
            for (uint32_t v : t) EXPECT_TRUE(inside(area, pm.position(v))) << "round " << round;
        };
        for (const auto& t : after)
            if (!before.count(t)) check_inside(t);
        for (const auto& t : before)
            if (!after.count(t)) check_inside(t);
        if (round % 3 != 2) {
            EXPECT_GT(changed, 0u);  // (a full coarsen may restore the cut exactly)
        }

        pm.undo(journal, 0);
        EXPECT_TRUE(journal.empty());
        ASSERT_EQ(check_current(pm, chi0), "");
        EXPECT_EQ(pm.face_count(), faces);
        EXPECT_GE(pm.node_count(), nodes);
        EXPECT_EQ(alive_set(pm), before) << "round " << round;
    }
}

TEST(ProgressiveMesh, RegionMeshHoldsEveryTriangleOverTheRegion) {
    ProgressiveMesh pm(blanca(60), SurfaceKind::terrain);
    simplify_randomly(pm, pm.original().vertex_count() / 15, 21);
    const Box3 bb = pm.original().bounds();
    const double w = bb.max.x - bb.min.x, h = bb.max.y - bb.min.y;
    pm.refine({bb.min.x + 0.2 * w, bb.min.y + 0.2 * h, bb.min.x + 0.4 * w, bb.min.y + 0.4 * h}, 0);
    std::mt19937_64 rng(4);
    std::uniform_real_distribution<double> u(0, 1);
    for (int i = 0; i < 40; ++i) {
        // Regions from a fraction of a post spacing (no vertex inside) to half the data set.
        const double size = std::pow(10.0, -3 + 2.7 * u(rng)) * w;
        const double x = bb.min.x + u(rng) * w, y = bb.min.y + u(rng) * h;
        const XYBox region{x, y, x + size, y + size};
        std::vector<uint32_t> nodes;
        const Mesh part = region_mesh(pm, region, &nodes);
        ASSERT_EQ(nodes.size(), part.positions.size());
        std::set<std::array<uint32_t, 3>> got;
        for (const Triangle& t : part.triangles) {
            std::array<uint32_t, 3> c{nodes[t[0]], nodes[t[1]], nodes[t[2]]};
            got.insert(c);
        }
        const std::set<std::array<uint32_t, 3>> all = alive_set(pm);
        size_t meeting = 0;
        for (const auto& c : all) {
            if (!triangle_meets_box(pm.position(c[0]), pm.position(c[1]), pm.position(c[2]), region)) continue;
            ++meeting;
            EXPECT_TRUE(got.count(c)) << "region " << i << " misses a triangle over it: size " << size << " at " << x - bb.min.x << "," << y - bb.min.y
                                      << " of " << w << "x" << h << " tri " << pm.position(c[0]).x - bb.min.x << "," << pm.position(c[0]).y - bb.min.y << " "
                                      << pm.position(c[1]).x - bb.min.x << "," << pm.position(c[1]).y - bb.min.y << " "
                                      << pm.position(c[2]).x - bb.min.x << "," << pm.position(c[2]).y - bb.min.y << " got " << got.size();
        }
        for (const auto& c : got) EXPECT_TRUE(all.count(c));  // only current triangles
        if (x + size <= bb.max.x && y + size <= bb.max.y) {
            EXPECT_GT(meeting, 0u);
        }
        EXPECT_LT(got.size(), all.size() / 2 + 200) << "region " << i << " read far more than its part";
        // Ordered as current_mesh(): increasing node ids.
        EXPECT_TRUE(std::is_sorted(nodes.begin(), nodes.end()));
    }
}

// A search's rejected try (expand p, collapse an edge into q, expand q, close p) followed by
// discard(q) leaves the forest as if q had never been made: the same node count and cut, the
// children's parents restored (so every old node still closes and expands: the whole forest
// expands back to the original), the next collapse under q's id, and, with a journal set, the
// journal without q's two entries (undoing it restores the start).
TEST(ProgressiveMesh, DiscardForgetsACollapseTakenBack) {
    for (const SurfaceKind kind : {SurfaceKind::general, SurfaceKind::terrain}) {
        SCOPED_TRACE(kind == SurfaceKind::terrain ? "terrain" : "general");
        ProgressiveMesh pm(kind == SurfaceKind::terrain ? blanca(40) : read_mesh(TERRAIN_TEST_DATA "/cgal_cow.off"), kind);
        const long chi0 = euler_characteristic(pm.original());
        simplify_randomly(pm, pm.original().vertex_count() / 10, 3);
        const auto start = current_set(pm);
        std::vector<ProgressiveMesh::Change> journal;
        pm.set_journal(&journal);
        std::mt19937_64 rng(17);
        std::vector<uint32_t> nb;
        size_t discarded = 0, kept = 0;
        for (int i = 0; i < 400; ++i) {
            const uint32_t p = random_visible(pm, rng);
            if (pm.is_leaf(p) || !pm.expand(p)) continue;
            const uint32_t v = random_visible(pm, rng);
            pm.neighbours(v, nb);
            const uint32_t w = nb.empty() ? kNone : nb[rng() % nb.size()];
            const uint32_t parent_v = pm.node(v).parent, parent_w = w == kNone ? kNone : pm.node(w).parent;
            const uint32_t q = w == kNone ? kNone : pm.collapse(v, w);
            if (q == kNone) {
                ASSERT_TRUE(pm.recollapse(p));
                continue;
            }
            if (i % 4 == 0) {  // kept: the move stands and q stays
                ++kept;
                continue;
            }
            const auto before_q = journal.size();
            ASSERT_TRUE(pm.expand(q)) << pm.why_not_expand(q);
            if (!pm.recollapse(p)) {  // q took one of p's children: close q again, the move stands
                ASSERT_TRUE(pm.recollapse(q));
                ++kept;
                continue;
            }
            const auto nodes = pm.node_count(), entries = journal.size();
            const auto cut = current_set(pm);
            const bool shared = pm.node(q).child[0] == pm.node(p).child[0] || pm.node(q).child[0] == pm.node(p).child[1] ||
                                pm.node(q).child[1] == pm.node(p).child[0] || pm.node(q).child[1] == pm.node(p).child[1];
            EXPECT_FALSE(pm.discard(p)) << "p is no newest node";
            if (!pm.discard(q)) {
                EXPECT_TRUE(shared) << "refused with its children under it";
                continue;
            }
            ++discarded;
            EXPECT_EQ(pm.node_count(), nodes - 1);
            EXPECT_EQ(journal.size(), entries - 2);
            EXPECT_EQ(journal.size(), before_q);  // the entries of q's collapse and expansion went
            EXPECT_EQ(current_set(pm), cut);
            EXPECT_EQ(pm.node(v).parent, parent_v);  // q's children: their parents of before
            EXPECT_EQ(pm.node(w).parent, parent_w);
            EXPECT_FALSE(pm.discard(q)) << "twice";
            ASSERT_EQ(check_current(pm, chi0), "");
        }
        EXPECT_GT(discarded, 100u);
        EXPECT_GT(kept, 20u);
        // The next collapse takes the freed id.
        const size_t n0 = pm.node_count();
        for (int k = 0; k < 1000; ++k)
            if (try_random_collapse(pm, rng, nb)) break;
        EXPECT_EQ(pm.node_count(), n0 + 1);
        pm.set_journal(nullptr);
        std::vector<ProgressiveMesh::Change> copy = journal;
        ProgressiveMesh back = pm;
        back.undo(copy, 0);
        EXPECT_EQ(current_set(back), start);
        ASSERT_EQ(expand_all(pm), 0u);
        EXPECT_EQ(current_set(pm), canonical_set(pm.original().triangles));
    }
}

// Only a node's creation is forgotten: a node still the newest that was closed again under its id
// (a recollapse, journaled as a collapse too) stays when that recollapse is undone or discarded,
// so undoing the rest of the journal still finds it. (Once closed again it is kept for good: its
// creation undone later leaves it dead, as before discard() existed.) A creation undone at once
// goes.
TEST(ProgressiveMesh, UndoAndDiscardForgetOnlyACreation) {
    ProgressiveMesh pm(read_mesh(TERRAIN_TEST_DATA "/cgal_cow.off"), SurfaceKind::general);
    std::mt19937_64 rng(3);
    std::vector<uint32_t> nb;
    const auto start = current_set(pm);
    const size_t nodes = pm.node_count();
    std::vector<ProgressiveMesh::Change> journal;
    pm.set_journal(&journal);
    while (!try_random_collapse(pm, rng, nb)) {
    }
    const uint32_t q = uint32_t(pm.node_count() - 1);
    ASSERT_TRUE(pm.expand(q));
    ASSERT_TRUE(pm.recollapse(q));
    ASSERT_TRUE(pm.expand(q));
    EXPECT_FALSE(pm.discard(q)) << "its last collapse is a recollapse";
    ASSERT_TRUE(pm.recollapse(q));
    pm.undo(journal, 1);  // back to right after the creation: q stays, visible
    EXPECT_EQ(pm.node_count(), nodes + 1);
    EXPECT_TRUE(pm.is_visible(q));
    pm.undo(journal, 0);  // and the creation
    EXPECT_EQ(pm.node_count(), nodes + 1);
    EXPECT_FALSE(pm.is_visible(q));
    EXPECT_EQ(current_set(pm), start);
    while (!try_random_collapse(pm, rng, nb)) {
    }
    EXPECT_EQ(pm.node_count(), nodes + 2);
    pm.undo(journal, 0);
    EXPECT_EQ(pm.node_count(), nodes + 1);
    EXPECT_EQ(current_set(pm), start);
    pm.set_journal(nullptr);
}
