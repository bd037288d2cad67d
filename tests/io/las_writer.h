// Test-only LAS writer: lays out the public header, VLRs, point records and EVLRs exactly as the
// ASPRS LAS 1.4 R15 specification (tables 2-4, 7-17) describes, so the reader is checked against
// the spec rather than against itself. Fields the reader ignores are zero.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

namespace las_test {

struct Record {
    std::string user_id = "LASF_Projection";
    uint16_t record_id = 0;
    std::vector<uint8_t> data;
};

struct Spec {
    int minor = 2;                  // LAS 1.minor
    int format = 0;                 // point data record format 0-10
    int record_length = 0;          // 0: the format's minimum size
    std::vector<std::array<int32_t, 3>> points;
    double scale[3] = {0.01, 0.01, 0.01};
    double offset[3] = {0, 0, 0};
    std::vector<Record> vlrs, evlrs;
    int64_t declared = -1;          // point count written in the header; -1: points.size()
    char signature[4] = {'L', 'A', 'S', 'F'};
    uint16_t global_encoding = 0;
    int format_byte = -1;           // raw point format byte (to set the LAZ bits); -1: format
};

inline int min_record(int format) {
    static const int sizes[11] = {20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67};
    return sizes[format];
}

template <class T>
void put(std::vector<uint8_t>& b, size_t at, T v) {
    if (b.size() < at + sizeof v) b.resize(at + sizeof v);
    std::memcpy(b.data() + at, &v, sizeof v);
}

inline std::vector<uint8_t> build(const Spec& s) {
    const size_t header = s.minor >= 4 ? 375 : s.minor == 3 ? 235 : 227;
    const int rec = s.record_length ? s.record_length : min_record(s.format);
    const uint64_t n = s.declared >= 0 ? static_cast<uint64_t>(s.declared) : s.points.size();
    std::vector<uint8_t> b(header, 0);
    std::memcpy(b.data(), s.signature, 4);
    put<uint16_t>(b, 6, s.global_encoding);
    b[24] = 1;
    b[25] = static_cast<uint8_t>(s.minor);
    std::memcpy(b.data() + 26, "terrain-lod test", 16);
    put<uint16_t>(b, 94, static_cast<uint16_t>(header));
    size_t vlr_bytes = 0;
    for (const Record& r : s.vlrs) vlr_bytes += 54 + r.data.size();
    put<uint32_t>(b, 96, static_cast<uint32_t>(header + vlr_bytes));
    put<uint32_t>(b, 100, static_cast<uint32_t>(s.vlrs.size()));
    b[104] = static_cast<uint8_t>(s.format_byte >= 0 ? s.format_byte : s.format);
    put<uint16_t>(b, 105, static_cast<uint16_t>(rec));
    // Formats 6-10 must leave the legacy count 0 (LAS 1.4 section 2.4).
    put<uint32_t>(b, 107, s.format >= 6 || n > 0xFFFFFFFFu ? 0u : static_cast<uint32_t>(n));
    for (int i = 0; i < 3; ++i) {
        put<double>(b, 131 + 8 * i, s.scale[i]);
        put<double>(b, 155 + 8 * i, s.offset[i]);
    }
    for (const Record& r : s.vlrs) {
        std::vector<uint8_t> h(54, 0);
        std::memcpy(h.data() + 2, r.user_id.data(), std::min<size_t>(16, r.user_id.size()));
        put<uint16_t>(h, 18, r.record_id);
        put<uint16_t>(h, 20, static_cast<uint16_t>(r.data.size()));
        b.insert(b.end(), h.begin(), h.end());
        b.insert(b.end(), r.data.begin(), r.data.end());
    }
    for (const auto& p : s.points) {
        std::vector<uint8_t> r(rec, 0xAB);  // non-zero filler: the reader must skip it
        std::memcpy(r.data(), p.data(), 12);
        b.insert(b.end(), r.begin(), r.end());
    }
    if (s.minor >= 4) {
        put<uint64_t>(b, 235, s.evlrs.empty() ? 0 : b.size());
        put<uint32_t>(b, 243, static_cast<uint32_t>(s.evlrs.size()));
        put<uint64_t>(b, 247, n);
        for (const Record& r : s.evlrs) {
            std::vector<uint8_t> h(60, 0);
            std::memcpy(h.data() + 2, r.user_id.data(), std::min<size_t>(16, r.user_id.size()));
            put<uint16_t>(h, 18, r.record_id);
            put<uint64_t>(h, 20, r.data.size());
            b.insert(b.end(), h.begin(), h.end());
            b.insert(b.end(), r.data.begin(), r.data.end());
        }
    }
    return b;
}

inline void write(const std::string& path, const std::vector<uint8_t>& bytes) {
    std::ofstream f(path, std::ios::binary);
    f.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
}

// GeoKeyDirectoryTag with inline short values: {1,1,0,count} then {key, 0, 1, value} entries.
inline Record geokeys(const std::vector<std::pair<uint16_t, uint16_t>>& keys) {
    Record r;
    r.record_id = 34735;
    std::vector<uint16_t> v = {1, 1, 0, static_cast<uint16_t>(keys.size())};
    for (auto [k, val] : keys) v.insert(v.end(), {k, 0, 1, val});
    r.data.resize(v.size() * 2);
    std::memcpy(r.data.data(), v.data(), r.data.size());
    return r;
}

inline Record wkt_record(const std::string& wkt) {
    Record r;
    r.record_id = 2112;
    r.data.assign(wkt.begin(), wkt.end());
    r.data.push_back(0);
    return r;
}

}  // namespace las_test
