// The decoder on three real tiles (tests/data/qmesh, see PROVENANCE.md): two Cesium World Terrain
// tiles over the Himalaya and one tin-terrain tile. Counts, heights and extension sizes were read
// off the files independently (a separate throw-away decoder), the tile ids were identified from
// the header centre (see TileIdentifiedFromHeaderCentre).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <random>
#include <set>
#include <stdexcept>

#include "terrain/tiles/gzip.h"
#include "terrain/tiles/quantized_mesh.h"
#include "terrain/tiles/tms.h"
#include "tests/tiles/test_helpers.h"

namespace terrain {
namespace {

QuantizedMeshTile load(const std::string& name) { return decode(test::read_bytes(test::qmesh_path(name))); }

// The tiles' ids: the header centre is exactly the ECEF of the rectangle centre at height 0.
const TileId kExtensionsTile{11, 3035, 1345};
const TileId kMetadataTile{6, 94, 42};

std::pair<double, double> minmax(const std::vector<double>& v) {
    const auto [a, b] = std::minmax_element(v.begin(), v.end());
    return {*a, *b};
}

// Structure every valid tile has, checked from the definitions.
void expect_structure(const QuantizedMeshTile& t, const std::string& name) {
    SCOPED_TRACE(name);
    const size_t n = t.vertex_count();
    ASSERT_EQ(t.indices.size() % 3, 0u);
    uint32_t next = 0;
    for (uint32_t i : t.indices) {
        ASSERT_LT(i, n);
        // High-water-mark decoding never jumps: a new vertex is always the next unused number.
        ASSERT_LE(i, next);
        if (i == next) ++next;
    }
    EXPECT_EQ(next, n) << "every vertex is used by a triangle";
    // Counter-clockwise in (u, v).
    for (size_t k = 0; k < t.triangle_count(); ++k) {
        const uint32_t a = t.indices[3 * k], b = t.indices[3 * k + 1], c = t.indices[3 * k + 2];
        const long area2 = (long(t.u[b]) - t.u[a]) * (long(t.v[c]) - t.v[a]) - (long(t.v[b]) - t.v[a]) * (long(t.u[c]) - t.u[a]);
        EXPECT_GT(area2, 0) << "triangle " << k;
    }
    // Edge lists hold exactly the vertices with u or v at 0 / 32767.
    std::set<uint32_t> w, s, e, no;
    for (uint32_t i = 0; i < n; ++i) {
        if (t.u[i] == 0) w.insert(i);
        if (t.v[i] == 0) s.insert(i);
        if (t.u[i] == 32767) e.insert(i);
        if (t.v[i] == 32767) no.insert(i);
    }
    EXPECT_EQ(std::set<uint32_t>(t.west.begin(), t.west.end()), w);
    EXPECT_EQ(std::set<uint32_t>(t.south.begin(), t.south.end()), s);
    EXPECT_EQ(std::set<uint32_t>(t.east.begin(), t.east.end()), e);
    EXPECT_EQ(std::set<uint32_t>(t.north.begin(), t.north.end()), no);
    EXPECT_EQ(t.west.size(), w.size()) << "no duplicates";
}

TEST(RealTiles, WithExtensions) {
    const QuantizedMeshTile t = load("tile-with-extensions.terrain");
    EXPECT_EQ(t.vertex_count(), 627u);
    EXPECT_EQ(t.triangle_count(), 1175u);
    // PROVENANCE's 4588.7..6162.9 m is the header's height range; the vertices use a slightly
    // narrower range inside it (h spans 225..32704, not 0..32767).
    EXPECT_NEAR(t.header.min_height, 4588.7, 0.1);
    EXPECT_NEAR(t.header.max_height, 6162.9, 0.1);
    const auto [lo, hi] = minmax(decoded_heights(t));
    EXPECT_NEAR(lo, 4599.5, 0.1);
    EXPECT_NEAR(hi, 6159.8, 0.1);
    EXPECT_EQ(*std::min_element(t.h.begin(), t.h.end()), 225);
    EXPECT_EQ(*std::max_element(t.h.begin(), t.h.end()), 32704);
    EXPECT_EQ(t.west.size(), 25u);
    EXPECT_EQ(t.south.size(), 19u);
    EXPECT_EQ(t.east.size(), 25u);
    EXPECT_EQ(t.north.size(), 12u);
    EXPECT_TRUE(t.has_oct_normals);
    EXPECT_EQ(t.oct_normals.size(), 2 * 627u);
    EXPECT_TRUE(t.has_watermask);
    EXPECT_EQ(t.watermask.size(), 1u);
    EXPECT_EQ(t.watermask[0], 0) << "all land in the Himalaya";
    EXPECT_FALSE(t.has_metadata);
    expect_structure(t, "tile-with-extensions");
}

TEST(RealTiles, WithMetadataExtension) {
    const QuantizedMeshTile t = load("tile-with-metadata-extension.terrain");
    EXPECT_EQ(t.vertex_count(), 488u);
    EXPECT_EQ(t.triangle_count(), 912u);
    EXPECT_NEAR(t.header.min_height, 458.2, 0.1);
    EXPECT_NEAR(t.header.max_height, 8019.8, 0.1);
    const auto [lo, hi] = minmax(decoded_heights(t));
    EXPECT_NEAR(lo, 558.2, 0.1);
    EXPECT_NEAR(hi, 8019.8, 0.1);
    EXPECT_TRUE(t.has_oct_normals);
    EXPECT_TRUE(t.has_watermask);
    ASSERT_TRUE(t.has_metadata);
    // This tile's metadata carries geometric error and surface area, not "available".
    const nlohmann::json meta = nlohmann::json::parse(t.metadata_json);
    ASSERT_TRUE(meta.is_object());
    EXPECT_NEAR(meta.at("geometricerror").get<double>(), 1232.34, 0.01);
    EXPECT_NEAR(meta.at("surfacearea").get<double>(), 9.196e10, 1e7);
    EXPECT_FALSE(meta.contains("available"));
    expect_structure(t, "tile-with-metadata-extension");
}

TEST(RealTiles, OpenTin) {
    const QuantizedMeshTile t = load("tile-opentin.terrain");
    EXPECT_EQ(t.vertex_count(), 4u);
    EXPECT_EQ(t.triangle_count(), 2u);
    EXPECT_EQ(t.header.min_height, 0.0f);
    EXPECT_EQ(t.header.max_height, 7.0f);
    // tin-terrain wrote no edge vertices (its 4 vertices lie inside the tile) and no extensions.
    EXPECT_TRUE(t.west.empty() && t.south.empty() && t.east.empty() && t.north.empty());
    EXPECT_FALSE(t.has_oct_normals || t.has_watermask || t.has_metadata);
    expect_structure(t, "tile-opentin");
}

TEST(RealTiles, TileIdentifiedFromHeaderCentre) {
    for (auto [name, id] : {std::pair{"tile-with-extensions.terrain", kExtensionsTile},
                            std::pair{"tile-with-metadata-extension.terrain", kMetadataTile}}) {
        const QuantizedMeshTile t = load(name);
        const GeoRect r = tile_rect(id);
        const Vec3 c = geodetic_to_ecef({(r.west + r.east) / 2, (r.south + r.north) / 2, 0});
        EXPECT_LT(length(c - t.header.center), 1e-3) << name;
        // Cesium's bounding sphere contains every dequantised vertex of this tile id.
        for (const LonLatH& v : dequantize(t, id))
            EXPECT_LE(length(geodetic_to_ecef(v) - t.header.bounding_sphere_center), t.header.bounding_sphere_radius + 0.01);
    }
}

TEST(RealTiles, NormalsPointUp) {
    // Terrain normals in ECEF are within 80 degrees of the geodetic up direction.
    const QuantizedMeshTile t = load("tile-with-extensions.terrain");
    const std::vector<LonLatH> pos = dequantize(t, kExtensionsTile);
    double min_dot = 1;
    for (size_t i = 0; i < pos.size(); ++i) {
        const double lo = pos[i].lon * M_PI / 180, la = pos[i].lat * M_PI / 180;
        const Vec3 up{std::cos(la) * std::cos(lo), std::cos(la) * std::sin(lo), std::sin(la)};
        min_dot = std::min(min_dot, dot(up, oct_decode(t.oct_normals[2 * i], t.oct_normals[2 * i + 1])));
    }
    EXPECT_GT(min_dot, std::cos(80 * M_PI / 180));
}

TEST(RealTiles, HorizonOcclusionPointRecomputed) {
    for (auto [name, id] : {std::pair{"tile-with-extensions.terrain", kExtensionsTile},
                            std::pair{"tile-with-metadata-extension.terrain", kMetadataTile}}) {
        SCOPED_TRACE(name);
        const QuantizedMeshTile t = load(name);
        std::vector<Vec3> ecef, scaled;
        for (const LonLatH& v : dequantize(t, id)) {
            ecef.push_back(geodetic_to_ecef(v));
            scaled.push_back(to_scaled_space(ecef.back()));
        }
        const auto ours = horizon_occlusion_point(ecef, t.header.bounding_sphere_center);
        ASSERT_TRUE(ours.has_value());
        const Vec3 theirs = t.header.horizon_occlusion_point;
        // Same method up to the heights Cesium had before quantising: 3e-4 relative.
        EXPECT_LT(length(*ours - theirs) / length(theirs), 3e-4);
        // Both points are conservative for the decoded vertices.
        const Vec3 around = to_scaled_space(t.header.bounding_sphere_center);
        EXPECT_EQ(test::occlusion_violations(scaled, *ours, around, 0.5, 3000, 9), 0);
        EXPECT_EQ(test::occlusion_violations(scaled, theirs, around, 0.5, 3000, 9), 0);
    }
}

TEST(RealTiles, ReencodeIsByteIdentical) {
    // Decoding and encoding with the extensions present gives back the file: the layout, padding,
    // zig-zag and high-water-mark coding agree with Cesium's encoder byte for byte.
    for (const char* name : {"tile-with-extensions.terrain", "tile-with-metadata-extension.terrain", "tile-opentin.terrain"}) {
        const std::vector<uint8_t> bytes = test::read_bytes(test::qmesh_path(name));
        const QuantizedMeshTile t = decode(bytes);
        EXPECT_EQ(encode(t, t.extensions_present()), bytes) << name;
        EXPECT_EQ(decode(gzip_compress(bytes)).indices, t.indices) << name;
    }
}

// Byte offset where the edge lists end: 92 + 6n, padding, 4 + 3t * 2, then 4 x (4 + 2 * count).
size_t end_of_edges(const QuantizedMeshTile& t) {
    size_t at = 92 + 6 * t.vertex_count();
    at += at % 2;
    at += 4 + 2 * t.indices.size();
    for (const auto* e : {&t.west, &t.south, &t.east, &t.north}) at += 4 + 2 * e->size();
    return at;
}

TEST(RealTiles, EveryTruncationThrowsExceptAtExtensionBoundaries) {
    for (const char* name : {"tile-with-extensions.terrain", "tile-with-metadata-extension.terrain", "tile-opentin.terrain"}) {
        SCOPED_TRACE(name);
        const std::vector<uint8_t> bytes = test::read_bytes(test::qmesh_path(name));
        const QuantizedMeshTile full = decode(bytes);
        // A prefix that ends exactly where an extension starts is a valid tile with fewer extensions.
        std::set<size_t> boundaries;
        size_t at = end_of_edges(full);
        if (at < bytes.size()) boundaries.insert(at);
        if (full.has_oct_normals) boundaries.insert(at += 5 + full.oct_normals.size());
        if (full.has_watermask) boundaries.insert(at += 5 + full.watermask.size());
        if (full.has_metadata) boundaries.insert(at += 9 + full.metadata_json.size());
        boundaries.erase(bytes.size());
        std::set<size_t> decoded_at;
        for (size_t len = 0; len < bytes.size(); ++len) {
            try {
                const QuantizedMeshTile t = decode(std::span<const uint8_t>(bytes.data(), len));
                decoded_at.insert(len);
                EXPECT_EQ(t.indices, full.indices);
            } catch (const std::runtime_error& e) {
                EXPECT_NE(std::string(e.what()).find("quantized-mesh:"), std::string::npos) << e.what();
            }
        }
        EXPECT_EQ(decoded_at, boundaries);
    }
    // A gzip stream cut anywhere is always an error (the trailer is missing).
    const std::vector<uint8_t> gz = gzip_compress(test::read_bytes(test::qmesh_path("tile-with-extensions.terrain")));
    for (size_t len = 0; len < gz.size(); len += 7)
        EXPECT_THROW(decode(std::span<const uint8_t>(gz.data(), len)), std::runtime_error) << len;
}

TEST(RealTiles, GarbageThrows) {
    std::mt19937 rng(1234);
    std::uniform_int_distribution<int> byte(0, 255);
    for (int trial = 0; trial < 2000; ++trial) {
        std::vector<uint8_t> junk(size_t(trial) * 3);
        for (uint8_t& b : junk) b = uint8_t(byte(rng));
        if (junk.size() >= 2 && trial % 5 == 0) junk[0] = 0x1f, junk[1] = 0x8b;  // fake gzip header
        EXPECT_THROW(decode(junk), std::runtime_error) << "trial " << trial;
    }
}

TEST(RealTiles, MutatedTilesThrowOrStayConsistent) {
    // Random byte flips in a real tile: the decoder either reports corruption or returns a tile
    // whose indices and quantised values are all in range.
    const std::vector<uint8_t> bytes = test::read_bytes(test::qmesh_path("tile-with-metadata-extension.terrain"));
    std::mt19937 rng(99);
    std::uniform_int_distribution<size_t> pos(0, bytes.size() - 1);
    std::uniform_int_distribution<int> byte(0, 255);
    int threw = 0, ok = 0;
    for (int trial = 0; trial < 3000; ++trial) {
        std::vector<uint8_t> m = bytes;
        for (int k = 0; k < 1 + trial % 4; ++k) m[pos(rng)] = uint8_t(byte(rng));
        try {
            const QuantizedMeshTile t = decode(m);
            ++ok;
            const size_t n = t.vertex_count();
            for (uint32_t i : t.indices) ASSERT_LT(i, n);
            for (const auto* e : {&t.west, &t.south, &t.east, &t.north}) {
                for (uint32_t i : *e) {
                    ASSERT_LT(i, n);
                }
            }
            for (size_t i = 0; i < n; ++i) ASSERT_TRUE(t.u[i] <= 32767 && t.v[i] <= 32767 && t.h[i] <= 32767);
            if (t.has_oct_normals) {
                ASSERT_EQ(t.oct_normals.size(), 2 * n);
            }
        } catch (const std::runtime_error&) {
            ++threw;
        }
    }
    EXPECT_GT(threw, 100);
    EXPECT_GT(ok, 100);
}

}  // namespace
}  // namespace terrain
