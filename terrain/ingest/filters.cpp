// PCL-backed point filters for ingest (see filters.h). The only translation unit with PCL headers
// in terrain/ingest. PCL works in float; ENU coordinates are centred on the data, so float keeps
// millimetres over the ~100 km a single terrain spans.
#include "terrain/ingest/filters.h"

#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>

namespace terrain::ingest_detail {

static pcl::PointCloud<pcl::PointXYZ>::Ptr to_cloud(const std::vector<Vec3>& points, double zshift = 0) {
    auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
    cloud->resize(points.size());
    for (size_t i = 0; i < points.size(); ++i)
        (*cloud)[i] = pcl::PointXYZ(static_cast<float>(points[i].x), static_cast<float>(points[i].y),
                                    static_cast<float>(points[i].z - zshift));
    return cloud;
}

size_t remove_statistical_outliers(std::vector<Vec3>& points, int k, double stddev) {
    if (k < 1) throw std::invalid_argument("outlier removal: k must be at least 1");
    if (!(stddev > 0)) throw std::invalid_argument("outlier removal: stddev must be positive");
    if (points.size() <= static_cast<size_t>(k)) return 0;
    pcl::StatisticalOutlierRemoval<pcl::PointXYZ> sor;
    sor.setInputCloud(to_cloud(points));
    sor.setMeanK(k);
    sor.setStddevMulThresh(stddev);
    pcl::Indices kept;
    sor.filter(kept);  // indices of inliers, ascending: keeps the input order and the exact doubles
    std::vector<Vec3> out;
    out.reserve(kept.size());
    for (auto i : kept) out.push_back(points[static_cast<size_t>(i)]);
    const size_t removed = points.size() - out.size();
    points.swap(out);
    return removed;
}

size_t voxel_thin(std::vector<Vec3>& points, double leaf) {
    if (!(leaf > 0) || !std::isfinite(leaf)) throw std::invalid_argument("voxel size must be a positive number");
    if (points.empty()) return 0;
    Vec3 lo = points[0], hi = points[0];
    for (const Vec3& p : points) {
        lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
        hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
    }
    // PCL silently returns the input when the voxel count overflows int32; refuse instead.
    const double nx = std::floor((hi.x - lo.x) / leaf) + 1, ny = std::floor((hi.y - lo.y) / leaf) + 1;
    if (nx * ny > static_cast<double>(std::numeric_limits<int32_t>::max()))
        throw std::invalid_argument("voxel size " + std::to_string(leaf) + " m is too small for a " +
                                    std::to_string(hi.x - lo.x) + " x " + std::to_string(hi.y - lo.y) +
                                    " m extent (more than 2^31 cells)");
    // One cell over all heights: columns, not cubes. PCL anchors cells at multiples of the leaf,
    // so shift z into [zleaf/4, 3 zleaf/4) for the filter, then shift the centroids back.
    const double zleaf = 2 * (hi.z - lo.z) + 1;
    const double zshift = lo.z - 0.25 * zleaf;
    pcl::VoxelGrid<pcl::PointXYZ> grid;
    grid.setInputCloud(to_cloud(points, zshift));
    grid.setLeafSize(static_cast<float>(leaf), static_cast<float>(leaf), static_cast<float>(zleaf));
    pcl::PointCloud<pcl::PointXYZ> out;
    grid.filter(out);
    const size_t removed = points.size() - out.size();
    points.resize(out.size());
    for (size_t i = 0; i < out.size(); ++i) points[i] = {out[i].x, out[i].y, out[i].z + zshift};
    return removed;
}

}  // namespace terrain::ingest_detail
