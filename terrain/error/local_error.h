// Incremental two-sided sample error of a progressive mesh against its original, for optimisers
// that change the mesh one collapse or expansion at a time ("A Simulated Annealing Algorithm for
// Progressive Mesh Optimization", section III.D: compare both the current and the former mesh with
// the ORIGINAL, eq. (8), from representative samples; here Metro's samples, see hausdorff.h).
//
// Forward (original -> current): the samples of the original are taken once (sample_surface) and
// grouped by original triangle t. A sample of t is measured against the current triangles in the
// stars of representative(c) for t's three corners c: the current surface that the collapse trees
// holding t's corners map t onto. (A local distance: an upper bound of the true distance to the
// current surface, equal to it wherever the nearest current point lies in that neighbourhood.)
// Backward (current -> original): each current triangle (keyed by the alive original triangle it is
// the image of) gets its own similar-triangles grid, corners and edges included, with as many points
// as the forward density gives its area, measured against the whole original through one static AABB
// tree.
//
// Locality: an operation changes the stars of a few visible nodes; only original triangles with a
// corner under those nodes' trees can change their forward value, and only they can change their
// current image. update_around() recomputes exactly those. Totals are kept in a fixed-shape
// reduction tree over triangle ids, so they depend only on the per-triangle values: after any
// sequence of updates they equal a from-scratch recomputation of the same state bit for bit.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "terrain/error/hausdorff.h"
#include "terrain/pm/progressive_mesh.h"

namespace terrain {

struct FieldTotals {
    DistanceStats forward;   // original samples against the current mesh (max_at unset)
    DistanceStats backward;  // current-triangle samples against the original (max_at unset)
    double hausdorff = 0;    // max of the two maxima
};

class LocalErrorField {
public:
    // forward_samples = 0: Metro's default 10 x the original face count. The mesh must outlive the
    // field; the field reads it, never changes it.
    explicit LocalErrorField(const ProgressiveMesh& pm, size_t forward_samples = 0);
    ~LocalErrorField();
    LocalErrorField(const LocalErrorField&) = delete;
    LocalErrorField& operator=(const LocalErrorField&) = delete;

    // Recompute every triangle's contribution from the mesh as it is now.
    void recompute_all();
    // After operations whose effect is confined to `nodes` and their one-rings (give the new node
    // after a collapse, the two children after an expansion; several at once is fine): recomputes
    // the triangles that can have changed. Returns how many original triangles were recomputed.
    size_t update_around(const std::vector<uint32_t>& nodes);

    FieldTotals totals() const;

    // --- per original triangle t
    size_t triangle_count() const;
    double forward_max(uint32_t t) const;   // over t's samples
    double backward_max(uint32_t t) const;  // over the samples of t's current image (0 when t is dead)
    // The samples of t (positions on the original surface).
    const std::vector<SurfaceSample>& samples() const;
    std::pair<size_t, size_t> sample_range(uint32_t t) const;  // [begin, end) into samples()
    // The current triangles (alive original ids) a sample of t is measured against.
    void candidates(uint32_t t, std::vector<uint32_t>& out) const;
    // The backward sample points of a current triangle (t alive), in the order they are measured.
    void backward_points(uint32_t t, std::vector<Vec3>& out) const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace terrain
