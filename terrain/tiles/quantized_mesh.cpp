// Cesium quantized-mesh-1.0 codec (CesiumGS/quantized-mesh README; CesiumJS
// CesiumTerrainProvider.createQuantizedMeshTerrainData is the reader we must satisfy).
//
// Layout, little-endian:
//   0  3 x f64 centre (ECEF)      24 2 x f32 min/max height   32 4 x f64 bounding sphere
//   64 3 x f64 horizon occlusion point (scaled space)         88 u32 vertex count n
//   92 u16[n] u, u16[n] v, u16[n] h, each zig-zag encoded delta from the previous value
//   padding to the index width (2 bytes, or 4 when n > 65536), counted from the tile start
//   u32 triangle count t, idx[3t] high-water-mark codes
//   4 x (u32 count, idx[count]) west, south, east, north edge vertices (plain indices)
//   {u8 id, u32 length, bytes}* extensions to the end
#include "terrain/tiles/quantized_mesh.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

#include "terrain/tiles/gzip.h"

namespace terrain {

namespace {

constexpr uint8_t kExtOctNormals = 1, kExtWatermask = 2, kExtMetadata = 4;
constexpr size_t kHeaderBytes = 88;
constexpr size_t kWatermaskGridBytes = 256 * 256;

// ---- writing ----

struct Writer {
    std::vector<uint8_t> out;
    void u8(uint8_t x) { out.push_back(x); }
    void u16(uint16_t x) {
        out.push_back(uint8_t(x));
        out.push_back(uint8_t(x >> 8));
    }
    void u32(uint32_t x) {
        for (int i = 0; i < 4; ++i) out.push_back(uint8_t(x >> (8 * i)));
    }
    void u64(uint64_t x) {
        for (int i = 0; i < 8; ++i) out.push_back(uint8_t(x >> (8 * i)));
    }
    void f32(float x) { u32(std::bit_cast<uint32_t>(x)); }
    void f64(double x) { u64(std::bit_cast<uint64_t>(x)); }
    void vec3(Vec3 p) {
        f64(p.x);
        f64(p.y);
        f64(p.z);
    }
    void index(uint32_t x, int width) {
        if (width == 4)
            u32(x);
        else
            u16(uint16_t(x));
    }
    void bytes(const uint8_t* p, size_t n) { out.insert(out.end(), p, p + n); }
};

uint16_t zigzag(int delta) { return uint16_t((unsigned(delta) << 1) ^ unsigned(delta >> 31)); }
int unzigzag(uint16_t z) { return int(z >> 1) ^ -int(z & 1); }

void check_tile(const QuantizedMeshTile& t, ExtensionSet ext, size_t max_vertices) {
    const size_t n = t.vertex_count();
    if (t.v.size() != n || t.h.size() != n)
        throw std::invalid_argument("quantized-mesh encode: u, v, h arrays differ in length");
    if (n > max_vertices)
        throw std::invalid_argument("quantized-mesh encode: " + std::to_string(n) + " vertices, more than " +
                                    std::to_string(max_vertices) +
                                    " (CesiumJS misreads tiles from 65,536 vertices on: split or simplify the tile)");
    for (size_t i = 0; i < n; ++i)
        if (t.u[i] > kQuantMax || t.v[i] > kQuantMax || t.h[i] > kQuantMax)
            throw std::invalid_argument("quantized-mesh encode: vertex " + std::to_string(i) +
                                        " has a u, v or h value above 32767");
    if (t.indices.size() % 3 != 0)
        throw std::invalid_argument("quantized-mesh encode: index count is not a multiple of 3");
    if (t.indices.size() / 3 > 0xffffffffu)
        throw std::invalid_argument("quantized-mesh encode: too many triangles");
    for (uint32_t i : t.indices)
        if (i >= n) throw std::invalid_argument("quantized-mesh encode: triangle index " + std::to_string(i) + " >= vertex count");
    const std::vector<uint32_t>* edges[4] = {&t.west, &t.south, &t.east, &t.north};
    for (const auto* e : edges)
        for (uint32_t i : *e)
            if (i >= n) throw std::invalid_argument("quantized-mesh encode: edge index " + std::to_string(i) + " >= vertex count");
    if (ext.octvertexnormals && t.has_oct_normals && t.oct_normals.size() != 2 * n)
        throw std::invalid_argument("quantized-mesh encode: oct_normals must hold 2 bytes per vertex");
    if (ext.watermask && t.has_watermask && t.watermask.size() != 1 && t.watermask.size() != kWatermaskGridBytes)
        throw std::invalid_argument("quantized-mesh encode: watermask must be 1 or 65536 bytes");
    if (ext.metadata && t.has_metadata && t.metadata_json.size() > 0xfffffff0u)
        throw std::invalid_argument("quantized-mesh encode: metadata JSON too large");
}

std::vector<uint8_t> encode_impl(const QuantizedMeshTile& input, ExtensionSet ext, size_t max_vertices) {
    check_tile(input, ext, max_vertices);
    QuantizedMeshTile reordered;
    const QuantizedMeshTile* tp = &input;
    if (!is_first_use_order(input)) {
        reordered = input;
        reorder_first_use(reordered);
        tp = &reordered;
    }
    const QuantizedMeshTile& t = *tp;
    const size_t n = t.vertex_count();
    const int width = index_bytes(n);

    Writer w;
    w.out.reserve(kHeaderBytes + 4 + 6 * n + 4 + width * (t.indices.size() + 4 * 16) + 2 * n + 64);
    w.vec3(t.header.center);
    w.f32(t.header.min_height);
    w.f32(t.header.max_height);
    w.vec3(t.header.bounding_sphere_center);
    w.f64(t.header.bounding_sphere_radius);
    w.vec3(t.header.horizon_occlusion_point);
    w.u32(uint32_t(n));
    for (const auto* arr : {&t.u, &t.v, &t.h}) {
        int prev = 0;
        for (uint16_t x : *arr) {
            w.u16(zigzag(int(x) - prev));
            prev = x;
        }
    }
    while (w.out.size() % width != 0) w.u8(0);  // CesiumJS aligns from the buffer start
    w.u32(uint32_t(t.indices.size() / 3));
    uint32_t highest = 0;
    for (uint32_t i : t.indices) {
        // First-use order guarantees i <= highest, so every code is a non-negative integer.
        w.index(highest - i, width);
        if (i == highest) ++highest;
    }
    for (const auto* e : {&t.west, &t.south, &t.east, &t.north}) {
        w.u32(uint32_t(e->size()));
        for (uint32_t i : *e) w.index(i, width);
    }
    if (ext.octvertexnormals && t.has_oct_normals) {
        w.u8(kExtOctNormals);
        w.u32(uint32_t(t.oct_normals.size()));
        w.bytes(t.oct_normals.data(), t.oct_normals.size());
    }
    if (ext.watermask && t.has_watermask) {
        w.u8(kExtWatermask);
        w.u32(uint32_t(t.watermask.size()));
        w.bytes(t.watermask.data(), t.watermask.size());
    }
    if (ext.metadata && t.has_metadata) {
        w.u8(kExtMetadata);
        w.u32(uint32_t(4 + t.metadata_json.size()));
        w.u32(uint32_t(t.metadata_json.size()));
        w.bytes(reinterpret_cast<const uint8_t*>(t.metadata_json.data()), t.metadata_json.size());
    }
    return std::move(w.out);
}

// ---- reading ----

[[noreturn]] void corrupt(const std::string& what) { throw std::runtime_error("quantized-mesh: " + what); }

struct Reader {
    std::span<const uint8_t> b;
    size_t pos = 0;

    size_t remaining() const { return b.size() - pos; }
    void need(size_t bytes, const char* field) const {
        if (bytes > remaining())
            corrupt(std::string("truncated tile: ") + field + " needs " + std::to_string(bytes) + " bytes at offset " +
                    std::to_string(pos) + ", only " + std::to_string(remaining()) + " left");
    }
    // Callers have checked need() for the whole run they read.
    uint8_t u8() { return b[pos++]; }
    uint16_t u16() {
        const uint16_t x = uint16_t(b[pos] | (b[pos + 1] << 8));
        pos += 2;
        return x;
    }
    uint32_t u32() {
        uint32_t x = 0;
        for (int i = 0; i < 4; ++i) x |= uint32_t(b[pos + i]) << (8 * i);
        pos += 4;
        return x;
    }
    uint64_t u64() {
        uint64_t x = 0;
        for (int i = 0; i < 8; ++i) x |= uint64_t(b[pos + i]) << (8 * i);
        pos += 8;
        return x;
    }
    float f32() { return std::bit_cast<float>(u32()); }
    double f64() { return std::bit_cast<double>(u64()); }
    Vec3 vec3() {
        Vec3 p;
        p.x = f64();
        p.y = f64();
        p.z = f64();
        return p;
    }
    uint32_t index(int width) { return width == 4 ? u32() : u16(); }
    uint32_t checked_u32(const char* field) {
        need(4, field);
        return u32();
    }
};

bool finite(Vec3 p) { return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z); }

QuantizedMeshTile decode_raw(std::span<const uint8_t> bytes) {
    Reader r{bytes};
    QuantizedMeshTile t;
    r.need(kHeaderBytes, "header");
    QuantizedMeshHeader& hd = t.header;
    hd.center = r.vec3();
    hd.min_height = r.f32();
    hd.max_height = r.f32();
    hd.bounding_sphere_center = r.vec3();
    hd.bounding_sphere_radius = r.f64();
    hd.horizon_occlusion_point = r.vec3();
    if (!finite(hd.center) || !finite(hd.bounding_sphere_center) || !finite(hd.horizon_occlusion_point) ||
        !std::isfinite(hd.bounding_sphere_radius) || !std::isfinite(hd.min_height) || !std::isfinite(hd.max_height))
        corrupt("header holds a non-finite number");
    if (hd.min_height > hd.max_height) corrupt("header min_height is above max_height");
    if (hd.bounding_sphere_radius < 0) corrupt("header bounding sphere radius is negative");

    const uint32_t n = r.checked_u32("vertex count");
    // 6 bytes per vertex must be present before anything is allocated: a garbage count fails here.
    if (uint64_t(n) * 6 > r.remaining())
        corrupt("truncated tile: vertex count " + std::to_string(n) + " needs " + std::to_string(uint64_t(n) * 6) +
                " bytes of u/v/h data at offset 92, only " + std::to_string(r.remaining()) + " left");
    const char* names[3] = {"u", "v", "h"};
    std::vector<uint16_t>* arrays[3] = {&t.u, &t.v, &t.h};
    for (int a = 0; a < 3; ++a) {
        arrays[a]->resize(n);
        int value = 0;
        for (uint32_t i = 0; i < n; ++i) {
            value += unzigzag(r.u16());
            if (value < 0 || value > kQuantMax)
                corrupt(std::string(names[a]) + " of vertex " + std::to_string(i) + " decodes to " +
                        std::to_string(value) + ", outside 0..32767");
            (*arrays[a])[i] = uint16_t(value);
        }
    }

    const int width = index_bytes(n);
    const size_t pad = (width - r.pos % width) % width;
    r.need(pad, "index alignment padding");
    r.pos += pad;

    const uint32_t tri = r.checked_u32("triangle count");
    if (uint64_t(tri) * 3 * width > r.remaining())
        corrupt("truncated tile: " + std::to_string(tri) + " triangles need " + std::to_string(uint64_t(tri) * 3 * width) +
                " bytes of indices at offset " + std::to_string(r.pos) + ", only " + std::to_string(r.remaining()) + " left");
    t.indices.resize(size_t(tri) * 3);
    uint32_t highest = 0;
    for (size_t k = 0; k < t.indices.size(); ++k) {
        const uint32_t code = r.index(width);
        if (code > highest)
            corrupt("high-water-mark code " + std::to_string(code) + " of index " + std::to_string(k) +
                    " exceeds the high-water mark " + std::to_string(highest));
        const uint32_t idx = highest - code;
        if (idx >= n)
            corrupt("triangle index " + std::to_string(idx) + " (index " + std::to_string(k) + ") >= vertex count " +
                    std::to_string(n));
        t.indices[k] = idx;
        if (code == 0) ++highest;
    }

    const char* edge_names[4] = {"west", "south", "east", "north"};
    std::vector<uint32_t>* edges[4] = {&t.west, &t.south, &t.east, &t.north};
    for (int e = 0; e < 4; ++e) {
        const std::string field = std::string(edge_names[e]) + " edge vertex count";
        const uint32_t count = r.checked_u32(field.c_str());
        if (uint64_t(count) * width > r.remaining())
            corrupt("truncated tile: " + std::string(edge_names[e]) + " edge of " + std::to_string(count) +
                    " vertices at offset " + std::to_string(r.pos) + " runs past the end");
        edges[e]->resize(count);
        for (uint32_t i = 0; i < count; ++i) {
            const uint32_t idx = r.index(width);
            if (idx >= n)
                corrupt(std::string(edge_names[e]) + " edge index " + std::to_string(idx) + " >= vertex count " +
                        std::to_string(n));
            (*edges[e])[i] = idx;
        }
    }

    while (r.remaining() > 0) {
        const size_t at = r.pos;
        r.need(5, "extension header");
        const uint8_t id = r.u8();
        const uint32_t len = r.u32();
        if (len > r.remaining())
            corrupt("truncated tile: extension " + std::to_string(id) + " at offset " + std::to_string(at) +
                    " declares " + std::to_string(len) + " bytes, only " + std::to_string(r.remaining()) + " left");
        const uint8_t* p = bytes.data() + r.pos;
        if (id == kExtOctNormals) {
            if (t.has_oct_normals) corrupt("octvertexnormals extension appears twice");
            if (len != uint64_t(n) * 2)
                corrupt("octvertexnormals extension has " + std::to_string(len) + " bytes, expected 2 per vertex (" +
                        std::to_string(uint64_t(n) * 2) + ")");
            t.has_oct_normals = true;
            t.oct_normals.assign(p, p + len);
        } else if (id == kExtWatermask) {
            if (t.has_watermask) corrupt("watermask extension appears twice");
            if (len != 1 && len != kWatermaskGridBytes)
                corrupt("watermask extension has " + std::to_string(len) + " bytes, expected 1 or 65536");
            t.has_watermask = true;
            t.watermask.assign(p, p + len);
        } else if (id == kExtMetadata) {
            if (t.has_metadata) corrupt("metadata extension appears twice");
            if (len < 4) corrupt("metadata extension shorter than its 4-byte JSON length");
            const uint32_t json_len = uint32_t(p[0] | (p[1] << 8) | (p[2] << 16) | (uint32_t(p[3]) << 24));
            if (json_len > len - 4)
                corrupt("metadata JSON length " + std::to_string(json_len) + " exceeds the extension's " +
                        std::to_string(len - 4) + " bytes");
            t.has_metadata = true;
            t.metadata_json.assign(reinterpret_cast<const char*>(p + 4), json_len);
        }
        r.pos += len;
    }
    return t;
}

}  // namespace

std::vector<uint8_t> encode(const QuantizedMeshTile& tile, ExtensionSet extensions) {
    return encode_impl(tile, extensions, kMaxEncodableVertices);
}

std::vector<uint8_t> detail::encode_unlimited(const QuantizedMeshTile& tile, ExtensionSet extensions) {
    return encode_impl(tile, extensions, 0xffffffffu);
}

QuantizedMeshTile decode(std::span<const uint8_t> bytes) {
    if (is_gzip(bytes)) {
        const std::vector<uint8_t> raw = gzip_decompress(bytes);
        return decode_raw(raw);
    }
    return decode_raw(bytes);
}

bool is_first_use_order(const QuantizedMeshTile& tile) {
    uint32_t next = 0;
    for (uint32_t i : tile.indices) {
        if (i > next) return false;
        if (i == next) ++next;
    }
    return true;
}

void reorder_first_use(QuantizedMeshTile& t) {
    const size_t n = t.vertex_count();
    if (t.v.size() != n || t.h.size() != n) throw std::invalid_argument("reorder_first_use: u, v, h arrays differ in length");
    if (t.has_oct_normals && t.oct_normals.size() != 2 * n)
        throw std::invalid_argument("reorder_first_use: oct_normals must hold 2 bytes per vertex");
    constexpr uint32_t kUnset = std::numeric_limits<uint32_t>::max();
    std::vector<uint32_t> new_of_old(n, kUnset);
    uint32_t next = 0;
    for (uint32_t i : t.indices) {
        if (i >= n) throw std::invalid_argument("reorder_first_use: triangle index out of range");
        if (new_of_old[i] == kUnset) new_of_old[i] = next++;
    }
    for (size_t i = 0; i < n; ++i)
        if (new_of_old[i] == kUnset) new_of_old[i] = next++;  // unused vertices last, order kept

    auto permute16 = [&](std::vector<uint16_t>& a) {
        std::vector<uint16_t> out(a.size());
        for (size_t i = 0; i < a.size(); ++i) out[new_of_old[i]] = a[i];
        a = std::move(out);
    };
    permute16(t.u);
    permute16(t.v);
    permute16(t.h);
    if (t.oct_normals.size() == 2 * n) {
        std::vector<uint8_t> out(2 * n);
        for (size_t i = 0; i < n; ++i) {
            out[2 * new_of_old[i]] = t.oct_normals[2 * i];
            out[2 * new_of_old[i] + 1] = t.oct_normals[2 * i + 1];
        }
        t.oct_normals = std::move(out);
    }
    for (uint32_t& i : t.indices) i = new_of_old[i];
    for (auto* e : {&t.west, &t.south, &t.east, &t.north})
        for (uint32_t& i : *e) {
            if (i >= n) throw std::invalid_argument("reorder_first_use: edge index out of range");
            i = new_of_old[i];
        }
}

// ---- geometry -----------------------------------------------------------------------------------

Vec3 geodetic_to_ecef(const LonLatH& p) {
    constexpr double e2 = 1.0 - (kWgs84B * kWgs84B) / (kWgs84A * kWgs84A);
    const double lon = p.lon * std::numbers::pi / 180, lat = p.lat * std::numbers::pi / 180;
    const double s = std::sin(lat), c = std::cos(lat);
    const double n = kWgs84A / std::sqrt(1.0 - e2 * s * s);  // prime vertical radius
    return {(n + p.height) * c * std::cos(lon), (n + p.height) * c * std::sin(lon), (n * (1.0 - e2) + p.height) * s};
}

BoundingSphere bounding_sphere(const std::vector<Vec3>& ecef) {
    if (ecef.empty()) throw std::invalid_argument("bounding_sphere: no points");
    Box3 box;
    for (const Vec3& p : ecef) box.add(p);
    BoundingSphere s;
    s.center = (box.min + box.max) * 0.5;
    for (const Vec3& p : ecef) s.radius = std::max(s.radius, length(p - s.center));
    return s;
}

std::optional<Vec3> horizon_occlusion_point(const std::vector<Vec3>& ecef, Vec3 direction_ecef) {
    const Vec3 ds = to_scaled_space(direction_ecef);
    const double dl = length(ds);
    if (!(dl > 0) || !std::isfinite(dl)) return std::nullopt;
    const Vec3 d = ds * (1.0 / dl);
    double max_mag = 0;
    for (const Vec3& q : ecef) {
        const Vec3 p = to_scaled_space(q);
        const double len = length(p);
        if (!(len > 0)) return std::nullopt;
        const Vec3 dir = p * (1.0 / len);
        const double m = std::max(1.0, len);  // points below the ellipsoid count as on it
        const double cos_a = dot(dir, d);
        const double sin_a = length(cross(dir, d));
        const double cos_b = 1.0 / m, sin_b = std::sqrt(m * m - 1.0) * cos_b;
        const double denom = cos_a * cos_b - sin_a * sin_b;
        if (!(denom > 0)) return std::nullopt;
        max_mag = std::max(max_mag, 1.0 / denom);
    }
    if (ecef.empty()) return std::nullopt;
    return d * max_mag;
}

std::array<uint8_t, 2> oct_encode(Vec3 n) {
    const double l1 = std::abs(n.x) + std::abs(n.y) + std::abs(n.z);
    if (!(l1 > 0) || !std::isfinite(l1)) throw std::invalid_argument("oct_encode: zero or non-finite normal");
    double px = n.x / l1, py = n.y / l1;
    if (n.z < 0) {
        const double ox = px;
        px = (1.0 - std::abs(py)) * (ox >= 0 ? 1.0 : -1.0);
        py = (1.0 - std::abs(ox)) * (py >= 0 ? 1.0 : -1.0);
    }
    // JavaScript's Math.round is floor(x + 0.5); (0,0,1) gives 127.5 -> 128.
    auto to_byte = [](double v) { return uint8_t(std::floor((std::clamp(v, -1.0, 1.0) * 0.5 + 0.5) * 255.0 + 0.5)); };
    return {to_byte(px), to_byte(py)};
}

Vec3 oct_decode(uint8_t bx, uint8_t by) {
    double x = bx / 255.0 * 2.0 - 1.0, y = by / 255.0 * 2.0 - 1.0;
    const double z = 1.0 - (std::abs(x) + std::abs(y));
    if (z < 0) {
        const double ox = x;
        x = (1.0 - std::abs(y)) * (ox >= 0 ? 1.0 : -1.0);
        y = (1.0 - std::abs(ox)) * (y >= 0 ? 1.0 : -1.0);
    }
    const Vec3 v{x, y, z};
    return v * (1.0 / length(v));
}

std::vector<double> decoded_heights(const QuantizedMeshTile& tile) {
    const double lo = tile.header.min_height, hi = tile.header.max_height;
    std::vector<double> out(tile.h.size());
    for (size_t i = 0; i < out.size(); ++i) out[i] = lo + tile.h[i] / double(kQuantMax) * (hi - lo);
    return out;
}

std::vector<LonLatH> dequantize(const QuantizedMeshTile& tile, const TileId& id) {
    const GeoRect r = tile_rect(id);
    const std::vector<double> heights = decoded_heights(tile);
    std::vector<LonLatH> out(tile.vertex_count());
    for (size_t i = 0; i < out.size(); ++i) {
        out[i].lon = r.west + tile.u[i] / double(kQuantMax) * (r.east - r.west);
        out[i].lat = r.south + tile.v[i] / double(kQuantMax) * (r.north - r.south);
        out[i].height = heights[i];
    }
    return out;
}

// ---- building -----------------------------------------------------------------------------------

namespace {

uint16_t quantize(double value, double lo, double hi) {
    if (hi <= lo) return 0;
    const double q = std::round((value - lo) / (hi - lo) * kQuantMax);
    return uint16_t(std::clamp(q, 0.0, double(kQuantMax)));
}

// The float nearest to x on the given side, so that [min, max] as floats still encloses the data.
float float_below(double x) {
    float f = float(x);
    if (double(f) > x) f = std::nextafter(f, -std::numeric_limits<float>::infinity());
    return f;
}
float float_above(double x) {
    float f = float(x);
    if (double(f) < x) f = std::nextafter(f, std::numeric_limits<float>::infinity());
    return f;
}

}  // namespace

QuantizedMeshTile make_tile(const TileId& id, const std::vector<LonLatH>& vertices,
                            const std::vector<Triangle>& triangles, const std::vector<Vec3>* normals_ecef) {
    check_valid(id);
    const GeoRect r = tile_rect(id);
    const size_t n = vertices.size();
    const std::string where = "make_tile " + to_string(id) + ": ";
    if (n == 0) throw std::invalid_argument(where + "no vertices");
    if (n > kMaxEncodableVertices)
        throw std::invalid_argument(where + std::to_string(n) + " vertices, more than 65535 (CesiumJS limit)");
    if (normals_ecef && normals_ecef->size() != n)
        throw std::invalid_argument(where + "normals count " + std::to_string(normals_ecef->size()) +
                                    " differs from vertex count " + std::to_string(n));

    const double tol_lon = 0.5 * (r.east - r.west) / kQuantMax, tol_lat = 0.5 * (r.north - r.south) / kQuantMax;
    double hmin = INFINITY, hmax = -INFINITY;
    for (size_t i = 0; i < n; ++i) {
        const LonLatH& p = vertices[i];
        if (!std::isfinite(p.lon) || !std::isfinite(p.lat) || !std::isfinite(p.height))
            throw std::invalid_argument(where + "vertex " + std::to_string(i) + " has a non-finite coordinate");
        if (p.lon < r.west - tol_lon || p.lon > r.east + tol_lon || p.lat < r.south - tol_lat || p.lat > r.north + tol_lat)
            throw std::invalid_argument(where + "vertex " + std::to_string(i) + " (" + std::to_string(p.lon) + ", " +
                                        std::to_string(p.lat) + ") lies outside the tile rectangle");
        hmin = std::min(hmin, p.height);
        hmax = std::max(hmax, p.height);
    }
    for (size_t k = 0; k < triangles.size(); ++k) {
        const Triangle& t = triangles[k];
        if (t[0] >= n || t[1] >= n || t[2] >= n)
            throw std::invalid_argument(where + "triangle " + std::to_string(k) + " has an index out of range");
        if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2])
            throw std::invalid_argument(where + "triangle " + std::to_string(k) + " repeats a vertex");
        const LonLatH &a = vertices[t[0]], &b = vertices[t[1]], &c = vertices[t[2]];
        const double area2 = (b.lon - a.lon) * (c.lat - a.lat) - (b.lat - a.lat) * (c.lon - a.lon);
        if (!(area2 > 0))
            throw std::invalid_argument(where + "triangle " + std::to_string(k) +
                                        " is not counter-clockwise in lon/lat (area <= 0)");
    }

    QuantizedMeshTile tile;
    tile.header.min_height = float_below(hmin);
    tile.header.max_height = float_above(hmax);
    const double qlo = tile.header.min_height, qhi = tile.header.max_height;
    tile.u.resize(n);
    tile.v.resize(n);
    tile.h.resize(n);
    for (size_t i = 0; i < n; ++i) {
        tile.u[i] = quantize(vertices[i].lon, r.west, r.east);
        tile.v[i] = quantize(vertices[i].lat, r.south, r.north);
        tile.h[i] = quantize(vertices[i].height, qlo, qhi);
    }
    // CesiumJS renders what the integers say: a triangle that collapses or flips on the 32767 grid
    // would be a hole or a fold, so refuse it rather than write it.
    for (size_t k = 0; k < triangles.size(); ++k) {
        const Triangle& t = triangles[k];
        const int64_t ua = tile.u[t[0]], va = tile.v[t[0]];
        const int64_t area2 = (tile.u[t[1]] - ua) * (tile.v[t[2]] - va) - (tile.v[t[1]] - va) * (tile.u[t[2]] - ua);
        if (area2 <= 0)
            throw std::invalid_argument(where + "triangle " + std::to_string(k) +
                                        " collapses or flips when quantised to the 0..32767 grid (vertices closer "
                                        "than 1/32767 of the tile): simplify it away or use a deeper level");
    }
    tile.indices.reserve(triangles.size() * 3);
    for (const Triangle& t : triangles) tile.indices.insert(tile.indices.end(), t.begin(), t.end());

    for (uint32_t i = 0; i < n; ++i) {
        if (tile.u[i] == 0) tile.west.push_back(i);
        if (tile.v[i] == 0) tile.south.push_back(i);
        if (tile.u[i] == kQuantMax) tile.east.push_back(i);
        if (tile.v[i] == kQuantMax) tile.north.push_back(i);
    }

    if (normals_ecef) {
        tile.has_oct_normals = true;
        tile.oct_normals.resize(2 * n);
        for (size_t i = 0; i < n; ++i) {
            const auto e = oct_encode((*normals_ecef)[i]);
            tile.oct_normals[2 * i] = e[0];
            tile.oct_normals[2 * i + 1] = e[1];
        }
    }
    reorder_first_use(tile);
    // Sorted along the edge (south to north, west to east) so the output does not depend on the
    // input order; CesiumJS sorts them again for its skirts.
    auto by_v = [&](uint32_t a, uint32_t b) { return tile.v[a] < tile.v[b]; };
    auto by_u = [&](uint32_t a, uint32_t b) { return tile.u[a] < tile.u[b]; };
    std::stable_sort(tile.west.begin(), tile.west.end(), by_v);
    std::stable_sort(tile.east.begin(), tile.east.end(), by_v);
    std::stable_sort(tile.south.begin(), tile.south.end(), by_u);
    std::stable_sort(tile.north.begin(), tile.north.end(), by_u);

    // Header from what the client will reconstruct, not from the unquantised input.
    std::vector<Vec3> ecef;
    ecef.reserve(n);
    for (const LonLatH& p : dequantize(tile, id)) ecef.push_back(geodetic_to_ecef(p));
    const BoundingSphere bs = bounding_sphere(ecef);
    tile.header.center = bs.center;
    tile.header.bounding_sphere_center = bs.center;
    tile.header.bounding_sphere_radius = bs.radius;
    const std::optional<Vec3> hop = horizon_occlusion_point(ecef, bs.center);
    if (hop) {
        tile.header.horizon_occlusion_point = *hop;
    } else {
        const Vec3 d = to_scaled_space(bs.center);
        tile.header.horizon_occlusion_point = d * (1e4 / length(d));
    }
    return tile;
}

}  // namespace terrain
