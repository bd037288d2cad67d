// Constrained Delaunay triangulation of points in the xy plane (CGAL
// Constrained_Delaunay_triangulation_2), behind plain types: the tiles use it to close the part of
// a tile rectangle that the data does not cover.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include "terrain/mesh/mesh.h"

namespace terrain {

// Triangulates `points` (xy; z is ignored) so that every segment in `constraints` (pairs of point
// indices) is an edge. Constraints may meet only at their end points and may not pass through
// another point: no point is added (std::invalid_argument otherwise, or on duplicate points).
// Returns every finite triangle of the convex hull, counter-clockwise in xy, as point indices.
std::vector<Triangle> constrained_delaunay_xy(const std::vector<Vec3>& points,
                                              const std::vector<std::pair<uint32_t, uint32_t>>& constraints);

}  // namespace terrain
