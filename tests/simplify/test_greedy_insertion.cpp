// Greedy insertion (terrain/simplify/greedy_insertion.h) on synthetic grids with known answers and
// on real posts (samples/blanca.asc): the triangle count asked for, a CCW manifold, a reported error
// that an independent point location (vertical_error) confirms, and error falling to 0 when every
// post is a vertex.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "terrain/error/vertical_error.h"
#include "terrain/simplify/greedy_insertion.h"
#include "tests/error/test_meshes.h"

using namespace terrain;

namespace {

// The grid of an ascii_grid_tin window (its positions are row-major from the south-west).
struct Crop {
    Mesh tin;
    HeightGrid grid;
};

Crop blanca(int cols, int rows) {
    Crop c;
    c.tin = terrain::testing::ascii_grid_tin(TERRAIN_SAMPLES "/blanca.asc", cols, rows);
    c.grid.width = cols;
    c.grid.height = rows;
    for (const Vec3& p : c.tin.positions) c.grid.heights.push_back(p.z);
    c.grid.dx = c.tin.positions[1].x - c.tin.positions[0].x;
    c.grid.dy = c.tin.positions[size_t(cols)].y - c.tin.positions[0].y;
    return c;
}

// Structural promises plus the reported error checked against the full-resolution TIN.
void check(const Crop& c, const GreedyInsertionResult& r, size_t target) {
    EXPECT_EQ(r.mesh.face_count(), target);
    EXPECT_TRUE(r.exact);
    EXPECT_EQ(validate_manifold(r.mesh), "");
    EXPECT_EQ(count_non_ccw_xy(r.mesh), 0u);
    EXPECT_EQ(euler_characteristic(r.mesh), 1);  // a disc
    ASSERT_EQ(r.vertex_posts.size(), r.mesh.vertex_count());
    for (size_t v = 0; v < r.vertex_posts.size(); ++v) {
        const Vec3& post = c.tin.positions[r.vertex_posts[v]];
        EXPECT_NEAR(r.mesh.positions[v].x, post.x, 1e-6);
        EXPECT_NEAR(r.mesh.positions[v].y, post.y, 1e-6);
        EXPECT_EQ(r.mesh.positions[v].z, post.z);
    }
    const VerticalError e = vertical_error(c.tin, r.mesh);
    EXPECT_EQ(e.posts_outside, 0u);
    EXPECT_NEAR(r.max_error, e.max_at_posts, 1e-6) << target << " triangles";
}

TEST(GreedyInsertion, PlaneNeedsOnlyTheCorners) {
    HeightGrid g;
    g.width = 30, g.height = 20, g.dx = 70, g.dy = 90;
    for (int j = 0; j < g.height; ++j)
        for (int i = 0; i < g.width; ++i) g.heights.push_back(5 + 3 * i - 2 * j);
    const GreedyInsertionResult two = greedy_insertion(g, 2);
    EXPECT_EQ(two.mesh.face_count(), 2u);
    EXPECT_EQ(two.mesh.vertex_count(), 4u);
    EXPECT_NEAR(two.max_error, 0, 1e-9);
    // More triangles than the error needs are still delivered (zero-error posts).
    const GreedyInsertionResult more = greedy_insertion(g, 101);
    EXPECT_EQ(more.mesh.face_count(), 101u);
    EXPECT_NEAR(more.max_error, 0, 1e-9);
}

TEST(GreedyInsertion, InsertsTheWorstPostFirst) {
    Crop c;
    HeightGrid& g = c.grid;
    g.width = 9, g.height = 9;
    g.heights.assign(81, 100.0);
    g.heights[5 * 9 + 3] = 110;  // the worst post against the corners' plane
    g.heights[2 * 9 + 7] = 104;  // the second worst there
    // The grid as a full TIN, for the independent error check.
    for (int j = 0; j < 9; ++j)
        for (int i = 0; i < 9; ++i) c.tin.positions.push_back({double(i), double(j), g.heights[size_t(j * 9 + i)]});
    for (uint32_t j = 0; j < 8; ++j)
        for (uint32_t i = 0; i < 8; ++i) {
            const uint32_t a = j * 9 + i;
            c.tin.triangles.push_back({a, a + 1, a + 10});
            c.tin.triangles.push_back({a, a + 10, a + 9});
        }
    const GreedyInsertionResult r = greedy_insertion(g, 4);
    ASSERT_EQ(r.vertex_posts.size(), 5u);
    EXPECT_EQ(r.vertex_posts[4], 5u * 9 + 3);
    check(c, r, 4);
    // The next pick is the worst post against that surface: the one vertical_error finds.
    const VerticalError e = vertical_error(c.tin, r.mesh);
    const GreedyInsertionResult r6 = greedy_insertion(g, 6);
    ASSERT_EQ(r6.vertex_posts.size(), 6u);
    // Several posts may tie (neighbours of the bump): the pick must be one of the worst.
    const uint32_t pick = r6.vertex_posts[5];
    const Vec3 p{double(pick % 9), double(pick / 9), g.heights[pick]};
    double surface = NAN;
    for (const Triangle& t : r.mesh.triangles) {
        const Vec3 &a = r.mesh.positions[t[0]], &b = r.mesh.positions[t[1]], &q = r.mesh.positions[t[2]];
        const double d = signed_area2_xy(a, b, q), wa = signed_area2_xy(p, b, q) / d, wb = signed_area2_xy(a, p, q) / d;
        if (wa >= -1e-12 && wb >= -1e-12 && 1 - wa - wb >= -1e-12) surface = wa * a.z + wb * b.z + (1 - wa - wb) * q.z;
    }
    EXPECT_NEAR(std::abs(p.z - surface), e.max_at_posts, 1e-9);
    EXPECT_GT(e.max_at_posts, 4);  // worse than the 104 post was against the corners' plane
    check(c, r6, 6);
}

TEST(GreedyInsertion, BlancaTargetsAreExactAndErrorsConfirmed) {
    const Crop c = blanca(100, 100);
    double previous = INFINITY;
    for (size_t target : {2, 3, 10, 51, 200, 1001, 4000}) {
        const GreedyInsertionResult r = greedy_insertion(c.grid, target);
        check(c, r, target);
        // Greedy insertion does not promise a monotone max error from one insertion to the next
        // (an insertion re-triangulates its conflict zone), but over these steps it falls.
        EXPECT_LE(r.max_error, previous) << target << " triangles";
        previous = r.max_error;
    }
    EXPECT_LT(previous, 15);  // 4000 triangles of 19,602: metres, not tens of metres (z range ~1000 m)
}

TEST(GreedyInsertion, EveryPostInsertedGivesZeroError) {
    const Crop c = blanca(20, 15);
    const size_t all = 2 * 19 * 14;
    const GreedyInsertionResult r = greedy_insertion(c.grid, all);
    check(c, r, all);
    EXPECT_EQ(r.mesh.vertex_count(), 300u);
    EXPECT_EQ(r.max_error, 0);
    // A target beyond the grid clamps to every post.
    const GreedyInsertionResult over = greedy_insertion(c.grid, all * 3);
    EXPECT_EQ(over.mesh.face_count(), all);
    EXPECT_EQ(over.target_triangles, all);
    EXPECT_EQ(over.max_error, 0);
    // The error before the last posts is positive (blanca has no flat 20 x 15 window).
    EXPECT_GT(greedy_insertion(c.grid, all / 2).max_error, 0);
}

TEST(GreedyInsertion, NarrowGridsReachEveryPost) {
    // 2 x N and N x 2 windows: every post is on the border, so each insertion adds one triangle.
    for (const auto& [cols, rows] : {std::pair{2, 40}, std::pair{40, 2}}) {
        const Crop c = blanca(cols, rows);
        for (size_t target = 2; target <= 2 * 39; target += 7) check(c, greedy_insertion(c.grid, target), target);
        const GreedyInsertionResult all = greedy_insertion(c.grid, 2 * 39);
        EXPECT_EQ(all.mesh.vertex_count(), 80u);
        EXPECT_EQ(all.max_error, 0);
    }
}

TEST(GreedyInsertion, StopErrorEndsAtTheFirstMeshWithinIt) {
    const Crop c = blanca(100, 100);
    const double limit = 10;
    const GreedyInsertionResult r = greedy_insertion(c.grid, 1u << 30, limit);
    EXPECT_LE(r.max_error, limit);
    EXPECT_NEAR(r.max_error, vertical_error(c.tin, r.mesh).max_at_posts, 1e-6);
    EXPECT_FALSE(r.exact);
    // The same deterministic sequence cut by count: at r's count it is r; one insertion earlier
    // (one triangle fewer for a border post, two for an interior one) it is still above the limit.
    const GreedyInsertionResult same = greedy_insertion(c.grid, r.mesh.face_count());
    EXPECT_EQ(same.vertex_posts, r.vertex_posts);
    const uint32_t last = r.vertex_posts.back(), i = last % 100, j = last / 100;
    const bool border = i == 0 || j == 0 || i == 99 || j == 99;
    const GreedyInsertionResult before = greedy_insertion(c.grid, r.mesh.face_count() - (border ? 1 : 2));
    ASSERT_EQ(before.vertex_posts.size() + 1, r.vertex_posts.size());
    EXPECT_TRUE(std::equal(before.vertex_posts.begin(), before.vertex_posts.end(), r.vertex_posts.begin()));
    EXPECT_GT(before.max_error, limit);
}

TEST(GreedyInsertion, Deterministic) {
    const Crop c = blanca(60, 40);
    const GreedyInsertionResult a = greedy_insertion(c.grid, 777), b = greedy_insertion(c.grid, 777);
    EXPECT_EQ(a.vertex_posts, b.vertex_posts);
    EXPECT_EQ(a.mesh.triangles, b.mesh.triangles);
}

TEST(GreedyInsertion, BadGridsThrow) {
    HeightGrid g;
    g.width = 1, g.height = 5;
    g.heights.assign(5, 0.0);
    EXPECT_THROW(greedy_insertion(g, 10), std::invalid_argument);
    g.width = 3, g.height = 3;
    g.heights.assign(8, 0.0);
    EXPECT_THROW(greedy_insertion(g, 10), std::invalid_argument);
    g.heights.assign(9, 0.0);
    g.heights[4] = NAN;
    EXPECT_THROW(greedy_insertion(g, 10), std::invalid_argument);
    g.heights[4] = 0;
    g.dy = 0;
    EXPECT_THROW(greedy_insertion(g, 10), std::invalid_argument);
}

}  // namespace
