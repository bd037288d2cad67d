// The annealer's energy: a two-sided sample distance between the current cut of a progressive mesh
// and its ORIGINAL ("A Simulated Annealing Algorithm for Progressive Mesh Optimization", section
// IV.B, eq. 8: both meshes are compared with M0, from representative samples), kept up to date by
// work proportional to the triangles an operation touches, not to the mesh.
//
// Forward (original -> current), general meshes: every original vertex l is measured against the
// star of its visible ancestor rep(l) (the paper: the leaves of a collapse tree lie in the star of
// its root) by 3D point-triangle distance. Each leaf keeps its value and the triangle that attains
// it; after an operation only the trees whose star changed are visited, and a leaf whose attaining
// triangle is unchanged is tested only against the changed triangles (bounding-sphere culled):
// min over the new star = min(old value, changed ones).
// Terrain: every original post is kept in the bucket of the current triangle that holds it in xy,
// and measured by its vertical distance to that triangle (the vertical error at the posts). An
// operation re-triangulates a polygon of the TIN, so the posts of the changed triangles are
// the posts the new triangles hold: only those are relocated and measured again. A post no
// triangle holds (a border post cut off by a simplified border, within the border tolerance) is
// measured on the extended plane of the triangle whose border edge stands for it
// (outside_triangle()); at the border the re-triangulated polygon can grow or shrink by slivers,
// so the posts the changed triangles' border edges stand for are taken from unchanged buckets too.
// Backward (current -> original): each current triangle carries a fixed barycentric grid of
// samples (level n: the (n+1)(n+2)/2 grid points minus the three corners, which are original
// vertices); a sample's distance is the smaller of its distance to the original triangle whose
// image the current triangle is and a greedy descent over the original vertex graph, then over
// edge-adjacent original triangles (see walk()). No global spatial query per move. Both directions are upper bounds of the true
// distances, so the search can never profit from an underestimate.
//
// Aggregation: forward slots (general: one per original vertex, the values of the tree whose root
// carries that vertex's position, visible roots carry distinct ones; terrain: one per original
// triangle, its bucket) and one backward slot per original triangle (the samples of its current
// image), each (max, sum of (d / diagonal)^p), in a fixed-shape
// segment tree: the global max and sum update in O(log n) and are bit-identical to a from-scratch
// build of the same values. Every value changed since begin() is logged, so a rejected move is
// undone by rollback() without recomputing anything.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "terrain/pm/progressive_mesh.h"

namespace terrain {

struct SaEnergyOptions {
    double power = 12;        // p of the power-mean surrogate
    // Barycentric grid level of the backward samples, 1..32; 0: by kind, 8 on terrain (a TIN's
    // coarse triangles are long and thin over many posts: at level 4 the two-sided maximum of the
    // annealed crop lay between the samples; after 60,000 moves at 1 % the median over four seeds
    // was 60.8 m against 57.1 m at level 8, docs/benchmarks.md), 4 on general meshes.
    int backward_level = 0;
    // Forward distances (original -> current; the vertical error at the posts on terrain) count
    // this many times the backward ones in every slot, so the max, the surrogate and the worst
    // sample all see weighted values (leaf_distance() stays a plain distance). 1: the two-sided
    // distance itself.
    double forward_weight = 1;
};

class SaEnergy {
public:
    SaEnergy(const ProgressiveMesh& pm, const SaEnergyOptions& options = {});

    // Everything from the mesh as it is now (also the reference for tests).
    void recompute_all();
    // Call right after pm.expand(p) / force-free expand succeeded, and right after a collapse or
    // recollapse that made node q visible.
    void after_expand(uint32_t p);
    void after_collapse(uint32_t q);
    // Several expansions made in one call (force_expand), the mesh valid after them though not in
    // between: one update over everything they changed, as a sequence of after_expand() would give.
    void after_expansions(const uint32_t* expanded, size_t n);

    // Undo log: begin() starts recording, rollback() restores every value changed since, commit()
    // drops the record.
    void begin();
    void rollback();
    void commit();
    // Checkpoint (the annealer's best state): from checkpoint() on every change is kept, commit()
    // keeps an operation's changes and rollback() undoes only the operation since its begin(), so
    // that restore_checkpoint() brings back every value of the checkpoint, in time proportional to
    // the changes since, where recompute_all() visits every sample. It returns false (nothing
    // done) when a recompute_all() came in between; the caller then recomputes. The checkpoint
    // stays set after a restore; drop_checkpoint() ends it.
    void checkpoint();
    bool restore_checkpoint();
    void drop_checkpoint();
    // Nested undo while recording: mark() now, rollback_to(mark) later restores the values changed
    // in between and keeps recording (an outer rollback() still goes back to begin()).
    size_t mark() const { return log_.size(); }
    void rollback_to(size_t mark);

    // Surrogate: diagonal * (mean over all samples of (d / diagonal)^p)^(1/p).
    double energy() const;
    double max_error() const;  // max over both directions (distance units)
    double forward_max() const;
    double backward_max() const;
    // Where the max is: a visible node (general forward: its tree) or an alive triangle (backward;
    // terrain forward: its bucket).
    struct Worst {
        uint32_t node = kNone, triangle = kNone;
        double value = 0;
    };
    Worst worst() const;
    // The original vertex whose forward sample is the max (general: the farthest leaf of the worst
    // tree; terrain: the farthest post of the worst bucket); kNone when the max is a backward sample.
    uint32_t worst_leaf() const;
    double leaf_distance(uint32_t leaf) const;            // forward value of an original vertex
    // The current triangle it is measured on (general: the nearest; terrain: the one holding it,
    // or outside_triangle()); kNone when none.
    uint32_t leaf_triangle(uint32_t leaf) const { return leaf_arg_[leaf]; }
    // Max over the forward values of the node's tree (general) or its star's buckets (terrain), and
    // the backward values of its star.
    double node_error(uint32_t visible_node) const;
    double triangle_max(uint32_t alive_triangle) const;    // max backward value of its samples
    size_t forward_samples() const { return leaf_d2_.size(); }
    size_t backward_samples_per_triangle() const { return bary_.size(); }
    size_t leaves_visited() const { return visited_; }   // statistics: forward leaf visits so far
    // Distance evaluations so far (forward leaves measured plus backward samples): a measure of
    // work that, unlike a clock, is the same on every run, so schedules built on it keep a fixed
    // seed's output fixed.
    size_t work() const { return work_; }

private:
    struct TriGeo {
        Vec3 a, b, c;
        Vec3 centre;
        double radius;  // bounding sphere around the centroid
    };
    enum class Kind : uint8_t { leaf, slot, img, head, next };
    struct LogEntry {
        Kind kind;
        uint32_t index;
        double v0, v1;
        std::array<uint32_t, 3> img;
    };

    double to_term(double d2) const;
    double leaf_value(Vec3 p, const TriGeo& g, double& inside) const;  // squared distance
    void fill_geo(uint32_t t, TriGeo& g) const;
    void update(const uint32_t* full, size_t nfull, const uint32_t* removed, size_t nremoved, uint32_t side_node);
    void update_nodes(const std::vector<uint32_t>& full, const std::vector<uint32_t>& partial);
    void set_slot(uint32_t slot, double max2, double sum);
    void set_leaf(uint32_t l, double d2, uint32_t a);
    void backward_of(uint32_t t, double& max2, double& sum) const;
    // squared, to the original surface; `reached` = the vertex the walk ended at
    double walk(Vec3 s, const uint32_t* seeds, int nseeds, uint32_t home, uint32_t& reached) const;
    double descend(Vec3 s, uint32_t at, double r) const;
    void collect_leaves(uint32_t v);
    void update_buckets();                        // terrain: relocate the posts of changed_
    void bucket_slot(uint32_t t);                 // terrain: forward slot of triangle t from its bucket
    uint32_t outside_triangle(uint32_t leaf);     // terrain: the triangle of a post none holds
    uint32_t locate(uint32_t leaf);               // terrain: a current triangle holding the post in xy
    void unlink(uint32_t t, uint32_t l);          // terrain: post l out of triangle t's bucket
    void set_head(uint32_t t, uint32_t l);
    void set_next(uint32_t l, uint32_t n);

    const ProgressiveMesh& pm_;
    SaEnergyOptions o_;
    bool terrain_ = false;
    uint32_t nv_ = 0, nt_ = 0;
    uint32_t fwd_slots_ = 0;  // forward slots: nv (general) or nt (terrain); backward slots follow
    double scale2_ = 1, half_p_ = 6;
    double fw2_ = 1, fwp_ = 1;  // forward_weight squared and to the power p
    int int_half_p_ = 6;  // half_p_ when it is a small integer, else -1
    // original graph
    std::vector<uint32_t> vv_start_, vv_, vt_start_, vt_;
    std::vector<std::array<uint32_t, 3>> tt_;  // triangle across each edge (kNone on a border)
    std::vector<Vec3> ocentre_;                // original triangles' centroids and bounding radii
    std::vector<double> oradius_;
    // per leaf
    std::vector<double> leaf_d2_;
    std::vector<uint32_t> leaf_arg_;  // attaining triangle (general), holding triangle (terrain)
    std::vector<uint32_t> head_, next_;  // terrain buckets: first post per triangle, next post per post
    // per original triangle: position leaves of its current image (kNone: dead)
    std::vector<std::array<uint32_t, 3>> img_;
    // segment tree over slots [0, nv) forward, [nv, nv + nt) backward
    size_t seg_n_ = 1;
    std::vector<double> seg_max_, seg_sum_;
    std::vector<std::array<double, 3>> bary_;
    // undo log
    std::vector<LogEntry> log_;
    bool recording_ = false;
    bool held_ = false, held_valid_ = false;  // checkpoint set; its log complete
    size_t move_mark_ = 0;                    // inside a checkpoint: where the current begin() started
    // scratch
    std::vector<uint32_t> changed_mark_;  // per triangle: epoch when found changed
    std::vector<uint32_t> node_mark_;
    uint32_t epoch_ = 0;
    std::vector<uint32_t> batch_;
    std::vector<uint32_t> changed_, moved_, touched_, leaves_, stack_, cand_, nodes_full_, nodes_partial_;
    std::vector<TriGeo> geo_, cgeo_;
    std::vector<double> ctr2_;
    std::vector<uint32_t> geo_id_, cgeo_id_;
    size_t visited_ = 0;
    mutable size_t work_ = 0;
};

}  // namespace terrain
