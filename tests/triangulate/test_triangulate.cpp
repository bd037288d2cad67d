// Delaunay triangulation on synthetic point sets with exactly known answers.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "terrain/triangulate/delaunay.h"
#include "tests/triangulate/tin_checks.h"

using namespace terrain;

namespace {

// Number of vertices of the convex hull (strict: no collinear points), Andrew's monotone chain.
size_t hull_size(std::vector<Vec3> p) {
    std::sort(p.begin(), p.end(), [](Vec3 a, Vec3 b) { return a.x < b.x || (a.x == b.x && a.y < b.y); });
    std::vector<Vec3> h(2 * p.size());
    size_t k = 0;
    for (size_t i = 0; i < p.size(); ++i) {
        while (k >= 2 && signed_area2_xy(h[k - 2], h[k - 1], p[i]) <= 0) --k;
        h[k++] = p[i];
    }
    for (size_t i = p.size() - 1, t = k + 1; i > 0; --i) {
        while (k >= t && signed_area2_xy(h[k - 2], h[k - 1], p[i - 1]) <= 0) --k;
        h[k++] = p[i - 1];
    }
    return k - 1;
}

std::vector<Vec3> random_points(size_t n, unsigned seed, double size = 1000) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-size / 2, size / 2);
    std::vector<Vec3> p(n);
    for (Vec3& v : p) v = {u(rng), u(rng), u(rng) * 0.1};
    return p;
}

std::string error_of(const std::vector<Vec3>& pts, const TriangulateOptions& opt = {}) {
    try {
        triangulate(pts, opt);
    } catch (const TriangulationError& e) {
        return e.what();
    }
    return "";
}

}  // namespace

TEST(Triangulate, RandomPointsGiveEulerCount) {
    // A triangulation of n points with h on the convex hull has exactly 2n - 2 - h triangles.
    for (unsigned seed : {1u, 2u, 3u}) {
        const std::vector<Vec3> pts = random_points(5000, seed);
        TriangulateOptions opt;
        opt.max_edge_factor = 0;  // keep every Delaunay triangle
        TriangulateStats st;
        const Mesh m = triangulate(pts, opt, &st);
        EXPECT_EQ(m.triangles.size(), 2 * pts.size() - 2 - hull_size(pts));
        EXPECT_EQ(st.delaunay_triangles, m.triangles.size());
        EXPECT_EQ(st.dropped_long_triangles, 0u);
        EXPECT_EQ(test::check_tin(m, pts, 400, seed), 0u);
        EXPECT_EQ(st.unused_vertices, 0u);
        EXPECT_EQ(euler_characteristic(m), 1);  // a disc
    }
}

TEST(Triangulate, LocalHoleRuleKeepsUniformCloudsWhole) {
    const std::vector<Vec3> pts = random_points(20000, 11);
    TriangulateStats st;
    const Mesh m = triangulate(pts, {}, &st);
    const size_t unused = test::check_tin(m, pts, 300, 5);
    EXPECT_EQ(unused, st.unused_vertices);
    EXPECT_EQ(st.delaunay_triangles, m.triangles.size() + st.dropped_long_triangles);
    // Uniform density: only slivers along the hull are long compared with their ends' spacing.
    EXPECT_LT(st.dropped_long_triangles, st.delaunay_triangles / 100);
    EXPECT_LT(unused, pts.size() / 1000);
    EXPECT_GT(st.median_local_spacing, 0);
}

namespace {
// 20 x 20 unit grid without the 5 x 5 posts i, j in 7..11: the cells touching them form the
// square [6, 12]^2, a hole of 6 x 6 cells.
std::vector<Vec3> grid_with_hole() {
    std::vector<Vec3> p;
    for (int j = 0; j < 20; ++j)
        for (int i = 0; i < 20; ++i)
            if (!(i >= 7 && i <= 11 && j >= 7 && j <= 11)) p.push_back({double(i), double(j), 0.1 * i});
    return p;
}
bool covers(const Mesh& m, Vec3 p) {
    for (const Triangle& t : m.triangles)
        if (test::strictly_inside(m.positions[t[0]], m.positions[t[1]], m.positions[t[2]], p)) return true;
    return false;
}
}  // namespace

TEST(Triangulate, FixedSpacingDoesNotBridgeAHole) {
    const std::vector<Vec3> pts = grid_with_hole();
    TriangulateOptions opt;
    opt.post_spacing = 1.0;
    opt.max_edge_factor = 3.0;
    TriangulateStats st;
    const Mesh m = triangulate(pts, opt, &st);
    EXPECT_EQ(test::check_tin(m, pts), 0u);
    EXPECT_LE(test::max_edge_xy(m), 3.0);
    EXPECT_EQ(st.fixed_max_edge, 3.0);
    EXPECT_FALSE(covers(m, {9.5, 9.5, 0}));
    // Every cell outside the hole square is two triangles, whatever diagonal CGAL chose.
    size_t outside = 0;
    for (const Triangle& t : m.triangles) {
        const double cx = (pts[t[0]].x + pts[t[1]].x + pts[t[2]].x) / 3, cy = (pts[t[0]].y + pts[t[1]].y + pts[t[2]].y) / 3;
        if (!(cx > 6 && cx < 12 && cy > 6 && cy < 12)) ++outside;
    }
    EXPECT_EQ(outside, 2u * (19 * 19 - 36));
    EXPECT_GT(st.dropped_long_triangles, 0u);

    opt.max_edge_factor = 0;  // without the rule the hole is bridged: the check above can fail
    EXPECT_TRUE(covers(triangulate(pts, opt), {9.5, 9.5, 0}));
}

TEST(Triangulate, LocalSpacingDoesNotBridgeAHole) {
    const std::vector<Vec3> pts = grid_with_hole();
    TriangulateStats st;
    const Mesh m = triangulate(pts, {}, &st);
    EXPECT_EQ(test::check_tin(m, pts), 0u);
    EXPECT_FALSE(covers(m, {9.5, 9.5, 0}));
    EXPECT_NEAR(st.median_local_spacing, 1.0, 1e-6);
}

TEST(Triangulate, RegularGridIsTwoTrianglesPerCell) {
    std::vector<Vec3> pts;
    for (int j = 0; j < 30; ++j)
        for (int i = 0; i < 40; ++i) pts.push_back({i * 2.0, j * 3.0, std::sin(i * 0.3) * 5});
    TriangulateOptions opt;
    opt.post_spacing = 3.0;
    const Mesh m = triangulate(pts, opt);
    EXPECT_EQ(m.triangles.size(), 2u * 39 * 29);
    EXPECT_EQ(test::check_tin(m, pts), 0u);
    EXPECT_NEAR(test::max_edge_xy(m), std::hypot(2.0, 3.0), 1e-12);
}

TEST(Triangulate, Errors) {
    EXPECT_NE(error_of({{0, 0, 0}, {1, 0, 0}}).find("at least 3"), std::string::npos);
    std::vector<Vec3> line;
    for (int i = 0; i < 100; ++i) line.push_back({i * 1.5, i * 0.5, double(i % 7)});
    EXPECT_EQ(error_of(line), "all points are collinear: cannot triangulate");
    // Collinear up to rounding (a rotated line with inexact coordinates) is collinear too.
    std::vector<Vec3> rotated;
    for (int i = 0; i < 100; ++i) rotated.push_back({i * std::cos(0.7) * 3.1, i * std::sin(0.7) * 3.1, 0});
    EXPECT_EQ(error_of(rotated), "all points are collinear: cannot triangulate");
    std::vector<Vec3> nan = {{0, 0, 0}, {1, 0, 0}, {0, 1, std::nan("")}};
    EXPECT_NE(error_of(nan).find("point 2 has a non-finite"), std::string::npos);
    std::vector<Vec3> dup = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 0, 5}};
    EXPECT_NE(error_of(dup).find("same x, y"), std::string::npos) << error_of(dup);
    TriangulateOptions bad;
    bad.post_spacing = -1;
    EXPECT_NE(error_of(random_points(10, 1), bad).find("spacing"), std::string::npos);
}

TEST(Triangulate, ThreePointsInClockwiseOrderComeOutCounterClockwise) {
    const std::vector<Vec3> pts = {{0, 0, 0}, {0, 1, 0}, {1, 0, 0}};
    TriangulateOptions opt;
    opt.max_edge_factor = 0;
    const Mesh m = triangulate(pts, opt);
    ASSERT_EQ(m.triangles.size(), 1u);
    EXPECT_GT(signed_area2_xy(pts[m.triangles[0][0]], pts[m.triangles[0][1]], pts[m.triangles[0][2]]), 0);
}
