// Two-sided Hausdorff distance between triangle meshes by surface sampling, after Cignoni, Rocchini,
// Scopigno, "Metro: measuring error on simplified surfaces" (1998): mesh A is sampled (every vertex,
// points along every edge, a similar-triangles grid on every face, faces getting samples in proportion
// to their area) and each sample's distance to the nearest point of B's surface is measured; then the
// same from B to A. Closest points come from an AABB tree over B's triangles (CGAL, kept inside
// hausdorff.cpp behind SurfaceDistance).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "terrain/mesh/distance.h"
#include "terrain/mesh/mesh.h"

namespace terrain {

// One sample on a mesh surface and the triangle it was taken from (vertex and edge samples are
// assigned to one of the triangles that hold them).
struct SurfaceSample {
    Vec3 p;
    uint32_t triangle;
};

// Sampling density of one direction. samples_target = 0 means Metro's default,
// 10 x max(face count of A, face count of B).
struct SamplingOptions {
    size_t samples_target = 0;
    bool vertices = true;
    bool edges = true;
    bool faces = true;
};

// Metro's scheme on one mesh for a total budget of `target` samples: all vertices (each once), then
// edge samples at sqrt(area density) per unit length (each edge once, endpoints excluded; capped at
// half of the budget the vertices left, which matters only below ~20 samples per face), then the
// remaining budget over the faces by area: a face that gets k samples is cut into similar triangles
// of level n with (n-1)(n-2)/2 ~ k interior grid points (the grid's edge and corner points are
// already edge and vertex samples). Fractional shares carry over from face to face (Metro does the
// same), so the total tracks the budget. Degenerate faces get no face samples.
std::vector<SurfaceSample> sample_surface(const Mesh& mesh, size_t target, const SamplingOptions& options = {});

// Distances of a set of samples to one surface.
struct DistanceStats {
    double max = 0;
    double mean = 0;
    double rms = 0;
    size_t samples = 0;
    Vec3 max_at{};  // the sample where the max was reached
};

struct HausdorffResult {
    DistanceStats forward;   // samples of A measured against B
    DistanceStats backward;  // samples of B measured against A
    double hausdorff = 0;    // max(forward.max, backward.max)
    double diagonal = 0;     // bbox diagonal of A
    double hausdorff_pct = 0;  // 100 * hausdorff / diagonal (0 when the diagonal is 0)
};

// Unsigned distance from points to a fixed triangle mesh (the AABB tree is built once in the
// constructor; queries are const and safe from several threads). Zero-area triangles are skipped:
// their points lie on the edges of their neighbours. Throws std::invalid_argument when the mesh has
// no triangle of positive area.
class SurfaceDistance {
public:
    explicit SurfaceDistance(const Mesh& mesh);
    ~SurfaceDistance();
    SurfaceDistance(const SurfaceDistance&) = delete;
    SurfaceDistance& operator=(const SurfaceDistance&) = delete;

    double distance(Vec3 p) const;
    // Distances of points[i] into out[i], split over `threads` threads (0 = hardware concurrency,
    // capped at 2). Every value is independent of the split, so results are deterministic.
    void distances(const std::vector<Vec3>& points, std::vector<double>& out, unsigned threads = 0) const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// Max, mean and RMS of the distances of `samples` to `target` (sums in a fixed order).
DistanceStats measure_distances(const std::vector<SurfaceSample>& samples, const SurfaceDistance& target,
                                unsigned threads = 0);

// The two-sided Metro measurement of A against B. Throws std::invalid_argument for an empty mesh.
HausdorffResult hausdorff(const Mesh& a, const Mesh& b, const SamplingOptions& options = {}, unsigned threads = 0);

}  // namespace terrain
