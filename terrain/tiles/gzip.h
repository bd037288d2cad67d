// gzip (RFC 1952) helpers for quantized-mesh tiles, which are usually served with
// Content-Encoding: gzip. Thin wrappers over zlib with size limits and clear errors.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace terrain {

// True when the bytes start with the gzip magic 1f 8b.
bool is_gzip(std::span<const uint8_t> bytes);

// One gzip member; level is zlib's 0..9 (6 is zlib's default trade-off).
std::vector<uint8_t> gzip_compress(std::span<const uint8_t> bytes, int level = 6);

// Inflates one gzip member. Throws std::runtime_error on corrupt or truncated input, and when the
// output would exceed max_output bytes (a guard against decompression bombs; 256 MiB is far above
// any tile CesiumJS can use).
std::vector<uint8_t> gzip_decompress(std::span<const uint8_t> bytes, size_t max_output = size_t(256) << 20);

}  // namespace terrain
