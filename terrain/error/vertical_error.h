// Exact vertical error between two terrain TINs over the same domain. Both are piecewise-linear
// heightfields, so max |f - g| is reached at a vertex of either mesh or where an edge of one crosses an
// edge of the other (inside a triangle of their overlay both are linear). When the simplified
// vertices are a subset of the original ones, the original vertices plus the edge crossings cover
// every candidate (see ../shared/reference/selective-refinement.md, last section).
#pragma once

#include <cstddef>

#include "terrain/mesh/mesh.h"

namespace terrain {

struct VerticalError {
    double max = 0;  // over original vertices and edge crossings
    double rms = 0;  // over the same points, each counted once
    double max_at_posts = 0;  // over the original vertices only
    double rms_at_posts = 0;
    Vec3 max_at{};         // xy of the max, z of the original surface there
    size_t posts = 0;      // original vertices located in the simplified mesh
    size_t crossings = 0;  // proper crossings of an original edge with a simplified edge
    // original vertices (used by a triangle) outside the simplified mesh by more than the border
    // tolerance (border_tolerance_xy(original)); those within it are measured on the nearest
    // triangle's plane
    size_t posts_outside = 0;
    size_t flipped_triangles = 0;  // simplified triangles with signed xy area <= 0
};

// `original` and `simplified` are heightfield TINs (counter-clockwise in xy). Point location uses a
// uniform grid over the simplified triangles; a point on a shared edge is found in either triangle
// (both give the same height). Throws std::invalid_argument when either mesh has no triangle or an
// index is out of range.
VerticalError vertical_error(const Mesh& original, const Mesh& simplified);

}  // namespace terrain
