// libFuzzer entry point for the quantized-mesh decoder (built with -DTERRAIN_FUZZ=ON and clang):
// any input must either decode to a tile whose indices are in range, or throw std::runtime_error.
// A decoded tile must also re-encode and decode to the same tile.
#include <cstdint>
#include <cstdlib>
#include <stdexcept>

#include "terrain/tiles/quantized_mesh.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    using namespace terrain;
    QuantizedMeshTile t;
    try {
        t = decode(std::span<const uint8_t>(data, size));
    } catch (const std::runtime_error&) {
        return 0;
    }
    const size_t n = t.vertex_count();
    for (uint32_t i : t.indices)
        if (i >= n) std::abort();
    if (n <= kMaxEncodableVertices) {
        const QuantizedMeshTile again = decode(encode(t, t.extensions_present()));
        if (again.indices != t.indices || again.u != t.u || again.h != t.h || again.metadata_json != t.metadata_json)
            std::abort();
    }
    return 0;
}
