// gzip helpers over zlib (deflateInit2/inflateInit2 with windowBits 15 + 16 = gzip framing).
#include "terrain/tiles/gzip.h"

#include <zlib.h>

#include <stdexcept>
#include <string>

namespace terrain {

bool is_gzip(std::span<const uint8_t> bytes) {
    return bytes.size() >= 2 && bytes[0] == 0x1f && bytes[1] == 0x8b;
}

std::vector<uint8_t> gzip_compress(std::span<const uint8_t> bytes, int level) {
    if (level < 0 || level > 9) throw std::invalid_argument("gzip_compress: level must be 0..9");
    if (bytes.size() > 0xffffffffu) throw std::invalid_argument("gzip_compress: input larger than 4 GiB");
    z_stream zs{};
    if (deflateInit2(&zs, level, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY) != Z_OK)
        throw std::runtime_error("gzip_compress: deflateInit2 failed");
    std::vector<uint8_t> out(deflateBound(&zs, uLong(bytes.size())) + 32);
    zs.next_in = const_cast<Bytef*>(bytes.data());
    zs.avail_in = uInt(bytes.size());
    zs.next_out = out.data();
    zs.avail_out = uInt(out.size());
    const int rc = deflate(&zs, Z_FINISH);  // the buffer is deflateBound-sized: one call finishes
    const size_t written = zs.total_out;
    deflateEnd(&zs);
    if (rc != Z_STREAM_END) throw std::runtime_error("gzip_compress: deflate failed (" + std::to_string(rc) + ")");
    out.resize(written);
    return out;
}

std::vector<uint8_t> gzip_decompress(std::span<const uint8_t> bytes, size_t max_output) {
    if (!is_gzip(bytes)) throw std::runtime_error("gzip: input does not start with the gzip magic 1f 8b");
    if (bytes.size() > 0xffffffffu) throw std::runtime_error("gzip: input larger than 4 GiB");
    z_stream zs{};
    if (inflateInit2(&zs, 15 + 16) != Z_OK) throw std::runtime_error("gzip: inflateInit2 failed");
    zs.next_in = const_cast<Bytef*>(bytes.data());
    zs.avail_in = uInt(bytes.size());
    std::vector<uint8_t> out;
    uint8_t chunk[1 << 15];
    int rc = Z_OK;
    while (rc != Z_STREAM_END) {
        zs.next_out = chunk;
        zs.avail_out = sizeof chunk;
        rc = inflate(&zs, Z_NO_FLUSH);
        if (rc != Z_OK && rc != Z_STREAM_END) {
            const std::string msg = zs.msg ? zs.msg : "";
            inflateEnd(&zs);
            if (rc == Z_BUF_ERROR) throw std::runtime_error("gzip: truncated stream");
            throw std::runtime_error("gzip: corrupt stream (" + (msg.empty() ? std::to_string(rc) : msg) + ")");
        }
        const size_t got = sizeof chunk - zs.avail_out;
        if (out.size() + got > max_output) {
            inflateEnd(&zs);
            throw std::runtime_error("gzip: decompressed size exceeds " + std::to_string(max_output) + " bytes");
        }
        out.insert(out.end(), chunk, chunk + got);
        if (rc == Z_OK && got == 0 && zs.avail_in == 0) {  // input exhausted before the end marker
            inflateEnd(&zs);
            throw std::runtime_error("gzip: truncated stream");
        }
    }
    inflateEnd(&zs);
    return out;
}

}  // namespace terrain
