// Level-of-detail tiles against greedy insertion (the Delatin method, Garland & Heckbert 1995:
// terrain/simplify/greedy_insertion.h) at the same triangle count, tile by tile.
//
// Builds the pyramid the way `terrain-lod tile` does (ingest -> terrain model -> build_pyramid),
// keeps every tile's bytes, and per level, for every tile (or a deterministic sample of
// --max-tiles per level):
//   - decodes our tile (what a client gets: quantised u, v, h), counts its triangles T and
//     interpolates it at every original raster post inside the tile rectangle;
//   - runs greedy insertion on the same posts (the grid window inside the rectangle) up to T
//     triangles and interpolates it at the same posts;
//   - takes each mesh's max |post height - surface| over the posts it covers.
// Our tile is clipped exactly to the tile rectangle; the insertion mesh covers the window of posts
// inside it (their hull), so it never has to span the strip between the last post and the tile edge.
// Posts a mesh does not cover are counted, not measured.
//
//   build/<dir>/bench/bench_levels_delatin [--input FILE --crs C --z-units U] [--max-tiles N]
//                                          [--max-zoom Z] [--quality Q] [--anneal-seconds S] [--anchor]
// Default input tests/data/trinidad.nc (EPSG:4326, feet). Prints a markdown table on stdout.
// --anchor instead runs greedy insertion on the 513 x 513 crop around Blanca Peak at the triangle
// counts of ../shared/reference/anchors.md (Delatin 0.2: 52.18 / 41.29 / 16.65 m at the posts).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

#include "terrain/ingest/ingest.h"
#include "terrain/simplify/greedy_insertion.h"
#include "terrain/tiles/pyramid.h"
#include "terrain/tiles/quantized_mesh.h"
#include "terrain/tiles/terrain_model.h"
#include "terrain/mesh/huge_pages.h"

using namespace terrain;

namespace {

// The raster's posts as a regular lon/lat grid, row j = 0 at the south.
struct PostGrid {
    int width = 0, height = 0;
    double lon0 = 0, lat0 = 0, dlon = 0, dlat = 0;  // post (i, j) at (lon0 + i dlon, lat0 + j dlat)
    std::vector<double> h;                          // NaN where the raster had no data
    double at(int i, int j) const { return h[size_t(j) * size_t(width) + size_t(i)]; }
};

PostGrid post_grid(const IngestResult& d) {
    if (d.raster_cells.size() != d.lonlath.size() || d.raster_width < 2 || d.raster_height < 2)
        throw std::runtime_error(d.path + ": needs an unfiltered raster (posts with their grid cells)");
    PostGrid g;
    g.width = d.raster_width;
    g.height = d.raster_height;
    // Corner posts of the grid from the extreme rows and columns seen.
    double lon_c0 = NAN, lon_c1 = NAN, lat_r0 = NAN, lat_r1 = NAN;
    for (size_t k = 0; k < d.lonlath.size(); ++k) {
        const int c = int(d.raster_cells[k] % uint32_t(g.width)), r = int(d.raster_cells[k] / uint32_t(g.width));
        if (c == 0) lon_c0 = d.lonlath[k].x;
        if (c == g.width - 1) lon_c1 = d.lonlath[k].x;
        if (r == 0) lat_r0 = d.lonlath[k].y;
        if (r == g.height - 1) lat_r1 = d.lonlath[k].y;
    }
    if (!std::isfinite(lon_c0 + lon_c1 + lat_r0 + lat_r1)) throw std::runtime_error(d.path + ": a border row or column has no data");
    const bool north_first = lat_r0 > lat_r1;
    g.lon0 = std::min(lon_c0, lon_c1);
    g.dlon = std::abs(lon_c1 - lon_c0) / (g.width - 1);
    g.lat0 = std::min(lat_r0, lat_r1);
    g.dlat = std::abs(lat_r1 - lat_r0) / (g.height - 1);
    const bool west_first = lon_c0 < lon_c1;
    g.h.assign(size_t(g.width) * size_t(g.height), NAN);
    for (size_t k = 0; k < d.lonlath.size(); ++k) {
        int i = int(d.raster_cells[k] % uint32_t(g.width)), j = int(d.raster_cells[k] / uint32_t(g.width));
        if (!west_first) i = g.width - 1 - i;
        if (north_first) j = g.height - 1 - j;
        const Vec3& p = d.lonlath[k];
        if (std::abs(p.x - (g.lon0 + i * g.dlon)) > 1e-6 * g.dlon || std::abs(p.y - (g.lat0 + j * g.dlat)) > 1e-6 * g.dlat)
            throw std::runtime_error(d.path + ": posts are not a regular lon/lat grid");
        g.h[size_t(j) * size_t(g.width) + size_t(i)] = p.z;
    }
    return g;
}

// Posts [i0, i0 + w) x [j0, j0 + h) of the grid.
struct Window {
    int i0 = 0, j0 = 0, w = 0, h = 0;
};

Window window_in(const PostGrid& g, const GeoRect& r) {
    const double tol = 1e-9;
    const int i0 = std::max(0, int(std::ceil((r.west - g.lon0) / g.dlon - tol)));
    const int i1 = std::min(g.width - 1, int(std::floor((r.east - g.lon0) / g.dlon + tol)));
    const int j0 = std::max(0, int(std::ceil((r.south - g.lat0) / g.dlat - tol)));
    const int j1 = std::min(g.height - 1, int(std::floor((r.north - g.lat0) / g.dlat + tol)));
    return {i0, j0, std::max(0, i1 - i0 + 1), std::max(0, j1 - j0 + 1)};
}

struct Measured {
    double max = 0, sum2 = 0;
    size_t posts = 0;         // measured
    size_t extrapolated = 0;  // of those: outside every triangle, but within `slack` of one
    size_t uncovered = 0;     // farther than `slack` from every triangle: not measured
};

// Interpolates the triangles (lon/lat/height vertices, CCW) at every post of the window and
// compares with the post heights. Each triangle visits the posts of its bounding box, tested with
// barycentric weights in grid-index units (a post on an edge within 1e-9 counts as inside). A post
// outside every triangle but within `slack` grid steps of one (distance to each edge line) is
// measured on that triangle's plane extended: for our tiles, slack is half a quantisation step,
// the amount by which quantising u, v can pull the data's border vertices inwards.
Measured measure(const PostGrid& g, const Window& win, const std::vector<LonLatH>& v, const std::vector<Triangle>& tris,
                 double slack = 0) {
    std::vector<double> surface(size_t(win.w) * size_t(win.h), NAN);
    std::vector<uint8_t> outside(surface.size(), 0);
    std::vector<Vec3> q(v.size());
    for (size_t k = 0; k < v.size(); ++k) q[k] = {(v[k].lon - g.lon0) / g.dlon - win.i0, (v[k].lat - g.lat0) / g.dlat - win.j0, v[k].height};
    const double eps = 1e-9;
    for (int pass = 0; pass < (slack > 0 ? 2 : 1); ++pass) {
        const double grow = pass ? slack + eps : eps;
        for (const Triangle& t : tris) {
            const Vec3 &a = q[t[0]], &b = q[t[1]], &c = q[t[2]];
            const double d = signed_area2_xy(a, b, c);
            if (!(d > 0)) continue;
            // Distance limits per edge line, as a bound on the signed doubled area.
            const double la = -grow * std::hypot(c.x - b.x, c.y - b.y), lb = -grow * std::hypot(a.x - c.x, a.y - c.y),
                         lc = -grow * std::hypot(b.x - a.x, b.y - a.y);
            const int i0 = std::max(0, int(std::ceil(std::min({a.x, b.x, c.x}) - grow)));
            const int i1 = std::min(win.w - 1, int(std::floor(std::max({a.x, b.x, c.x}) + grow)));
            const int j0 = std::max(0, int(std::ceil(std::min({a.y, b.y, c.y}) - grow)));
            const int j1 = std::min(win.h - 1, int(std::floor(std::max({a.y, b.y, c.y}) + grow)));
            for (int j = j0; j <= j1; ++j)
                for (int i = i0; i <= i1; ++i) {
                    const size_t k = size_t(j) * size_t(win.w) + size_t(i);
                    double& s = surface[k];
                    if (!std::isnan(s)) continue;
                    const Vec3 p{double(i), double(j), 0};
                    const double A = signed_area2_xy(p, b, c), B = signed_area2_xy(a, p, c), C = d - A - B;
                    if (pass == 0 ? (A / d >= -eps && B / d >= -eps && C / d >= -eps) : (A >= la && B >= lb && C >= lc)) {
                        s = (A * a.z + B * b.z + C * c.z) / d;
                        outside[k] = uint8_t(pass);
                    }
                }
        }
    }
    Measured m;
    for (int j = 0; j < win.h; ++j)
        for (int i = 0; i < win.w; ++i) {
            const double z = g.at(win.i0 + i, win.j0 + j);
            if (std::isnan(z)) continue;
            const size_t k = size_t(j) * size_t(win.w) + size_t(i);
            if (std::isnan(surface[k])) {
                ++m.uncovered;
                continue;
            }
            const double e = std::abs(z - surface[k]);
            m.max = std::max(m.max, e);
            m.sum2 += e * e;
            ++m.posts;
            m.extrapolated += outside[k];
        }
    return m;
}

// Greedy insertion over the window's posts with `triangles` triangles, as lon/lat/height.
struct Greedy {
    std::vector<LonLatH> vertices;
    std::vector<Triangle> triangles;
    bool exact = false;
};

// grid_steps: Delaunay in grid steps (Delatin's pixel space) instead of metres.
// stop_error >= 0: as many triangles as it takes to bring every post within stop_error instead.
Greedy greedy_tile(const PostGrid& g, const Window& win, const GeoPlane& plane, size_t triangles, bool grid_steps = false,
                   double stop_error = -1) {
    HeightGrid hg;
    hg.width = win.w;
    hg.height = win.h;
    hg.dx = grid_steps ? 1 : g.dlon * plane.metres_per_degree_lon();  // metres: the posts' true aspect
    hg.dy = grid_steps ? 1 : g.dlat * plane.metres_per_degree_lat();
    hg.heights.reserve(size_t(win.w) * size_t(win.h));
    for (int j = 0; j < win.h; ++j)
        for (int i = 0; i < win.w; ++i) hg.heights.push_back(g.at(win.i0 + i, win.j0 + j));
    const GreedyInsertionResult r = greedy_insertion(hg, stop_error >= 0 ? SIZE_MAX : triangles, stop_error);
    Greedy out;
    for (size_t k = 0; k < r.vertex_posts.size(); ++k) {
        const uint32_t p = r.vertex_posts[k];
        const int i = win.i0 + int(p % uint32_t(win.w)), j = win.j0 + int(p / uint32_t(win.w));
        out.vertices.push_back({g.lon0 + i * g.dlon, g.lat0 + j * g.dlat, r.mesh.positions[k].z});
    }
    out.triangles = r.mesh.triangles;
    out.exact = r.exact;
    return out;
}

double median(std::vector<double> v) {
    if (v.empty()) return NAN;
    std::sort(v.begin(), v.end());
    const size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

struct Options {
    std::string input = TERRAIN_TEST_DATA "/trinidad.nc", crs = "EPSG:4326", z_units = "ft";
    size_t max_tiles = 0;  // 0: every tile
    int max_zoom = -1;
    double quality = 1.0;
    double anneal_seconds = 0;  // PyramidOptions::anneal_seconds (`terrain-lod tile --anneal-seconds`)
    bool anchor = false;
};

Options parse(int argc, char** argv) {
    Options o;
    bool custom_input = false, custom_crs = false, custom_units = false;
    for (int k = 1; k < argc; ++k) {
        const std::string a = argv[k];
        auto value = [&]() -> std::string {
            if (k + 1 >= argc) throw std::invalid_argument(a + " needs a value");
            return argv[++k];
        };
        if (a == "--input") o.input = value(), custom_input = true;
        else if (a == "--crs") o.crs = value(), custom_crs = true;
        else if (a == "--z-units") o.z_units = value(), custom_units = true;
        else if (a == "--max-tiles") o.max_tiles = std::stoul(value());
        else if (a == "--max-zoom") o.max_zoom = std::stoi(value());
        else if (a == "--quality") o.quality = std::stod(value());
        else if (a == "--anneal-seconds") o.anneal_seconds = std::stod(value());
        else if (a == "--anchor") o.anchor = true;
        else throw std::invalid_argument("unknown option " + a);
    }
    // trinidad.nc names no CRS and stores feet (PROVENANCE); another file speaks for itself.
    if (custom_input && !custom_crs) o.crs.clear();
    if (custom_input && !custom_units) o.z_units.clear();
    return o;
}

// Greedy insertion on the anchors.md crop: 513 x 513 posts centred on the post nearest Blanca Peak.
void anchor_crop(const PostGrid& g, const GeoPlane& plane) {
    if (g.width < 513 || g.height < 513) throw std::invalid_argument("--anchor needs a grid of at least 513 x 513 posts");
    const int ci = int(std::lround((-105.4856 - g.lon0) / g.dlon)), cj = int(std::lround((37.5775 - g.lat0) / g.dlat));
    const Window win{std::clamp(ci - 256, 0, g.width - 513), std::clamp(cj - 256, 0, g.height - 513), 513, 513};
    double zmin = INFINITY, zmax = -INFINITY;
    for (int j = 0; j < win.h; ++j)
        for (int i = 0; i < win.w; ++i) zmin = std::min(zmin, g.at(win.i0 + i, win.j0 + j)), zmax = std::max(zmax, g.at(win.i0 + i, win.j0 + j));
    std::printf("\nGreedy insertion on the 513 x 513 crop around Blanca Peak (posts %d..%d, %d..%d; z %.0f-%.0f m), max error at the posts:\n\n",
                win.i0, win.i0 + 512, win.j0, win.j0 + 512, zmin, zmax);
    std::printf("| triangles | Delatin 0.2 (anchors.md) m | ours, Delaunay in metres m | ms | ours, Delaunay in grid steps m | ms |\n"
                "|---|---|---|---|---|---|\n");
    const std::pair<size_t, double> rows[] = {{5244, 52.18}, {10487, 41.29}, {26215, 16.65}};
    for (const auto& [t, delatin] : rows) {
        std::printf("| %zu | %.2f ", t, delatin);
        for (bool steps : {false, true}) {
            const auto t0 = std::chrono::steady_clock::now();
            const Greedy gr = greedy_tile(g, win, plane, t, steps);
            const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
            const Measured m = measure(g, win, gr.vertices, gr.triangles);
            if (gr.triangles.size() != t || m.uncovered) throw std::logic_error("anchor crop: greedy mesh short or not covering");
            std::printf("| %.2f | %.0f ", m.max, ms);
        }
        std::printf("|\n");
    }
}

int run(int argc, char** argv) {
    const Options o = parse(argc, argv);
    const auto t0 = std::chrono::steady_clock::now();
    auto seconds = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
    IngestOptions io;
    io.crs = o.crs;
    io.z_units = o.z_units;
    const IngestResult data = ingest(o.input, io);
    const PostGrid grid = post_grid(data);
    std::fprintf(stderr, "ingested %zu posts (%d x %d) in %.1f s\n", data.lonlath.size(), grid.width, grid.height, seconds());
    if (o.anchor) {  // the terrain model's plane: centred on the data
        anchor_crop(grid, GeoPlane(0.5 * (data.bounds[0] + data.bounds[2]), 0.5 * (data.bounds[1] + data.bounds[3])));
        return 0;
    }
    TerrainModel model = build_terrain_model(data);
    std::fprintf(stderr, "terrain model (%zu TIN triangles, coarsest %zu) at %.1f s\n", model.tin_triangles,
                 model.coarsest_faces, seconds());

    PyramidOptions po;
    po.max_zoom = o.max_zoom;
    po.post_spacing_m = data.post_spacing_m;
    po.quality = o.quality;
    po.anneal_seconds = o.anneal_seconds;
    std::map<std::tuple<int, uint32_t, uint32_t>, std::vector<uint8_t>> tiles;
    const PyramidResult pyramid = build_pyramid(model.pm, model.plane, po, [&](const TileId& id, const std::vector<uint8_t>& b) {
        tiles[{id.z, id.x, id.y}] = b;
    });
    std::fprintf(stderr, "pyramid 0..%d, %zu tiles at %.1f s\n", pyramid.max_zoom, tiles.size(), seconds());

    std::printf("\nPer level: our tiles (decoded, quantised) vs greedy insertion on the same posts at the same triangle count.\n"
                "Error = max |post height - surface| over the raster posts inside the tile rectangle, per tile;\n"
                "median and max over the level's tiles. Our tile is clipped exactly to the tile rectangle; the\n"
                "greedy mesh covers the hull of the posts inside it. Quantising u, v moves our vertices by up to half a\n"
                "quantum (tile width / 65,534): posts that fall outside our tile by no more than that are measured on\n"
                "the nearest triangle's plane extended (counted in their own column); posts farther out are not measured.\n"
                "\"greedy triangles for our per-tile max\": greedy insertion run per tile until its max error is at most\n"
                "our tile's (equal error instead of equal count), summed over the level.\n\n");
    std::printf("| z | target m | pyramid measured m | tiles compared | posts | level mesh triangles (before clipping) | triangles ours | triangles greedy "
                "| ours median m | greedy median m | median ratio | ours max m | greedy max m | max ratio "
                "| tiles ours <= greedy | greedy triangles for our per-tile max | triangle ratio ours / greedy | ours RMS m | greedy RMS m | ours: posts within half a quantum outside | posts uncovered ours / greedy | greedy s |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    std::vector<std::string> notes;
    for (const LevelReport& level : pyramid.levels) {
        std::vector<TileId> ids;
        for (const auto& [key, bytes] : tiles)
            if (std::get<0>(key) == level.z) ids.push_back({level.z, std::get<1>(key), std::get<2>(key)});
        const size_t all = ids.size();
        if (o.max_tiles && ids.size() > o.max_tiles) {  // evenly spaced in (x, y) order
            std::vector<TileId> sample;
            for (size_t k = 0; k < o.max_tiles; ++k) sample.push_back(ids[k * all / o.max_tiles]);
            ids = sample;
        }
        std::vector<double> ours_max, greedy_max;
        size_t posts = 0, extra_ours = 0, tri_ours = 0, tri_equal = 0, over_equal = 0, tri_greedy = 0, wins = 0, unc_ours = 0, unc_greedy = 0, skipped = 0, inexact = 0;
        double sum2_ours = 0, sum2_greedy = 0, greedy_s = 0;
        for (const TileId& id : ids) {
            const Window win = window_in(grid, tile_rect(id));
            bool holes = win.w < 2 || win.h < 2;
            for (int j = 0; !holes && j < win.h; ++j)
                for (int i = 0; !holes && i < win.w; ++i) holes = std::isnan(grid.at(win.i0 + i, win.j0 + j));
            if (holes) {  // greedy insertion needs a full window of posts
                ++skipped;
                continue;
            }
            const QuantizedMeshTile t = decode(tiles.at({id.z, id.x, id.y}));
            // The data's triangles only: the fill around the data (terrain/tiles/fill.h, a corner at
            // the fill height; trinidad has no post at exactly 0 m) is no part of the comparison.
            const std::vector<LonLatH> verts = dequantize(t, id);
            std::vector<Triangle> tris;
            for (size_t k = 0; k < t.triangle_count(); ++k) {
                const Triangle tri{t.indices[3 * k], t.indices[3 * k + 1], t.indices[3 * k + 2]};
                if (verts[tri[0]].height != kFillHeight && verts[tri[1]].height != kFillHeight &&
                    verts[tri[2]].height != kFillHeight)
                    tris.push_back(tri);
            }
            const GeoRect r = tile_rect(id);
            const double half_quantum = 0.5 / kQuantMax * std::max((r.east - r.west) / grid.dlon, (r.north - r.south) / grid.dlat);
            const Measured ours = measure(grid, win, verts, tris, half_quantum);
            const auto g0 = std::chrono::steady_clock::now();
            const Greedy gr = greedy_tile(grid, win, model.plane, tris.size());
            greedy_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - g0).count();
            const Measured theirs = measure(grid, win, gr.vertices, gr.triangles);
            // Equal error instead of equal count: the triangles greedy insertion needs for our error.
            const Greedy eq = greedy_tile(grid, win, model.plane, 0, false, ours.max);
            tri_equal += eq.triangles.size();
            over_equal += measure(grid, win, eq.vertices, eq.triangles).max > ours.max + 1e-9;
            ours_max.push_back(ours.max);
            greedy_max.push_back(theirs.max);
            wins += ours.max <= theirs.max;
            posts += ours.posts + ours.uncovered;
            tri_ours += tris.size();
            tri_greedy += gr.triangles.size();
            inexact += !gr.exact;
            unc_ours += ours.uncovered;
            extra_ours += ours.extrapolated;
            unc_greedy += theirs.uncovered;
            sum2_ours += ours.sum2;
            sum2_greedy += theirs.sum2;
        }
        const double mo = median(ours_max), mg = median(greedy_max);
        const double xo = ours_max.empty() ? NAN : *std::max_element(ours_max.begin(), ours_max.end());
        const double xg = greedy_max.empty() ? NAN : *std::max_element(greedy_max.begin(), greedy_max.end());
        std::printf("| %d | %.2f | %.2f | %zu of %zu | %zu | %zu | %zu | %zu | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %zu | %zu | %.2f | %.2f | %.2f | %zu | %zu / %zu | %.2f |\n",
                    level.z, level.target_error, level.measured_error, ours_max.size(), all, posts, level.mesh_triangles, tri_ours, tri_greedy,
                    mo, mg, mo / mg, xo, xg, xo / xg, wins, tri_equal, double(tri_ours) / double(tri_equal), std::sqrt(sum2_ours / double(posts - unc_ours)),
                    std::sqrt(sum2_greedy / double(posts - unc_greedy)), extra_ours, unc_ours, unc_greedy, greedy_s);
        if (level.annealed) {
            char note[160];
            std::snprintf(note, sizeof note, "level %d: annealed mesh kept (greedy cut %.2f m -> %.2f m, %.1f s)", level.z,
                          level.greedy_error, level.measured_error, level.anneal_seconds);
            notes.push_back(note);
        }
        if (over_equal)
            notes.push_back("level " + std::to_string(level.z) + ": " + std::to_string(over_equal) +
                            " equal-error greedy meshes measured above our error (should be none)");
        if (skipped || inexact)
            notes.push_back("level " + std::to_string(level.z) + ": " + std::to_string(skipped) +
                            " tiles skipped (a window under 2 x 2 posts or with nodata), " + std::to_string(inexact) +
                            " greedy meshes one triangle short of the count");
        std::fflush(stdout);
    }
    for (const std::string& n : notes) std::printf("\n- %s", n.c_str());
    std::printf("\n");
    std::fprintf(stderr, "done in %.1f s\n", seconds());
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    terrain::use_huge_pages(argv);
    try {
        return run(argc, argv);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "bench_levels_delatin: %s\n", e.what());
        return 1;
    }
}
