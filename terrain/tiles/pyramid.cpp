#include "terrain/tiles/pyramid.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>

#include "terrain/tiles/clip.h"
#include "terrain/tiles/gzip.h"
#include "terrain/tiles/quantized_mesh.h"

namespace terrain {
namespace {

constexpr double kDeg = M_PI / 180.0;

uint64_t tile_key(uint32_t x, uint32_t y) { return (uint64_t(x) << 32) | y; }

// True when triangle abc (lon/lat) and the rectangle overlap with positive area: no separating
// axis among the rectangle's two and the triangle's three edge normals.
bool overlaps(const Vec3& a, const Vec3& b, const Vec3& c, const GeoRect& r) {
    if (std::max({a.x, b.x, c.x}) <= r.west || std::min({a.x, b.x, c.x}) >= r.east ||
        std::max({a.y, b.y, c.y}) <= r.south || std::min({a.y, b.y, c.y}) >= r.north)
        return false;
    const Vec3 corners[4] = {{r.west, r.south, 0}, {r.east, r.south, 0}, {r.east, r.north, 0}, {r.west, r.north, 0}};
    const Vec3 tri[3] = {a, b, c};
    for (int i = 0; i < 3; ++i) {
        const Vec3 p = tri[i], q = tri[(i + 1) % 3];
        bool all_outside = true;  // every corner strictly right of the (CCW) edge p->q
        for (const Vec3& k : corners)
            if (signed_area2_xy(p, q, k) > 0) all_outside = false;
        if (all_outside) return false;
    }
    return true;
}

// Area-weighted vertex normals of `mesh` (ENU), rotated to ECEF with the frame's axes.
std::vector<Vec3> ecef_vertex_normals(const Mesh& mesh, const LocalFrame& frame) {
    std::vector<Vec3> n(mesh.positions.size());
    for (const Triangle& t : mesh.triangles) {
        const Vec3 f = face_normal(mesh, t);
        for (uint32_t v : t) n[v] = n[v] + f;
    }
    const double lon = frame.lon0() * kDeg, lat = frame.lat0() * kDeg;
    const Vec3 east{-std::sin(lon), std::cos(lon), 0};
    const Vec3 north{-std::sin(lat) * std::cos(lon), -std::sin(lat) * std::sin(lon), std::cos(lat)};
    const Vec3 up{std::cos(lat) * std::cos(lon), std::cos(lat) * std::sin(lon), std::sin(lat)};
    for (Vec3& v : n) {
        const double len = length(v);
        const Vec3 enu = len > 0 ? v * (1.0 / len) : Vec3{0, 0, 1};
        v = east * enu.x + north * enu.y + up * enu.z;
    }
    return n;
}

// Child availability below tile t for the metadata extension: levels t.z+1 .. t.z+depth.
std::string metadata_json(const TileId& t, const std::vector<std::vector<TileRange>>& available, int depth) {
    nlohmann::json levels = nlohmann::json::array();
    for (int d = 1; d <= depth && t.z + d < int(available.size()); ++d) {
        const int z = t.z + d;
        const uint32_t x0 = t.x << d, x1 = ((t.x + 1) << d) - 1, y0 = t.y << d, y1 = ((t.y + 1) << d) - 1;
        nlohmann::json ranges = nlohmann::json::array();
        for (const TileRange& r : available[z]) {
            const uint32_t sx = std::max(r.start_x, x0), ex = std::min(r.end_x, x1);
            const uint32_t sy = std::max(r.start_y, y0), ey = std::min(r.end_y, y1);
            if (sx <= ex && sy <= ey) ranges.push_back({{"startX", sx}, {"startY", sy}, {"endX", ex}, {"endY", ey}});
        }
        if (ranges.empty()) break;
        levels.push_back(ranges);
    }
    return nlohmann::json{{"available", levels}}.dump();
}

// Once u, v are quantised, several vertices can share one (u, v): where many long, thin
// triangles cross a tile border within one quantum (coarse levels, fans from a full-resolution
// border). Two tiles quantise their heights differently, so such a stack would read as a wall
// along the seam. Merge each stack into its lowest vertex (heights come bit-identical from the
// global mesh, so both neighbours pick the same one), drop triangles left without area (they cover
// less than a quantum, far below the level's error), then drop unused vertices.
void merge_coincident_vertices(QuantizedMeshTile& tile) {
    const size_t n = tile.vertex_count();
    std::map<uint32_t, uint32_t> at;  // (u << 16 | v) -> representative
    std::vector<uint32_t> rep(n);
    for (uint32_t i = 0; i < n; ++i) {
        auto [it, fresh] = at.try_emplace((uint32_t(tile.u[i]) << 16) | tile.v[i], i);
        if (!fresh && tile.h[i] < tile.h[it->second]) it->second = i;
    }
    for (uint32_t i = 0; i < n; ++i) rep[i] = at[(uint32_t(tile.u[i]) << 16) | tile.v[i]];
    std::vector<uint32_t> kept;
    kept.reserve(tile.indices.size());
    for (size_t k = 0; k < tile.indices.size(); k += 3) {
        const uint32_t a = rep[tile.indices[k]], b = rep[tile.indices[k + 1]], c = rep[tile.indices[k + 2]];
        const long area = long(tile.u[b] - tile.u[a]) * (tile.v[c] - tile.v[a]) -
                          long(tile.v[b] - tile.v[a]) * (tile.u[c] - tile.u[a]);
        if (area > 0) kept.insert(kept.end(), {a, b, c});
    }
    tile.indices.swap(kept);
    if (tile.indices.empty()) return;
    // reorder_first_use puts the used vertices first; the rest go.
    reorder_first_use(tile);
    std::vector<uint8_t> used(n, 0);
    for (uint32_t i : tile.indices) used[i] = 1;
    size_t m = 0;
    while (m < n && used[m]) ++m;
    tile.u.resize(m);
    tile.v.resize(m);
    tile.h.resize(m);
    if (tile.has_oct_normals) tile.oct_normals.resize(2 * m);
    for (std::vector<uint32_t>* e : {&tile.west, &tile.south, &tile.east, &tile.north})
        e->erase(std::remove_if(e->begin(), e->end(), [&](uint32_t i) { return i >= m; }), e->end());
}

// A tile whose data is smaller than one quantum in both directions: a flat quad over the tile at
// the data's mean height, so an available tile always has a surface.
QuantizedMeshTile placeholder_tile(const TileId& id, const std::vector<LonLatH>& data) {
    double h = 0;
    for (const LonLatH& v : data) h += v.height;
    h /= double(std::max<size_t>(1, data.size()));
    const GeoRect r = tile_rect(id);
    const std::vector<LonLatH> corners = {{r.west, r.south, h}, {r.east, r.south, h}, {r.east, r.north, h}, {r.west, r.north, h}};
    const Vec3 up = geodetic_to_ecef({0.5 * (r.west + r.east), 0.5 * (r.south + r.north), 1.0}) -
                    geodetic_to_ecef({0.5 * (r.west + r.east), 0.5 * (r.south + r.north), 0.0});
    const std::vector<Vec3> normals(4, up);
    return make_tile(id, corners, {{0, 1, 2}, {0, 2, 3}}, &normals);
}

}  // namespace

std::vector<TileRange> ranges_of(int z, std::vector<TileId> tiles) {
    std::sort(tiles.begin(), tiles.end(),
              [](const TileId& a, const TileId& b) { return a.y != b.y ? a.y < b.y : a.x < b.x; });
    std::vector<TileRange> out;
    for (const TileId& t : tiles) {
        if (!out.empty() && out.back().start_y == t.y && out.back().end_x + 1 == t.x) {
            out.back().end_x = t.x;
            continue;
        }
        out.push_back({z, t.x, t.y, t.x, t.y});
    }
    // Merge identical x-runs of consecutive rows into rectangles (a rectangular footprint: one range).
    std::vector<TileRange> merged;
    for (const TileRange& r : out) {
        bool done = false;
        for (TileRange& m : merged)
            if (m.start_x == r.start_x && m.end_x == r.end_x && m.end_y + 1 == r.start_y) {
                m.end_y = r.end_y;
                done = true;
                break;
            }
        if (!done) merged.push_back(r);
    }
    return merged;
}

std::vector<TileId> cut_level_tiles(const ProgressiveMesh& pm, const LocalFrame& frame, int z, const GeoRect& region,
                                    const std::vector<std::vector<TileRange>>& available, const TileSink& sink,
                                    LevelReport& report) {
    const Mesh mesh = pm.current_mesh();
    const std::vector<Vec3> geo = frame.reverse(mesh.positions);  // lon, lat, h
    const std::vector<Vec3> normals = ecef_vertex_normals(mesh, frame);
    report.mesh_triangles = mesh.triangles.size();

    std::map<uint64_t, std::vector<uint32_t>> buckets;  // ordered: deterministic output order
    const TileRange want = tiles_covering(region, z);
    for (uint32_t f = 0; f < mesh.triangles.size(); ++f) {
        const Triangle& t = mesh.triangles[f];
        const Vec3 &a = geo[t[0]], &b = geo[t[1]], &c = geo[t[2]];
        GeoRect box{std::min({a.x, b.x, c.x}), std::min({a.y, b.y, c.y}), std::max({a.x, b.x, c.x}),
                    std::max({a.y, b.y, c.y})};
        if (box.east < region.west || box.west > region.east || box.north < region.south || box.south > region.north)
            continue;
        const TileRange r = tiles_covering(box, z);
        for (uint32_t y = std::max(r.start_y, want.start_y); y <= std::min(r.end_y, want.end_y); ++y)
            for (uint32_t x = std::max(r.start_x, want.start_x); x <= std::min(r.end_x, want.end_x); ++x)
                buckets[tile_key(x, y)].push_back(f);
    }

    std::vector<TileId> written;
    for (const auto& [key, candidates] : buckets) {
        const TileId id{z, uint32_t(key >> 32), uint32_t(key & 0xffffffffu)};
        bool listed = false;
        if (z < int(available.size()))
            for (const TileRange& r : available[z]) listed = listed || r.contains(id);
        if (!listed) continue;
        const ClippedTile clipped = clip_to_rect(geo, mesh.triangles, candidates, tile_rect(id));
        if (clipped.triangles.empty()) continue;
        std::vector<LonLatH> verts(clipped.vertices.size());
        std::vector<Vec3> vnormals(clipped.vertices.size());
        for (size_t i = 0; i < verts.size(); ++i) {
            verts[i] = {clipped.vertices[i].x, clipped.vertices[i].y, clipped.vertices[i].z};
            const Triangle& src = mesh.triangles[clipped.source_triangle[i]];
            const Vec3 w = clipped.weights[i];
            Vec3 n = normals[src[0]] * w.x + normals[src[1]] * w.y + normals[src[2]] * w.z;
            const double len = length(n);
            vnormals[i] = len > 0 ? n * (1.0 / len) : normals[src[0]];
        }
        QuantizedMeshTile tile = make_tile(id, verts, clipped.triangles, &vnormals);
        merge_coincident_vertices(tile);
        if (tile.indices.empty()) tile = placeholder_tile(id, verts);
        tile.has_watermask = true;
        tile.watermask = {0};  // all land
        tile.has_metadata = true;
        tile.metadata_json = metadata_json(id, available, 10);
        const std::vector<uint8_t> bytes = gzip_compress(encode(tile, ExtensionSet::all()));
        sink(id, bytes);
        report.tiles++;
        report.tile_triangles += tile.triangle_count();
        report.bytes += bytes.size();
        written.push_back(id);
    }
    return written;
}

PyramidResult build_pyramid(ProgressiveMesh& pm, const LocalFrame& frame, const PyramidOptions& options,
                            const TileSink& sink) {
    PyramidResult result;
    const Mesh& original = pm.original();
    const std::vector<Vec3> geo = frame.reverse(original.positions);
    GeoRect bounds{INFINITY, INFINITY, -INFINITY, -INFINITY};
    for (const Vec3& g : geo)
        bounds = {std::min(bounds.west, g.x), std::min(bounds.south, g.y), std::max(bounds.east, g.x),
                  std::max(bounds.north, g.y)};
    result.bounds = bounds;
    result.max_zoom = options.max_zoom >= 0
                          ? options.max_zoom
                          : max_zoom_for_spacing(options.post_spacing_m, 0.5 * (bounds.south + bounds.north));

    // Availability from the original surface: a tile is available where the data covers part of
    // it with positive area. Every level's mesh covers the same domain (terrain collapses keep
    // the border), so these are exactly the tiles with triangles. Overlap is found at the deepest
    // level only: a parent is covered exactly when one of its children is.
    result.available.resize(result.max_zoom + 1);
    std::map<uint64_t, bool> level;  // tile -> covered, at the level being built
    const int zmax = result.max_zoom;
    for (const Triangle& t : original.triangles) {
        const Vec3 &a = geo[t[0]], &b = geo[t[1]], &c = geo[t[2]];
        const TileRange r = tiles_covering({std::min({a.x, b.x, c.x}), std::min({a.y, b.y, c.y}),
                                            std::max({a.x, b.x, c.x}), std::max({a.y, b.y, c.y})},
                                           zmax);
        for (uint32_t y = r.start_y; y <= r.end_y; ++y)
            for (uint32_t x = r.start_x; x <= r.end_x; ++x) {
                bool& covered = level[tile_key(x, y)];
                if (!covered) covered = overlaps(a, b, c, tile_rect({zmax, x, y}));
            }
    }
    for (int z = zmax; z >= 0; --z) {
        std::vector<TileId> tiles;
        std::map<uint64_t, bool> up;
        for (const auto& [key, covered] : level) {
            if (!covered) continue;
            const uint32_t x = uint32_t(key >> 32), y = uint32_t(key & 0xffffffffu);
            tiles.push_back({z, x, y});
            up[tile_key(x >> 1, y >> 1)] = true;
        }
        result.available[z] = ranges_of(z, tiles);
        level.swap(up);
    }

    std::vector<uint32_t> posts(original.positions.size());
    for (uint32_t i = 0; i < posts.size(); ++i) posts[i] = i;
    PostLocator locator(pm, &geo);
    for (int z = 0; z <= result.max_zoom; ++z) {
        if (options.progress) options.progress(double(z) / (result.max_zoom + 1), "tile");
        LevelReport report;
        report.z = z;
        report.target_error = options.quality * level_geometric_error(z);
        const CutStats cut = cut_to_vertical_error(pm, locator, posts, report.target_error);
        report.measured_error = cut.max_error;
        report.posts_over = cut.posts_over;
        cut_level_tiles(pm, frame, z, bounds, result.available, sink, report);
        result.levels.push_back(report);
    }
    if (options.progress) options.progress(1.0, "tile");
    return result;
}

}  // namespace terrain
