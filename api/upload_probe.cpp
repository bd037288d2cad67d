#include "api/upload_probe.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>
#include <vector>

#include "api/problem.h"

namespace terrain::api {

static ApiError invalid(const std::string& detail) {
    return ApiError(400, "invalid-upload", "Invalid upload", detail, "body");
}

template <class T>
static T read_le(const std::vector<char>& b, size_t off) {
    T v;
    std::memcpy(&v, b.data() + off, sizeof(T));  // little-endian host (x86-64, aarch64)
    return v;
}

static void probe_las(const std::vector<char>& h, uint64_t file_size) {
    if (h.size() < 4 || std::memcmp(h.data(), "LASF", 4) != 0)
        throw invalid("format=las but the body does not start with the LAS signature 'LASF'");
    if (h.size() < 227) throw invalid("truncated LAS: the public header block needs 227 bytes, the body has " +
                                      std::to_string(file_size));
    const unsigned major = static_cast<unsigned char>(h[24]), minor = static_cast<unsigned char>(h[25]);
    if (major != 1 || minor > 4)
        throw invalid("LAS version " + std::to_string(major) + "." + std::to_string(minor) + " is not 1.0-1.4");
    const uint16_t header_size = read_le<uint16_t>(h, 94);
    const uint32_t offset = read_le<uint32_t>(h, 96);
    const uint8_t point_format = static_cast<uint8_t>(h[104]);
    const uint16_t record_length = read_le<uint16_t>(h, 105);
    if (point_format & 0xC0)
        throw ApiError(415, "unsupported-media-type", "Unsupported media type",
                       "the body is LAZ (compressed LAS, point format bit 7/6 set): upload uncompressed LAS "
                       "(laszip -i in.laz -o out.las)",
                       "body");
    static const uint16_t min_length[11] = {20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67};
    if (point_format > 10) throw invalid("LAS point data format " + std::to_string(point_format) + " is not 0-10");
    if (record_length < min_length[point_format])
        throw invalid("LAS point record length " + std::to_string(record_length) + " is below the " +
                      std::to_string(min_length[point_format]) + " bytes of point format " + std::to_string(point_format));
    const uint16_t min_header = minor >= 4 ? 375 : minor == 3 ? 235 : 227;
    if (header_size < min_header || header_size > file_size)
        throw invalid("LAS header size " + std::to_string(header_size) + " is invalid for LAS 1." + std::to_string(minor));
    if (offset < header_size || offset > file_size)
        throw invalid("LAS offset to point data " + std::to_string(offset) + " lies outside the header/file (" +
                      std::to_string(file_size) + " bytes)");
    // The same count the reader uses (terrain/io/las_reader.cpp): LAS 1.4 takes the 64-bit field
    // when it is set or the format is 6-10 (whose legacy field must be 0).
    uint64_t count = read_le<uint32_t>(h, 107);
    if (minor >= 4 && h.size() >= 255) {
        const uint64_t count64 = read_le<uint64_t>(h, 247);
        if (count64 != 0 || point_format >= 6) count = count64;
    }
    if (count == 0) throw invalid("the LAS header declares no points");
    for (int i = 0; i < 3; ++i) {
        const double scale = read_le<double>(h, 131 + 8 * i);
        if (!std::isfinite(scale) || scale == 0) throw invalid("LAS scale factor " + std::to_string(i) + " is zero or not finite");
    }
    const uint64_t need = offset + count * record_length;
    if (count > file_size || need > file_size) {
        std::ostringstream os;
        os << "truncated LAS: the header declares " << count << " points of " << record_length << " bytes from offset "
           << offset << " (" << need << " bytes), the body has " << file_size;
        throw invalid(os.str());
    }
}

static void probe_text_start(const std::vector<char>& h, const char* format) {
    for (char c : h)
        if (c == '\0') throw invalid(std::string("format=") + format + " but the body holds binary bytes (NUL)");
}

static void probe_xyz(const std::vector<char>& h) {
    probe_text_start(h, "xyz");
    std::stringstream in(std::string(h.begin(), h.end()));
    std::string line;
    int looked = 0;
    while (std::getline(in, line) && looked < 5) {
        // '#' starts a comment anywhere on a line, as in the reader (terrain/io/xyz_reader.cpp).
        if (const size_t hash = line.find('#'); hash != std::string::npos) line.resize(hash);
        for (char& c : line)
            if (c == ',' || c == ';' || c == '\t' || c == '\r') c = ' ';
        std::stringstream words(line);
        std::string w;
        int count = 0, leading = 0;  // words, and how many of the first three are numbers
        while (words >> w) {
            char* end = nullptr;
            std::strtod(w.c_str(), &end);
            if (leading == count && leading < 3 && end && *end == '\0') ++leading;
            ++count;
        }
        if (count == 0) continue;
        if (leading == 3) return;  // x y z first; further columns (intensity, class...) are ignored
        ++looked;  // a header line such as "x y z" is allowed before the numbers
    }
    throw invalid("format=xyz but no line of the first five holds three numbers x y z");
}

static void probe_ply(const std::vector<char>& h) {
    const std::string s(h.begin(), h.end());
    if (s.rfind("ply\n", 0) != 0 && s.rfind("ply\r\n", 0) != 0)
        throw invalid("format=ply but the body does not start with the PLY magic line 'ply'");
    if (s.find("end_header") == std::string::npos)
        throw invalid("format=ply but no 'end_header' in the first " + std::to_string(h.size()) + " bytes");
}

static void probe_pcd(const std::vector<char>& h) {
    const std::string s(h.begin(), h.end());
    if (s.find("FIELDS") == std::string::npos || s.find("DATA") == std::string::npos)
        throw invalid("format=pcd but the body has no PCD header (FIELDS ... DATA)");
}

void probe_upload(const std::string& path, const std::string& format) {
    std::ifstream f(path, std::ios::binary | std::ios::ate);
    if (!f) throw std::runtime_error("cannot reopen the upload " + path);
    const uint64_t size = static_cast<uint64_t>(f.tellg());
    if (size == 0) throw ApiError(400, "empty-body", "Empty body", "the request body is empty: send the file with --data-binary @FILE", "body");
    std::vector<char> head(std::min<uint64_t>(size, 64 * 1024));
    f.seekg(0);
    f.read(head.data(), static_cast<std::streamsize>(head.size()));
    if (format == "las") probe_las(head, size);
    else if (format == "xyz") probe_xyz(head);
    else if (format == "ply") probe_ply(head);
    else if (format == "pcd") probe_pcd(head);
    else if (format == "raster" && size >= 4 && std::memcmp(head.data(), "LASF", 4) == 0)
        throw invalid("format=raster but the body is a LAS point cloud: use format=las");
}

// The unsigned integer after `key` (and blanks) in a text header, or 0.
static uint64_t header_number(const std::string& text, const std::string& key) {
    const size_t at = text.find(key);
    if (at == std::string::npos) return 0;
    size_t i = at + key.size();
    while (i < text.size() && (text[i] == ' ' || text[i] == '\t')) ++i;
    uint64_t n = 0;
    for (; i < text.size() && text[i] >= '0' && text[i] <= '9'; ++i) {
        if (n > (UINT64_MAX - 9) / 10) return UINT64_MAX;
        n = n * 10 + uint64_t(text[i] - '0');
    }
    return n;
}

uint64_t probe_point_count(const std::string& path, const std::string& format) {
    std::ifstream f(path, std::ios::binary);
    if (!f) throw std::runtime_error("cannot reopen the upload " + path);
    std::vector<char> head(64 * 1024);
    f.read(head.data(), static_cast<std::streamsize>(head.size()));
    head.resize(static_cast<size_t>(f.gcount()));
    if (format == "las") {
        if (head.size() < 227) return 0;
        const unsigned minor = static_cast<unsigned char>(head[25]);
        const uint8_t point_format = static_cast<uint8_t>(head[104]);
        uint64_t count = read_le<uint32_t>(head, 107);
        if (minor >= 4 && head.size() >= 255) {
            const uint64_t count64 = read_le<uint64_t>(head, 247);
            if (count64 != 0 || point_format >= 6) count = count64;
        }
        return count;
    }
    const std::string text(head.begin(), head.end());
    if (format == "ply") return header_number(text.substr(0, text.find("end_header")), "element vertex");
    if (format == "pcd") return header_number(text.substr(0, text.find("DATA")), "\nPOINTS");
    if (format == "xyz") {
        // One point per line at most: count the newlines (a last line without one counts too).
        f.clear();
        f.seekg(0);
        std::vector<char> buf(1 << 20);
        uint64_t lines = 0;
        char last = '\n';
        while (f.read(buf.data(), static_cast<std::streamsize>(buf.size())) || f.gcount() > 0) {
            const size_t n = static_cast<size_t>(f.gcount());
            lines += static_cast<uint64_t>(std::count(buf.data(), buf.data() + n, '\n'));
            last = buf[n - 1];
        }
        return lines + (last != '\n');
    }
    return 0;
}

}  // namespace terrain::api
