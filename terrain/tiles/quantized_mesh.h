// Cesium quantized-mesh-1.0 terrain tiles: plain tile struct, encoder, bounds-checked decoder,
// and the header helpers (WGS84 ECEF, bounding sphere, horizon occlusion point, oct normals).
// Format: CesiumGS/quantized-mesh README; where CesiumJS (CesiumTerrainProvider,
// AttributeCompression, EllipsoidalOccluder, IndexDatatype) reads differently, we follow CesiumJS.
// Byte layout and quirks: docs in /work/shared/reference/quantized-mesh.md, summarised in
// quantized_mesh.cpp.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "terrain/mesh/mesh.h"
#include "terrain/tiles/tms.h"

namespace terrain {

// u, v, h are quantised to 0..kQuantMax; u 0 = west edge, v 0 = south edge, h 0 = min_height.
inline constexpr uint16_t kQuantMax = 32767;
// CesiumJS reads indices as 32-bit from 65,536 vertices on but strides 2 bytes up to 65,536
// inclusive, so a tile of exactly 65,536 vertices is misread: our encoder stops at 65,535.
inline constexpr size_t kMaxEncodableVertices = 65535;

// WGS84 radii as CesiumJS's Ellipsoid.WGS84 has them.
inline constexpr double kWgs84A = 6378137.0;
inline constexpr double kWgs84B = 6356752.3142451793;

struct QuantizedMeshHeader {
    Vec3 center;                  // ECEF metres; vertices are rendered relative to it
    float min_height = 0, max_height = 0;  // metres above the WGS84 ellipsoid
    Vec3 bounding_sphere_center;  // ECEF metres
    double bounding_sphere_radius = 0;
    Vec3 horizon_occlusion_point;  // ellipsoid-scaled space: ECEF / (a, a, b)
};

// Which optional extensions to write (or which a client asked for). Extension ids on the wire:
// 1 octvertexnormals, 2 watermask, 4 metadata.
struct ExtensionSet {
    bool octvertexnormals = false;
    bool watermask = false;
    bool metadata = false;
    bool operator==(const ExtensionSet&) const = default;
    static ExtensionSet all() { return {true, true, true}; }
    // What to send: the extensions the client asked for that the layer has.
    ExtensionSet operator&(const ExtensionSet& o) const {
        return {octvertexnormals && o.octvertexnormals, watermask && o.watermask, metadata && o.metadata};
    }
};

struct QuantizedMeshTile {
    QuantizedMeshHeader header;
    std::vector<uint16_t> u, v, h;  // one each per vertex, 0..kQuantMax
    std::vector<uint32_t> indices;  // 3 per triangle, counter-clockwise in (u, v)
    // Vertices on each tile edge (u == 0, v == 0, u == kQuantMax, v == kQuantMax); CesiumJS builds
    // skirts from them and sorts them itself, we keep them sorted along the edge.
    std::vector<uint32_t> west, south, east, north;

    bool has_oct_normals = false;
    std::vector<uint8_t> oct_normals;  // 2 bytes per vertex (x, y of the octahedral encoding)
    bool has_watermask = false;
    std::vector<uint8_t> watermask;  // 1 byte (0 all land, 255 all water) or 256x256, rows north to south
    bool has_metadata = false;
    std::string metadata_json;  // UTF-8 JSON object

    size_t vertex_count() const { return u.size(); }
    size_t triangle_count() const { return indices.size() / 3; }
    ExtensionSet extensions_present() const { return {has_oct_normals, has_watermask, has_metadata}; }
};

// ---- Codec -------------------------------------------------------------------------------------

// Uncompressed tile bytes (gzip separately, see gzip.h). Writes each extension that is both in
// `extensions` and present in the tile; absent ones are silently left out (the client asked, we
// have none). Vertices are renumbered into first-use order when they are not already (see
// reorder_first_use). Throws std::invalid_argument for more than kMaxEncodableVertices vertices,
// values above kQuantMax, mismatched array sizes, indices or edge indices out of range, an
// oct-normal array that is not 2 bytes per vertex, or a watermask of neither 1 nor 65536 bytes.
std::vector<uint8_t> encode(const QuantizedMeshTile& tile, ExtensionSet extensions = {});

// Decodes a tile, inflating it first when it starts with the gzip magic. Every read is bounds
// checked: a truncated or corrupt tile throws std::runtime_error("quantized-mesh: ...") naming the
// field and byte offset. Unknown extension ids are skipped (the format allows vendor extensions).
QuantizedMeshTile decode(std::span<const uint8_t> bytes);

// Index width on the wire for n vertices: 4 bytes when n > 65536, else 2.
inline int index_bytes(size_t vertex_count) { return vertex_count > 65536 ? 4 : 2; }

// True when the vertices are numbered in order of first use by `indices` (vertex k is first
// referenced after vertices 0..k-1), which the high-water-mark index code requires.
bool is_first_use_order(const QuantizedMeshTile& tile);

// Renumbers the vertices into first-use order; vertices no triangle uses keep their relative
// order after the used ones. Permutes u, v, h and oct normals, remaps indices and edge lists.
void reorder_first_use(QuantizedMeshTile& tile);

namespace detail {
// encode() without the 65,535-vertex limit, to produce 32-bit-index tiles for decoder tests.
// Not for tiles meant for CesiumJS.
std::vector<uint8_t> encode_unlimited(const QuantizedMeshTile& tile, ExtensionSet extensions);
}  // namespace detail

// ---- Geometry helpers (computed as CesiumJS does) ------------------------------------------------

struct LonLatH {
    double lon = 0, lat = 0;  // degrees
    double height = 0;        // metres above the WGS84 ellipsoid
};

// WGS84 geodetic -> ECEF metres (Ellipsoid.cartographicToCartesian).
Vec3 geodetic_to_ecef(const LonLatH& p);
// ECEF -> ellipsoid-scaled space (Ellipsoid.transformPositionToScaledSpace).
inline Vec3 to_scaled_space(Vec3 p) { return {p.x / kWgs84A, p.y / kWgs84A, p.z / kWgs84B}; }

struct BoundingSphere {
    Vec3 center;
    double radius = 0;
};

// Centre of the axis-aligned ECEF bounding box and the largest distance from it to a point: not
// minimal (up to ~1.7x a minimal sphere for a box-like cloud, close to minimal for a thin tile)
// but always contains every point, which is what culling needs. Throws for no points.
BoundingSphere bounding_sphere(const std::vector<Vec3>& ecef);

// Horizon occlusion point (EllipsoidalOccluder.computeHorizonCullingPoint): direction
// d = normalise(scaled(direction_ecef)); for each scaled point P with m = max(1, |P|),
// cosA = P/|P| . d, sinA = |P/|P| x d|, magnitude = 1 / (cosA/m - sinA sqrt(m^2-1)/m); the result is
// d * max(magnitude), in scaled space. nullopt where CesiumJS returns undefined: some point has a
// non-positive denominator (it lies beyond the horizon of every point on the ray, e.g. a level-0
// tile spanning a hemisphere).
std::optional<Vec3> horizon_occlusion_point(const std::vector<Vec3>& ecef, Vec3 direction_ecef);

// Octahedral unit-normal encoding (AttributeCompression.octEncode, range 255): p = n.xy/|n|_1;
// for z < 0, p = ((1-|p.y|) sgn p.x, (1-|p.x|) sgn p.y) with sgn(0) = +1; byte =
// round((clamp(p,-1,1) * 0.5 + 0.5) * 255) with JavaScript's round-half-up. Throws for a zero or
// non-finite vector.
std::array<uint8_t, 2> oct_encode(Vec3 n);
// AttributeCompression.octDecode: returns a unit vector.
Vec3 oct_decode(uint8_t x, uint8_t y);

// ---- Building tiles -----------------------------------------------------------------------------

// Quantises a triangulated patch into tile `id`: u = round((lon-west)/(east-west)*32767) (and v
// likewise, h between the float min and max heights), so vertices exactly on the rectangle edge get
// exactly 0 / 32767; fills the edge lists with exactly the vertices at u or v 0 / 32767; computes
// the header from the dequantised positions (what the client renders): centre = bounding-sphere
// centre, bounding_sphere(), horizon_occlusion_point() towards that centre (for a tile where
// CesiumJS's method has no answer we write the point far out along the direction, scaled
// magnitude 1e4, which only hides the tile from cameras on the far side of the globe); and
// renumbers vertices to first-use order. `normals_ecef`, when given, has one unit normal per
// vertex and becomes the octvertexnormals extension.
// Validates: id valid; every coordinate finite; vertices inside the rectangle within half a
// quantisation step (then clamped onto it); triangle indices in range, three distinct vertices,
// counter-clockwise (positive area) in lon/lat and still so on the quantised grid; normals count.
// Throws std::invalid_argument.
QuantizedMeshTile make_tile(const TileId& id, const std::vector<LonLatH>& vertices,
                            const std::vector<Triangle>& triangles, const std::vector<Vec3>* normals_ecef = nullptr);

// Dequantised vertex positions of a tile at `id` (lon/lat from u/v over the tile rectangle,
// height = min + h/32767 * (max - min)).
std::vector<LonLatH> dequantize(const QuantizedMeshTile& tile, const TileId& id);
// Heights alone (they do not need the tile id).
std::vector<double> decoded_heights(const QuantizedMeshTile& tile);

}  // namespace terrain
