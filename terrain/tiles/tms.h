// Geographic TMS tiling as used by Cesium quantized-mesh-1.0 terrain (EPSG:4326).
// Level z has 2^(z+1) x 2^z square tiles of 180 / 2^z degrees; the roots are 0/0/0 (west
// hemisphere) and 0/1/0 (east); x counts from -180 eastwards, y from -90 northwards ("tms" scheme).
// Reference: CesiumGS/quantized-mesh README, CesiumJS GeographicTilingScheme.
#pragma once

#include <array>
#include <cstdint>
#include <string>

namespace terrain {

// Deepest level we accept: 2^(kMaxTileLevel+1) still fits in uint32_t, and tiles are millimetres.
inline constexpr int kMaxTileLevel = 30;

struct TileId {
    int z = 0;
    uint32_t x = 0, y = 0;
    bool operator==(const TileId&) const = default;
};

// Degrees: west, south, east, north.
struct GeoRect {
    double west = 0, south = 0, east = 0, north = 0;
};

// An inclusive range of tiles at one level (the shape of layer.json's "available" entries).
struct TileRange {
    int z = 0;
    uint32_t start_x = 0, start_y = 0, end_x = 0, end_y = 0;
    uint64_t count() const { return uint64_t(end_x - start_x + 1) * (end_y - start_y + 1); }
    bool contains(const TileId& t) const {
        return t.z == z && t.x >= start_x && t.x <= end_x && t.y >= start_y && t.y <= end_y;
    }
    bool operator==(const TileRange&) const = default;
};

inline uint32_t tiles_x(int z) { return uint32_t(2) << z; }  // 2^(z+1)
inline uint32_t tiles_y(int z) { return uint32_t(1) << z; }  // 2^z
inline double tile_size_degrees(int z) { return 180.0 / double(tiles_y(z)); }

// True when 0 <= z <= kMaxTileLevel and x, y lie inside level z.
bool is_valid(const TileId& t);
// Throws std::invalid_argument naming the tile when it is not valid.
void check_valid(const TileId& t);
std::string to_string(const TileId& t);  // "z/x/y"

GeoRect tile_rect(const TileId& t);

// Tiles at level z that intersect the rectangle (degrees, west <= east, south <= north, inside
// [-180,180] x [-90,90]). A rectangle edge lying exactly on a tile boundary does not pull in the
// neighbouring tile (only touching is not covering); a degenerate rectangle still gives its tile.
TileRange tiles_covering(const GeoRect& r, int z);

// Level z-1 tile containing t; throws for a root.
TileId parent(const TileId& t);
// The four level z+1 tiles in CesiumJS child-mask order: SW, SE, NW, NE.
std::array<TileId, 4> children(const TileId& t);

// Geometric error (metres) CesiumJS assumes for a level of a terrain provider that does not state
// one: TerrainProvider.getEstimatedLevelZeroGeometricErrorForAHeightmap(WGS84, 65, 2) =
// a * 2 pi * 0.25 / (65 * 2) = 77,067.34 m at level 0 (a = 6378137 m, heightmap width 65,
// terrain quality 0.25, two root tiles), halving per level (getLevelMaximumGeometricError).
// Tiles at level z should therefore be simplified to at most this error.
double level_geometric_error(int z);

// The level whose tiles, sampled at 65 posts per side (64 intervals), match data of the given post
// spacing: the smallest z with (east-west tile width in metres at `latitude_deg`) / 64 <= spacing,
// the way cesium-terrain-builder picks its maximum zoom from the source resolution. The width is
// measured along the parallel on the WGS84 ellipsoid (N cos(phi) * dlon). Clamped to
// [0, kMaxTileLevel]; throws std::invalid_argument for a non-positive spacing or |lat| > 90.
int max_zoom_for_spacing(double post_spacing_m, double latitude_deg);

}  // namespace terrain
