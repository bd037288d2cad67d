// Collapse-tree progressive mesh: "A Simulated Annealing Algorithm for Progressive Mesh
// Optimization", sections III.A-C (collapse points, relevant vertices, collapse trees, disordered
// expansion), with the legality rules of view-dependent progressive meshes (Hoppe 1997, El-Sana and
// Varshney 1999, Kim and Lee 2001) as summarised in ../shared/reference/selective-refinement.md.
//
// State: per original triangle its current corners (cur_) and an alive flag; per visible node its
// star (alive original triangle ids) in a pooled block. Everything else (neighbours, borders) is
// derived from the stars. Checks fill scratch_ with the triangles an operation would produce, test
// them, and only then the operation is applied, so a refused operation changes nothing.
#include "terrain/pm/progressive_mesh.h"

#include "terrain/mesh/distance.h"

#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <stdexcept>

namespace terrain {

namespace {

// Relative area below which a new triangle counts as degenerate (twice the area against the
// squared longest edge, about its height over its length). Original triangles are exempt (only
// their sign is checked), so a sliver of the input can always be restored. Grid posts are often
// exactly collinear; rounding leaves such triangles a relative area near 1e-14, so the threshold
// must sit well above it, or slivers with no defined plane enter the mesh (point location and
// interpolation inside them return garbage heights).
constexpr double kAreaEps = 1e-9;
constexpr size_t kTxBudget = 1u << 16;  // expansion attempts per force_expand call

// k with 4 << k the smallest block of at least cap entries
uint32_t size_class(uint32_t cap) { return cap <= 4 ? 0 : uint32_t(32 - __builtin_clz(cap - 1)) - 2; }

XYBox point_box(Vec3 p) { return {p.x, p.y, p.x, p.y}; }
XYBox box_union(const XYBox& a, const XYBox& b) {
    return {std::min(a.min_x, b.min_x), std::min(a.min_y, b.min_y), std::max(a.max_x, b.max_x),
            std::max(a.max_y, b.max_y)};
}

double max_edge2_xy(Vec3 a, Vec3 b, Vec3 c) {
    auto l = [](Vec3 u, Vec3 v) { return (u.x - v.x) * (u.x - v.x) + (u.y - v.y) * (u.y - v.y); };
    return std::max({l(a, b), l(b, c), l(c, a)});
}
double max_edge2(Vec3 a, Vec3 b, Vec3 c) {
    return std::max({dot(a - b, a - b), dot(b - c, b - c), dot(c - a, c - a)});
}

int corner_index(const std::array<uint32_t, 3>& c, uint32_t v) {
    return c[0] == v ? 0 : c[1] == v ? 1 : c[2] == v ? 2 : -1;
}

}  // namespace

// ---------------------------------------------------------------- construction

ProgressiveMesh::ProgressiveMesh(Mesh original, SurfaceKind kind) : orig_(std::move(original)), kind_(kind) {
    if (orig_.positions.size() >= size_t(kNone) / 2 || orig_.triangles.size() >= size_t(kNone))
        throw std::invalid_argument("progressive mesh: too many vertices or triangles");
    const std::string bad = validate_manifold(orig_);
    if (!bad.empty()) throw std::invalid_argument("progressive mesh: input mesh is not an oriented manifold: " + bad);
    if (kind_ == SurfaceKind::terrain && count_non_ccw_xy(orig_) != 0)
        throw std::invalid_argument("progressive mesh: terrain input has triangles that are not counter-clockwise in xy");
    const uint32_t n = uint32_t(orig_.positions.size());
    reserve_nodes(n + 1);
    nodes_.resize(n);
    relevant_.assign(n, {kNone, kNone});
    for (uint32_t v = 0; v < n; ++v) {
        nodes_[v].position_leaf = v;
        nodes_[v].leaf_box = point_box(orig_.positions[v]);
    }
    visible_.assign(n, 1);
    rebuild_from_cut();
    build_grid();
    build_border();
}

void ProgressiveMesh::build_border() {
    border_next_.clear();
    border_tol_ = 0;
    if (kind_ != SurfaceKind::terrain) return;
    border_next_ = border_successors(orig_);  // UINT32_MAX off the border: kNone
    border_tol_ = border_tolerance_xy(orig_, border_next_);
}

// The per-node arrays get room for a whole forest (2n - 1 nodes) at once, then half as much again
// when undone nodes outgrow it: a new mesh or a copy (whose vectors have no spare capacity) would
// otherwise reallocate, copy and page-fault every array about log2(n) times during its first
// simplification (with this, bunny collapses went from 320 k/s to 545 k/s in bench_pm).
void ProgressiveMesh::reserve_nodes(size_t n) {
    if (nodes_.capacity() >= n) return;
    const size_t cap = std::max({n, 2 * orig_.positions.size(), nodes_.capacity() + nodes_.capacity() / 2});
    nodes_.reserve(cap);
    parent_.reserve(cap);
    npos_.reserve(cap);
    visible_.reserve(cap);
    vis_pos_.reserve(cap);
    stars_.reserve(cap);
    err_valid_.reserve(cap);
    relevant_.reserve(cap);
    forced_.reserve(cap);
    ns_.reserve(cap + 1);
}

// The per-node flags and star references take the whole reserved capacity at once (entries past
// the last node read as invisible, starless and unflagged): grown by one entry per collapse, their
// five resizes cost about 3 % of a QEM run's instructions on the bunny.
void ProgressiveMesh::grow_node_arrays(size_t n) {
    if (std::min({visible_.size(), vis_pos_.size(), stars_.size(), err_valid_.size(), forced_.size()}) >= n) return;
    reserve_nodes(n);
    const size_t to = std::max(n, nodes_.capacity());
    visible_.resize(to, 0);
    vis_pos_.resize(to, kNone);
    stars_.resize(to);
    err_valid_.resize(to, 0);
    forced_.resize(to, 0);
    ensure_scratch(to);
}

void ProgressiveMesh::ensure_scratch(size_t n) const {
    if (ns_.size() < n) ns_.resize(n);  // within the capacity reserve_nodes() gave it
}

uint32_t ProgressiveMesh::next_stamp() const {
    if (++stamp_ == 0) {
        for (NodeScratch& x : ns_) x.mark_a = x.mark_b = x.mark_f = 0;
        stamp_ = 1;
    }
    return stamp_;
}

// Derives alive triangles, corners, stars and the visible list from nodes_ and visible_ (used by the
// constructor and by load). Throws when the cut is not a cut.
void ProgressiveMesh::rebuild_from_cut() {
    const size_t nn = nodes_.size();
    parent_.resize(nn);
    npos_.resize(nn);
    for (size_t v = 0; v < nn; ++v) {
        parent_[v] = nodes_[v].parent;
        npos_[v] = orig_.positions[nodes_[v].position_leaf];
    }
    const uint32_t nv = uint32_t(orig_.positions.size());
    grow_node_arrays(nn + 1);
    visible_list_.clear();
    for (uint32_t v = 0; v < nn; ++v) {
        vis_pos_[v] = kNone;
        stars_[v] = {};
        err_valid_[v] = 0;
        if (visible_[v]) {
            vis_pos_[v] = uint32_t(visible_list_.size());
            visible_list_.push_back(v);
        }
    }
    // every leaf has exactly one visible node on its path to the root
    std::vector<uint32_t> rep(nv);
    for (uint32_t l = 0; l < nv; ++l) {
        uint32_t r = kNone, x = l;
        size_t steps = 0;
        while (x != kNone) {
            if (visible_[x]) {
                if (r != kNone)
                    throw std::runtime_error("inconsistent cut: original vertex " + std::to_string(l) +
                                             " has two visible ancestors");
                r = x;
            }
            x = nodes_[x].parent;
            if (++steps > nn) throw std::runtime_error("inconsistent forest: parent cycle");
        }
        if (r == kNone)
            throw std::runtime_error("inconsistent cut: original vertex " + std::to_string(l) + " has no visible ancestor");
        rep[l] = r;
    }
    // visible collapse points must own their subtree
    for (uint32_t v : visible_list_)
        if (!is_leaf(v))
            for (uint32_t c : nodes_[v].child)
                if (nodes_[c].parent != v)
                    throw std::runtime_error("inconsistent forest: visible node " + std::to_string(v) +
                                             " does not own its child " + std::to_string(c));
    const size_t nt = orig_.triangles.size();
    cur_.resize(nt);
    alive_.assign(nt, 0);
    face_count_ = 0;
    std::vector<uint32_t> count(nn, 0);
    for (size_t t = 0; t < nt; ++t) {
        const Triangle& o = orig_.triangles[t];
        cur_[t] = {rep[o[0]], rep[o[1]], rep[o[2]]};
        if (cur_[t][0] != cur_[t][1] && cur_[t][1] != cur_[t][2] && cur_[t][0] != cur_[t][2]) {
            alive_[t] = 1;
            ++face_count_;
            for (uint32_t c : cur_[t]) ++count[c];
        }
    }
    pool_.clear();
    free_blocks_.clear();
    carrying_count_ = 0;
    for (uint32_t v : visible_list_)
        if (count[v]) {
            const uint32_t cap = 4u << size_class(count[v]);
            stars_[v] = {pool_alloc(cap), 0, cap};
            ++carrying_count_;
        }
    for (size_t t = 0; t < nt; ++t)
        if (alive_[t])
            for (uint32_t c : cur_[t]) pool_[stars_[c].off + stars_[c].size++] = uint32_t(t);
    for (uint32_t v = 0; v < nn; ++v)
        if (!visible_[v] && count[v]) throw std::runtime_error("inconsistent cut");
}

// Grid cell index of a coordinate offset, clamped to [lo, hi] in double before the integer
// conversion: a corrupt or extreme file can put vertices 1e300 apart, and converting an
// out-of-range double to an integer is undefined behaviour. NaN goes to lo.
static int64_t grid_cell(double scaled, int64_t lo, int64_t hi) {
    const double f = std::floor(scaled);
    if (!(f > double(lo))) return lo;
    if (f >= double(hi)) return hi;
    return int64_t(f);
}

void ProgressiveMesh::build_grid() {
    const size_t n = orig_.positions.size();
    double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
    for (const Vec3& p : orig_.positions) {
        x0 = std::min(x0, p.x), y0 = std::min(y0, p.y), x1 = std::max(x1, p.x), y1 = std::max(y1, p.y);
    }
    if (n == 0) x0 = y0 = 0, x1 = y1 = 1;
    const double w = std::max(x1 - x0, 0.0), h = std::max(y1 - y0, 0.0);
    // about two vertices per cell, at most 4096 cells a side
    double cell = std::sqrt(std::max(w * h, 1e-300) * 2.0 / double(std::max<size_t>(n, 1)));
    cell = std::max({cell, w / 4096.0, h / 4096.0, 1e-300});
    if (!(cell > 0) || !std::isfinite(cell)) cell = 1;
    grid_x0_ = x0;
    grid_y0_ = y0;
    grid_inv_ = 1.0 / cell;
    // Spans near the double range (w * h overflows) defeat the estimate and would give a
    // 4096 x 4096 grid for a handful of vertices: use one cell (region queries stay correct).
    if (!std::isfinite(w * h)) grid_inv_ = 0;
    grid_nx_ = uint32_t(std::min(4096.0, std::floor(w * grid_inv_))) + 1;
    grid_ny_ = uint32_t(std::min(4096.0, std::floor(h * grid_inv_))) + 1;
    cell_off_.assign(size_t(grid_nx_) * grid_ny_ + 1, 0);
    auto cell_of = [&](const Vec3& p) {
        const auto i = uint32_t(grid_cell((p.x - grid_x0_) * grid_inv_, 0, grid_nx_ - 1));
        const auto j = uint32_t(grid_cell((p.y - grid_y0_) * grid_inv_, 0, grid_ny_ - 1));
        return size_t(j) * grid_nx_ + i;
    };
    for (const Vec3& p : orig_.positions) ++cell_off_[cell_of(p) + 1];
    for (size_t c = 1; c < cell_off_.size(); ++c) cell_off_[c] += cell_off_[c - 1];
    cell_leaves_.resize(n);
    std::vector<uint32_t> fill(cell_off_.begin(), cell_off_.end() - 1);
    for (uint32_t v = 0; v < n; ++v) cell_leaves_[fill[cell_of(orig_.positions[v])]++] = v;
}

// ---------------------------------------------------------------- star pool

uint32_t ProgressiveMesh::pool_alloc(uint32_t cap) {
    const uint32_t k = size_class(cap);
    if (free_blocks_.size() <= k) free_blocks_.resize(k + 1);
    if (!free_blocks_[k].empty()) {
        const uint32_t off = free_blocks_[k].back();
        free_blocks_[k].pop_back();
        return off;
    }
    const size_t off = pool_.size();
    if (off + (4u << k) >= size_t(kNone)) throw std::length_error("progressive mesh: star pool overflow");
    pool_.resize(off + (4u << k));
    return uint32_t(off);
}

void ProgressiveMesh::pool_free(uint32_t off, uint32_t cap) {
    if (cap == 0) return;
    const uint32_t k = size_class(cap);
    if (free_blocks_.size() <= k) free_blocks_.resize(k + 1);
    free_blocks_[k].push_back(off);
}

void ProgressiveMesh::star_set(uint32_t v, uint32_t off, uint32_t size, uint32_t cap) {
    pool_free(stars_[v].off, stars_[v].cap);
    stars_[v] = {off, size, cap};
}

void ProgressiveMesh::star_push(uint32_t v, uint32_t t) {
    StarRef& r = stars_[v];
    if (r.size == r.cap) {
        const uint32_t cap = std::max(4u, r.cap * 2);
        const uint32_t off = pool_alloc(cap);  // may move pool_
        std::copy_n(pool_.begin() + stars_[v].off, stars_[v].size, pool_.begin() + off);
        pool_free(stars_[v].off, stars_[v].cap);
        stars_[v].off = off;
        stars_[v].cap = cap;
    }
    pool_[stars_[v].off + stars_[v].size++] = t;
}

void ProgressiveMesh::star_remove(uint32_t v, uint32_t t) {
    StarRef& r = stars_[v];
    uint32_t* s = pool_.data() + r.off;
    for (uint32_t i = 0; i < r.size; ++i)
        if (s[i] == t) {
            s[i] = s[--r.size];
            return;
        }
}

void ProgressiveMesh::set_visible(uint32_t v, bool on) {
    if (bool(visible_[v]) == on) return;
    visible_[v] = on;
    if (on) {
        vis_pos_[v] = uint32_t(visible_list_.size());
        visible_list_.push_back(v);
    } else {
        const uint32_t i = vis_pos_[v], last = visible_list_.back();
        visible_list_[i] = last;
        vis_pos_[last] = i;
        visible_list_.pop_back();
        vis_pos_[v] = kNone;
    }
}

// ---------------------------------------------------------------- queries

void ProgressiveMesh::star(uint32_t v, std::vector<uint32_t>& triangles) const {
    const auto s = star(v);
    triangles.assign(s.begin(), s.end());
}

void ProgressiveMesh::neighbours(uint32_t v, std::vector<uint32_t>& out) const {
    out.clear();
    if (v >= nodes_.size() || !visible_[v]) return;
    ensure_scratch(nodes_.size() + 1);
    const uint32_t s = next_stamp();
    for (uint32_t t : star(v)) __builtin_prefetch(&cur_[t]);  // scattered: their misses overlap
    for (uint32_t t : star(v))
        for (uint32_t c : cur_[t])
            if (c != v && ns_[c].mark_f != s) {
                ns_[c].mark_f = s;
                out.push_back(c);
            }
}

bool ProgressiveMesh::is_boundary(uint32_t v) const {
    if (v >= nodes_.size() || !visible_[v]) return false;
    ensure_scratch(nodes_.size() + 1);
    const uint32_t s = next_stamp();
    // each directed edge v->x and x->v appears once; an edge is on the border when only one does
    for (uint32_t t : star(v)) {
        const int i = corner_index(cur_[t], v);
        const uint32_t x = cur_[t][(i + 1) % 3], y = cur_[t][(i + 2) % 3];
        for (uint32_t c : {x, y})
            if (ns_[c].mark_f != s) ns_[c].mark_f = s, ns_[c].cnt_a = 0;
        ns_[x].cnt_a++;
        ns_[y].cnt_a++;
    }
    for (uint32_t t : star(v))
        for (uint32_t c : cur_[t])
            if (c != v && ns_[c].cnt_a == 1) return true;
    return false;
}

bool ProgressiveMesh::is_boundary_edge(uint32_t a, uint32_t b) const {
    if (a >= nodes_.size() || !visible_[a]) return false;
    int n = 0;
    for (uint32_t t : star(a)) n += corner_index(cur_[t], b) >= 0;
    return n == 1;
}

uint32_t ProgressiveMesh::representative(uint32_t leaf) const {
    uint32_t x = leaf;
    while (x != kNone && !visible_[x]) x = parent_[x];
    return x;
}

Mesh ProgressiveMesh::current_mesh(std::vector<uint32_t>* visible_out) const {
    Mesh m;
    std::vector<uint32_t> index(nodes_.size(), kNone);
    if (visible_out) visible_out->clear();
    for (uint32_t v = 0; v < nodes_.size(); ++v)
        if (visible_[v] && stars_[v].size) {
            index[v] = uint32_t(m.positions.size());
            m.positions.push_back(position(v));
            if (visible_out) visible_out->push_back(v);
        }
    m.triangles.reserve(face_count_);
    for (size_t t = 0; t < cur_.size(); ++t)
        if (alive_[t]) m.triangles.push_back({index[cur_[t][0]], index[cur_[t][1]], index[cur_[t][2]]});
    return m;
}

// ---------------------------------------------------------------- legality

// Geometry of one new or changed triangle: terrain = strictly counter-clockwise in xy; general =
// non-degenerate and its normal not turned by 90 degrees or more against `before` (the triangle's
// corners before the operation) or, without `before`, against the original triangle t.
bool ProgressiveMesh::triangle_ok(uint32_t t, const std::array<uint32_t, 3>& after,
                                  const std::array<uint32_t, 3>* before) const {
    if (kind_ == SurfaceKind::terrain) {
        const Vec3 a = pos_of(after[0]), b = pos_of(after[1]), c = pos_of(after[2]);
        const double a2 = signed_area2_xy(a, b, c);
        if (a2 > kAreaEps * max_edge2_xy(a, b, c)) return true;
        return a2 > 0 && is_original_shape(t, after);
    }
    Vec3 nb;
    if (before) {
        const Vec3 pa = pos_of((*before)[0]), pb = pos_of((*before)[1]), pc = pos_of((*before)[2]);
        nb = cross(pb - pa, pc - pa);
    } else {
        const Triangle& o = orig_.triangles[t];
        const Vec3 pa = orig_.positions[o[0]], pb = orig_.positions[o[1]], pc = orig_.positions[o[2]];
        nb = cross(pb - pa, pc - pa);
    }
    return normal_ok(t, after, nb);
}

// General meshes: triangle t with corners `after` is not degenerate and faces the way `reference`
// does (or is the original triangle itself, which is valid whatever the reference says).
bool ProgressiveMesh::normal_ok(uint32_t t, const std::array<uint32_t, 3>& after, Vec3 reference) const {
    const Vec3 a = pos_of(after[0]), b = pos_of(after[1]), c = pos_of(after[2]);
    const Vec3 n = cross(b - a, c - a);
    const double n2 = dot(n, n);
    const double l2 = max_edge2(a, b, c);
    if (n2 > kAreaEps * kAreaEps * l2 * l2 && dot(n, reference) > 0) return true;
    return n2 > 0 && is_original_shape(t, after);
}

bool ProgressiveMesh::is_original_shape(uint32_t t, const std::array<uint32_t, 3>& after) const {
    const Triangle& o = orig_.triangles[t];
    return leaf_of(after[0]) == o[0] && leaf_of(after[1]) == o[1] && leaf_of(after[2]) == o[2];
}

// A split's edge-manifold and duplicate test around one child `centre` over the scratch triangles
// `tris` (indices into scratch_, each holding centre): each directed edge centre->x and x->centre
// at most once, and the two triangles on an edge centre-x must not share their third corner (that
// would be the same face twice). links = (#neighbours - #triangles): 0 for a closed fan, 1 for one open fan,
// more for a split fan. `fan` receives the table of this fan's neighbours and their count;
// neighbours also in the fan `prev` (null: none) are counted in fan.shared (a split's two fans:
// their union is the old one-ring).
// Two choices keep this cheap. The caller lists the fan's triangles, so no scan over the others
// mispredicts a branch on each (a split's children own every other star triangle, unpredictably).
// The neighbours go to a small open-addressing table in fan_slots_, not to per-node marks: a fan
// has a handful of neighbours and its table stays in L1, where the marks of ns_ (one entry per
// node) miss the cache on nearly every neighbour of an expansion.
const char* ProgressiveMesh::check_fan(uint32_t centre, std::span<const uint32_t> tris, int& links, FanCount& fan,
                                       const FanCount* prev) const {
    uint32_t bits = 4;  // at least four slots per triangle: each gives at most two neighbours
    while ((1u << bits) < 4 * tris.size()) ++bits;
    const uint32_t base = prev ? prev->base + (1u << prev->bits) : 0;
    if (fan_slots_.size() < base + (1u << bits)) fan_slots_.resize(base + (1u << bits));
    FanSlot* tab = fan_slots_.data() + base;
    std::fill_n(tab, 1u << bits, FanSlot{});
    const uint32_t mask = (1u << bits) - 1;
    int nverts = 0, shared = 0;
    const int ntris = int(tris.size());
    // the slot of x, claimed (and counted) on first sight
    auto slot = [&](uint32_t x) -> FanSlot& {
        for (uint32_t h = fan_hash(x, bits);; h = (h + 1) & mask) {
            if (tab[h].v == x) return tab[h];
            if (tab[h].v == kNone) {
                ++nverts;
                shared += prev && fan_holds(*prev, x);
                tab[h].v = x;
                return tab[h];
            }
        }
    };
    const char* why = nullptr;
    for (uint32_t k : tris) {
        const ScratchTri& st = scratch_[k];
        const int i = (st.c[1] == centre) + 2 * (st.c[2] == centre);  // without a branch: centre is a corner
        const uint32_t x = st.c[(i + 1) % 3], y = st.c[(i + 2) % 3];
        FanSlot& nx = slot(x);
        FanSlot& ny = slot(y);
        if (nx.out3 != kNone || ny.in3 != kNone) why = "non-manifold edge";
        // the triangle across edge centre-x (x->centre) must not have y as third corner, nor the
        // one across centre-y (centre->y) x: that would be the same face twice
        else if (nx.in3 == y || ny.out3 == x) why = "duplicate face";
        nx.out3 = y;
        ny.in3 = x;
        if (why) break;
    }
    links = nverts - ntris;
    fan = {base, bits, nverts, shared};
    return why;
}

bool ProgressiveMesh::fan_holds(const FanCount& fan, uint32_t x) const {
    const FanSlot* tab = fan_slots_.data() + fan.base;
    const uint32_t mask = (1u << fan.bits) - 1;
    for (uint32_t h = fan_hash(x, fan.bits);; h = (h + 1) & mask) {
        if (tab[h].v == x) return true;
        if (tab[h].v == kNone) return false;
    }
}

const char* ProgressiveMesh::check_collapse(uint32_t from, uint32_t to, uint32_t reuse, bool geometry, bool border_rule) const {
    const size_t nn = nodes_.size();
    if (from >= nn || to >= nn) return "no such node";
    if (from == to) return "same node";
    if (!visible_[from] || !visible_[to]) return "not visible";
    const auto sf = star(from), st = star(to);
    if (sf.empty() || st.empty()) return "isolated vertex";
    // the two stars' corners are scattered; their misses overlap when asked for together (as in check_expand)
    for (uint32_t t : sf) __builtin_prefetch(&cur_[t]);
    for (uint32_t t : st) __builtin_prefetch(&cur_[t]);
    // So do those of what the end of the check and apply_collapse read of the two nodes (records,
    // parents, places in the visible list): missed there, they took about a tenth of a QEM run's
    // time on the bunny (sampled).
    for (uint32_t v : {from, to}) {
        prefetch_node(v);
        __builtin_prefetch(&parent_[v]);
        __builtin_prefetch(&vis_pos_[v]);
    }
    ensure_scratch(nn + 1);
    // one-ring of `from` with the number of triangles on each edge from-x
    const uint32_t sa = next_stamp();
    size_t na = 0;  // distinct neighbours of `from`
    int ne = 0;
    // each triangle brings at most two new neighbours
    if (ring_a_.size() < 2 * sf.size()) ring_a_.resize(2 * sf.size());
    if (ring_b_.size() < 2 * st.size()) ring_b_.resize(2 * st.size());
    for (uint32_t t : sf) {
        const auto& cc = cur_[t];
        bool has_to = false;
        uint32_t third = kNone;
        for (uint32_t c : cc)
            if (c != from) {
                if (ns_[c].mark_a != sa) ns_[c].mark_a = sa, ns_[c].cnt_a = 0, ring_a_[na++] = c;
                if (ns_[c].cnt_a < 255) ++ns_[c].cnt_a;
                if (c == to) has_to = true;
                else third = c;
            }
        if (has_to) {
            if (ne >= 2) return "non-manifold edge";
            e_tris_[ne] = t;
            e_third_[ne] = third;
            ++ne;
        }
    }
    if (ne == 0) return "not adjacent";
    if (ne == 1) e_tris_[1] = e_third_[1] = kNone;
    if (geometry)  // the flip test reads from's neighbours' positions: their misses overlap to's walk
        for (size_t i = 0; i < na; ++i) prefetch_position(ring_a_[i]);
    for (int j = 0; j < ne; ++j) {  // apply_collapse records their position leaves and edits their stars
        prefetch_node(e_third_[j]);
        __builtin_prefetch(&stars_[e_third_[j]]);
    }
    if (ne == 2 && e_third_[0] == e_third_[1]) return "non-manifold edge";
    // link condition: the common neighbours of from and to are exactly the edge's third corners
    const uint32_t sb = next_stamp();
    size_t nb = 0;  // distinct neighbours of `to`
    int common = 0;
    for (uint32_t t : st)
        for (uint32_t c : cur_[t])
            if (c != to) {
                if (ns_[c].mark_b != sb) {
                    ns_[c].mark_b = sb, ns_[c].cnt_b = 0, ring_b_[nb++] = c;
                    if (c != from && ns_[c].mark_a == sa) ++common;
                }
                if (ns_[c].cnt_b < 255) ++ns_[c].cnt_b;
            }
    if (common != ne) return "link condition";
    ring_na_ = uint32_t(na), ring_nb_ = uint32_t(nb), ring_sb_ = sb;
    // Every edge lies on one or two triangles (the input is validated, every operation checks its
    // fans), so a star's neighbours number its triangles plus half its single-triangle edges: a
    // vertex has a border edge exactly when it has more neighbours than triangles.
    const bool from_border = na > sf.size(), to_border = nb > st.size();
    if (ne == 2 && from_border && to_border) return "interior edge between border vertices (would pinch)";
    if (border_rule && kind_ == SurfaceKind::terrain && from_border) {
        if (ne != 1) return "border vertex would leave the border";
        // the neighbours on a single triangle of the star are its border neighbours
        uint32_t border_nb[3] = {kNone, kNone, kNone};
        int nborder = 0;
        for (uint32_t t : sf)
            for (uint32_t c : cur_[t])
                if (c != from && ns_[c].cnt_a == 1) {
                    if (nborder < 3) border_nb[nborder] = c;
                    ++nborder;
                }
        if (nborder != 2) return "non-manifold border vertex";
        const uint32_t w = border_nb[0] == to ? border_nb[1] : border_nb[0];
        const Vec3 p = position(from), u = position(to) - p, v = position(w) - p;
        if (!(u.x * v.x + u.y * v.y < 0)) return "border vertex not on a straight border";
        // The new border edge w-to (or to-w) stands for the original border posts between its ends:
        // every one must lie within border_tol_ of it, so no post falls outside the mesh by more
        // (and the mesh reaches no farther beyond the data). The loop runs with the mesh on its
        // left; from -> to in a triangle of the star means the order w, from, to.
        bool forward = false;
        for (uint32_t t : sf)
            for (int i = 0; i < 3; ++i)
                if (cur_[t][i] == from && cur_[t][(i + 1) % 3] == to) forward = true;
        const uint32_t first = nodes_[forward ? w : to].position_leaf, last = nodes_[forward ? to : w].position_leaf;
        const uint32_t mid = nodes_[from].position_leaf;
        const Vec3 a = orig_.positions[first], d = orig_.positions[last] - a;
        const double len = std::sqrt(d.x * d.x + d.y * d.y);
        bool passed = false;
        uint32_t x = border_next_[first];
        for (size_t steps = 0; x != last; x = border_next_[x]) {
            if (x == kNone || ++steps > border_next_.size()) return "border chain broken";
            passed |= x == mid;
            const Vec3 e = orig_.positions[x] - a;
            if (!(std::abs(d.x * e.y - d.y * e.x) <= border_tol_ * len)) return "border vertex not on a straight border";
        }
        if (!passed) return "border chain broken";
    }
    if (reuse != kNone) {
        const auto& sd = nodes_[reuse].side;
        const bool same = (sd[0] == e_tris_[0] && sd[1] == e_tris_[1]) || (sd[0] == e_tris_[1] && sd[1] == e_tris_[0]);
        if (!same) return "the edge's triangles are not the node's side triangles";
    }
    for (int j = 0; j < ne; ++j) {
        const auto s3 = star(e_third_[j]);
        if (s3.size() <= 1) return "would isolate a vertex";
        __builtin_prefetch(s3.data());  // for star_remove in apply_collapse
    }
    if (sf.size() + st.size() == size_t(2 * ne)) return "would remove a component";

    const uint32_t q = reuse != kNone ? reuse : uint32_t(nn);
    q_id_ = q;
    q_leaf_ = nodes_[to].position_leaf;
    q_src_ = to;
    scratch_.resize(sf.size() + st.size());  // written in place: push_back does not inline here
    size_t ns = 0;
    const char* why = nullptr;
    // q's new fan needs no pass of its own (as check_fan makes for a split). Every operation keeps
    // each directed edge in at most one triangle and no face twice; with the link condition above,
    // a directed edge q-x twice would need x to be a third corner, whose edge triangle holds one of
    // the two. So only two faults remain:
    //  - the same face twice: from and to both on a triangle over the two third corners (the
    //    collapse of a tetrahedron);
    //  - more than one fan (links > 1, as in check_fan: neighbours minus triangles), counted from
    //    the two one-rings: na + nb - 2 - ne neighbours, less each third corner on no triangle but
    //    its edge triangle, and sf + st - 2 ne triangles.
    const uint32_t t0 = e_third_[0], t1 = ne == 2 ? e_third_[1] : kNone;
    const auto over_thirds = [&](const std::array<uint32_t, 3>& c) {
        return ne == 2 && (c[0] == t0 || c[1] == t0 || c[2] == t0) && (c[0] == t1 || c[1] == t1 || c[2] == t1);
    };
    bool twice_a = false, twice_b = false;
    for (uint32_t t : sf) {
        if (t == e_tris_[0] || t == e_tris_[1]) continue;
        ScratchTri& s = scratch_[ns++];
        s = {t, cur_[t], 0};
        twice_a |= over_thirds(s.c);
        s.c[corner_index(s.c, from)] = q;
    }
    for (uint32_t t : st) {
        if (t == e_tris_[0] || t == e_tris_[1]) continue;
        ScratchTri& s = scratch_[ns++];
        s = {t, cur_[t], 1};
        twice_b |= over_thirds(s.c);
        s.c[corner_index(s.c, to)] = q;
    }
    scratch_.resize(ns);
    int alone = 0;
    for (int j = 0; j < ne; ++j) alone += third_leaves_ring(e_third_[j]);
    const long links = long(na + nb) - 2 - ne - alone - long(ns);
    if (twice_a && twice_b) why = "duplicate face";
    else if (links > 1) why = "non-manifold vertex";
    if (!why && geometry)
        for (const ScratchTri& s : scratch_)
            if (s.kind == 0 && !triangle_ok(s.t, s.c, &cur_[s.t])) {
                why = "flips triangle";
                break;
            }
    q_id_ = kNone;
    return why;
}

// Walks up from `leaf` to the child of p whose subtree holds it (kNone if p is not an ancestor).
uint32_t ProgressiveMesh::down_to_child(uint32_t leaf, uint32_t p) const {
    uint32_t x = leaf;
    while (x != kNone && parent_[x] != p) x = parent_[x];
    return x;
}

const char* ProgressiveMesh::check_expand(uint32_t p, std::vector<uint32_t>* blockers, bool geometry) const {
    if (p >= nodes_.size()) return "no such node";
    if (!visible_[p]) return "not visible";
    if (is_leaf(p)) return "leaf";
    // A split reads a few dozen scattered cache lines (the star's triangles, their original
    // corners, the children's nodes and positions); asking for the independent ones up front lets
    // their misses overlap instead of queueing behind each loop's dependent loads.
    for (uint32_t t : star(p)) {
        __builtin_prefetch(&cur_[t]);
        __builtin_prefetch(&orig_.triangles[t]);
    }
    for (uint32_t sd : nodes_[p].side)
        if (sd != kNone) __builtin_prefetch(&orig_.triangles[sd]);
    const uint32_t a = nodes_[p].child[0], b = nodes_[p].child[1];
    __builtin_prefetch(&nodes_[a].leaf_box);
    __builtin_prefetch(&nodes_[b].leaf_box);
    __builtin_prefetch(&npos_[a]);
    __builtin_prefetch(&npos_[b]);
    if (parent_[a] != p || parent_[b] != p) return "children belong to another node";
    q_id_ = kNone;
    scratch_.clear();
    auto add_blockers = [&](const std::array<uint32_t, 3>& c) {
        if (blockers)
            for (uint32_t x : c)
                if (x != a && x != b && !is_leaf(x)) blockers->push_back(x);
    };
    // the star of p: each corner p goes to the child whose subtree holds the original corner. A
    // half-edge collapse put p where one child is: a triangle whose corner goes to that child keeps
    // its shape (kind 1) and needs no geometric test.
    const auto same_place = [](Vec3 u, Vec3 v) { return u.x == v.x && u.y == v.y && u.z == v.z; };
    const uint8_t kind_a = same_place(npos_[a], npos_[p]), kind_b = same_place(npos_[b], npos_[p]);
    // Which child holds the original corner: one look when it is a child itself, else the
    // children's leaf boxes when only one holds it (far from the leaves, the climb is the split's
    // main cost in random order), else the climb.
    const XYBox& box_a = nodes_[a].leaf_box;
    const XYBox& box_b = nodes_[b].leaf_box;
    const auto holds = [](const XYBox& x, Vec3 v) { return v.x >= x.min_x && v.x <= x.max_x && v.y >= x.min_y && v.y <= x.max_y; };
    const auto sp = star(p);
    const size_t nmax = sp.size() + 2;
    scratch_.resize(nmax);  // written in place: push_back does not inline here
    size_t ns = 0;
    uint32_t to_a = 0;  // star triangles whose corner p goes to a
    // the children's fans for check_fan: a's triangles from fan_tris_[0], b's from fan_tris_[nmax]
    if (fan_tris_.size() < 2 * nmax) fan_tris_.resize(2 * nmax);
    uint32_t* fan_a = fan_tris_.data();
    uint32_t* fan_b = fan_a + nmax;
    for (uint32_t t : sp) {
        ScratchTri& s = scratch_[ns++];
        s = {t, cur_[t], 0};
        const int i = corner_index(s.c, p);
        const uint32_t leaf = orig_.triangles[t][i];
        uint32_t c = parent_[leaf] == p ? leaf : kNone;
        if (c == kNone) {
            const Vec3 at = orig_.positions[leaf];
            const bool in_a = holds(box_a, at), in_b = holds(box_b, at);
            c = in_a != in_b ? (in_a ? a : b) : down_to_child(leaf, p);
        }
        if (c != a && c != b) return "broken collapse tree";
        s.c[i] = c;
        s.kind = c == a ? kind_a : kind_b;
        const bool in_b = c == b;
        (in_b ? fan_b : fan_a)[in_b ? ns - 1 - to_a : to_a] = uint32_t(ns - 1);
        to_a += !in_b;
    }
    const size_t nstar = ns;
    // A split that turns one of p's own triangles is refused before the side triangles' climbs:
    // in random order nine refusals in ten are such flips (bunny at 1 %). Gathering blockers
    // needs every reason, in the order below.
    const bool star_tested = geometry && !blockers;
    if (star_tested)
        for (size_t k = 0; k < nstar; ++k) {
            const ScratchTri& s = scratch_[k];
            if (s.kind == 0 && !triangle_ok(s.t, s.c, &cur_[s.t])) return "flips triangle";
        }
    // the side triangles revive, their third corner traced up to the cut (paper III.B, case (1))
    uint32_t rel[2] = {kNone, kNone};
    // General meshes: the normal each side triangle died with (see relevant()), when recorded and
    // asked for; otherwise it is compared with its original triangle.
    const bool use_record = geometry && kind_ == SurfaceKind::general && !sides_face_originals_;
    Vec3 side_normal[2];
    bool recorded[2] = {false, false};
    int nside = 0;
    for (int j = 0; j < 2; ++j) {
        const uint32_t sd = nodes_[p].side[j];
        if (sd == kNone) continue;
        if (alive_[sd]) return "side triangle already alive";
        ScratchTri& s = scratch_[ns++];
        s = {sd, {}, 2};
        int na = 0, nb = 0;
        uint32_t r = kNone;
        for (int i = 0; i < 3; ++i) {
            uint32_t x = orig_.triangles[sd][i];
            while (parent_[x] != p && !visible_[x]) x = parent_[x];
            s.c[i] = x;
            if (x == a) ++na;
            else if (x == b) ++nb;
            else r = x;
        }
        if (na != 1 || nb != 1) return "relevant vertex inside the split";
        if (use_record && relevant_[p][j] != kNone) {
            Vec3 died[3];
            for (int i = 0; i < 3; ++i)
                died[i] = s.c[i] == a || s.c[i] == b ? npos_[s.c[i]] : orig_.positions[relevant_[p][j]];
            side_normal[nside] = cross(died[1] - died[0], died[2] - died[0]);
            recorded[nside] = true;
        }
        rel[nside++] = r;
        fan_a[to_a + nside - 1] = fan_b[nstar - to_a + nside - 1] = uint32_t(ns - 1);
    }
    scratch_.resize(ns);
    // each star triangle holds one child, each side triangle both (apply_expand sizes their stars)
    split_size_ = {to_a + nside, uint32_t(nstar) - to_a + nside};
    if (nside == 0) return "no side triangle";
    if (nside == 2 && rel[0] == rel[1]) {
        if (blockers && !is_leaf(rel[0])) blockers->push_back(rel[0]);
        return "relevant vertices coincide";
    }
    const char* why = nullptr;
    int side_seen = 0;
    for (size_t k = star_tested ? nstar : 0; k < scratch_.size() && geometry; ++k) {
        const ScratchTri& s = scratch_[k];
        // A revived side triangle must face the way it did when it died, as a changed triangle must
        // face the way it does now: in exact reverse order every split is then legal again.
        if (s.kind == 1) continue;
        const bool ok = s.kind == 0              ? triangle_ok(s.t, s.c, &cur_[s.t])
                        : recorded[side_seen] ? normal_ok(s.t, s.c, side_normal[side_seen])
                                              : triangle_ok(s.t, s.c, nullptr);
        side_seen += s.kind == 2;
        if (!ok) {
            why = "flips triangle";
            if (!blockers) break;
            add_blockers(s.c);
        }
    }
    if (why) return why;
    int la = 0, lb = 0;
    FanCount fa, fb;
    const std::span<const uint32_t> tris_a(fan_tris_.data(), to_a + nside), tris_b(fan_tris_.data() + nmax, nstar - to_a + nside);
    why = check_fan(a, tris_a, la, fa, nullptr);
    if (!why) why = check_fan(b, tris_b, lb, fb, &fa);
    if (!why) {
        // links of p before = #neighbours - #triangles. Its neighbours are the two fans' union
        // without a and b (each in the other's fan) and without a relevant vertex that is no corner
        // of p's star. Counting them from the fans saves a third pass over p's one-ring.
        int np = fa.verts + fb.verts - fb.shared - 2;
        for (int j = 0; j < nside; ++j) {
            if (j == 1 && rel[1] == rel[0]) break;
            bool in_star = false;
            for (size_t k = 0; k < nstar && !in_star; ++k)
                in_star = corner_index(scratch_[k].c, rel[j]) >= 0;
            np -= !in_star;
        }
        const int links_p = np - int(nstar);
        if (la < 0 || lb < 0 || la > 1 || lb > 1 || la + lb != links_p + (nside == 1 ? 1 : 0))
            why = "split would not be a manifold fan";
    }
    if (why && blockers)
        for (const ScratchTri& s : scratch_) add_blockers(s.c);
    return why;
}

std::string ProgressiveMesh::why_not_collapse(uint32_t from, uint32_t to) const {
    const char* why = check_collapse(from, to, kNone, true, true);
    return why ? why : "";
}

std::string ProgressiveMesh::why_not_expand(uint32_t node) const {
    const char* why = check_expand(node, nullptr, true);
    return why ? why : "";
}

std::string ProgressiveMesh::why_not_recollapse(uint32_t p) const {
    if (p >= nodes_.size()) return "no such node";
    if (is_leaf(p)) return "leaf";
    if (visible_[p]) return "visible";
    const uint32_t a = nodes_[p].child[0], b = nodes_[p].child[1];
    if (parent_[a] != p || parent_[b] != p) return "children belong to another node";
    const char* why = check_collapse(a, b, p, true, true);
    return why ? why : "";
}

// ---------------------------------------------------------------- operations

void ProgressiveMesh::apply_collapse(uint32_t from, uint32_t to, uint32_t q) {
    const bool created = q == nodes_.size();
    if (created) {
        reserve_nodes(q + 2);
        nodes_.emplace_back();
        relevant_.push_back({kNone, kNone});
        parent_.push_back(kNone);
        npos_.push_back(npos_[to]);
        grow_node_arrays(nodes_.size() + 1);
    }
    CollapseNode& nq = nodes_[q];
    nq.child = {from, to};
    nq.position_leaf = nodes_[to].position_leaf;
    nq.side = e_tris_;
    if (created)  // a record is made once: a recollapse under the same id keeps it
        for (int j = 0; j < 2; ++j)
            relevant_[q][j] = e_tris_[j] == kNone ? kNone : nodes_[e_third_[j]].position_leaf;
    nq.leaf_box = box_union(nodes_[from].leaf_box, nodes_[to].leaf_box);
    nq.error = 0;
    err_valid_[q] = 0;
    for (int j = 0; j < 2; ++j) {
        const uint32_t t = e_tris_[j];
        if (t == kNone) continue;
        alive_[t] = 0;
        --face_count_;
        star_remove(e_third_[j], t);
        err_valid_[e_third_[j]] = 0;
    }
    const uint32_t n = uint32_t(scratch_.size());
    const uint32_t cap = 4u << size_class(n);
    const uint32_t off = pool_alloc(cap);
    uint32_t* dst = pool_.data() + off;
    for (uint32_t i = 0; i < n; ++i) {
        const ScratchTri& s = scratch_[i];
        cur_[s.t] = s.c;
        dst[i] = s.t;
        for (uint32_t c : s.c) err_valid_[c] = 0;
    }
    star_set(from, 0, 0, 0);
    star_set(to, 0, 0, 0);
    stars_[q] = {off, n, cap};
    if (created) {
        newest_ = q;
        newest_old_parents_ = {parent_[from], parent_[to]};
    } else if (q == newest_) {
        newest_ = kNone;  // closed again under its id: no longer a collapse just made (discard)
    }
    nodes_[from].parent = parent_[from] = q;
    nodes_[to].parent = parent_[to] = q;
    set_visible(from, false);
    set_visible(to, false);
    set_visible(q, true);
    --carrying_count_;
    ++collapse_ops_;
    if (journal_) journal(q, false, created);
}

void ProgressiveMesh::apply_expand(uint32_t p) {
    const uint32_t a = nodes_[p].child[0], b = nodes_[p].child[1];
    const auto [na, nb] = split_size_;
    const uint32_t capa = 4u << size_class(na), capb = 4u << size_class(nb);
    const uint32_t offa = pool_alloc(capa), offb = pool_alloc(capb);
    star_set(p, 0, 0, 0);
    stars_[a] = {offa, 0, capa};
    stars_[b] = {offb, 0, capb};
    for (const ScratchTri& s : scratch_) {
        cur_[s.t] = s.c;
        for (uint32_t c : s.c) {
            err_valid_[c] = 0;
            if (c == a) pool_[stars_[a].off + stars_[a].size++] = s.t;
            else if (c == b) pool_[stars_[b].off + stars_[b].size++] = s.t;
            else if (s.kind == 2) star_push(c, s.t);
        }
        if (s.kind == 2) {
            alive_[s.t] = 1;
            ++face_count_;
        }
    }
    set_visible(p, false);
    set_visible(a, true);
    set_visible(b, true);
    err_valid_[p] = 0;
    ++carrying_count_;
    ++expand_ops_;
    if (journal_) journal(p, true);
}

// scratch_ holds the corners of every triangle the operation left (the changed star); they span
// the changed area, since the star's outline does not move.
void ProgressiveMesh::journal(uint32_t node, bool expanded, bool created) {
    XYBox box{INFINITY, INFINITY, -INFINITY, -INFINITY};
    for (const ScratchTri& s : scratch_)
        for (uint32_t c : s.c) {
            const Vec3& p = npos_[c];
            box = {std::min(box.min_x, p.x), std::min(box.min_y, p.y), std::max(box.max_x, p.x), std::max(box.max_y, p.y)};
        }
    journal_->push_back({node, expanded, box, created});
}

void ProgressiveMesh::undo(std::vector<Change>& journal, size_t from) {
    std::vector<Change>* const saved = journal_;
    journal_ = nullptr;  // the undo is not journaled
    for (size_t i = journal.size(); i-- > from;) {
        const uint32_t p = journal[i].node;
        if (journal[i].expanded) {
            if (check_collapse(nodes_[p].child[0], nodes_[p].child[1], p, false, false)) {
                journal_ = saved;
                throw CorruptForest("progressive mesh: cannot undo the expansion of node " + std::to_string(p));
            }
            apply_collapse(nodes_[p].child[0], nodes_[p].child[1], p);
        } else {
            if (check_expand(p, nullptr, false)) {
                journal_ = saved;
                throw CorruptForest("progressive mesh: cannot undo the collapse into node " + std::to_string(p));
            }
            apply_expand(p);
            if (journal[i].created && is_discardable(p)) drop_newest();  // its entry goes with this undo
        }
    }
    journal.resize(std::min(journal.size(), from));
    journal_ = saved;
}

void ProgressiveMesh::leaves_in(const XYBox& region, std::vector<uint32_t>& out) const {
    out.clear();
    const int64_t nx = grid_nx_, ny = grid_ny_;
    const int64_t i0 = std::max<int64_t>(0, grid_cell((region.min_x - grid_x0_) * grid_inv_, -2, nx + 1));
    const int64_t i1 = std::min<int64_t>(nx - 1, grid_cell((region.max_x - grid_x0_) * grid_inv_, -2, nx + 1));
    const int64_t j0 = std::max<int64_t>(0, grid_cell((region.min_y - grid_y0_) * grid_inv_, -2, ny + 1));
    const int64_t j1 = std::min<int64_t>(ny - 1, grid_cell((region.max_y - grid_y0_) * grid_inv_, -2, ny + 1));
    for (int64_t j = j0; j <= j1; ++j)
        for (int64_t i = i0; i <= i1; ++i) {
            const size_t c = size_t(j) * grid_nx_ + size_t(i);
            for (uint32_t k = cell_off_[c]; k < cell_off_[c + 1]; ++k) {
                const uint32_t leaf = cell_leaves_[k];
                const Vec3& p = orig_.positions[leaf];
                if (p.x >= region.min_x && p.x <= region.max_x && p.y >= region.min_y && p.y <= region.max_y)
                    out.push_back(leaf);
            }
        }
}

void ProgressiveMesh::collapse_ring(uint32_t from, uint32_t to, CollapseRing& ring) const {
    ring.nodes.clear();
    // every neighbour of from or to but the third corners that leave it is on a triangle that stays
    for (uint32_t i = 0; i < ring_nb_; ++i) {
        const uint32_t c = ring_b_[i];
        if (c != from && !((c == e_third_[0] || c == e_third_[1]) && third_leaves_ring(c))) ring.nodes.push_back(c);
    }
    ring.kept = ring.nodes.size();
    for (uint32_t i = 0; i < ring_na_; ++i) {
        const uint32_t c = ring_a_[i];
        if (c != to && ns_[c].mark_b != ring_sb_) ring.nodes.push_back(c);
    }
}

uint32_t ProgressiveMesh::collapse(uint32_t from, uint32_t to, CollapseRing* ring) {
    if (check_collapse(from, to, kNone, true, true)) return kNone;
    if (ring) collapse_ring(from, to, *ring);
    const uint32_t q = uint32_t(nodes_.size());
    apply_collapse(from, to, q);
    return q;
}

bool ProgressiveMesh::recollapse(uint32_t p) {
    if (!why_not_recollapse(p).empty()) return false;
    apply_collapse(nodes_[p].child[0], nodes_[p].child[1], p);
    return true;
}

bool ProgressiveMesh::is_discardable(uint32_t q) const {
    if (q != newest_ || q + 1 != nodes_.size() || visible_[q] || parent_[q] != kNone) return false;
    for (uint32_t c : nodes_[q].child)
        if (!visible_[c] || parent_[c] != q) return false;
    return true;
}

void ProgressiveMesh::drop_newest() {
    const uint32_t q = newest_;
    const std::array<uint32_t, 2> ch = nodes_[q].child;
    for (int k = 0; k < 2; ++k) nodes_[ch[k]].parent = parent_[ch[k]] = newest_old_parents_[k];
    nodes_.pop_back();
    relevant_.pop_back();
    parent_.pop_back();
    npos_.pop_back();
    star_set(q, 0, 0, 0);
    err_valid_[q] = 0;
    forced_[q] = 0;
    vis_pos_[q] = kNone;
    newest_ = kNone;
}

bool ProgressiveMesh::discard(uint32_t q) {
    if (!is_discardable(q)) return false;
    if (journal_) {
        std::vector<Change>& j = *journal_;
        size_t at = j.size();
        for (size_t i = j.size(); i-- > 1 && i + 4 >= j.size();)
            if (j[i].node == q && j[i].expanded && j[i - 1].node == q && j[i - 1].created) {
                at = i - 1;
                break;
            }
        if (at == j.size()) return false;
        j.erase(j.begin() + at, j.begin() + at + 2);
    }
    drop_newest();
    return true;
}

bool ProgressiveMesh::expand(uint32_t node) {
    if (check_expand(node, nullptr, true)) return false;
    apply_expand(node);
    return true;
}

bool ProgressiveMesh::force_expand(uint32_t node) {
    if (!check_expand(node, nullptr, true)) {
        apply_expand(node);
        return true;
    }
    if (node >= nodes_.size() || !visible_[node] || is_leaf(node)) return false;
    return expand_transaction(node);
}

// Hoppe's force_vsplit, made transactional: expand `node` with the topological checks only, then
// keep expanding (a) the blockers named by a topological refusal and (b) the collapse points on
// every triangle that is geometrically bad (flipped, degenerate) until no bad triangle is left.
// Intermediate states may be geometrically invalid, but only the final state is ever observed:
// when the work bound is hit or no progress is possible the expansions are undone (re-collapsed
// in reverse order under the same ids). This always makes progress: a triangle whose corners are
// all original vertices is an original triangle and is valid.
bool ProgressiveMesh::expand_transaction(uint32_t node) {
    if (tx_flag_.size() < cur_.size()) {
        tx_flag_.resize(cur_.size(), 0);
        tx_start_.resize(cur_.size());
    }
    std::vector<uint32_t> stack{node}, log, blockers, touched;
    size_t budget = kTxBudget, nbad = 0;
    bool ok = true;
    for (;;) {
        while (ok && !stack.empty()) {
            const uint32_t x = stack.back();
            if (!visible_[x] || is_leaf(x)) {
                stack.pop_back();
                continue;
            }
            if (budget-- == 0 || stack.size() > kTxBudget) {
                ok = false;
                break;
            }
            ++tx_attempts_;
            blockers.clear();
            if (check_expand(x, &blockers, false)) {
                size_t pushed = 0;
                for (uint32_t b : blockers)
                    if (b != x && visible_[b] && !is_leaf(b)) stack.push_back(b), ++pushed;
                if (!pushed) ok = false;
                continue;
            }
            for (const ScratchTri& st : scratch_)
                if (!(tx_flag_[st.t] & 1)) {
                    tx_flag_[st.t] = st.kind == 2 ? 1 | 4 : 1;  // 4: compare with the original triangle
                    tx_start_[st.t] = cur_[st.t];
                    touched.push_back(st.t);
                }
            apply_expand(x);  // leaves scratch_ as it was
            log.push_back(x);
            stack.pop_back();
            for (const ScratchTri& st : scratch_) {
                const uint8_t f = tx_flag_[st.t];
                const bool good = triangle_ok(st.t, st.c, (f & 4) ? nullptr : &tx_start_[st.t]);
                if (good && (f & 2)) tx_flag_[st.t] &= uint8_t(~2), --nbad;
                if (!good && !(f & 2)) tx_flag_[st.t] |= 2, ++nbad;
            }
        }
        if (!ok || nbad == 0) break;
        for (uint32_t t : touched)
            if (tx_flag_[t] & 2)
                for (uint32_t c : cur_[t])
                    if (!is_leaf(c)) stack.push_back(c);
        if (stack.empty()) {
            ok = false;
            break;
        }
    }
    if (!ok) {
        for (auto it = log.rbegin(); it != log.rend(); ++it) {
            const uint32_t p = *it;
            if (check_collapse(nodes_[p].child[0], nodes_[p].child[1], p, false, false))
                throw CorruptForest("progressive mesh: cannot undo the expansion of node " + std::to_string(p) + " (corrupt forest)");
            apply_collapse(nodes_[p].child[0], nodes_[p].child[1], p);
        }
    } else {
        for (uint32_t x : log)
            if (x != node && !forced_[x]) forced_[x] = 1, forced_list_.push_back(x);
    }
    for (uint32_t t : touched) tx_flag_[t] = 0;
    return ok;
}

// ---------------------------------------------------------------- collapse error ET(v)

double ProgressiveMesh::collapse_error(uint32_t v) {
    if (v >= nodes_.size() || is_leaf(v)) return 0;
    if (err_valid_[v]) return nodes_[v].error;
    const double e = compute_error(v);
    nodes_[v].error = float(e);
    err_valid_[v] = 1;
    return e;
}

double ProgressiveMesh::compute_error(uint32_t v) {
    const auto st = star(v);
    if (st.empty()) return 0;
    tmp2_.assign(st.begin(), st.end());
    tmp_.clear();
    tmp_.push_back(v);
    double err = 0;
    while (!tmp_.empty()) {
        const uint32_t x = tmp_.back();
        tmp_.pop_back();
        if (!is_leaf(x)) {  // descend only along owned children (the tree below the cut)
            for (uint32_t c : nodes_[x].child)
                if (nodes_[c].parent == x) tmp_.push_back(c);
            continue;
        }
        const Vec3 p = orig_.positions[x];
        if (kind_ == SurfaceKind::terrain) {
            double best_in = -INFINITY, dz = 0;
            for (uint32_t t : tmp2_) {
                const Vec3 a = position(cur_[t][0]), b = position(cur_[t][1]), c = position(cur_[t][2]);
                const double area = signed_area2_xy(a, b, c);
                if (!(area > 0)) continue;
                const double l0 = signed_area2_xy(b, c, p) / area, l1 = signed_area2_xy(c, a, p) / area;
                const double l2 = 1 - l0 - l1;
                const double inside = std::min({l0, l1, l2});  // >= 0 inside; the least negative is nearest
                if (inside > best_in) {
                    best_in = inside;
                    dz = std::abs(l0 * a.z + l1 * b.z + l2 * c.z - p.z);
                }
                if (inside >= 0) break;
            }
            err = std::max(err, dz);
        } else {
            double d = INFINITY;
            for (uint32_t t : tmp2_)
                d = std::min(d, point_triangle_distance(p, position(cur_[t][0]), position(cur_[t][1]), position(cur_[t][2])));
            err = std::max(err, d);
        }
    }
    return err;
}

// ---------------------------------------------------------------- selective refinement

// Visible nodes (distinct) that represent the leaves in the grid cells of `region` grown by a cell.
void ProgressiveMesh::collect_region(const XYBox& region, std::vector<uint32_t>& out) {
    out.clear();
    // Clamped two cells beyond the grid on either side: a region that far out stays empty after
    // growing by one cell, as without the clamp.
    const int64_t nx = grid_nx_, ny = grid_ny_;
    const int64_t i0 = std::max<int64_t>(0, grid_cell((region.min_x - grid_x0_) * grid_inv_, -2, nx + 1) - 1);
    const int64_t i1 = std::min<int64_t>(nx - 1, grid_cell((region.max_x - grid_x0_) * grid_inv_, -2, nx + 1) + 1);
    const int64_t j0 = std::max<int64_t>(0, grid_cell((region.min_y - grid_y0_) * grid_inv_, -2, ny + 1) - 1);
    const int64_t j1 = std::min<int64_t>(ny - 1, grid_cell((region.max_y - grid_y0_) * grid_inv_, -2, ny + 1) + 1);
    if (i0 > i1 || j0 > j1) return;
    ensure_scratch(nodes_.size() + 1);
    const uint32_t s = next_stamp();
    for (int64_t j = j0; j <= j1; ++j)
        for (int64_t i = i0; i <= i1; ++i) {
            const size_t c = size_t(j) * grid_nx_ + size_t(i);
            for (uint32_t k = cell_off_[c]; k < cell_off_[c + 1]; ++k) {
                const uint32_t r = representative(cell_leaves_[k]);
                if (r != kNone && ns_[r].mark_b != s) {
                    ns_[r].mark_b = s;
                    out.push_back(r);
                }
            }
        }
}

size_t ProgressiveMesh::refine(const XYBox& region, double max_error) {
    const size_t start = expand_ops_;
    // Work bound for the whole call: a valid forest needs a few expansion attempts per node it
    // opens; a corrupt one (a loaded file whose records pass every check yet keep blocking each
    // other) could otherwise spend a transaction budget per node on every pass (55 s for 4,096
    // vertices, found by fuzzing).
    const size_t attempt_limit = tx_attempts_ + kTxBudget + 16 * nodes_.size();
    std::vector<uint32_t> work;
    for (int pass = 0; pass < 64 && tx_attempts_ <= attempt_limit; ++pass) {
        const size_t before = expand_ops_;
        collect_region(region, work);
        while (!work.empty() && tx_attempts_ <= attempt_limit) {
            const uint32_t v = work.back();
            work.pop_back();
            if (!visible_[v] || is_leaf(v) || !nodes_[v].leaf_box.intersects(region)) continue;
            if (max_error > 0 && collapse_error(v) <= max_error) continue;
            if (force_expand(v)) {
                work.push_back(nodes_[v].child[0]);
                work.push_back(nodes_[v].child[1]);
            }
        }
        if (expand_ops_ == before) break;
    }
    return expand_ops_ - start;
}

size_t ProgressiveMesh::coarsen(const XYBox& region, double max_error) {
    size_t ops = 0;
    std::vector<uint32_t> vis, work, retry, nb;
    const double limit = std::max(max_error, 0.0);
    auto candidate = [&](uint32_t p) {
        if (p == kNone || p >= nodes_.size() || visible_[p] || is_leaf(p)) return false;
        const uint32_t a = nodes_[p].child[0], b = nodes_[p].child[1];
        return visible_[a] && visible_[b] && nodes_[a].parent == p && nodes_[b].parent == p;
    };
    auto wanted = [&](uint32_t p) { return candidate(p) && (forced_[p] || nodes_[p].leaf_box.intersects(region)); };
    for (int pass = 0; pass < 64; ++pass) {
        size_t pass_ops = 0;
        collect_region(region, vis);
        work.clear();
        for (uint32_t v : vis)
            if (wanted(nodes_[v].parent)) work.push_back(nodes_[v].parent);
        for (uint32_t p : retry)
            if (wanted(p)) work.push_back(p);
        retry.clear();
        // the nodes force_expand opened to make room, wherever they are
        size_t keep = 0;
        for (uint32_t p : forced_list_)
            if (p < nodes_.size() && forced_[p] && !visible_[p]) {
                forced_list_[keep++] = p;
                if (wanted(p)) work.push_back(p);
            }
        forced_list_.resize(keep);
        std::sort(work.begin(), work.end());
        work.erase(std::unique(work.begin(), work.end()), work.end());
        while (!work.empty()) {
            const uint32_t p = work.back();
            work.pop_back();
            if (!wanted(p)) continue;
            if (!recollapse(p)) {
                retry.push_back(p);
                continue;
            }
            if (collapse_error(p) > limit && expand(p)) continue;
            ++pass_ops;
            forced_[p] = 0;
            if (wanted(nodes_[p].parent)) work.push_back(nodes_[p].parent);
            // neighbours opened up by refine (inside the region or forced to make room) close again
            neighbours(p, nb);
            for (uint32_t y : nb)
                if (wanted(nodes_[y].parent)) work.push_back(nodes_[y].parent);
        }
        std::sort(retry.begin(), retry.end());
        retry.erase(std::unique(retry.begin(), retry.end()), retry.end());
        if (pass_ops == 0 && !retry.empty()) pass_ops = coarsen_transaction(retry, region, limit);
        ops += pass_ops;
        if (pass_ops == 0) break;
    }
    return ops;
}

// The mirror of expand_transaction for coarsen, one candidate at a time: recollapse it checking
// topology (and the terrain border rule) only; while triangles are flipped or degenerate,
// recollapse the wanted parents of their corners too. If that does not end in a valid mesh within a
// small bound, undo it all in exact reverse order (always legal). Returns the recollapses kept.
size_t ProgressiveMesh::coarsen_transaction(const std::vector<uint32_t>& candidates, const XYBox& region, double limit) {
    if (tx_flag_.size() < cur_.size()) {
        tx_flag_.resize(cur_.size(), 0);
        tx_start_.resize(cur_.size());
    }
    auto wanted = [&](uint32_t p) {
        if (p == kNone || p >= nodes_.size() || visible_[p] || is_leaf(p)) return false;
        const uint32_t a = nodes_[p].child[0], b = nodes_[p].child[1];
        return visible_[a] && visible_[b] && nodes_[a].parent == p && nodes_[b].parent == p &&
               (forced_[p] || nodes_[p].leaf_box.intersects(region));
    };
    std::vector<uint32_t> stack, log, touched, nb;
    size_t kept = 0;
    for (uint32_t cand : candidates) {
        if (!wanted(cand)) continue;
        stack.assign(1, cand);
        log.clear();
        touched.clear();
        size_t nbad = 0, budget = 1024;
        auto touch = [&](uint32_t t) {
            if (!(tx_flag_[t] & 1)) {
                tx_flag_[t] = 1;
                tx_start_[t] = cur_[t];
                touched.push_back(t);
            }
        };
        auto evaluate = [&](uint32_t t) {
            const bool good = !alive_[t] || triangle_ok(t, cur_[t], &tx_start_[t]);
            const uint8_t f = tx_flag_[t];
            if (good && (f & 2)) tx_flag_[t] &= uint8_t(~2), --nbad;
            if (!good && !(f & 2)) tx_flag_[t] |= 2, ++nbad;
        };
        bool ok = false;
        while (budget) {
            while (!stack.empty() && budget) {
                const uint32_t p = stack.back();
                stack.pop_back();
                --budget;
                if (!wanted(p)) continue;
                if (check_collapse(nodes_[p].child[0], nodes_[p].child[1], p, false, true)) {
                    // topologically blocked (e.g. link condition): try again after the neighbours close
                    if (stack.size() > 4096) continue;
                    const size_t before = stack.size();
                    for (uint32_t c : nodes_[p].child) {
                        neighbours(c, nb);
                        for (uint32_t y : nb)
                            if (wanted(parent_[y]) && parent_[y] != p) stack.push_back(parent_[y]);
                    }
                    if (stack.size() > before) stack.insert(stack.begin() + before, p);
                    continue;
                }
                for (const ScratchTri& st : scratch_) touch(st.t);
                for (uint32_t t : e_tris_)
                    if (t != kNone) touch(t);
                apply_collapse(nodes_[p].child[0], nodes_[p].child[1], p);
                log.push_back(p);
                for (const ScratchTri& st : scratch_) evaluate(st.t);
                for (uint32_t t : nodes_[p].side)
                    if (t != kNone) evaluate(t);
                if (nbad == 0) break;
            }
            if (log.empty()) break;
            if (nbad == 0) {
                ok = true;
                break;
            }
            for (uint32_t t : touched)
                if (tx_flag_[t] & 2)
                    for (uint32_t c : cur_[t]) {
                        if (wanted(parent_[c])) stack.push_back(parent_[c]);
                        neighbours(c, nb);
                        for (uint32_t y : nb)
                            if (wanted(parent_[y])) stack.push_back(parent_[y]);
                    }
            if (stack.empty()) break;
        }
        if (ok && limit < INFINITY)
            for (uint32_t p : log)
                if (visible_[p] && collapse_error(p) > limit) ok = false;
        if (!ok)
            for (auto it = log.rbegin(); it != log.rend(); ++it) {
                if (check_expand(*it, nullptr, false)) throw CorruptForest("progressive mesh: cannot undo a collapse (corrupt forest)");
                apply_expand(*it);
            }
        else
            for (uint32_t p : log) forced_[p] = 0;
        if (ok) kept += log.size();
        for (uint32_t t : touched) tx_flag_[t] = 0;
    }
    return kept;
}

// ---------------------------------------------------------------- persistence

namespace {

constexpr char kMagic[4] = {'T', 'L', 'P', 'M'};
// Version 2 adds each node's recorded relevant vertices (relevant()); version 1 files
// still load, their nodes without a record.
constexpr uint32_t kVersion = 2;
constexpr size_t kHeader = 4 + 4 + 4 + 4 + 4 + 4;  // magic, version, kind, #vertices, #triangles, #nodes
constexpr size_t kNodeBytesV1 = 4 * 6 + 4 + 8 * 4;
constexpr size_t kNodeBytes = kNodeBytesV1 + 4 * 2;

struct Writer {
    std::vector<unsigned char> buf;
    template <class T>
    void put(T v) {
        unsigned char b[sizeof(T)];
        std::memcpy(b, &v, sizeof(T));
        buf.insert(buf.end(), b, b + sizeof(T));
    }
};

struct Reader {
    const unsigned char* p;
    size_t left;
    template <class T>
    T get() {
        if (left < sizeof(T)) throw std::runtime_error("truncated progressive mesh file");
        T v;
        std::memcpy(&v, p, sizeof(T));
        p += sizeof(T);
        left -= sizeof(T);
        return v;
    }
};

}  // namespace

// The order save() writes and compact() applies. Leaves keep their ids (they are the original
// vertices, in the input's order). Dead nodes are dropped: a node is dead when a child of it (or
// of a node below it) names another parent (an annealing move created it, the move was undone, it
// was expanded again, and a later collapse took the child); recollapse refuses such a node for
// good, so it carries nothing, and a live node whose parent is dead becomes a root. The live
// collapse nodes follow tree by tree, each tree in post-order (children before their parent, as
// load() requires), the trees sorted by the Morton code of their leaf box's centre. Ids given in
// collapse order scatter the nodes of one area over the whole forest; in this order a box touches
// a few runs of consecutive ids (see docs/benchmarks.md, box refine). Returns the live count.
uint32_t ProgressiveMesh::forest_order(std::vector<uint32_t>& renumber, std::vector<uint32_t>& order) const {
    const uint32_t nn = uint32_t(nodes_.size()), nv = uint32_t(orig_.positions.size());
    std::vector<uint8_t> live(nn, 1);
    for (uint32_t id = nv; id < nn; ++id)
        for (uint32_t c : nodes_[id].child)
            if (nodes_[c].parent != id || !live[c]) live[id] = 0;
    XYBox all = nv ? point_box(orig_.positions[0]) : XYBox{0, 0, 0, 0};
    for (const Vec3& p : orig_.positions) all = box_union(all, point_box(p));
    const double sx = 65535.0 / std::max(all.max_x - all.min_x, 1e-300);
    const double sy = 65535.0 / std::max(all.max_y - all.min_y, 1e-300);
    auto spread = [](uint32_t v) {  // 16 bits to the even bit positions of 32
        v = (v | (v << 8)) & 0x00FF00FFu;
        v = (v | (v << 4)) & 0x0F0F0F0Fu;
        v = (v | (v << 2)) & 0x33333333u;
        return (v | (v << 1)) & 0x55555555u;
    };
    // A loaded file's leaf boxes are not checked for finiteness: NaN and out-of-range values must
    // not reach the integer conversion (undefined behaviour). NaN and below 0 -> 0.
    auto cell = [](double t) { return t > 0 ? (t < 65535.0 ? uint32_t(t) : 65535u) : 0u; };
    std::vector<std::pair<uint32_t, uint32_t>> roots;  // (Morton code, node)
    for (uint32_t id = nv; id < nn; ++id) {
        const uint32_t p = nodes_[id].parent;
        if (!live[id] || (p != kNone && live[p])) continue;
        const XYBox& b = nodes_[id].leaf_box;
        const double cx = ((b.min_x + b.max_x) / 2 - all.min_x) * sx, cy = ((b.min_y + b.max_y) / 2 - all.min_y) * sy;
        roots.push_back({spread(cell(cx)) | (spread(cell(cy)) << 1), id});
    }
    std::sort(roots.begin(), roots.end());
    renumber.assign(nn, kNone);
    order.clear();
    for (uint32_t l = 0; l < nv; ++l) renumber[l] = l, order.push_back(l);
    std::vector<std::pair<uint32_t, bool>> stack;
    for (const auto& [code, root] : roots) {
        stack.push_back({root, false});
        while (!stack.empty()) {
            const auto [x, done] = stack.back();
            stack.pop_back();
            if (done) {
                renumber[x] = uint32_t(order.size());
                order.push_back(x);
                continue;
            }
            stack.push_back({x, true});
            for (int k = 1; k >= 0; --k)
                if (!is_leaf(nodes_[x].child[k])) stack.push_back({nodes_[x].child[k], false});
        }
    }
    return uint32_t(order.size());
}

void ProgressiveMesh::compact() {
    if (journal_) throw std::logic_error("progressive mesh: compact() while a journal is set (its node ids would go stale)");
    std::vector<uint32_t> renumber, order;
    const uint32_t kept = forest_order(renumber, order);
    auto link = [&](uint32_t x) { return x == kNone ? kNone : renumber[x]; };
    std::vector<CollapseNode> nodes(kept);
    std::vector<uint8_t> vis(kept), err(kept), forced(kept);
    std::vector<std::array<uint32_t, 2>> rel(kept);
    for (uint32_t k = 0; k < kept; ++k) {
        const uint32_t o = order[k];
        nodes[k] = nodes_[o];
        rel[k] = relevant_[o];
        nodes[k].parent = link(nodes_[o].parent);
        nodes[k].child = {link(nodes_[o].child[0]), link(nodes_[o].child[1])};
        vis[k] = visible_[o];
        err[k] = err_valid_[o];
        forced[k] = forced_[o];
    }
    // copied into the old vectors so that they keep the capacity reserve_nodes() gave them
    nodes_.assign(nodes.begin(), nodes.end());
    relevant_.assign(rel.begin(), rel.end());
    visible_.assign(vis.begin(), vis.end());
    vis_pos_.assign(kept, kNone);
    stars_.assign(kept, StarRef{});
    err_valid_.assign(kept, 0);
    forced_.assign(forced.begin(), forced.end());
    newest_ = kNone;  // ids renumbered
    rebuild_from_cut();
    std::copy(err.begin(), err.end(), err_valid_.begin());  // the same stars: cached errors still hold
    forced_list_.clear();
    for (uint32_t k = 0; k < kept; ++k)
        if (forced_[k]) forced_list_.push_back(k);
}

void ProgressiveMesh::save(const std::string& path) const {
    // In forest_order(): the file holds only live nodes (the loader checks that links agree both
    // ways), children before their parents, each tree's nodes together.
    std::vector<uint32_t> renumber, order;
    const uint32_t kept = forest_order(renumber, order);
    auto link = [&](uint32_t x) { return x == kNone ? kNone : renumber[x]; };  // a dead parent: kNone

    Writer w;
    w.buf.assign(kMagic, kMagic + 4);  // (insert after reserve trips a false -Wstringop-overflow in g++ 12)
    w.buf.reserve(kHeader + orig_.positions.size() * 24 + orig_.triangles.size() * 12 + size_t(kept) * (kNodeBytes + 1) + 4);
    w.put<uint32_t>(kVersion);
    w.put<uint32_t>(uint32_t(kind_));
    w.put<uint32_t>(uint32_t(orig_.positions.size()));
    w.put<uint32_t>(uint32_t(orig_.triangles.size()));
    w.put<uint32_t>(kept);
    for (const Vec3& p : orig_.positions) w.put(p.x), w.put(p.y), w.put(p.z);
    for (const Triangle& t : orig_.triangles) w.put(t[0]), w.put(t[1]), w.put(t[2]);
    for (uint32_t id : order) {
        const CollapseNode& n = nodes_[id];
        w.put(link(n.parent)), w.put(link(n.child[0])), w.put(link(n.child[1])), w.put(n.position_leaf);
        w.put(n.side[0]), w.put(n.side[1]), w.put(n.error);
        w.put(n.leaf_box.min_x), w.put(n.leaf_box.min_y), w.put(n.leaf_box.max_x), w.put(n.leaf_box.max_y);
        w.put(relevant_[id][0]), w.put(relevant_[id][1]);
    }
    for (uint32_t id : order) w.buf.push_back(visible_[id] ? 1 : 0);
    const uint32_t crc = uint32_t(crc32(0L, w.buf.data(), uInt(w.buf.size())));
    w.put(crc);
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    if (!f) throw std::runtime_error("cannot write progressive mesh file " + path);
    f.write(reinterpret_cast<const char*>(w.buf.data()), std::streamsize(w.buf.size()));
    if (!f) throw std::runtime_error("error writing progressive mesh file " + path);
}

ProgressiveMesh ProgressiveMesh::load(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    if (!f) throw std::runtime_error("cannot open progressive mesh file " + path);
    std::vector<unsigned char> buf((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    const std::string where = path + ": ";
    if (buf.size() < 4 || std::memcmp(buf.data(), kMagic, 4) != 0)
        throw std::runtime_error(where + (buf.size() < 4 ? "truncated progressive mesh file" : "not a progressive mesh file (bad magic)"));
    Reader r{buf.data() + 4, buf.size() - 4};
    try {
        const uint32_t version = r.get<uint32_t>();
        if (version != 1 && version != kVersion)
            throw std::runtime_error("unsupported progressive mesh file version " + std::to_string(version));
        const size_t node_bytes = version == 1 ? kNodeBytesV1 : kNodeBytes;
        const uint32_t kind = r.get<uint32_t>();
        if (kind > 1) throw std::runtime_error("bad surface kind " + std::to_string(kind));
        const uint64_t nv = r.get<uint32_t>(), nt = r.get<uint32_t>(), nn = r.get<uint32_t>();
        const uint64_t expect = kHeader + nv * 24 + nt * 12 + nn * (node_bytes + 1) + 4;
        if (buf.size() < expect) throw std::runtime_error("truncated progressive mesh file");
        if (buf.size() > expect) throw std::runtime_error("trailing bytes after the progressive mesh");
        const uint32_t stored = [&] {
            uint32_t c;
            std::memcpy(&c, buf.data() + buf.size() - 4, 4);
            return c;
        }();
        if (uint32_t(crc32(0L, buf.data(), uInt(buf.size() - 4))) != stored)
            throw std::runtime_error("bad checksum (corrupt progressive mesh file)");
        if (nn < nv || nv >= kNone / 2 || nt >= kNone) throw std::runtime_error("bad node count");
        ProgressiveMesh pm;
        pm.kind_ = SurfaceKind(kind);
        pm.orig_.positions.resize(nv);
        for (Vec3& p : pm.orig_.positions) {
            p.x = r.get<double>(), p.y = r.get<double>(), p.z = r.get<double>();
            if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
                throw std::runtime_error("non-finite vertex coordinate");
        }
        pm.orig_.triangles.resize(nt);
        for (Triangle& t : pm.orig_.triangles)
            for (uint32_t& c : t) {
                c = r.get<uint32_t>();
                if (c >= nv) throw std::runtime_error("triangle vertex index out of range");
            }
        const std::string bad = validate_manifold(pm.orig_);
        if (!bad.empty()) throw std::runtime_error("original mesh is not an oriented manifold: " + bad);
        pm.nodes_.resize(nn);
        pm.relevant_.assign(nn, {kNone, kNone});
        for (uint64_t id = 0; id < nn; ++id) {
            CollapseNode& n = pm.nodes_[id];
            n.parent = r.get<uint32_t>(), n.child[0] = r.get<uint32_t>(), n.child[1] = r.get<uint32_t>();
            n.position_leaf = r.get<uint32_t>(), n.side[0] = r.get<uint32_t>(), n.side[1] = r.get<uint32_t>();
            n.error = r.get<float>();
            n.leaf_box.min_x = r.get<double>(), n.leaf_box.min_y = r.get<double>();
            n.leaf_box.max_x = r.get<double>(), n.leaf_box.max_y = r.get<double>();
            auto& rel = pm.relevant_[id];
            if (version >= 2) rel[0] = r.get<uint32_t>(), rel[1] = r.get<uint32_t>();
            const std::string at = "node " + std::to_string(id) + ": ";
            for (int j = 0; j < 2; ++j)
                if (rel[j] != kNone && (rel[j] >= nv || n.side[j] == kNone))
                    throw std::runtime_error(at + "relevant vertex out of range");
            if (n.parent != kNone && (n.parent >= nn || n.parent <= id)) throw std::runtime_error(at + "bad parent");
            if (n.position_leaf >= nv) throw std::runtime_error(at + "position leaf out of range");
            if (id < nv) {
                if (n.child[0] != kNone || n.child[1] != kNone || n.position_leaf != id || n.side[0] != kNone ||
                    n.side[1] != kNone)
                    throw std::runtime_error(at + "bad leaf record");
            } else {
                if (n.child[0] >= id || n.child[1] >= id || n.child[0] == n.child[1])
                    throw std::runtime_error(at + "bad children");
                if (n.position_leaf != pm.nodes_[n.child[1]].position_leaf)
                    throw std::runtime_error(at + "position does not follow child[1]");
                if (n.side[0] == kNone || (n.side[0] >= nt) || (n.side[1] != kNone && n.side[1] >= nt))
                    throw std::runtime_error(at + "side triangle out of range");
            }
        }
        // Parent and child links must agree both ways; the cut and every undo walk the forest in
        // both directions, and a one-sided link makes an expansion impossible to take back.
        for (uint64_t id = nv; id < nn; ++id)
            for (uint32_t c : pm.nodes_[id].child)
                if (pm.nodes_[c].parent != id)
                    throw std::runtime_error("node " + std::to_string(id) + ": child " + std::to_string(c) +
                                             " names another parent");
        for (uint64_t id = 0; id < nn; ++id) {
            const uint32_t p = pm.nodes_[id].parent;
            if (p != kNone && pm.nodes_[p].child[0] != id && pm.nodes_[p].child[1] != id)
                throw std::runtime_error("node " + std::to_string(id) + ": parent " + std::to_string(p) +
                                         " does not list it as a child");
        }
        // Leaf boxes are exactly what the collapses made (region queries and check_expand's choice
        // of child rely on them); children come before their parent, so one pass in id order.
        const auto same_box = [](const XYBox& x, const XYBox& y) {
            return x.min_x == y.min_x && x.min_y == y.min_y && x.max_x == y.max_x && x.max_y == y.max_y;
        };
        for (uint64_t id = 0; id < nn; ++id) {
            const CollapseNode& n = pm.nodes_[id];
            const XYBox want = id < nv ? point_box(pm.orig_.positions[id])
                                       : box_union(pm.nodes_[n.child[0]].leaf_box, pm.nodes_[n.child[1]].leaf_box);
            if (!same_box(n.leaf_box, want)) throw std::runtime_error("node " + std::to_string(id) + ": bad leaf box");
        }
        // A node's side triangles are the ones its collapse removed: each has one original corner
        // under child[0], one under child[1] and one outside the node's tree, and no triangle dies
        // twice. (An expansion rebuilds them from this record; a wrong one makes a split that its
        // collapse cannot take back.) Subtrees as intervals of a depth-first leaf numbering make
        // each test O(1).
        {
            std::vector<uint32_t> lo(nn), hi(nn);
            std::vector<std::pair<uint32_t, bool>> stack;
            uint32_t next = 0;
            for (uint64_t root = 0; root < nn; ++root) {
                if (pm.nodes_[root].parent != kNone) continue;
                stack.push_back({uint32_t(root), false});
                while (!stack.empty()) {
                    const auto [x, done] = stack.back();
                    stack.pop_back();
                    const CollapseNode& n = pm.nodes_[x];
                    if (x < nv) {
                        lo[x] = hi[x] = next++;
                    } else if (done) {
                        lo[x] = std::min(lo[n.child[0]], lo[n.child[1]]);
                        hi[x] = std::max(hi[n.child[0]], hi[n.child[1]]);
                    } else {
                        stack.push_back({x, true});
                        stack.push_back({n.child[0], false});
                        stack.push_back({n.child[1], false});
                    }
                }
            }
            auto under = [&](uint32_t leaf, uint32_t node) { return lo[node] <= lo[leaf] && lo[leaf] <= hi[node]; };
            std::vector<uint8_t> died(nt, 0);
            for (uint64_t id = nv; id < nn; ++id) {
                const CollapseNode& n = pm.nodes_[id];
                for (uint32_t sd : n.side) {
                    if (sd == kNone) continue;
                    int in0 = 0, in1 = 0, outside = 0;
                    for (uint32_t l : pm.orig_.triangles[sd]) {
                        in0 += under(l, n.child[0]);
                        in1 += under(l, n.child[1]);
                        outside += !under(l, uint32_t(id));
                    }
                    if (in0 != 1 || in1 != 1 || outside != 1 || died[sd]++)
                        throw std::runtime_error("node " + std::to_string(id) + ": side triangle " + std::to_string(sd) +
                                                 " is not one its collapse removed");
                }
            }
        }
        pm.visible_.resize(nn);
        for (uint64_t id = 0; id < nn; ++id) {
            const uint8_t b = r.get<uint8_t>();
            if (b > 1) throw std::runtime_error("bad visibility flag");
            pm.visible_[id] = b;
        }
        pm.rebuild_from_cut();
        const Mesh current = pm.current_mesh();
        const std::string cut = validate_manifold(current);
        if (!cut.empty()) throw std::runtime_error("inconsistent cut: current mesh " + cut);
        // A terrain never holds a triangle with xy area <= 0 (SurfaceKind::terrain); refine and
        // coarsen rely on it, and a file that breaks it only wastes their expansion budget.
        if (pm.kind_ == SurfaceKind::terrain && (count_non_ccw_xy(pm.orig_) || count_non_ccw_xy(current)))
            throw std::runtime_error("terrain mesh has triangles that are not counter-clockwise in xy");
        pm.build_grid();
        pm.build_border();
        pm.newest_ = kNone;  // a loaded forest's nodes are recorded ones, never to be discarded
        return pm;
    } catch (const std::runtime_error& e) {
        throw std::runtime_error(where + e.what());
    }
}

}  // namespace terrain
