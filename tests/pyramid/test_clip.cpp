// Clipping a global mesh to tile rectangles: area is conserved, neighbours share bit-identical
// border vertices, every triangle stays counter-clockwise.
#include <gtest/gtest.h>

#include <map>
#include <random>
#include <set>

#include "terrain/tiles/clip.h"

using namespace terrain;

namespace {

// A jittered grid over [0,1]^2 (lon/lat degrees), two CCW triangles per cell, random heights.
void jittered_grid(int n, uint32_t seed, std::vector<Vec3>& v, std::vector<Triangle>& t) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> jitter(-0.3, 0.3), height(0, 1000);
    v.clear();
    t.clear();
    for (int j = 0; j <= n; ++j)
        for (int i = 0; i <= n; ++i) {
            const bool inner = i > 0 && j > 0 && i < n && j < n;
            v.push_back({(i + (inner ? jitter(rng) : 0)) / n, (j + (inner ? jitter(rng) : 0)) / n, height(rng)});
        }
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const uint32_t a = j * (n + 1) + i, b = a + 1, c = a + n + 1, d = c + 1;
            t.push_back({a, b, d});
            t.push_back({a, d, c});
        }
}

double area(const std::vector<Vec3>& v, const std::vector<Triangle>& t) {
    double s = 0;
    for (const Triangle& f : t) s += 0.5 * signed_area2_xy(v[f[0]], v[f[1]], v[f[2]]);
    return s;
}

std::vector<uint32_t> all(size_t n) {
    std::vector<uint32_t> out(n);
    for (size_t i = 0; i < n; ++i) out[i] = uint32_t(i);
    return out;
}

}  // namespace

TEST(Clip, TilesPartitionTheMeshAreaAndShareBorders) {
    for (uint32_t seed : {1u, 2u, 3u}) {
        std::vector<Vec3> v;
        std::vector<Triangle> t;
        jittered_grid(17, seed, v, t);
        const auto candidates = all(t.size());
        // A 3 x 3 grid of rectangles covering [0,1]^2 with boundaries off the mesh's grid lines.
        const double cuts[4] = {0.0, 0.3137, 0.6911, 1.0};
        double total = 0;
        std::map<std::pair<int, int>, ClippedTile> tiles;
        for (int j = 0; j < 3; ++j)
            for (int i = 0; i < 3; ++i) {
                const GeoRect r{cuts[i], cuts[j], cuts[i + 1], cuts[j + 1]};
                ClippedTile c = clip_to_rect(v, t, candidates, r);
                for (const Triangle& f : c.triangles)
                    ASSERT_GT(signed_area2_xy(c.vertices[f[0]], c.vertices[f[1]], c.vertices[f[2]]), 0);
                for (const Vec3& p : c.vertices) {
                    ASSERT_GE(p.x, r.west);
                    ASSERT_LE(p.x, r.east);
                    ASSERT_GE(p.y, r.south);
                    ASSERT_LE(p.y, r.north);
                }
                const double a = area(c.vertices, c.triangles);
                EXPECT_NEAR(a, (r.east - r.west) * (r.north - r.south), 1e-12) << "seed " << seed;
                total += a;
                tiles[{i, j}] = std::move(c);
            }
        EXPECT_NEAR(total, area(v, t), 1e-12);

        // Shared borders: the vertices on the common line are the same set, bit for bit.
        auto on_line = [](const ClippedTile& c, bool vertical, double value) {
            std::set<std::tuple<double, double, double>> s;
            for (const Vec3& p : c.vertices)
                if ((vertical ? p.x : p.y) == value) s.insert({p.x, p.y, p.z});
            return s;
        };
        for (int j = 0; j < 3; ++j)
            for (int i = 0; i < 2; ++i) {
                const auto west = on_line(tiles[{i, j}], true, cuts[i + 1]);
                const auto east = on_line(tiles[{i + 1, j}], true, cuts[i + 1]);
                EXPECT_GE(west.size(), 2u);
                EXPECT_EQ(west, east) << "vertical border " << i << "," << j;
            }
        for (int j = 0; j < 2; ++j)
            for (int i = 0; i < 3; ++i)
                EXPECT_EQ(on_line(tiles[{i, j}], false, cuts[j + 1]), on_line(tiles[{i, j + 1}], false, cuts[j + 1]));
    }
}

TEST(Clip, HeightsOnTheBorderFollowTheGlobalSurface) {
    // One big triangle with a planar height field z = 10 + 100 x + 50 y, clipped to a small box.
    std::vector<Vec3> v = {{0, 0, 10}, {4, 0, 410}, {0, 4, 210}};
    std::vector<Triangle> t = {{0, 1, 2}};
    const GeoRect r{0.5, 0.5, 1.5, 1.25};
    const ClippedTile c = clip_to_rect(v, t, {0}, r);
    ASSERT_EQ(c.vertices.size(), 4u);  // the box lies inside the triangle: its four corners
    for (const Vec3& p : c.vertices) {
        EXPECT_NEAR(p.z, 10 + 100 * p.x + 50 * p.y, 1e-9);
        EXPECT_EQ(c.global_id[&p - c.vertices.data()], kNoGlobal);
    }
    EXPECT_NEAR(area(c.vertices, c.triangles), 0.75, 1e-12);
}

TEST(Clip, VertexExactlyOnTheLineIsSharedNotDuplicated) {
    // Two triangles meeting at x = 1 where the tile boundary lies.
    std::vector<Vec3> v = {{0, 0, 1}, {1, 0, 2}, {2, 0, 3}, {1, 1, 4}};
    std::vector<Triangle> t = {{0, 1, 3}, {1, 2, 3}};
    const ClippedTile west = clip_to_rect(v, t, {0, 1}, {0, 0, 1, 1});
    const ClippedTile east = clip_to_rect(v, t, {0, 1}, {1, 0, 2, 1});
    EXPECT_EQ(west.triangles.size(), 1u);
    EXPECT_EQ(east.triangles.size(), 1u);
    EXPECT_EQ(west.vertices.size(), 3u);
    EXPECT_EQ(east.vertices.size(), 3u);
    std::set<uint32_t> w(west.global_id.begin(), west.global_id.end()), e(east.global_id.begin(), east.global_id.end());
    EXPECT_TRUE(w.count(1) && w.count(3) && e.count(1) && e.count(3));
}
