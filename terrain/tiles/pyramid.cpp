#include "terrain/tiles/pyramid.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>

#include "terrain/pm/region_mesh.h"
#include "terrain/simplify/anneal.h"
#include "terrain/simplify/sa_energy.h"
#include "terrain/tiles/clip.h"
#include "terrain/tiles/fill.h"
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

// Area-weighted vertex normals of `mesh` (geographic plane: east, north, up metres), turned to
// ECEF with each vertex's own east/north/up axes (`geo` holds its lon, lat).
std::vector<Vec3> ecef_vertex_normals(const Mesh& mesh, const std::vector<Vec3>& geo) {
    std::vector<Vec3> n(mesh.positions.size());
    for (const Triangle& t : mesh.triangles) {
        const Vec3 f = face_normal(mesh, t);
        for (uint32_t v : t) n[v] = n[v] + f;
    }
    for (size_t i = 0; i < n.size(); ++i) {
        const double lon = geo[i].x * kDeg, lat = geo[i].y * kDeg, len = length(n[i]);
        const Vec3 enu = len > 0 ? n[i] * (1.0 / len) : Vec3{0, 0, 1};
        const Vec3 east{-std::sin(lon), std::cos(lon), 0};
        const Vec3 north{-std::sin(lat) * std::cos(lon), -std::sin(lat) * std::sin(lon), std::cos(lat)};
        const Vec3 up{std::cos(lat) * std::cos(lon), std::cos(lat) * std::sin(lon), std::sin(lat)};
        n[i] = east * enu.x + north * enu.y + up * enu.z;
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
// along the seam, and CesiumJS would draw the triangles it leaves without area as holes or folds.
// So, on the encoder's grid (u = round((lon - west) / width * 32767), likewise v): merge each stack
// into its lowest vertex (heights come bit-identical from the global mesh, so both neighbours pick
// the same one), drop triangles left without area (they cover less than a quantum, far below the
// level's error) and the vertices no triangle uses.
void merge_coincident_vertices(const TileId& id, std::vector<LonLatH>& verts, std::vector<Vec3>& normals,
                               std::vector<Triangle>& triangles) {
    const GeoRect r = tile_rect(id);
    auto q = [](double x, double lo, double hi) {
        return int64_t(std::clamp(std::round((x - lo) / (hi - lo) * kQuantMax), 0.0, double(kQuantMax)));
    };
    const size_t n = verts.size();
    std::vector<int64_t> u(n), v(n);
    std::map<int64_t, uint32_t> at;  // (u << 16 | v) -> lowest vertex there
    for (uint32_t i = 0; i < n; ++i) {
        u[i] = q(verts[i].lon, r.west, r.east);
        v[i] = q(verts[i].lat, r.south, r.north);
        auto [it, fresh] = at.try_emplace((u[i] << 16) | v[i], i);
        if (!fresh && verts[i].height < verts[it->second].height) it->second = i;
    }
    std::vector<uint32_t> rep(n), renumber(n, kNone);
    for (uint32_t i = 0; i < n; ++i) rep[i] = at[(u[i] << 16) | v[i]];
    std::vector<Triangle> kept;
    std::vector<LonLatH> out_verts;
    std::vector<Vec3> out_normals;
    // Vertices move onto their grid points, so lon/lat orientation is the grid's orientation.
    auto take = [&](uint32_t i) {
        if (renumber[i] == kNone) {
            renumber[i] = uint32_t(out_verts.size());
            out_verts.push_back({r.west + double(u[i]) / kQuantMax * (r.east - r.west),
                                 r.south + double(v[i]) / kQuantMax * (r.north - r.south), verts[i].height});
            out_normals.push_back(normals[i]);
        }
        return renumber[i];
    };
    for (const Triangle& t : triangles) {
        const uint32_t a = rep[t[0]], b = rep[t[1]], c = rep[t[2]];
        if ((u[b] - u[a]) * (v[c] - v[a]) - (v[b] - v[a]) * (u[c] - u[a]) > 0) kept.push_back({take(a), take(b), take(c)});
    }
    triangles.swap(kept);
    verts.swap(out_verts);
    normals.swap(out_normals);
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

namespace {

// The rectangle of a range of tiles (degrees).
GeoRect tiles_rect(int z, const TileRange& r) {
    const GeoRect a = tile_rect({z, r.start_x, r.start_y}), b = tile_rect({z, r.end_x, r.end_y});
    return {std::min(a.west, b.west), std::min(a.south, b.south), std::max(a.east, b.east), std::max(a.north, b.north)};
}

// The tiles of level z over `region`, cut from `mesh` (the current surface, or the part of it over
// the region: the result is the same).
std::vector<TileId> cut_tiles(const Mesh& mesh, const GeoPlane& plane, int z, const GeoRect& region,
                              const std::vector<std::vector<TileRange>>& available, const TileSink& sink,
                              LevelReport& report) {
    const std::vector<Vec3> geo = plane.reverse(mesh.positions);  // lon, lat, h
    const std::vector<Vec3> normals = ecef_vertex_normals(mesh, geo);
    report.mesh_triangles = mesh.triangles.size();

    std::map<uint64_t, std::vector<uint32_t>> buckets;  // ordered: deterministic output order
    const TileRange want = tiles_covering(region, z);
    const GeoRect cover = tiles_rect(z, want);  // whole tiles: a tile is cut with all its triangles
    for (uint32_t f = 0; f < mesh.triangles.size(); ++f) {
        const Triangle& t = mesh.triangles[f];
        const Vec3 &a = geo[t[0]], &b = geo[t[1]], &c = geo[t[2]];
        GeoRect box{std::min({a.x, b.x, c.x}), std::min({a.y, b.y, c.y}), std::max({a.x, b.x, c.x}),
                    std::max({a.y, b.y, c.y})};
        if (box.east < cover.west || box.west > cover.east || box.north < cover.south || box.south > cover.north)
            continue;
        const TileRange r = tiles_covering(box, z);
        for (uint32_t y = std::max(r.start_y, want.start_y); y <= std::min(r.end_y, want.end_y); ++y)
            for (uint32_t x = std::max(r.start_x, want.start_x); x <= std::min(r.end_x, want.end_x); ++x)
                buckets[tile_key(x, y)].push_back(f);
    }

    // Both roots are always available (CesiumJS never draws a root it cannot load): one without
    // data is all fill.
    if (z == 0)
        for (uint32_t x = want.start_x; x <= want.end_x; ++x) buckets[tile_key(x, 0)];

    std::vector<TileId> written;
    for (const auto& [key, candidates] : buckets) {
        const TileId id{z, uint32_t(key >> 32), uint32_t(key & 0xffffffffu)};
        bool listed = false;
        if (z < int(available.size()))
            for (const TileRange& r : available[z]) listed = listed || r.contains(id);
        if (!listed) continue;
        const ClippedTile clipped = clip_to_rect(geo, mesh.triangles, candidates, tile_rect(id));
        if (clipped.triangles.empty() && z > 0) continue;
        std::vector<Vec3> points = clipped.vertices;
        std::vector<Triangle> triangles = clipped.triangles;
        const size_t data_vertices = points.size();
        report.fill_triangles += fill_tile(tile_rect(id), points, triangles, kFillHeight);
        if (triangles.empty()) continue;
        std::vector<LonLatH> verts(points.size());
        std::vector<Vec3> vnormals(points.size());
        for (size_t i = 0; i < verts.size(); ++i) {
            verts[i] = {points[i].x, points[i].y, points[i].z};
            if (i >= data_vertices) {  // fill: the ellipsoid's normal
                const double lon = points[i].x * kDeg, lat = points[i].y * kDeg;
                vnormals[i] = {std::cos(lat) * std::cos(lon), std::cos(lat) * std::sin(lon), std::sin(lat)};
                continue;
            }
            const Triangle& src = mesh.triangles[clipped.source_triangle[i]];
            const Vec3 w = clipped.weights[i];
            Vec3 n = normals[src[0]] * w.x + normals[src[1]] * w.y + normals[src[2]] * w.z;
            const double len = length(n);
            vnormals[i] = len > 0 ? n * (1.0 / len) : normals[src[0]];
        }
        const std::vector<LonLatH> data(verts.begin(), verts.begin() + data_vertices);
        merge_coincident_vertices(id, verts, vnormals, triangles);
        QuantizedMeshTile tile = triangles.empty() ? placeholder_tile(id, data) : make_tile(id, verts, triangles, &vnormals);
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

// Max vertical error over `posts` of pm's current surface.
double max_vertical_error(PostLocator& locator, const std::vector<uint32_t>& posts) {
    double worst = 0;
    for (uint32_t p : posts) worst = std::max(worst, locator.vertical_error(p));
    return worst;
}

// Anneals the level's greedy cut at its size for `seconds` (the paper's moves: expand one visible
// collapse point, collapse one edge). The annealer minimises a two-sided distance; the level
// promises a vertical error at the posts, so the result is kept only when that is lower than the
// greedy cut's, else every move is undone through the journal.
void anneal_level(ProgressiveMesh& pm, PostLocator& locator, const std::vector<uint32_t>& posts, double seconds,
                  uint64_t seed, std::vector<Quadric>& quadrics, const std::function<void()>& tick,
                  LevelReport& report) {
    std::vector<ProgressiveMesh::Change> journal;
    struct JournalOff {  // an exception (a cancelled job) must not leave pm pointing at `journal`
        ProgressiveMesh& pm;
        ~JournalOff() { pm.set_journal(nullptr); }
    } off{pm};
    pm.set_journal(&journal);
    const auto t0 = std::chrono::steady_clock::now();
    auto since = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
    if (quadrics.empty()) quadrics = vertex_quadrics(pm.original(), pm.kind());  // once, for every level
    SaEnergy energy(pm);
    AnnealOptions ao;
    ao.seed = seed;
    ao.max_moves = 0;
    // The share covers the set-up too (it grows with the posts). On a coarse level of a
    // large terrain one move re-buckets every post of the triangles it changes (trinidad z 6: ~0.1 s
    // a move), so the temperature is calibrated on 20 moves, not 200.
    ao.time_limit = std::max({0.01, 0.1 * seconds, seconds - since()});
    ao.calibration_moves = 20;
    ao.guard_true_hausdorff = false;  // the guard here is the level's own measure, below
    ao.leaf_quadrics = &quadrics;
    if (tick) ao.progress = [&](const AnnealProgress&) { tick(); };  // about once a second (a job's cancel check)
    const AnnealResult ar = anneal(pm, energy, ao);
    report.anneal_seconds = since();
    report.anneal_moves = ar.moves;
    report.anneal_accepted = ar.accepted;
    pm.set_journal(nullptr);
    const double err = max_vertical_error(locator, posts);
    if (err < report.greedy_error) {
        report.measured_error = err;
        report.annealed = true;
    } else {
        pm.undo(journal, 0);
    }
}

}  // namespace

std::vector<TileId> cut_level_tiles(const ProgressiveMesh& pm, const GeoPlane& plane, int z, const GeoRect& region,
                                    const std::vector<std::vector<TileRange>>& available, const TileSink& sink,
                                    LevelReport& report) {
    // Only the surface over the region's tiles is read: the plane is linear in lon and lat, so
    // they map to an xy rectangle (grown by a hair against rounding; the cut tests in degrees again).
    const GeoRect cover = tiles_rect(z, tiles_covering(region, z));
    const Vec3 lo = plane.forward({cover.west, cover.south, 0}), hi = plane.forward({cover.east, cover.north, 0});
    const double eps = 1e-9 * (1 + std::max({std::fabs(lo.x), std::fabs(lo.y), std::fabs(hi.x), std::fabs(hi.y)}));
    const XYBox box{std::min(lo.x, hi.x) - eps, std::min(lo.y, hi.y) - eps, std::max(lo.x, hi.x) + eps,
                    std::max(lo.y, hi.y) + eps};
    return cut_tiles(region_mesh(pm, box), plane, z, region, available, sink, report);
}

PyramidResult build_pyramid(ProgressiveMesh& pm, const GeoPlane& plane, const PyramidOptions& options,
                            const TileSink& sink) {
    PyramidResult result;
    const Mesh& original = pm.original();
    const std::vector<Vec3> geo = plane.reverse(original.positions);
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
    result.available[0] = {TileRange{0, 0, 0, 1, 0}};  // both roots (the one without data is fill)

    std::vector<uint32_t> posts(original.positions.size());
    for (uint32_t i = 0; i < posts.size(); ++i) posts[i] = i;
    PostLocator locator(pm);
    // Each level gets an equal share of what is left of the annealing budget, so the time a level
    // too small to move does not use goes to the finer ones.
    double anneal_left = options.anneal_seconds;
    std::vector<Quadric> leaf_quadrics;  // the annealer's, computed by the first level that anneals
    for (int z = 0; z <= result.max_zoom; ++z) {
        if (options.progress) options.progress(double(z) / (result.max_zoom + 1), "tile");
        LevelReport report;
        report.z = z;
        report.target_error = std::max(options.quality * level_geometric_error(z), options.min_error);
        const CutStats cut = cut_to_vertical_error(pm, locator, posts, report.target_error);
        report.measured_error = report.greedy_error = cut.max_error;
        report.posts_over = cut.posts_over;
        const double anneal_share = anneal_left / (result.max_zoom + 1 - z);
        if (anneal_share > 0 && pm.face_count() >= kMinAnnealFaces && cut.max_error > 0) {
            std::function<void()> tick;
            if (options.progress) {
                tick = [&] { options.progress(double(z) / (result.max_zoom + 1), "anneal"); };
                tick();
            }
            anneal_level(pm, locator, posts, anneal_share, options.anneal_seed + z, leaf_quadrics, tick, report);
            anneal_left = std::max(0.0, anneal_left - report.anneal_seconds);
        }
        // Level 0 covers the world: the root without data is written too (all fill).
        cut_tiles(pm.current_mesh(), plane, z, z == 0 ? GeoRect{-180, -90, 180, 90} : bounds, result.available, sink, report);
        result.levels.push_back(report);
    }
    if (options.progress) options.progress(1.0, "tile");
    return result;
}

}  // namespace terrain
