// Harness of the quantized-mesh decoder: any input must either decode to a tile whose indices are
// in range, or throw std::runtime_error. A decoded tile must also re-encode and decode to itself.
#include "terrain/tiles/quantized_mesh.h"
#include "tests/fuzz/fuzz_targets.h"

namespace terrain::fuzz {

int qmesh(const uint8_t* data, size_t size) {
    QuantizedMeshTile t;
    try {
        t = decode(std::span<const uint8_t>(data, size));
    } catch (const std::runtime_error&) {
        return 0;
    }
    const size_t n = t.vertex_count();
    for (uint32_t i : t.indices)
        if (i >= n) throw Violation("quantized-mesh: index out of range accepted");
    if (n <= kMaxEncodableVertices) {
        const QuantizedMeshTile again = decode(encode(t, t.extensions_present()));
        if (again.indices != t.indices || again.u != t.u || again.h != t.h || again.metadata_json != t.metadata_json)
            throw Violation("quantized-mesh: decode(encode(tile)) differs from the tile");
    }
    return 1;
}

}  // namespace terrain::fuzz
