#include <gtest/gtest.h>

#include "terrain/error/hausdorff.h"
#include "terrain/error/vertical_error.h"
#include "terrain/mesh/mesh_io.h"
#include "terrain/simplify/greedy.h"
#include "terrain/simplify/qem.h"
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
    const auto qs = vertex_quadrics(tri);
    for (size_t v = 0; v < 4; ++v) EXPECT_NEAR(qs[v].evaluate(tri.positions[v]), 0, 1e-12);
    // Moving a corner off the border line costs the border penalty.
    EXPECT_GT(qs[0].evaluate({0.5, -0.5, 1}), 10.0);
}
