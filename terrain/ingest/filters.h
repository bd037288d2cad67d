// Point-cloud filters of the ingest pipeline, backed by PCL (whose headers stay in filters.cpp).
#pragma once

#include <cstddef>
#include <vector>

#include "terrain/mesh/mesh.h"

namespace terrain::ingest_detail {

// PCL StatisticalOutlierRemoval: removes points whose mean distance to their k nearest neighbours
// exceeds the global mean by more than stddev standard deviations. Keeps the order of the rest.
// Returns the number removed.
size_t remove_statistical_outliers(std::vector<Vec3>& points, int k, double stddev);

// PCL VoxelGrid with cells of `leaf` metres in x and y and one cell over the whole z range, so each
// vertical column becomes one point (the centroid) and no two points end up stacked in xy.
// Returns the number removed. Throws std::invalid_argument when the grid would have too many cells.
size_t voxel_thin(std::vector<Vec3>& points, double leaf);

}  // namespace terrain::ingest_detail
