// Progressive mesh over a binary collapse forest, after "A Simulated Annealing Algorithm for
// Progressive Mesh Optimization" (sections III.A-C): every half-edge collapse creates a forest node
// whose two children are the collapsed edge's endpoints; the visible vertices of the current mesh
// are a cut through the forest, and ANY visible collapse point can be expanded, in any order.
//
// Representation (why it allows out-of-order expansion): every current triangle is the image of
// exactly one original triangle under the map leaf -> its visible ancestor, and the current mesh is
// exactly the set of original triangles whose three corners map to three distinct visible nodes.
// So a node does not store its neighbours; it stores the (at most two) ORIGINAL triangles that
// died when it was created ("side" triangles). Expanding p into (a, b):
//  - each alive triangle around p sends its corner to a or b by which subtree holds the original
//    corner vertex (the leaf test of view-dependent PMs; it settles the paper's case (2));
//  - the side triangles come back; their third corner is traced from the original vertex up to its
//    visible representative (the paper's case (1): "track back through the collapse tree").
// Legality is checked on the result (manifold, no duplicate face, no flip); an illegal expansion is
// refused with a reason, and force_expand() first expands the blocking neighbours (Hoppe's
// force_vsplit). See ../shared/reference/selective-refinement.md.
#pragma once

#include <array>
#include <cstdint>
#include <stdexcept>
#include <span>
#include <string>
#include <vector>

#include "terrain/mesh/mesh.h"

namespace terrain {

// terrain: a 2.5D TIN; no triangle may have signed xy area <= 0, and a border vertex may only be
// removed when every original border post between its border neighbours lies within
// border_tolerance_xy() of the new border edge (no post falls outside the mesh by more, and the
// mesh reaches no farther past the data). general: a closed or bordered manifold; no face normal
// may flip.
enum class SurfaceKind : uint8_t { terrain, general };

// Thrown when an operation finds that a step cannot be taken back, which a forest built by these
// operations never does: only a loaded file whose records pass every check of load() and still
// contradict each other. The mesh is then in an undefined state and must be dropped (reload it).
struct CorruptForest : std::runtime_error {
    using std::runtime_error::runtime_error;
};

struct XYBox {
    double min_x, min_y, max_x, max_y;
    bool intersects(const XYBox& o) const {
        return min_x <= o.max_x && o.min_x <= max_x && min_y <= o.max_y && o.min_y <= max_y;
    }
};

constexpr uint32_t kNone = UINT32_MAX;

// One node of the collapse forest. Nodes 0..n-1 are the original vertices (leaves); node n+k is the
// k-th collapse made, until compact() (or a save and load) renumbers the forest for locality. A
// child's id is always smaller than its parent's.
struct CollapseNode {
    uint32_t parent = kNone;
    std::array<uint32_t, 2> child{kNone, kNone};  // child[0] moved onto child[1] (half-edge collapse)
    uint32_t position_leaf = kNone;              // original vertex whose position the node carries
    std::array<uint32_t, 2> side{kNone, kNone};  // original triangles that died at the collapse (kNone on a border)
    float error = 0;                             // ET(v): collapse error of the tree rooted here
    XYBox leaf_box{};                            // xy bounds of the tree's leaves (for region queries)
};

// The one-ring of the node a collapse made, by where each neighbour came from: nodes[0, kept)
// were neighbours of `to` before (their edge to the node is their old edge to `to`), the rest were
// neighbours of `from` only (their edge to the node is new). A caller that updates per-neighbour
// data (a greedy simplifier's candidates) gets it from the collapse check's own walks over the two
// stars instead of walking the new star again.
struct CollapseRing {
    std::vector<uint32_t> nodes;
    size_t kept = 0;
};

class ProgressiveMesh {
public:
    ProgressiveMesh(Mesh original, SurfaceKind kind);

    // --- the original mesh and the forest
    const Mesh& original() const { return orig_; }
    SurfaceKind kind() const { return kind_; }
    size_t node_count() const { return nodes_.size(); }
    const CollapseNode& node(uint32_t id) const { return nodes_[id]; }
    // The paper's relevant vertices r1, r2 of a collapse as recorded when it was made: the position
    // leaves of side[i]'s third corner then. With the children they give the shape each side
    // triangle had when it died, which its expansion is checked against (kNone: unknown, from a
    // version-1 file; the original triangle's normal is used). Beside the nodes, not in them: a
    // node of 64 bytes is one cache line, and the collapse reads and writes three of them.
    std::array<uint32_t, 2> relevant(uint32_t id) const { return relevant_[id]; }
    // From the dense copy: one memory read instead of two dependent ones (node, then its leaf).
    Vec3 position(uint32_t node) const { return npos_[node]; }
    // Hints for a caller that knows whose star it reads soon: the star's reference, then (once
    // that is in) its list of triangles.
    void prefetch_star_ref(uint32_t node) const { __builtin_prefetch(&stars_[node]); }
    void prefetch_star_list(uint32_t node) const { __builtin_prefetch(pool_.data() + stars_[node].off); }
    void prefetch_position(uint32_t node) const {  // a hint, before a batch of reads (24 bytes: one or two lines)
        const char* at = reinterpret_cast<const char*>(&npos_[node]);
        __builtin_prefetch(at);
        __builtin_prefetch(at + sizeof(Vec3) - 1);
    }
    bool is_leaf(uint32_t node) const { return node < orig_.positions.size(); }

    // --- the current cut
    size_t face_count() const { return face_count_; }          // alive triangles
    size_t visible_count() const { return carrying_count_; }  // visible nodes that carry at least one alive triangle
    bool is_visible(uint32_t node) const { return node < visible_.size() && visible_[node]; }
    bool is_alive(uint32_t original_triangle) const { return alive_[original_triangle] != 0; }
    std::array<uint32_t, 3> current_triangle(uint32_t original_triangle) const { return cur_[original_triangle]; }
    const std::vector<uint32_t>& visible_nodes() const { return visible_list_; }  // unordered list of visible node ids
    // Alive original triangle ids around visible node v (its current star).
    void star(uint32_t v, std::vector<uint32_t>& triangles) const;
    // The same without a copy; the span is invalidated by the next operation on the mesh.
    std::span<const uint32_t> star(uint32_t v) const {
        const StarRef& r = stars_[v];
        return {pool_.data() + r.off, r.size};
    }
    // Visible neighbours of v (its one-ring), no particular order, no repeats.
    void neighbours(uint32_t v, std::vector<uint32_t>& out) const;
    // The alive triangle across edge a -> b of alive triangle t (the one holding b -> a), or kNone
    // on a border. Scans a's star.
    uint32_t triangle_across(uint32_t t, uint32_t a, uint32_t b) const {
        for (uint32_t s : star(a)) {
            if (s == t) continue;
            const auto& c = cur_[s];
            for (int i = 0; i < 3; ++i)
                if (c[i] == b && c[(i + 1) % 3] == a) return s;
        }
        return kNone;
    }
    // terrain: the next post of the ORIGINAL border loop (mesh on its left), kNone off the border
    // and on general meshes. A current border edge a -> b stands for the original border posts
    // from a's position leaf to b's along it.
    uint32_t border_successor(uint32_t leaf) const { return border_next_.empty() ? kNone : border_next_[leaf]; }
    bool is_boundary(uint32_t v) const;                   // v has a border edge
    bool is_boundary_edge(uint32_t a, uint32_t b) const;  // edge ab has exactly one alive triangle
    // The visible ancestor of original vertex `leaf` (trace up the tree to the cut).
    uint32_t representative(uint32_t leaf) const;
    // The current mesh, indexed by position in `visible_out` (visible node id per output vertex, in
    // increasing id order; visible nodes without a triangle are left out).
    Mesh current_mesh(std::vector<uint32_t>* visible_out = nullptr) const;

    // --- operations. why_not_* return "" when the operation is legal, else the reason.
    std::string why_not_collapse(uint32_t from, uint32_t to) const;
    // Half-edge collapse: `from` moves onto `to` (the new node carries `to`'s position). Returns the
    // new node id, or kNone (and changes nothing) when illegal. With `ring`, a legal collapse also
    // gives the new node's one-ring as the check found it (see CollapseRing).
    uint32_t collapse(uint32_t from, uint32_t to, CollapseRing* ring = nullptr);
    std::string why_not_expand(uint32_t node) const;
    // Vertex split of a visible collapse point; false (and nothing changed) when illegal. General
    // meshes: a revived side triangle must face the way it did when the collapse was recorded (see
    // relevant()), so a forest expands again in exact reverse order.
    bool expand(uint32_t node);
    // Stricter, for a search (the annealer turns it on): a revived side triangle must also face the
    // way its original triangle does. States with a triangle turned against its piece of the
    // original surface are valid meshes but poor places for annealing to pass through.
    void set_sides_face_originals(bool on) { sides_face_originals_ = on; }
    bool sides_face_originals() const { return sides_face_originals_; }
    // Expands the blocking neighbours first, then `node`. False (and nothing changed) if it still fails.
    // Policy (Hoppe's force_vsplit, made transactional): expand `node` checking topology only, then
    // keep expanding the nodes a topological refusal names (the representative shared by both side
    // triangles when the region is too coarse, the corners of a fan that would break) and the
    // collapse points on every triangle that became flipped or degenerate, until none is left; the
    // intermediate states are never observed. Bounded by 65536 expansion attempts per call; when the
    // bound is hit or nothing can be expanded, everything done is undone (same ids). Nodes expanded
    // on the way are flagged so coarsen() can close them again.
    bool force_expand(uint32_t node);
    // Re-collapses a previously expanded node p (child[0] onto child[1]) under the SAME id, so
    // refine/coarsen cycles do not grow the forest. Needs both children visible, still children of
    // p, adjacent through exactly p's side triangles, and the collapse legal. False otherwise.
    bool recollapse(uint32_t node);
    std::string why_not_recollapse(uint32_t node) const;
    // Forgets `node`, the newest collapse node, once expand(node) has taken its collapse back: the
    // forest is as before that collapse (its children's parents restored) and the next collapse
    // gets the id. A search that tries collapses and takes most back (the annealer) otherwise keeps
    // one dead node per try: on the cow, 350,000 more moves held 210 MB more. False, and nothing
    // changed, unless node is the newest node, invisible, its children visible under it, and (with
    // a journal set) its creation and expansion are among the journal's last four entries, one
    // right after the other; they are erased from it (together they change nothing).
    bool discard(uint32_t node);

    // ET(v) of the paper: the distance between the tree's leaves (original vertices) and the current
    // star of v. terrain: max |dz| of each leaf against the star triangle containing it in xy (a leaf
    // outside the star's footprint, possible after neighbours moved, is measured against the plane
    // of the star triangle it is least outside of, in barycentric terms); general: max 3D distance from each leaf to the star.
    // 0 for a leaf. Computed lazily (it visits every leaf of the tree) and cached in node(v).error
    // until v's star changes. Meaningful for visible nodes.
    double collapse_error(uint32_t node);

    // --- selective refinement. Visible collapse points whose tree's leaf_box touches `region` and
    // whose error exceeds max_error are expanded (max_error < 0 or == 0: down to the original
    // vertices); coarsen collapses back inside the region while the new ET stays <= max_error.
    // Cost follows the number of touched trees, not the mesh size. Return the operations made.
    // The trees are found through a uniform xy grid over the original vertices: the cells of the
    // region grown by one cell, each leaf there mapped to its representative. coarsen only
    // re-collapses recorded nodes (recollapse, same ids): the parents of visible nodes in the region
    // whose leaf_box touches it, and every node that force_expand opened to make room (flagged,
    // wherever it is). A recollapse that would flip a triangle is tried as a small transaction that
    // also closes the neighbours' parents; if that does not end valid it is undone. So coarsen is
    // not an exact inverse of refine: re-collapsing in another order than the collapses were made
    // can be blocked (on bench_pm's 300 x 300 terrain at 1 %, a full refine of a 900-post box and
    // coarsen(box, inf) end at 1,897 faces, not the 1,711 before). The exact inverse of a
    // refine is undo() of its journal. refine's work is bounded (2^16 + 16 x nodes expansion
    // attempts per call; a valid forest needs far fewer).
    size_t refine(const XYBox& region, double max_error);
    size_t coarsen(const XYBox& region, double max_error);

    // Original vertices whose xy lies inside `region` (closed), found through the region grid:
    // the cost follows the cells the region covers, not the mesh size.
    void leaves_in(const XYBox& region, std::vector<uint32_t>& out) const;

    // --- journal. While one is set, every expansion and collapse applied (also those made inside
    // force_expand, refine, coarsen and their undo paths) is appended with the xy bounds of the
    // triangles it changed (a vertex split or collapse only retriangulates the star it acts on, so
    // those bounds hold every triangle that changed). A server uses it to re-cut only the tiles a
    // refinement touched, and to answer a read-only query by refining, reading, and undoing.
    struct Change {
        uint32_t node;
        bool expanded;  // true: `node` was expanded; false: collapsed (created or re-collapsed)
        XYBox area;
        bool created = false;  // a collapse that created `node`
    };
    void set_journal(std::vector<Change>* journal) { journal_ = journal; }
    std::vector<Change>* current_journal() const { return journal_; }  // null when none is set
    // Reverts entries [from, end) of `journal` in reverse order and erases them: each is the exact
    // inverse of a state change that happened, so it is always legal (checked topologically; a
    // failure throws CorruptForest). A collapse that created a node is undone by expanding it:
    // the node stays in the forest, invisible, unless it is the newest node, which is then
    // forgotten as by discard() (a trial collapse undone at once leaves nothing behind; its id
    // goes to the next collapse). Undoing a recollapse keeps the node.
    void undo(std::vector<Change>& journal, size_t from);

    // --- persistence: versioned binary file (original vertices and triangles, forest, current cut).
    // load() throws std::runtime_error with a clear message on a corrupt, truncated or foreign file.
    // The file stores the forest in compact()'s order; a loaded mesh has the ids compact() gives.
    void save(const std::string& path) const;
    static ProgressiveMesh load(const std::string& path);
    // Renumbers the forest for locality: leaves keep their ids, dead nodes (see forest_order) are
    // dropped, and each tree's collapse nodes take consecutive ids in post-order, the trees in
    // spatial (Morton) order, so a region's nodes sit together in memory. The mesh, the forest's
    // shape and the cut stay the same under the new ids. Node ids held outside go stale; throws
    // std::logic_error while a journal is set. Call it when a forest is built, before refinements.
    void compact();

private:
    struct StarRef {
        uint32_t off = 0, size = 0, cap = 0;
    };
    struct ScratchTri {
        uint32_t t;
        std::array<uint32_t, 3> c;
        uint8_t kind;  // 0: corner moved, 1: corner renamed only (same position), 2: revived side triangle
        // Left unset when a check resizes the scratch to its size bound (every entry it keeps it
        // writes): zeroing them took about 1 % of a QEM run's instructions.
        ScratchTri() {}
        ScratchTri(uint32_t t_, std::array<uint32_t, 3> c_, uint8_t kind_) : t(t_), c(c_), kind(kind_) {}
    };
    ProgressiveMesh() = default;

    // checks; fill scratch_ with the new corner sets; return nullptr when legal
    const char* check_collapse(uint32_t from, uint32_t to, uint32_t reuse, bool geometry, bool border_rule) const;
    const char* check_expand(uint32_t p, std::vector<uint32_t>* blockers, bool geometry) const;
    struct FanCount {
        uint32_t base, bits;  // its table: fan_slots_[base, base + 2^bits)
        int verts, shared;
    };
    struct FanSlot {
        uint32_t v = kNone, out3 = kNone, in3 = kNone;  // a neighbour; third corners on edges centre->v, v->centre
    };
    const char* check_fan(uint32_t centre, std::span<const uint32_t> tris, int& links, FanCount& fan,
                          const FanCount* prev) const;
    bool fan_holds(const FanCount& fan, uint32_t x) const;
    static uint32_t fan_hash(uint32_t x, uint32_t bits) { return (x * 0x9E3779B1u) >> (32 - bits); }
    bool triangle_ok(uint32_t t, const std::array<uint32_t, 3>& after, const std::array<uint32_t, 3>* before) const;
    bool normal_ok(uint32_t t, const std::array<uint32_t, 3>& after, Vec3 reference) const;
    bool is_original_shape(uint32_t t, const std::array<uint32_t, 3>& after) const;  // its corners carry t's
    void apply_collapse(uint32_t from, uint32_t to, uint32_t q);
    // After a legal check_collapse(from, to): the new node's one-ring from the check's walks.
    void collapse_ring(uint32_t from, uint32_t to, CollapseRing& ring) const;
    void apply_expand(uint32_t p);
    bool expand_transaction(uint32_t node);
    size_t coarsen_transaction(const std::vector<uint32_t>& candidates, const XYBox& region, double limit);
    uint32_t down_to_child(uint32_t leaf, uint32_t p) const;
    double compute_error(uint32_t v);
    void collect_region(const XYBox& region, std::vector<uint32_t>& out);
    void build_grid();
    void build_border();
    void rebuild_from_cut();
    uint32_t forest_order(std::vector<uint32_t>& renumber, std::vector<uint32_t>& order) const;
    void grow_node_arrays(size_t n);

    // star pool with power-of-two blocks and free lists
    uint32_t pool_alloc(uint32_t cap);
    void pool_free(uint32_t off, uint32_t cap);
    void star_set(uint32_t v, uint32_t off, uint32_t size, uint32_t cap);
    void star_push(uint32_t v, uint32_t t);
    void star_remove(uint32_t v, uint32_t t);
    void set_visible(uint32_t v, bool on);
    bool is_discardable(uint32_t node) const;  // discard()'s conditions but the journal's
    void drop_newest();
    void invalidate_error(uint32_t v) { err_valid_[v] = 0; }

    Mesh orig_;
    SurfaceKind kind_ = SurfaceKind::terrain;
    bool sides_face_originals_ = false;
    std::vector<CollapseNode> nodes_;
    std::vector<uint32_t> parent_;  // = nodes_[v].parent, dense for the tree walks
    std::vector<Vec3> npos_;        // = position(v), dense for the geometric checks
    std::vector<uint8_t> visible_;
    std::vector<uint32_t> visible_list_, vis_pos_;
    std::vector<std::array<uint32_t, 3>> cur_;
    std::vector<uint8_t> alive_;
    std::vector<StarRef> stars_;
    std::vector<uint32_t> pool_;
    std::vector<std::vector<uint32_t>> free_blocks_;
    std::vector<uint8_t> err_valid_, forced_;
    std::vector<std::array<uint32_t, 2>> relevant_;  // per node (see relevant())
    std::vector<uint32_t> forced_list_;  // nodes with forced_ set (may hold stale entries)
    std::vector<uint8_t> tx_flag_;                    // per triangle, during expand_transaction
    std::vector<std::array<uint32_t, 3>> tx_start_;
    size_t face_count_ = 0, carrying_count_ = 0;

    // terrain: the original border loop (next post with the mesh on its left; kNone inside) and
    // how far a simplified border may stray from it (border_tolerance_xy)
    std::vector<uint32_t> border_next_;
    double border_tol_ = 0;

    // xy grid over the original vertices (region queries)
    double grid_x0_ = 0, grid_y0_ = 0, grid_inv_ = 1;
    uint32_t grid_nx_ = 1, grid_ny_ = 1;
    std::vector<uint32_t> cell_off_, cell_leaves_;

    // scratch, reused by every operation (mutable: the checks are const and fill it)
    mutable std::vector<ScratchTri> scratch_;
    struct NodeScratch {  // per node, one cache line for all the marks a check touches
        uint32_t mark_a = 0, mark_b = 0, mark_f = 0;
        uint8_t cnt_a = 0, cnt_b = 0;
    };
    mutable std::vector<NodeScratch> ns_;
    mutable std::vector<uint32_t> tmp_, tmp2_;
    mutable std::vector<FanSlot> fan_slots_;  // check_fan's tables
    mutable std::vector<uint32_t> fan_tris_;  // the fans' triangles (indices into scratch_) for check_fan
    mutable uint32_t stamp_ = 0;
    mutable uint32_t q_id_ = kNone, q_leaf_ = kNone;  // the not-yet-created collapse node during a check
    mutable std::array<uint32_t, 2> e_tris_{kNone, kNone}, e_third_{kNone, kNone};
    // check_collapse's one-rings of from (ring_a_) and to (ring_b_), in the order first seen, with
    // their sizes and the stamp of to's marks in ns_ (for collapse_ring)
    mutable std::vector<uint32_t> ring_a_, ring_b_;
    mutable uint32_t ring_na_ = 0, ring_nb_ = 0, ring_sb_ = 0;
    mutable std::array<uint32_t, 2> split_size_{0, 0};  // star sizes of the children after the split under check
    size_t expand_ops_ = 0, collapse_ops_ = 0;
    // the newest node (kNone: none since the last renumbering) and its children's parents before
    // it, which discard() restores
    uint32_t newest_ = kNone;
    std::array<uint32_t, 2> newest_old_parents_{kNone, kNone};
    size_t tx_attempts_ = 0;  // expansion attempts inside force_expand transactions, ever (refine's work bound)
    std::vector<Change>* journal_ = nullptr;  // not owned
    void journal(uint32_t node, bool expanded, bool created = false);
    uint32_t next_stamp() const;
    void ensure_scratch(size_t n) const;
    void reserve_nodes(size_t n);
    uint32_t leaf_of(uint32_t c) const { return c == q_id_ ? q_leaf_ : nodes_[c].position_leaf; }
    Vec3 pos_of(uint32_t c) const { return c == q_id_ ? npos_[q_src_] : npos_[c]; }
    // During a collapse check: a third corner on no triangle but its edge triangle (so it leaves
    // the new node's one-ring).
    bool third_leaves_ring(uint32_t third) const { return ns_[third].cnt_a == 1 && ns_[third].cnt_b == 1; }
    void prefetch_node(uint32_t v) const {  // a 64-byte record: one or two cache lines
        const char* at = reinterpret_cast<const char*>(&nodes_[v]);
        __builtin_prefetch(at);
        __builtin_prefetch(at + sizeof(CollapseNode) - 1);
    }
    mutable uint32_t q_src_ = 0;  // `to` of the collapse under check (q carries its position)
};

}  // namespace terrain
