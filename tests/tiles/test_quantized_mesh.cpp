// quantized-mesh codec on synthetic tiles: byte layout worked out by hand, make_tile/encode/decode
// round trips, index widths, first-use order, gzip, horizon occlusion point, oct normals, errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <random>
#include <set>
#include <stdexcept>

#include "terrain/tiles/gzip.h"
#include "terrain/tiles/quantized_mesh.h"
#include "terrain/tiles/tms.h"
#include "tests/tiles/test_helpers.h"

namespace terrain {
namespace {

uint32_t le32(const std::vector<uint8_t>& b, size_t at) {
    return uint32_t(b[at]) | uint32_t(b[at + 1]) << 8 | uint32_t(b[at + 2]) << 16 | uint32_t(b[at + 3]) << 24;
}
uint16_t le16(const std::vector<uint8_t>& b, size_t at) { return uint16_t(b[at] | b[at + 1] << 8); }

// A grid patch over tile `id`: (k+1) x (k+1) posts, interior posts jittered, border posts exactly
// on the rectangle edges; two CCW triangles per cell; vertices in a shuffled order.
struct Patch {
    std::vector<LonLatH> vertices;
    std::vector<Triangle> triangles;
};

Patch grid_patch(const TileId& id, int k, uint32_t seed) {
    const GeoRect r = tile_rect(id);
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> jitter(-0.3, 0.3);
    const int side = k + 1;
    std::vector<LonLatH> grid(size_t(side) * side);
    for (int j = 0; j < side; ++j)
        for (int i = 0; i < side; ++i) {
            double fu = double(i) / k, fv = double(j) / k;
            if (i > 0 && i < k) fu += jitter(rng) / k;
            if (j > 0 && j < k) fv += jitter(rng) / k;
            LonLatH p;
            p.lon = i == 0 ? r.west : i == k ? r.east : r.west + fu * (r.east - r.west);
            p.lat = j == 0 ? r.south : j == k ? r.north : r.south + fv * (r.north - r.south);
            p.height = 3000 + 1300 * std::sin(3 * fu) * std::cos(2 * fv);
            grid[size_t(j) * side + i] = p;
        }
    std::vector<uint32_t> perm(grid.size());
    std::iota(perm.begin(), perm.end(), 0u);
    std::shuffle(perm.begin(), perm.end(), rng);
    Patch out;
    out.vertices.resize(grid.size());
    for (size_t i = 0; i < grid.size(); ++i) out.vertices[perm[i]] = grid[i];
    for (int j = 0; j < k; ++j)
        for (int i = 0; i < k; ++i) {
            const uint32_t a = perm[j * side + i], b = perm[j * side + i + 1], c = perm[(j + 1) * side + i + 1],
                           d = perm[(j + 1) * side + i];
            out.triangles.push_back({a, b, c});
            out.triangles.push_back({a, c, d});
        }
    return out;
}

// Triangle rotated so its smallest index comes first: equal for the same oriented triangle.
Triangle canonical(Triangle t) {
    std::rotate(t.begin(), std::min_element(t.begin(), t.end()), t.end());
    return t;
}

TEST(QuantizedMesh, HandEncodedBytes) {
    // Three vertices u = (0, 32767, 0): deltas 0, +32767, -32767 -> zig-zag 0, 65534, 65533.
    // Triangles (0,1,2), (2,1,3) in first-use order -> high-water-mark codes 0,0,0, 1,2,0.
    QuantizedMeshTile t;
    t.u = {0, 32767, 0, 32767};
    t.v = {0, 0, 32767, 32767};
    t.h = {5, 5, 4, 6};
    t.indices = {0, 1, 2, 2, 1, 3};
    t.west = {0, 2};
    t.south = {0, 1};
    t.east = {1, 3};
    t.north = {2, 3};
    t.header.min_height = 1.5f;
    t.header.max_height = 2.5f;
    t.header.horizon_occlusion_point = {0.25, 0.5, 0.75};
    const std::vector<uint8_t> b = encode(t);
    // 88 header + 4 count + 24 u/v/h + 0 padding + 4 + 12 indices + 4 * (4 + 4) edges.
    ASSERT_EQ(b.size(), 88u + 4 + 24 + 4 + 12 + 32);
    EXPECT_EQ(le32(b, 88), 4u);
    const uint16_t u_expected[4] = {0, 65534, 65533, 65534};
    for (int i = 0; i < 4; ++i) EXPECT_EQ(le16(b, 92 + 2 * i), u_expected[i]);
    // h = 5, 5, 4, 6: deltas 5, 0, -1, 2 -> 10, 0, 1, 4.
    const uint16_t h_expected[4] = {10, 0, 1, 4};
    for (int i = 0; i < 4; ++i) EXPECT_EQ(le16(b, 92 + 16 + 2 * i), h_expected[i]);
    EXPECT_EQ(le32(b, 116), 2u);
    const uint16_t codes[6] = {0, 0, 0, 1, 2, 0};
    for (int i = 0; i < 6; ++i) EXPECT_EQ(le16(b, 120 + 2 * i), codes[i]);
    EXPECT_EQ(le32(b, 132), 2u);  // west count
    EXPECT_EQ(le16(b, 136), 0u);
    EXPECT_EQ(le16(b, 138), 2u);
    // min height 1.5f = 0x3fc00000 at offset 24.
    EXPECT_EQ(le32(b, 24), 0x3fc00000u);

    const QuantizedMeshTile d = decode(b);
    EXPECT_EQ(d.u, t.u);
    EXPECT_EQ(d.v, t.v);
    EXPECT_EQ(d.h, t.h);
    EXPECT_EQ(d.indices, t.indices);
    EXPECT_EQ(d.north, t.north);
    EXPECT_EQ(d.header.horizon_occlusion_point.z, 0.75);
    EXPECT_FALSE(d.has_oct_normals || d.has_watermask || d.has_metadata);
}

TEST(QuantizedMesh, DecoderRejectsCodesAboveTheHighWaterMark) {
    QuantizedMeshTile t;
    t.u = {0, 1, 2};
    t.v = {0, 1, 0};
    t.h = {0, 0, 0};
    t.indices = {0, 1, 2};
    std::vector<uint8_t> b = encode(t);
    // Indices start at 92 + 18 + 4 = 114. A first code of 1 exceeds the high-water mark 0 (it
    // would point below vertex 0).
    ASSERT_EQ(le16(b, 114), 0u);
    b[114] = 1;
    EXPECT_THROW(decode(b), std::runtime_error);
}

TEST(QuantizedMesh, FirstUseReorder) {
    QuantizedMeshTile t;
    t.u = {10, 20, 30, 40, 50};
    t.v = {1, 2, 3, 4, 5};
    t.h = {7, 8, 9, 10, 11};
    t.indices = {3, 1, 4, 4, 1, 0};  // vertex 2 unused
    t.west = {2, 3};
    EXPECT_FALSE(is_first_use_order(t));
    QuantizedMeshTile r = t;
    reorder_first_use(r);
    EXPECT_TRUE(is_first_use_order(r));
    // First use: 3 -> 0, 1 -> 1, 4 -> 2, 0 -> 3, then the unused 2 -> 4.
    EXPECT_EQ(r.indices, (std::vector<uint32_t>{0, 1, 2, 2, 1, 3}));
    EXPECT_EQ(r.u, (std::vector<uint16_t>{40, 20, 50, 10, 30}));
    EXPECT_EQ(r.west, (std::vector<uint32_t>{4, 0}));
    // encode() reorders by itself: the decoded tile is the reordered one.
    const QuantizedMeshTile d = decode(encode(t));
    EXPECT_EQ(d.indices, r.indices);
    EXPECT_EQ(d.u, r.u);
    EXPECT_EQ(d.h, r.h);
    EXPECT_EQ(d.west, r.west);
}

TEST(QuantizedMesh, MakeTileRoundTrip) {
    const TileId id{12, 1693, 2903};
    const GeoRect r = tile_rect(id);
    const Patch p = grid_patch(id, 40, 7);
    std::vector<Vec3> normals;
    for (const LonLatH& v : p.vertices) {
        const double lo = v.lon * M_PI / 180, la = v.lat * M_PI / 180;
        normals.push_back({std::cos(la) * std::cos(lo), std::cos(la) * std::sin(lo), std::sin(la)});
    }
    QuantizedMeshTile tile = make_tile(id, p.vertices, p.triangles, &normals);
    tile.has_watermask = true;
    tile.watermask = {0};
    EXPECT_TRUE(is_first_use_order(tile));
    const std::vector<uint8_t> bytes = encode(tile, ExtensionSet::all());
    const QuantizedMeshTile d = decode(bytes);
    ASSERT_EQ(d.vertex_count(), p.vertices.size());
    ASSERT_EQ(d.triangle_count(), p.triangles.size());
    EXPECT_TRUE(d.has_oct_normals);
    EXPECT_TRUE(d.has_watermask);
    EXPECT_FALSE(d.has_metadata);

    // Match decoded vertices to the inputs by position (the grid posts are well separated).
    const std::vector<LonLatH> got = dequantize(d, id);
    const double du = (r.east - r.west) / 32767, dv = (r.north - r.south) / 32767;
    const double dh = (d.header.max_height - d.header.min_height) / 32767.0;
    std::vector<uint32_t> orig_of(got.size(), UINT32_MAX);
    for (size_t i = 0; i < got.size(); ++i) {
        for (size_t j = 0; j < p.vertices.size(); ++j)
            if (std::abs(p.vertices[j].lon - got[i].lon) <= du && std::abs(p.vertices[j].lat - got[i].lat) <= dv) {
                ASSERT_EQ(orig_of[i], UINT32_MAX) << "two inputs match decoded vertex " << i;
                orig_of[i] = uint32_t(j);
            }
        ASSERT_NE(orig_of[i], UINT32_MAX) << "decoded vertex " << i << " matches no input";
        EXPECT_LE(std::abs(p.vertices[orig_of[i]].height - got[i].height), dh);
    }
    std::set<uint32_t> distinct(orig_of.begin(), orig_of.end());
    EXPECT_EQ(distinct.size(), got.size());

    // Same triangles with the same orientation.
    std::set<Triangle> want, have;
    for (const Triangle& t : p.triangles) want.insert(canonical(t));
    for (size_t k = 0; k < d.triangle_count(); ++k)
        have.insert(canonical({orig_of[d.indices[3 * k]], orig_of[d.indices[3 * k + 1]], orig_of[d.indices[3 * k + 2]]}));
    EXPECT_EQ(want, have);

    // Edge lists hold exactly the vertices placed on each edge, which quantise to exactly 0 / 32767.
    auto edge_set = [&](const std::vector<uint32_t>& e) {
        std::set<uint32_t> s;
        for (uint32_t i : e) s.insert(orig_of[i]);
        return s;
    };
    std::set<uint32_t> w, s, e, n;
    for (uint32_t j = 0; j < p.vertices.size(); ++j) {
        if (p.vertices[j].lon == r.west) w.insert(j);
        if (p.vertices[j].lat == r.south) s.insert(j);
        if (p.vertices[j].lon == r.east) e.insert(j);
        if (p.vertices[j].lat == r.north) n.insert(j);
    }
    EXPECT_EQ(w.size(), 41u);
    EXPECT_EQ(edge_set(d.west), w);
    EXPECT_EQ(edge_set(d.south), s);
    EXPECT_EQ(edge_set(d.east), e);
    EXPECT_EQ(edge_set(d.north), n);
    for (uint32_t i : d.west) EXPECT_EQ(d.u[i], 0);
    for (uint32_t i : d.east) EXPECT_EQ(d.u[i], 32767);
    for (uint32_t i : d.north) EXPECT_EQ(d.v[i], 32767);

    // Heights: min/max in the header enclose the data and are the data's extremes as floats.
    double lo = INFINITY, hi = -INFINITY;
    for (const LonLatH& v : p.vertices) lo = std::min(lo, v.height), hi = std::max(hi, v.height);
    EXPECT_LE(d.header.min_height, lo);
    EXPECT_GE(d.header.max_height, hi);
    EXPECT_NEAR(d.header.min_height, lo, 1e-3);
    EXPECT_NEAR(d.header.max_height, hi, 1e-3);

    // Bounding sphere holds every dequantised vertex.
    for (const LonLatH& v : got)
        EXPECT_LE(length(geodetic_to_ecef(v) - d.header.bounding_sphere_center), d.header.bounding_sphere_radius + 1e-6);

    // Normals decode to within 2 degrees of the input.
    for (size_t i = 0; i < got.size(); ++i) {
        const Vec3 nd = oct_decode(d.oct_normals[2 * i], d.oct_normals[2 * i + 1]);
        EXPECT_GT(dot(nd, normals[orig_of[i]]), std::cos(2 * M_PI / 180));
    }

    // Only the requested extensions are written.
    const QuantizedMeshTile plain = decode(encode(tile, {}));
    EXPECT_FALSE(plain.has_oct_normals || plain.has_watermask);
    EXPECT_EQ(plain.indices, d.indices);
    const QuantizedMeshTile wm = decode(encode(tile, {false, true, false}));
    EXPECT_FALSE(wm.has_oct_normals);
    EXPECT_TRUE(wm.has_watermask);
}

TEST(QuantizedMesh, MetadataExtensionRoundTrip) {
    const TileId id{5, 10, 20};
    const Patch p = grid_patch(id, 3, 1);
    QuantizedMeshTile tile = make_tile(id, p.vertices, p.triangles);
    tile.has_metadata = true;
    tile.metadata_json = R"({"available":[[{"startX":40,"startY":80,"endX":41,"endY":81}]]})";
    const std::vector<uint8_t> b = encode(tile, ExtensionSet::all());
    const QuantizedMeshTile d = decode(b);
    EXPECT_TRUE(d.has_metadata);
    EXPECT_EQ(d.metadata_json, tile.metadata_json);
    // Extension header: id 4, length = 4 + json length, then the json length itself.
    const size_t at = b.size() - tile.metadata_json.size() - 9;
    EXPECT_EQ(b[at], 4);
    EXPECT_EQ(le32(b, at + 1), 4 + tile.metadata_json.size());
    EXPECT_EQ(le32(b, at + 5), tile.metadata_json.size());
}

TEST(QuantizedMesh, GzipRoundTrip) {
    const TileId id{12, 1693, 2903};
    const Patch p = grid_patch(id, 30, 3);
    const std::vector<uint8_t> raw = encode(make_tile(id, p.vertices, p.triangles));
    const std::vector<uint8_t> gz = gzip_compress(raw);
    EXPECT_TRUE(is_gzip(gz));
    EXPECT_FALSE(is_gzip(raw));
    EXPECT_LT(gz.size(), raw.size());
    EXPECT_EQ(gzip_decompress(gz), raw);
    const QuantizedMeshTile a = decode(raw), b = decode(gz);
    EXPECT_EQ(a.u, b.u);
    EXPECT_EQ(a.indices, b.indices);
    // Truncated or corrupted gzip streams are errors, not short tiles.
    std::vector<uint8_t> cut(gz.begin(), gz.end() - 1);
    EXPECT_THROW(gzip_decompress(cut), std::runtime_error);
    std::vector<uint8_t> bad = gz;
    bad[gz.size() / 2] ^= 0xff;
    EXPECT_THROW(decode(bad), std::runtime_error);
    EXPECT_THROW(gzip_decompress(gz, raw.size() - 1), std::runtime_error);
    const std::vector<uint8_t> empty;
    EXPECT_EQ(gzip_decompress(gzip_compress(empty)), empty);
}

// A tile of n vertices (u, v, h distinct patterns) with triangles (i, i+1, i+2): first-use order.
QuantizedMeshTile strip_tile(size_t n) {
    QuantizedMeshTile t;
    for (size_t i = 0; i < n; ++i) {
        t.u.push_back(uint16_t(i % 32768));
        t.v.push_back(uint16_t((i * 7) % 32768));
        t.h.push_back(uint16_t((i * 13) % 32768));
    }
    for (size_t i = 0; i + 2 < n; i += 2) t.indices.insert(t.indices.end(), {uint32_t(i), uint32_t(i + 1), uint32_t(i + 2)});
    t.west = {0, uint32_t(n - 1)};
    t.north = {uint32_t(n / 2)};
    return t;
}

TEST(QuantizedMesh, IndexWidths) {
    // 16-bit: n = 65535 (the largest we encode), n*6 + 92 is even so no padding.
    {
        const QuantizedMeshTile t = strip_tile(65535);
        const std::vector<uint8_t> b = encode(t);
        const size_t tri_at = 92 + 6 * 65535;
        EXPECT_EQ(le32(b, tri_at), t.triangle_count());
        EXPECT_EQ(b.size(), tri_at + 4 + 2 * t.indices.size() + 4 * 4 + 2 * 3);
        const QuantizedMeshTile d = decode(b);
        EXPECT_EQ(d.indices, t.indices);
        EXPECT_EQ(d.v, t.v);
        EXPECT_EQ(d.west, t.west);
    }
    // Our encoder refuses 65,536 vertices and more (CesiumJS misreads exactly 65,536).
    {
        const QuantizedMeshTile t = strip_tile(65536);
        EXPECT_THROW(encode(t), std::invalid_argument);
        // The decoder follows the spec: 65,536 vertices still use 2-byte indices.
        const std::vector<uint8_t> b = detail::encode_unlimited(t, {});
        EXPECT_EQ(b.size(), 92 + 6 * 65536 + 4 + 2 * t.indices.size() + 4 * 4 + 2 * 3);
        EXPECT_EQ(decode(b).indices, t.indices);
    }
    // 32-bit: n = 70001 is odd, so 92 + 6n = 420098 needs 2 padding bytes before the count.
    {
        const QuantizedMeshTile t = strip_tile(70001);
        const std::vector<uint8_t> b = detail::encode_unlimited(t, {});
        EXPECT_EQ(le16(b, 420098), 0u);
        EXPECT_EQ(le32(b, 420100), t.triangle_count());
        // The last triangle (69998, 69999, 70000) follows (69996, 69997, 69998): high-water mark
        // 69999, so its codes are 1, 0, 0, written as 4-byte integers.
        const size_t idx_at = 420104;
        EXPECT_EQ(le32(b, idx_at + 4 * (t.indices.size() - 3)), 1u);
        EXPECT_EQ(le32(b, idx_at + 4 * (t.indices.size() - 2)), 0u);
        EXPECT_EQ(le32(b, idx_at + 4 * (t.indices.size() - 1)), 0u);
        EXPECT_EQ(b.size(), idx_at + 4 * t.indices.size() + 4 * 4 + 4 * 3);
        const QuantizedMeshTile d = decode(b);
        EXPECT_EQ(d.vertex_count(), 70001u);
        EXPECT_EQ(d.indices, t.indices);
        EXPECT_EQ(d.h, t.h);
        EXPECT_EQ(d.west, t.west);
        EXPECT_EQ(d.north, t.north);
        EXPECT_EQ(index_bytes(d.vertex_count()), 4);
    }
}

TEST(QuantizedMesh, EncoderRejectsBadTiles) {
    QuantizedMeshTile t = strip_tile(10);
    QuantizedMeshTile bad = t;
    bad.u[3] = 40000;
    EXPECT_THROW(encode(bad), std::invalid_argument);
    bad = t;
    bad.indices.push_back(0);
    EXPECT_THROW(encode(bad), std::invalid_argument);
    bad = t;
    bad.indices[4] = 10;
    EXPECT_THROW(encode(bad), std::invalid_argument);
    bad = t;
    bad.east = {11};
    EXPECT_THROW(encode(bad), std::invalid_argument);
    bad = t;
    bad.h.pop_back();
    EXPECT_THROW(encode(bad), std::invalid_argument);
    bad = t;
    bad.has_oct_normals = true;
    bad.oct_normals = {1, 2, 3};
    EXPECT_THROW(encode(bad, ExtensionSet::all()), std::invalid_argument);
    bad = t;
    bad.has_watermask = true;
    bad.watermask = {1, 2};
    EXPECT_THROW(encode(bad, ExtensionSet::all()), std::invalid_argument);
}

TEST(QuantizedMesh, MakeTileValidates) {
    const TileId id{12, 1693, 2903};
    const GeoRect r = tile_rect(id);
    const double cx = (r.west + r.east) / 2;
    std::vector<LonLatH> v = {{r.west, r.south, 0}, {r.east, r.south, 1}, {cx, r.north, 2}};
    EXPECT_NO_THROW(make_tile(id, v, {{0, 1, 2}}));
    EXPECT_THROW(make_tile(id, v, {{0, 2, 1}}), std::invalid_argument);  // clockwise
    EXPECT_THROW(make_tile(id, v, {{0, 1, 1}}), std::invalid_argument);
    EXPECT_THROW(make_tile(id, v, {{0, 1, 3}}), std::invalid_argument);
    EXPECT_THROW(make_tile({12, 9000, 0}, v, {{0, 1, 2}}), std::invalid_argument);
    std::vector<LonLatH> outside = v;
    outside[2].lat = r.north + (r.north - r.south) * 0.01;
    EXPECT_THROW(make_tile(id, outside, {{0, 1, 2}}), std::invalid_argument);
    // Within half a quantisation step of the edge is snapped onto it.
    std::vector<LonLatH> near = v;
    near[2].lat = r.north + (r.north - r.south) * 0.4 / 32767;
    const QuantizedMeshTile t = make_tile(id, near, {{0, 1, 2}});
    EXPECT_EQ(t.north.size(), 1u);
    // Counter-clockwise in lon/lat but flat on the quantised grid: the third vertex is a tenth of a
    // quantum off the line through the other two.
    const double q = (r.north - r.south) / 32767;
    std::vector<LonLatH> sliver = {{r.west, r.south + 100 * q, 0}, {r.east, r.south + 100 * q, 0}, {cx, r.south + 100.1 * q, 0}};
    EXPECT_THROW(make_tile(id, sliver, {{0, 1, 2}}), std::invalid_argument);
    sliver[2].lat = r.south + 101 * q;
    EXPECT_NO_THROW(make_tile(id, sliver, {{0, 1, 2}}));
    std::vector<LonLatH> nan = v;
    nan[1].height = NAN;
    EXPECT_THROW(make_tile(id, nan, {{0, 1, 2}}), std::invalid_argument);
    std::vector<Vec3> normals(2);
    EXPECT_THROW(make_tile(id, v, {{0, 1, 2}}, &normals), std::invalid_argument);
}

TEST(QuantizedMesh, GeodeticToEcefKnownPoints) {
    // Equator / prime meridian at height 0 is (a, 0, 0); the north pole is (0, 0, b).
    const Vec3 e = geodetic_to_ecef({0, 0, 0});
    EXPECT_DOUBLE_EQ(e.x, kWgs84A);
    EXPECT_NEAR(e.y, 0, 1e-9);
    const Vec3 n = geodetic_to_ecef({0, 90, 100});
    EXPECT_NEAR(n.z, kWgs84B + 100, 1e-6);
    EXPECT_NEAR(n.x, 0, 1e-6);
    const Vec3 w = geodetic_to_ecef({90, 0, 10});
    EXPECT_NEAR(w.y, kWgs84A + 10, 1e-6);
}

TEST(QuantizedMesh, HorizonOcclusionPointIsConservative) {
    const TileId id{9, 200, 300};
    Patch p = grid_patch(id, 20, 11);
    for (LonLatH& v : p.vertices) v.height *= 2;  // up to ~8.6 km relief
    const QuantizedMeshTile tile = make_tile(id, p.vertices, p.triangles);
    std::vector<Vec3> scaled;
    for (const LonLatH& v : dequantize(tile, id)) scaled.push_back(to_scaled_space(geodetic_to_ecef(v)));
    const Vec3 hop = tile.header.horizon_occlusion_point;
    EXPECT_GT(length(hop), 1.0);
    const Vec3 around = to_scaled_space(tile.header.bounding_sphere_center);
    EXPECT_EQ(test::occlusion_violations(scaled, hop, around, 0.6, 4000, 5), 0);
    // The check has teeth: a point halfway down towards the surface is wrongly occluded somewhere.
    const double m = length(hop);
    const Vec3 lower = hop * ((1.0 + 0.5 * (m - 1.0)) / m);
    EXPECT_GT(test::occlusion_violations(scaled, lower, around, 0.6, 4000, 5), 0);
}

TEST(QuantizedMesh, HorizonOcclusionPointMatchesFormulaForOnePoint) {
    // One point on the ray itself at scaled magnitude m: cosA = 1, sinA = 0, so the point is the
    // vertex itself (magnitude 1 / (1/m) = m).
    const Vec3 dir = geodetic_to_ecef({30, 40, 0});
    const Vec3 v = geodetic_to_ecef({30, 40, 5000});
    const auto hop = horizon_occlusion_point({v}, dir);
    ASSERT_TRUE(hop.has_value());
    const Vec3 sv = to_scaled_space(v);
    // The geodetic normal is not the scaled-space radial direction, so allow a tiny angle.
    EXPECT_NEAR(length(*hop), length(sv), 1e-6);
    // A point on the far side of the globe has no answer (CesiumJS returns undefined).
    EXPECT_FALSE(horizon_occlusion_point({v, geodetic_to_ecef({-150, -40, 0})}, dir).has_value());
    // A level-0 tile still gets a finite point.
    std::vector<LonLatH> hemi = {{-180, -90, 100}, {0, -90, 100}, {0, 90, 100}, {-180, 90, 100}, {-90, 0, 100}};
    const QuantizedMeshTile t = make_tile({0, 0, 0}, hemi, {{0, 1, 4}, {1, 2, 4}, {2, 3, 4}, {3, 0, 4}});
    EXPECT_TRUE(std::isfinite(length(t.header.horizon_occlusion_point)));
}

TEST(OctNormals, KnownValues) {
    // By hand from p = n.xy / |n|_1, byte = floor((p * 0.5 + 0.5) * 255 + 0.5).
    using B = std::array<uint8_t, 2>;
    EXPECT_EQ(oct_encode({0, 0, 1}), (B{128, 128}));  // 127.5 rounds up
    EXPECT_EQ(oct_encode({1, 0, 0}), (B{255, 128}));
    EXPECT_EQ(oct_encode({-1, 0, 0}), (B{0, 128}));
    EXPECT_EQ(oct_encode({0, 1, 0}), (B{128, 255}));
    EXPECT_EQ(oct_encode({0, -1, 0}), (B{128, 0}));
    // z < 0 folds: p = (0, 0) -> ((1 - 0) * sgn(0), (1 - 0) * sgn(0)) = (1, 1) with sgn(0) = +1.
    EXPECT_EQ(oct_encode({0, 0, -1}), (B{255, 255}));
    // (1,1,1): p = (1/3, 1/3) -> 170.
    EXPECT_EQ(oct_encode({1, 1, 1}), (B{170, 170}));
    // (0.6, 0, -0.8): p = (3/7, 0) folds to (1, 4/7) -> (255, floor(200.36 + 0.5) = 200).
    EXPECT_EQ(oct_encode({0.6, 0, -0.8}), (B{255, 200}));
    EXPECT_THROW(oct_encode({0, 0, 0}), std::invalid_argument);
    // Decoding (128, 128): x = y = 1/255, z = 1 - 2/255, normalised.
    const Vec3 d = oct_decode(128, 128);
    const double x = 1.0 / 255, z = 1 - 2.0 / 255, l = std::sqrt(2 * x * x + z * z);
    EXPECT_NEAR(d.x, x / l, 1e-12);
    EXPECT_NEAR(d.z, z / l, 1e-12);
    const Vec3 down = oct_decode(255, 255);
    EXPECT_NEAR(down.z, -1, 1e-12);
}

TEST(OctNormals, RandomRoundTripWithinTwoDegrees) {
    std::mt19937 rng(42);
    std::normal_distribution<double> g;
    double worst = 0;
    for (int i = 0; i < 20000; ++i) {
        Vec3 n{g(rng), g(rng), g(rng)};
        n = n * (1.0 / length(n));
        const auto e = oct_encode(n);
        const Vec3 d = oct_decode(e[0], e[1]);
        EXPECT_NEAR(length(d), 1.0, 1e-12);
        worst = std::max(worst, std::acos(std::min(1.0, dot(n, d))) * 180 / M_PI);
    }
    EXPECT_LT(worst, 2.0);
    EXPECT_GT(worst, 0.1);  // 8-bit quantisation is visible: the test measures something
}

}  // namespace
}  // namespace terrain
