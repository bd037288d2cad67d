// Exact clipping of a global level mesh to one tile rectangle (geographic degrees).
//
// Why this gives crack-free tiles: two neighbouring tiles clip the SAME global mesh against the
// same boundary line, and every point created on that line is computed from the global edge it
// lies on, with the edge's endpoints taken in a canonical order (smaller vertex id first). Both
// tiles therefore produce bit-identical boundary vertices and heights, and the same set of them,
// so their shared edges carry the same vertices with no T-junctions; skirts are only a fallback.
#pragma once

#include <cstdint>
#include <vector>

#include "terrain/mesh/mesh.h"
#include "terrain/tiles/tms.h"

namespace terrain {

// A vertex of the global mesh in lon (x), lat (y) degrees and ellipsoidal height (z, metres).
using LonLatHeight = Vec3;

struct ClippedTile {
    std::vector<LonLatHeight> vertices;  // tile-local vertex list
    std::vector<Triangle> triangles;     // CCW in lon/lat, no zero-area triangles
    // For each tile vertex: the global vertex id it copies, or kNoGlobal for a point created on
    // the rectangle's boundary (an edge crossing or a corner).
    std::vector<uint32_t> global_id;
    // For each tile vertex: a global triangle it lies in and its barycentric weights there, so
    // per-vertex attributes of the global mesh (normals) can be interpolated consistently.
    std::vector<uint32_t> source_triangle;
    std::vector<Vec3> weights;
};

constexpr uint32_t kNoGlobal = UINT32_MAX;

// Clips the triangles listed in `candidates` (indices into `triangles`; any superset of those
// touching `rect` is fine) of the global mesh (`vertices` in lon/lat/h, CCW triangles) to `rect`.
ClippedTile clip_to_rect(const std::vector<LonLatHeight>& vertices, const std::vector<Triangle>& triangles,
                         const std::vector<uint32_t>& candidates, const GeoRect& rect);

}  // namespace terrain
