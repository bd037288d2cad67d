// The raster path of triangulate() (delaunay.h): a TIN cut cell by cell from posts on a grid.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "terrain/triangulate/delaunay.h"

namespace terrain::triangulate_detail {

// Triangles (counter-clockwise in xy) of the grid cells, or nullopt when the grid is not a valid
// Delaunay triangulation as laid out (folded or non-convex cells, an edge between cells that is not
// locally Delaunay, cells out of range or repeated): the caller then runs the general algorithm.
// Applies the fixed hole rule (opt.max_edge_factor * opt.post_spacing) and fills `stats`.
std::optional<std::vector<Triangle>> triangulate_grid(const std::vector<Vec3>& pts, int width,
                                                      const std::vector<uint32_t>& cells,
                                                      const TriangulateOptions& opt, TriangulateStats& stats);

}  // namespace terrain::triangulate_detail
