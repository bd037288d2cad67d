// Geographic TMS math for quantized-mesh terrain (CesiumJS GeographicTilingScheme with two root
// tiles; geometric error from CesiumJS TerrainProvider). See tms.h.
#include "terrain/tiles/tms.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace terrain {

bool is_valid(const TileId& t) {
    return t.z >= 0 && t.z <= kMaxTileLevel && t.x < tiles_x(t.z) && t.y < tiles_y(t.z);
}

std::string to_string(const TileId& t) {
    return std::to_string(t.z) + "/" + std::to_string(t.x) + "/" + std::to_string(t.y);
}

void check_valid(const TileId& t) {
    if (is_valid(t)) return;
    if (t.z < 0 || t.z > kMaxTileLevel)
        throw std::invalid_argument("tile " + to_string(t) + ": level must be in 0.." +
                                    std::to_string(kMaxTileLevel));
    throw std::invalid_argument("tile " + to_string(t) + ": x must be < " + std::to_string(tiles_x(t.z)) +
                                " and y < " + std::to_string(tiles_y(t.z)) + " at this level");
}

GeoRect tile_rect(const TileId& t) {
    check_valid(t);
    const double s = tile_size_degrees(t.z);
    // x * s is exact (s is 180 * 2^-z), so shared edges of neighbours are bit-identical.
    return {-180.0 + t.x * s, -90.0 + t.y * s, -180.0 + (t.x + 1.0) * s, -90.0 + (t.y + 1.0) * s};
}

// First and last tile index along one axis for the interval [lo, hi] measured from the origin.
static void axis_range(double lo, double hi, double size, uint32_t n, uint32_t& first, uint32_t& last) {
    double f = std::floor(lo / size);
    double l = std::ceil(hi / size) - 1.0;  // hi on a boundary belongs to the tile below it
    f = std::clamp(f, 0.0, double(n - 1));
    l = std::clamp(l, f, double(n - 1));
    first = uint32_t(f);
    last = uint32_t(l);
}

TileRange tiles_covering(const GeoRect& r, int z) {
    if (z < 0 || z > kMaxTileLevel) throw std::invalid_argument("tiles_covering: level out of range");
    if (!(r.west >= -180 && r.east <= 180 && r.south >= -90 && r.north <= 90 && r.west <= r.east &&
          r.south <= r.north))
        throw std::invalid_argument("tiles_covering: rectangle must satisfy -180 <= west <= east <= 180 "
                                    "and -90 <= south <= north <= 90");
    const double s = tile_size_degrees(z);
    TileRange out;
    out.z = z;
    axis_range(r.west + 180.0, r.east + 180.0, s, tiles_x(z), out.start_x, out.end_x);
    axis_range(r.south + 90.0, r.north + 90.0, s, tiles_y(z), out.start_y, out.end_y);
    return out;
}

TileId parent(const TileId& t) {
    check_valid(t);
    if (t.z == 0) throw std::invalid_argument("tile " + to_string(t) + " is a root and has no parent");
    return {t.z - 1, t.x / 2, t.y / 2};
}

std::array<TileId, 4> children(const TileId& t) {
    check_valid(t);
    if (t.z >= kMaxTileLevel) throw std::invalid_argument("tile " + to_string(t) + " is at the deepest level");
    const int z = t.z + 1;
    const uint32_t x = t.x * 2, y = t.y * 2;  // y from the south: y*2 is the southern child
    return {TileId{z, x, y}, TileId{z, x + 1, y}, TileId{z, x, y + 1}, TileId{z, x + 1, y + 1}};
}

double level_geometric_error(int z) {
    if (z < 0 || z > kMaxTileLevel) throw std::invalid_argument("level_geometric_error: level out of range");
    constexpr double a = 6378137.0, heightmap_width = 65, quality = 0.25, root_tiles_x = 2;
    const double level0 = a * 2.0 * std::numbers::pi * quality / (heightmap_width * root_tiles_x);
    return std::ldexp(level0, -z);
}

int max_zoom_for_spacing(double post_spacing_m, double latitude_deg) {
    if (!(post_spacing_m > 0) || !std::isfinite(post_spacing_m))
        throw std::invalid_argument("max_zoom_for_spacing: post spacing must be a positive number of metres");
    if (!(std::abs(latitude_deg) <= 90))
        throw std::invalid_argument("max_zoom_for_spacing: latitude must be in [-90, 90]");
    constexpr double a = 6378137.0, f = 1 / 298.257223563, e2 = f * (2 - f);
    const double phi = latitude_deg * std::numbers::pi / 180;
    const double parallel_radius = a * std::cos(phi) / std::sqrt(1 - e2 * std::sin(phi) * std::sin(phi));
    for (int z = 0; z <= kMaxTileLevel; ++z) {
        const double width_m = parallel_radius * tile_size_degrees(z) * std::numbers::pi / 180;
        if (width_m / 64.0 <= post_spacing_m) return z;
    }
    return kMaxTileLevel;
}

}  // namespace terrain
