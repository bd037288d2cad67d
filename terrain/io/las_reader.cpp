// LAS 1.0-1.4 reader, point data record formats 0-10, uncompressed (ASPRS LAS Specification 1.4 R15).
// Only what a terrain needs: X/Y/Z of every record (scale/offset applied) and the CRS records
// (GeoKeyDirectoryTag 34735 per GeoTIFF 1.0 section 2.4, OGC WKT 2112, also as 1.4 EVLR).
// Every offset and count from the file is checked against the file size before use.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "terrain/io/readers.h"

namespace terrain::io_detail {

namespace {

// Header offsets (LAS 1.4 table 3). Fields up to min z exist in every version (227 bytes);
// 1.3 adds the waveform start (235), 1.4 the EVLR location and 64-bit counts (375).
constexpr size_t kHeader12 = 227, kHeader13 = 235, kHeader14 = 375;
constexpr size_t kVlrHeader = 54, kEvlrHeader = 60;

// Smallest record size of each point data format (LAS 1.4 tables 7-17); X, Y, Z are the first
// three int32 fields in all of them.
constexpr uint16_t kMinRecord[11] = {20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67};

template <class T>
T get(const unsigned char* p) {
    T v;
    std::memcpy(&v, p, sizeof v);  // LAS is little-endian, like every platform we build for
    return v;
}

[[noreturn]] void fail(const std::string& path, const std::string& what) {
    throw ReadError(path + ": " + what);
}

struct Crs {
    int projected = 0, geographic = 0, vertical = 0;
    int proj_linear_units = 0, vertical_units = 0;
    bool have_geokeys = false;
    std::string wkt;
};

// GeoKeyDirectoryTag: u16 header {version, revision, minor, count} then count entries of
// {key id, tag location, count, value}; location 0 means the value is the short itself.
void parse_geokeys(const unsigned char* p, size_t len, Crs& crs) {
    if (len < 8) return;
    size_t n = get<uint16_t>(p + 6);
    if (8 + n * 8 > len) n = (len - 8) / 8;
    crs.have_geokeys = true;
    for (size_t i = 0; i < n; ++i) {
        const unsigned char* e = p + 8 + i * 8;
        uint16_t key = get<uint16_t>(e), loc = get<uint16_t>(e + 2), value = get<uint16_t>(e + 6);
        if (loc != 0) continue;
        // 32767 means "user-defined"; the parameters would be in further keys we do not model.
        if (value == 0 || value == 32767) continue;
        switch (key) {
            case 3072: crs.projected = value; break;
            case 2048: crs.geographic = value; break;
            case 4096: crs.vertical = value; break;
            case 3076: crs.proj_linear_units = value; break;
            case 4099: crs.vertical_units = value; break;
            default: break;
        }
    }
}

void parse_record(const char* user_id, uint16_t record_id, const unsigned char* data, size_t len, Crs& crs) {
    if (std::strncmp(user_id, "LASF_Projection", 16) != 0) return;
    if (record_id == 34735) parse_geokeys(data, len, crs);
    if (record_id == 2112) {
        size_t n = 0;
        while (n < len && data[n] != 0) ++n;  // null-terminated, possibly padded
        crs.wkt.assign(reinterpret_cast<const char*>(data), n);
    }
}

std::vector<unsigned char> read_range(std::ifstream& f, const std::string& path, uint64_t offset, size_t n) {
    std::vector<unsigned char> buf(n);
    f.seekg(static_cast<std::streamoff>(offset));
    if (n && !f.read(reinterpret_cast<char*>(buf.data()), static_cast<std::streamsize>(n)))
        fail(path, "read error at byte " + std::to_string(offset));
    return buf;
}

}  // namespace

SourcePoints read_las(const std::string& path) {
    std::error_code ec;
    const uint64_t file_size = std::filesystem::file_size(path, ec);
    if (ec) fail(path, "cannot open: " + ec.message());
    std::ifstream f(path, std::ios::binary);
    if (!f) fail(path, "cannot open for reading");
    if (file_size == 0) fail(path, "empty file");

    std::vector<unsigned char> hdr = read_range(f, path, 0, std::min<uint64_t>(file_size, kHeader14));
    if (hdr.size() >= 4 && std::memcmp(hdr.data(), "LASF", 4) != 0) fail(path, "not a LAS file (signature is not \"LASF\")");
    if (hdr.size() < kHeader12)
        fail(path, "truncated LAS header (" + std::to_string(hdr.size()) + " bytes; needs at least 227)");
    const unsigned char* h = hdr.data();

    const int major = h[24], minor = h[25];
    if (major != 1 || minor > 4)
        fail(path, "unsupported LAS version " + std::to_string(major) + "." + std::to_string(minor));
    const uint16_t global_encoding = get<uint16_t>(h + 6);
    const uint16_t header_size = get<uint16_t>(h + 94);
    const uint32_t point_offset = get<uint32_t>(h + 96);
    const uint32_t vlr_count = get<uint32_t>(h + 100);
    const uint8_t format_byte = h[104];
    const uint16_t record_length = get<uint16_t>(h + 105);
    uint64_t count = get<uint32_t>(h + 107);

    const size_t needed = minor >= 4 ? kHeader14 : minor == 3 ? kHeader13 : kHeader12;
    if (header_size < needed)
        fail(path, "LAS 1." + std::to_string(minor) + " header size " + std::to_string(header_size) +
                       " is smaller than the " + std::to_string(needed) + " bytes the version defines");
    if (file_size < needed)
        fail(path, "truncated LAS header (" + std::to_string(file_size) + " bytes; LAS 1." +
                       std::to_string(minor) + " needs " + std::to_string(needed) + ")");

    // LAZ (laszip) marks compression by setting bit 7 (or bit 6, older writers) of the format id.
    if (format_byte & 0xC0)
        fail(path, "compressed LAS (LAZ) is not supported; decompress it first (e.g. laszip)");
    const int point_format = format_byte;
    if (point_format > 10) fail(path, "unsupported LAS point data format " + std::to_string(point_format));
    if (record_length < kMinRecord[point_format])
        fail(path, "point record length " + std::to_string(record_length) + " too small for point format " +
                       std::to_string(point_format) + " (needs " + std::to_string(kMinRecord[point_format]) + ")");

    uint64_t evlr_start = 0;
    uint32_t evlr_count = 0;
    if (minor >= 4) {
        evlr_start = get<uint64_t>(h + 235);
        evlr_count = get<uint32_t>(h + 243);
        const uint64_t count64 = get<uint64_t>(h + 247);
        if (count64 != 0 || point_format >= 6) count = count64;  // the legacy field must be 0 for 6-10
    }

    double scale[3], offset[3];
    for (int i = 0; i < 3; ++i) {
        scale[i] = get<double>(h + 131 + 8 * i);
        offset[i] = get<double>(h + 155 + 8 * i);
    }
    for (int i = 0; i < 3; ++i) {
        static const char axis[] = "xyz";
        if (!std::isfinite(scale[i]) || !std::isfinite(offset[i]))
            fail(path, std::string("non-finite ") + axis[i] + " scale or offset in the LAS header (NaN or inf coordinates)");
        if (scale[i] == 0) fail(path, std::string("zero ") + axis[i] + " scale factor in the LAS header");
    }

    if (point_offset > file_size)
        fail(path, "offset to point data (" + std::to_string(point_offset) + ") is beyond the end of the file (" +
                       std::to_string(file_size) + " bytes)");
    if (point_offset < header_size)
        fail(path, "offset to point data (" + std::to_string(point_offset) + ") lies inside the header (" +
                       std::to_string(header_size) + " bytes)");
    const uint64_t available = file_size - point_offset;
    if (count > available / record_length)
        fail(path, "header declares " + std::to_string(count) + " points of " + std::to_string(record_length) +
                       " bytes but the file holds only " + std::to_string(available / record_length) +
                       " (truncated file or wrong point count)");

    // VLRs sit between the header and the point data.
    Crs crs;
    {
        std::vector<unsigned char> vlrs = read_range(f, path, header_size, point_offset - header_size);
        size_t pos = 0;
        for (uint32_t i = 0; i < vlr_count; ++i) {
            if (vlrs.size() - pos < kVlrHeader)
                fail(path, "VLR " + std::to_string(i) + " of " + std::to_string(vlr_count) +
                               " runs past the start of the point data");
            const unsigned char* v = vlrs.data() + pos;
            const uint16_t record_id = get<uint16_t>(v + 18);
            const uint16_t len = get<uint16_t>(v + 20);
            if (vlrs.size() - pos - kVlrHeader < len)
                fail(path, "VLR " + std::to_string(i) + " (record " + std::to_string(record_id) + ", " +
                               std::to_string(len) + " bytes) runs past the start of the point data");
            char user_id[17] = {};
            std::memcpy(user_id, v + 2, 16);
            parse_record(user_id, record_id, v + kVlrHeader, len, crs);
            pos += kVlrHeader + len;
        }
    }
    // LAS 1.4 extended VLRs (after the points); 1.4 requires the WKT to be there for formats 6-10
    // when it exceeds a VLR's 64 KiB.
    if (minor >= 4 && evlr_count > 0 && evlr_start > 0) {
        uint64_t pos = evlr_start;
        for (uint32_t i = 0; i < evlr_count; ++i) {
            if (pos > file_size || file_size - pos < kEvlrHeader)
                fail(path, "EVLR " + std::to_string(i) + " of " + std::to_string(evlr_count) + " lies beyond the end of the file");
            std::vector<unsigned char> eh = read_range(f, path, pos, kEvlrHeader);
            const uint16_t record_id = get<uint16_t>(eh.data() + 18);
            const uint64_t len = get<uint64_t>(eh.data() + 20);
            if (file_size - pos - kEvlrHeader < len)
                fail(path, "EVLR " + std::to_string(i) + " (record " + std::to_string(record_id) + ", " +
                               std::to_string(len) + " bytes) runs past the end of the file");
            char user_id[17] = {};
            std::memcpy(user_id, eh.data() + 2, 16);
            if (std::strncmp(user_id, "LASF_Projection", 16) == 0 && (record_id == 2112 || record_id == 34735)) {
                std::vector<unsigned char> body = read_range(f, path, pos + kEvlrHeader, static_cast<size_t>(len));
                parse_record(user_id, record_id, body.data(), body.size(), crs);
            }
            pos += kEvlrHeader + len;
        }
    }

    SourcePoints out;
    out.format = "las";
    out.declared_points = static_cast<size_t>(count);

    // Formats 6-10 must use WKT; older ones use GeoKeys unless the WKT bit (global encoding bit 4)
    // says the WKT is authoritative.
    const bool wkt_first = (global_encoding & 0x10) || point_format >= 6 || !crs.have_geokeys;
    bool crs_done = false;
    if (!crs.wkt.empty() && wkt_first) crs_done = set_crs_from_wkt(crs.wkt, out);
    if (!crs_done && crs.have_geokeys) {
        set_crs_from_epsg(crs.projected ? crs.projected : crs.geographic, crs.vertical, out);
        if (crs.proj_linear_units && epsg_unit_to_metres(crs.proj_linear_units) > 0 && !out.z_units_known)
            out.z_to_metres = epsg_unit_to_metres(crs.proj_linear_units);
        if (crs.vertical_units && epsg_unit_to_metres(crs.vertical_units) > 0) {
            out.z_to_metres = epsg_unit_to_metres(crs.vertical_units);
            out.z_units_known = true;
        }
        crs_done = !out.crs_wkt.empty();
    }
    if (!crs_done && !crs.wkt.empty()) crs_done = set_crs_from_wkt(crs.wkt, out);
    if (!crs_done && !crs.wkt.empty() && out.crs_name.empty()) out.crs_name = "unparsable WKT record";

    // One read for the whole point block, then decode X/Y/Z from each record's first 12 bytes.
    const size_t n = static_cast<size_t>(count);
    std::vector<unsigned char> block = read_range(f, path, point_offset, n * record_length);
    out.points.resize(n);
    const unsigned char* p = block.data();
    for (size_t i = 0; i < n; ++i, p += record_length) {
        int32_t xyz[3];
        std::memcpy(xyz, p, sizeof xyz);
        Vec3& q = out.points[i];
        q.x = xyz[0] * scale[0] + offset[0];
        q.y = xyz[1] * scale[1] + offset[1];
        q.z = xyz[2] * scale[2] + offset[2];
        if (!std::isfinite(q.x) || !std::isfinite(q.y) || !std::isfinite(q.z))
            fail(path, "point " + std::to_string(i) + " has a non-finite coordinate (scale too large)");
    }
    return out;
}

}  // namespace terrain::io_detail
