// Geographic TMS math: tile counts, rectangles, covering ranges, hierarchy, geometric error, zoom
// from post spacing. Expected values are worked out by hand from the definitions in the comments.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "terrain/tiles/tms.h"

namespace terrain {
namespace {

TEST(Tms, LevelZeroHasTwoRoots) {
    EXPECT_EQ(tiles_x(0), 2u);
    EXPECT_EQ(tiles_y(0), 1u);
    EXPECT_TRUE(is_valid({0, 0, 0}));
    EXPECT_TRUE(is_valid({0, 1, 0}));
    EXPECT_FALSE(is_valid({0, 2, 0}));
    EXPECT_FALSE(is_valid({0, 0, 1}));
    EXPECT_FALSE(is_valid({-1, 0, 0}));
    EXPECT_FALSE(is_valid({31, 0, 0}));
    EXPECT_EQ(tiles_x(12), 8192u);
    EXPECT_EQ(tiles_y(12), 4096u);
}

TEST(Tms, TileRects) {
    const GeoRect w = tile_rect({0, 0, 0});
    EXPECT_EQ(w.west, -180);
    EXPECT_EQ(w.south, -90);
    EXPECT_EQ(w.east, 0);
    EXPECT_EQ(w.north, 90);
    const GeoRect e = tile_rect({0, 1, 0});
    EXPECT_EQ(e.west, 0);
    EXPECT_EQ(e.east, 180);
    // Level 1, x = 3, y = 1: the north-east quarter-sphere square [90,180] x [0,90].
    const GeoRect ne = tile_rect({1, 3, 1});
    EXPECT_EQ(ne.west, 90);
    EXPECT_EQ(ne.south, 0);
    EXPECT_EQ(ne.east, 180);
    EXPECT_EQ(ne.north, 90);
    EXPECT_THROW(tile_rect({1, 4, 0}), std::invalid_argument);
    // Neighbours share bit-identical edges.
    EXPECT_EQ(tile_rect({12, 1693, 2903}).east, tile_rect({12, 1694, 2903}).west);
    EXPECT_EQ(tile_rect({12, 1693, 2903}).north, tile_rect({12, 1693, 2904}).south);
}

TEST(Tms, BlancaPeakCoverageAtLevel12) {
    // Tile size 180 / 4096 = 0.0439453125 deg. x: (-105.611 + 180) / s = 1692.76 -> 1692,
    // (-105.361 + 180) / s = 1698.45 -> 1698; y: (37.452 + 90) / s = 2900.24 -> 2900,
    // (37.702 + 90) / s = 2905.93 -> 2905.
    const TileRange r = tiles_covering({-105.611, 37.452, -105.361, 37.702}, 12);
    EXPECT_EQ(r.z, 12);
    EXPECT_EQ(r.start_x, 1692u);
    EXPECT_EQ(r.end_x, 1698u);
    EXPECT_EQ(r.start_y, 2900u);
    EXPECT_EQ(r.end_y, 2905u);
    EXPECT_EQ(r.count(), 7u * 6u);
    // Every tile in the range overlaps the rectangle, the ones just outside do not.
    for (uint32_t x = r.start_x - 1; x <= r.end_x + 1; ++x)
        for (uint32_t y = r.start_y - 1; y <= r.end_y + 1; ++y) {
            const GeoRect t = tile_rect({12, x, y});
            const bool overlaps = t.west < -105.361 && t.east > -105.611 && t.south < 37.702 && t.north > 37.452;
            EXPECT_EQ(overlaps, r.contains({12, x, y})) << x << " " << y;
        }
}

TEST(Tms, CoveringEdgeCases) {
    // The whole world at level 0 is both roots.
    const TileRange all = tiles_covering({-180, -90, 180, 90}, 0);
    EXPECT_EQ(all.start_x, 0u);
    EXPECT_EQ(all.end_x, 1u);
    EXPECT_EQ(all.end_y, 0u);
    // A rectangle ending exactly on the level-0 boundary (lon 0) stays in the west root.
    const TileRange west = tiles_covering({-10, -10, 0, 10}, 0);
    EXPECT_EQ(west.start_x, 0u);
    EXPECT_EQ(west.end_x, 0u);
    // A point still gets its tile.
    const TileRange pt = tiles_covering({10, 10, 10, 10}, 3);
    EXPECT_EQ(pt.count(), 1u);
    EXPECT_TRUE(pt.contains({3, uint32_t((10 + 180) / 22.5), uint32_t((10 + 90) / 22.5)}));
    EXPECT_THROW(tiles_covering({10, 0, 5, 1}, 3), std::invalid_argument);
    EXPECT_THROW(tiles_covering({-190, 0, 5, 1}, 3), std::invalid_argument);
}

TEST(Tms, ParentAndChildren) {
    const TileId t{12, 1693, 2903};
    const auto kids = children(t);
    const GeoRect pr = tile_rect(t);
    const double half = tile_size_degrees(13);
    // SW, SE, NW, NE.
    EXPECT_EQ(tile_rect(kids[0]).west, pr.west);
    EXPECT_EQ(tile_rect(kids[0]).south, pr.south);
    EXPECT_EQ(tile_rect(kids[1]).west, pr.west + half);
    EXPECT_EQ(tile_rect(kids[2]).south, pr.south + half);
    EXPECT_EQ(tile_rect(kids[3]).east, pr.east);
    EXPECT_EQ(tile_rect(kids[3]).north, pr.north);
    for (const TileId& k : kids) EXPECT_EQ(parent(k), t);
    EXPECT_THROW(parent({0, 1, 0}), std::invalid_argument);
    EXPECT_EQ(parent({1, 3, 1}), (TileId{0, 1, 0}));
}

TEST(Tms, GeometricError) {
    // 6378137 * 2 pi * 0.25 / 130 = 77,067.34 m, halving per level.
    EXPECT_NEAR(level_geometric_error(0), 77067.34, 0.01);
    EXPECT_NEAR(level_geometric_error(12), 18.8, 18.8 * 0.01);
    EXPECT_NEAR(level_geometric_error(15), 2.35, 2.35 * 0.01);
    // 77067.34 / 2^18 = 0.29399 m ("0.29 m" in the reference is that value cut to two digits).
    EXPECT_NEAR(level_geometric_error(18), 0.294, 0.294 * 0.01);
    EXPECT_DOUBLE_EQ(level_geometric_error(7) * 2, level_geometric_error(6));
}

TEST(Tms, MaxZoomForSpacing) {
    // Equator: tile width = 2 pi a / 2^(z+1) = 20,037,508 m / 2^z. 30 m posts need
    // 2^z >= 20037508 / (64 * 30) = 10436 -> z = 14; 1 m needs 2^z >= 313,086 -> z = 19.
    EXPECT_EQ(max_zoom_for_spacing(30, 0), 14);
    EXPECT_EQ(max_zoom_for_spacing(1, 0), 19);
    // Latitude 60: parallel radius N cos(phi) = 3,197,105 m, width = pi * 3197105 / 2^z =
    // 10,044,000 / 2^z; 30 m -> 2^z >= 5231 -> z = 13.
    EXPECT_EQ(max_zoom_for_spacing(30, 60), 13);
    // Coarse data stays at the roots.
    EXPECT_EQ(max_zoom_for_spacing(1e6, 0), 0);
    EXPECT_THROW(max_zoom_for_spacing(0, 0), std::invalid_argument);
    EXPECT_THROW(max_zoom_for_spacing(10, 91), std::invalid_argument);
}

}  // namespace
}  // namespace terrain
