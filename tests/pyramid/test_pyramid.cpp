// The tile pyramid on real data: every tile decodes with our decoder and is structurally valid,
// neighbours meet without cracks, availability matches the tiles written, and every original post
// is within its level's target error of the served surface.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "terrain/ingest/ingest.h"
#include "terrain/tiles/fill.h"
#include "terrain/tiles/gzip.h"
#include "terrain/tiles/quantized_mesh.h"
#include "terrain/tiles/pyramid.h"
#include "terrain/tiles/terrain_model.h"

using namespace terrain;

namespace {

struct Built {
    IngestResult data;
    PyramidResult pyramid;
    std::map<std::tuple<int, uint32_t, uint32_t>, QuantizedMeshTile> tiles;
    size_t bytes = 0;
};

Built build(const std::string& path, int max_zoom = -1, double anneal_seconds = 0) {
    Built b;
    b.data = ingest(path);
    TerrainModel model = build_terrain_model(b.data);
    ProgressiveMesh& pm = model.pm;
    PyramidOptions po;
    po.max_zoom = max_zoom;
    po.post_spacing_m = b.data.post_spacing_m;
    po.anneal_seconds = anneal_seconds;
    b.pyramid = build_pyramid(pm, model.plane, po, [&](const TileId& id, const std::vector<uint8_t>& bytes) {
        b.bytes += bytes.size();
        b.tiles[{id.z, id.x, id.y}] = decode(bytes);
    });
    return b;
}

// Height of the tile surface at (lon, lat), or NaN outside every triangle. A post that is a vertex
// of the tile (within a quantum) reads that vertex: next to a near-degenerate sliver the surface
// can fold steeply within centimetres, and the sample must not land on the wrong side of it.
double surface_height(const QuantizedMeshTile& t, const std::vector<LonLatH>& v, double lon, double lat,
                      double quantum_lon, double quantum_lat) {
    for (const LonLatH& p : v)
        if (std::abs(p.lon - lon) <= quantum_lon && std::abs(p.lat - lat) <= quantum_lat) return p.height;
    for (size_t k = 0; k < t.indices.size(); k += 3) {
        const LonLatH &a = v[t.indices[k]], &b = v[t.indices[k + 1]], &c = v[t.indices[k + 2]];
        // Fill triangles (a corner at the fill height: no sample data here is at exactly 0 m) are
        // not data: a border post that quantisation puts a hair outside the data would read the
        // fill's slope down to the ellipsoid.
        if (a.height == kFillHeight || b.height == kFillHeight || c.height == kFillHeight) continue;
        const Vec3 A{a.lon, a.lat, 0}, B{b.lon, b.lat, 0}, C{c.lon, c.lat, 0}, P{lon, lat, 0};
        const double d = signed_area2_xy(A, B, C);
        const double wa = signed_area2_xy(P, B, C) / d, wb = signed_area2_xy(A, P, C) / d, wc = 1 - wa - wb;
        const double eps = -1e-9;
        if (wa >= eps && wb >= eps && wc >= eps) return wa * a.height + wb * b.height + wc * c.height;
    }
    return NAN;
}

// Twice the area a tile's triangles cover, in quantised (u, v) units.
long long covered_area2(const QuantizedMeshTile& t) {
    long long sum = 0;
    for (size_t k = 0; k < t.indices.size(); k += 3) {
        const uint32_t a = t.indices[k], b = t.indices[k + 1], c = t.indices[k + 2];
        sum += (long long)(t.u[b] - t.u[a]) * (t.v[c] - t.v[a]) - (long long)(t.v[b] - t.v[a]) * (t.u[c] - t.u[a]);
    }
    return sum;
}

// Profile of one edge: (position along it 0..32767, height), sorted.
std::vector<std::pair<int, double>> profile(const QuantizedMeshTile& t, int side) {
    const std::vector<double> h = decoded_heights(t);
    const std::vector<uint32_t>& e = side == 0 ? t.west : side == 1 ? t.south : side == 2 ? t.east : t.north;
    std::vector<std::pair<int, double>> p;
    for (uint32_t i : e) p.push_back({(side == 0 || side == 2) ? t.v[i] : t.u[i], h[i]});
    std::sort(p.begin(), p.end());
    return p;
}

// Largest height gap between two profiles of the same edge, interpolating across T-junctions.
double seam_gap(const std::vector<std::pair<int, double>>& a, const std::vector<std::pair<int, double>>& b) {
    double gap = 0;
    for (int pass = 0; pass < 2; ++pass) {
        const auto& p = pass ? b : a;
        const auto& q = pass ? a : b;
        for (const auto& [x, h] : p)
            for (size_t i = 0; i + 1 < q.size(); ++i)
                if (q[i].first <= x && x <= q[i + 1].first) {
                    const double span = q[i + 1].first - q[i].first;
                    const double hq = span == 0 ? q[i].second : q[i].second + (q[i + 1].second - q[i].second) * (x - q[i].first) / span;
                    gap = std::max(gap, std::abs(h - hq));
                    break;
                }
    }
    return gap;
}

void check_pyramid(const Built& b) {
    ASSERT_FALSE(b.tiles.empty());
    // Availability lists exactly the tiles written.
    size_t listed = 0;
    for (int z = 0; z <= b.pyramid.max_zoom; ++z)
        for (const TileRange& r : b.pyramid.available[z]) {
            listed += r.count();
            for (uint32_t y = r.start_y; y <= r.end_y; ++y)
                for (uint32_t x = r.start_x; x <= r.end_x; ++x)
                    EXPECT_TRUE(b.tiles.count({z, x, y})) << "available but missing: " << z << "/" << x << "/" << y;
        }
    EXPECT_EQ(listed, b.tiles.size());

    for (const auto& [key, t] : b.tiles) {
        const auto [z, x, y] = key;
        SCOPED_TRACE(std::to_string(z) + "/" + std::to_string(x) + "/" + std::to_string(y));
        ASSERT_LE(t.vertex_count(), 65535u);
        ASSERT_GT(t.triangle_count(), 0u);
        // Edge lists hold exactly the vertices on each edge.
        for (int side = 0; side < 4; ++side) {
            const std::vector<uint32_t>& e = side == 0 ? t.west : side == 1 ? t.south : side == 2 ? t.east : t.north;
            std::vector<uint32_t> want;
            for (uint32_t i = 0; i < t.vertex_count(); ++i) {
                const bool on = side == 0 ? t.u[i] == 0 : side == 1 ? t.v[i] == 0 : side == 2 ? t.u[i] == kQuantMax : t.v[i] == kQuantMax;
                if (on) want.push_back(i);
            }
            std::vector<uint32_t> got = e;
            std::sort(got.begin(), got.end());
            EXPECT_EQ(got, want) << "side " << side;
        }
        // Counter-clockwise in (u, v).
        for (size_t k = 0; k < t.indices.size(); k += 3) {
            const uint32_t a = t.indices[k], bb = t.indices[k + 1], c = t.indices[k + 2];
            const long area = long(t.u[bb] - t.u[a]) * (t.v[c] - t.v[a]) - long(t.v[bb] - t.v[a]) * (t.u[c] - t.u[a]);
            ASSERT_GT(area, 0);
        }
        EXPECT_TRUE(t.has_oct_normals && t.has_metadata && t.has_watermask);
        // Seams with the east and north neighbours.
        for (int dir = 0; dir < 2; ++dir) {
            auto it = b.tiles.find({z, x + (dir == 0), y + (dir == 1)});
            if (it == b.tiles.end()) continue;
            const QuantizedMeshTile& n = it->second;
            const double quantum = std::max(t.header.max_height - t.header.min_height, n.header.max_height - n.header.min_height) / kQuantMax;
            const double gap = dir == 0 ? seam_gap(profile(t, 2), profile(n, 0)) : seam_gap(profile(t, 3), profile(n, 1));
            EXPECT_LE(gap, quantum + 1e-6) << (dir == 0 ? "east" : "north") << " seam";
        }
    }

    // Every original post is within the level's target (plus one height quantum) of its tile.
    for (const LevelReport& level : b.pyramid.levels) {
        EXPECT_EQ(level.posts_over, 0u) << "level " << level.z;
        EXPECT_LE(level.measured_error, level.target_error) << "level " << level.z;
    }
    const int zmax = b.pyramid.max_zoom;
    for (int z : {zmax / 2, zmax}) {
        std::map<std::pair<uint32_t, uint32_t>, std::vector<LonLatH>> verts;
        double worst = 0;
        size_t checked = 0;
        for (size_t i = 0; i < b.data.lonlath.size(); i += 7) {  // every 7th post keeps the test fast
            const Vec3 p = b.data.lonlath[i];
            const TileRange r = tiles_covering({p.x, p.y, p.x, p.y}, z);
            const auto it = b.tiles.find({z, r.start_x, r.start_y});
            ASSERT_NE(it, b.tiles.end()) << "no tile for a post at level " << z;
            auto& v = verts[{r.start_x, r.start_y}];
            if (v.empty()) v = dequantize(it->second, {z, r.start_x, r.start_y});
            const double q = tile_size_degrees(z) / kQuantMax;
            const double h = surface_height(it->second, v, p.x, p.y, q, q);
            if (std::isnan(h)) continue;  // on a tile edge handled by the neighbour, or in a hole
            const double quantum = (it->second.header.max_height - it->second.header.min_height) / kQuantMax;
            worst = std::max(worst, std::abs(h - p.z) - quantum);
            ++checked;
        }
        EXPECT_GT(checked, b.data.lonlath.size() / 8);
        EXPECT_LE(worst, b.pyramid.levels[z].target_error * 1.001 + 0.01) << "level " << z;
    }
}

}  // namespace

TEST(Pyramid, BlancaDemIsCrackFreeAndWithinEveryLevelsError) {
    const Built b = build(TERRAIN_SAMPLES "/blanca.asc");
    EXPECT_GE(b.pyramid.max_zoom, 11);  // 3" posts (~73 x 92 m): a 65-post tile at z 12 is ~60 m per post
    EXPECT_NEAR(b.pyramid.bounds.west, -105.6108, 0.001);
    EXPECT_NEAR(b.pyramid.bounds.north, 37.7017, 0.001);
    check_pyramid(b);
    // Every tile covers its whole rectangle, without overlap: the data, and the ellipsoid fill
    // around it (fill.h); both roots exist, the eastern one all fill.
    for (const auto& [key, t] : b.tiles)
        EXPECT_EQ(covered_area2(t), (long long)kQuantMax * kQuantMax * 2)
            << std::get<0>(key) << "/" << std::get<1>(key) << "/" << std::get<2>(key);
    ASSERT_TRUE(b.tiles.count({0, 0, 0}) && b.tiles.count({0, 1, 0}));
    const QuantizedMeshTile& east = b.tiles.at({0, 1, 0});
    EXPECT_EQ(east.header.min_height, 0.f);
    EXPECT_EQ(east.header.max_height, 0.f);
    EXPECT_GE(east.triangle_count(), size_t(2 * kFillSubdivisions * kFillSubdivisions));
    EXPECT_GT(b.pyramid.levels[0].fill_triangles, 0u);
    // Detail grows with the level and the finest level is far below full resolution.
    for (size_t z = 1; z < b.pyramid.levels.size(); ++z)
        EXPECT_GE(b.pyramid.levels[z].mesh_triangles, b.pyramid.levels[z - 1].mesh_triangles);
    EXPECT_LT(b.pyramid.levels.back().mesh_triangles, 2 * b.data.enu.size() / 2);
}

// Annealed levels (the paper's moves at each level's greedy size): the pyramid keeps every
// guarantee of the greedy one, and a level that kept its annealed mesh has a lower max vertical
// error than its greedy cut had at the same size.
TEST(Pyramid, AnnealedLevelsLowerTheErrorAndStayCrackFree) {
    const Built greedy = build(TERRAIN_SAMPLES "/blanca.asc");
    const Built b = build(TERRAIN_SAMPLES "/blanca.asc", -1, 8.0);
    check_pyramid(b);
    ASSERT_EQ(b.pyramid.levels.size(), greedy.pyramid.levels.size());
    int annealed = 0;
    for (size_t z = 0; z < b.pyramid.levels.size(); ++z) {
        const LevelReport& l = b.pyramid.levels[z];
        SCOPED_TRACE("level " + std::to_string(z));
        EXPECT_LE(l.measured_error, l.greedy_error);
        EXPECT_LE(l.greedy_error, l.target_error);
        if (l.mesh_triangles >= kMinAnnealFaces) {
            EXPECT_GT(l.anneal_moves, 0u);
        }
        if (l.annealed) {
            ++annealed;
            EXPECT_LT(l.measured_error, l.greedy_error);
        } else {
            EXPECT_EQ(l.measured_error, l.greedy_error);
        }
        // Up to the first annealed level both runs cut the same greedy meshes.
        if (annealed == 0) {
            EXPECT_EQ(l.mesh_triangles, greedy.pyramid.levels[z].mesh_triangles);
        }
    }
    EXPECT_GE(annealed, 2);
    // The coarsest level that moves: the annealed mesh beats the greedy one by a clear margin.
    for (const LevelReport& l : b.pyramid.levels)
        if (l.mesh_triangles >= kMinAnnealFaces) {
            EXPECT_LT(l.measured_error, 0.97 * l.greedy_error) << "level " << l.z;
            break;
        }
}

TEST(Pyramid, HaystackRockPointCloud) {
    const Built b = build(TERRAIN_SAMPLES "/Haystack_Rock.las");
    check_pyramid(b);
}

// A refinement re-cuts only the tiles over its area from the part of the mesh there
// (region_mesh): each such tile must come out byte for byte as a cut from the whole mesh.
TEST(Pyramid, RegionCutEqualsTheWholeMeshCut) {
    const IngestResult data = ingest(TERRAIN_SAMPLES "/blanca.asc");
    TerrainModel model = build_terrain_model(data);
    PyramidOptions po;
    po.post_spacing_m = data.post_spacing_m;
    std::map<std::tuple<int, uint32_t, uint32_t>, std::vector<uint8_t>> whole;
    const PyramidResult pyramid = build_pyramid(model.pm, model.plane, po, [&](const TileId& id, const std::vector<uint8_t>& b) {
        whole[{id.z, id.x, id.y}] = b;
    });
    // build_pyramid cut the last level from the whole current mesh and left pm at that cut.
    const int z = pyramid.max_zoom;
    const GeoRect& bb = pyramid.bounds;
    const double w = bb.east - bb.west, h = bb.north - bb.south;
    size_t compared = 0;
    for (const GeoRect r : {GeoRect{bb.west + 0.3 * w, bb.south + 0.4 * h, bb.west + 0.32 * w, bb.south + 0.41 * h},
                            GeoRect{bb.west + 0.6 * w, bb.south + 0.1 * h, bb.west + 0.8 * w, bb.south + 0.3 * h},
                            GeoRect{bb.west - 0.1 * w, bb.north - 0.05 * h, bb.west + 0.1 * w, bb.north + 0.1 * h}}) {
        LevelReport report;
        size_t here = 0;
        cut_level_tiles(model.pm, model.plane, z, r, pyramid.available, [&](const TileId& id, const std::vector<uint8_t>& b) {
            ++here;
            const auto it = whole.find({id.z, id.x, id.y});
            ASSERT_NE(it, whole.end()) << id.z << "/" << id.x << "/" << id.y;
            if (b != it->second) {
                const QuantizedMeshTile x = decode(b), y = decode(it->second);
                ADD_FAILURE() << "tile " << id.z << "/" << id.x << "/" << id.y << " v " << x.vertex_count() << " vs " << y.vertex_count()
                              << " t " << x.triangle_count() << " vs " << y.triangle_count() << " u " << (x.u == y.u) << " v " << (x.v == y.v)
                              << " h " << (x.h == y.h) << " idx " << (x.indices == y.indices) << " n " << (x.oct_normals == y.oct_normals)
                              << " meta " << (x.metadata_json == y.metadata_json) << " hdr " << (x.header.min_height == y.header.min_height) << " " << x.header.center.x - y.header.center.x;
            }
        }, report);
        EXPECT_GT(here, 0u);
        EXPECT_EQ(here, report.tiles);
        // Read only the part over the region, not the whole level.
        EXPECT_LT(report.mesh_triangles, pyramid.levels.back().mesh_triangles / 2);
        compared += here;
    }
    EXPECT_GE(compared, 4u);
}
