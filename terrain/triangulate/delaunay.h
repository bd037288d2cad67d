// Delaunay TIN of terrain points in the xy plane (CGAL Delaunay_triangulation_2 with
// Projection_traits_xy_3), with a hole rule that drops triangles spanning gaps in the data.
#pragma once

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "terrain/mesh/mesh.h"

namespace terrain {

struct TriangulationError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

struct TriangulateOptions {
    // Hole rule: an edge longer (in xy) than max_edge_factor times the local post spacing makes its
    // triangles go, so nodata holes and concave outlines are not bridged. <= 0 keeps every triangle.
    double max_edge_factor = 3.0;
    // > 0: one fixed spacing in metres for every edge (rasters: the cell size; an edge is too long
    // when longer than max_edge_factor * post_spacing).
    // 0: local spacing (point clouds): each vertex gets the median xy length of its Delaunay edges,
    // and an edge is too long when longer than max_edge_factor * the larger of its two ends' spacings,
    // so sparse regions keep their triangles while gaps between dense ones are cut.
    double post_spacing = 0;
    // Raster posts: grid_cells[i] = row * grid_width + column of point i (IngestResult::raster_cells).
    // With a fixed post_spacing (or no hole rule) the TIN is then cut cell by cell in O(n), each
    // cell split along its Delaunay diagonal (exact in-circle test), and every edge between cells is
    // checked to be locally Delaunay; if any is not (a strongly sheared grid), or the cells fold, the
    // general triangulation runs instead. Null: the general CGAL Delaunay triangulation.
    int grid_width = 0;
    const std::vector<uint32_t>* grid_cells = nullptr;
};

struct TriangulateStats {
    size_t points = 0;                  // input points = mesh vertices
    size_t delaunay_triangles = 0;      // finite Delaunay triangles before the hole rule
    size_t dropped_long_triangles = 0;  // removed by the hole rule
    size_t unused_vertices = 0;         // vertices left in no triangle (isolated by the hole rule)
    double fixed_max_edge = 0;          // max_edge_factor * post_spacing in fixed mode, else 0
    double median_local_spacing = 0;    // median of the per-vertex spacings in local mode, else 0
    std::string method;                 // "grid" (cell by cell) or "delaunay" (CGAL, general points)
};

// Triangulates `enu` (x east, y north, z up; metres). The mesh keeps every input point at its index
// (mesh.positions == enu) and its triangles are counter-clockwise in xy. Input must have distinct
// x, y (ingest merges exact duplicates). Throws TriangulationError for fewer than 3 points,
// non-finite coordinates, duplicate x, y, or all points collinear.
Mesh triangulate(const std::vector<Vec3>& enu, const TriangulateOptions& options = {},
                 TriangulateStats* stats = nullptr);

}  // namespace terrain
