// Cutting the progressive mesh at a guaranteed vertical error: the cut each tile level (and each
// bbox refinement) serves. The forest's ET values are local estimates; a tile level promises that
// no original post is farther than its target error from the served surface, so the cut is driven
// by the exact vertical error at the posts instead.
#pragma once

#include <cstdint>
#include <vector>

#include "terrain/pm/progressive_mesh.h"

namespace terrain {

// Finds, for original vertices of a terrain progressive mesh, the current triangle containing
// them in xy and their vertical error, remembering the answer so that a later query re-walks only
// for posts whose triangle has changed since.
class PostLocator {
public:
    // With `geographic` (lon, lat, ellipsoidal height per original vertex), posts are located and
    // measured on the surface as tiles serve it: triangles straight in lon/lat, heights linear in
    // lon/lat. Without it, in the mesh's own frame. (Under long triangles the two differ: the ENU
    // frame's curvature drop, and edges that bow between the two planes.)
    explicit PostLocator(const ProgressiveMesh& pm, const std::vector<Vec3>* geographic = nullptr);

    // |z(post) - z(current surface at post's xy)|; -1 when the post is outside the mesh.
    double vertical_error(uint32_t post);
    // The alive original triangle id whose current shape contains the post (kNone outside).
    uint32_t containing_triangle(uint32_t post);

private:
    uint32_t locate(uint32_t post);
    uint32_t search(uint32_t post);
    bool still_valid(uint32_t post) const;
    Vec3 point(uint32_t leaf) const { return geo_ ? (*geo_)[leaf] : pm_.original().positions[leaf]; }
    Vec3 node_point(uint32_t node) const { return point(pm_.node(node).position_leaf); }

    const ProgressiveMesh& pm_;
    const std::vector<Vec3>* geo_;
    std::vector<uint32_t> tri_;                   // cached containing triangle per post
    std::vector<std::array<uint32_t, 3>> corners_;  // its corners when cached
    std::vector<float> err_;
    uint32_t rng_ = 12345;
    std::vector<uint32_t> seen_;   // search(): per original triangle, the stamp of the search that saw it
    std::vector<uint32_t> queue_;  // search()'s queue, kept for its capacity
    uint32_t stamp_ = 0;
};

struct CutStats {
    size_t rounds = 0, expansions = 0, checked = 0;
    double max_error = 0;        // measured over the posts after the cut
    size_t posts_over = 0;       // posts still above the target (0 unless expansion was refused)
};

// Expands the progressive mesh until every post in `posts` (original vertex ids) is within
// `max_error` metres vertically of the current surface (max_error 0: every post becomes a
// vertex). Only expands; cost follows the posts given and the part of the mesh that changes.
CutStats cut_to_vertical_error(ProgressiveMesh& pm, PostLocator& locator, const std::vector<uint32_t>& posts,
                               double max_error);

}  // namespace terrain
