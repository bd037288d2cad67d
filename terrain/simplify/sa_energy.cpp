// Incremental two-sided sample energy of a progressive mesh against its original (see sa_energy.h).
#include "terrain/simplify/sa_energy.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "terrain/mesh/distance.h"

namespace terrain {

namespace {

// Squared distance from p to triangle abc: Ericson, Real-Time Collision Detection 5.1.5, without
// the square root and the normal (the hot loop of both directions). Degenerate triangles, where
// the barycentric denominator vanishes, go to the general routine.
double sq_dist(Vec3 p, Vec3 a, Vec3 b, Vec3 c) {
    const Vec3 ab = b - a, ac = c - a, ap = p - a;
    const double d1 = dot(ab, ap), d2 = dot(ac, ap);
    if (d1 <= 0 && d2 <= 0) return dot(ap, ap);
    const Vec3 bp = p - b;
    const double d3 = dot(ab, bp), d4 = dot(ac, bp);
    if (d3 >= 0 && d4 <= d3) return dot(bp, bp);
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) {
        const Vec3 q = ap - ab * (d1 / (d1 - d3));
        return dot(q, q);
    }
    const Vec3 cp = p - c;
    const double d5 = dot(ab, cp), d6 = dot(ac, cp);
    if (d6 >= 0 && d5 <= d6) return dot(cp, cp);
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) {
        const Vec3 q = ap - ac * (d2 / (d2 - d6));
        return dot(q, q);
    }
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
        const Vec3 q = bp - (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
        return dot(q, q);
    }
    const double sum = va + vb + vc;
    if (!(std::abs(sum) > 0)) {
        const double d = point_triangle_distance(p, a, b, c);
        return d * d;
    }
    const double denom = 1.0 / sum;
    const Vec3 q = ap - ab * (vb * denom) - ac * (vc * denom);
    return dot(q, q);
}

// A post is held by a triangle when its smallest xy barycentric coordinate there is at least this:
// a post on an edge (grid posts along a long border edge) can read a hair below 0 in both
// triangles. The from-scratch build and the update must use the same bound, or they disagree.
constexpr double kHeld = -1e-9;

void csr(size_t n, const std::vector<std::pair<uint32_t, uint32_t>>& pairs, std::vector<uint32_t>& start,
         std::vector<uint32_t>& items) {
    start.assign(n + 1, 0);
    for (const auto& [k, v] : pairs) ++start[k + 1];
    for (size_t i = 0; i < n; ++i) start[i + 1] += start[i];
    items.resize(pairs.size());
    std::vector<uint32_t> fill(start.begin(), start.end() - 1);
    for (const auto& [k, v] : pairs) items[fill[k]++] = v;
}

}  // namespace

SaEnergy::SaEnergy(const ProgressiveMesh& pm, const SaEnergyOptions& options) : pm_(pm), o_(options) {
    if (!(o_.power >= 1)) throw std::invalid_argument("sa energy: the power mean needs p >= 1");
    if (!(o_.forward_weight > 0) || !std::isfinite(o_.forward_weight))
        throw std::invalid_argument("sa energy: forward_weight must be a positive number");
    if (o_.backward_level < 0 || o_.backward_level > 32)
        throw std::invalid_argument("sa energy: backward_level must be in 1..32 (0: by surface kind)");
    const Mesh& m = pm.original();
    terrain_ = pm.kind() == SurfaceKind::terrain;
    if (o_.backward_level == 0) o_.backward_level = terrain_ ? 8 : 4;
    nv_ = uint32_t(m.positions.size());
    nt_ = uint32_t(m.triangles.size());
    double diag = m.bounds().diagonal();
    if (!(diag > 0) || !std::isfinite(diag)) diag = 1;
    scale2_ = diag * diag;
    half_p_ = o_.power / 2;
    int_half_p_ = (half_p_ == std::floor(half_p_) && half_p_ >= 1 && half_p_ <= 32) ? int(half_p_) : -1;
    fw2_ = o_.forward_weight * o_.forward_weight;
    fwp_ = std::pow(o_.forward_weight, o_.power);

    std::vector<std::pair<uint32_t, uint32_t>> pairs;
    pairs.reserve(6 * m.triangles.size());
    for (const Triangle& t : m.triangles)
        for (int i = 0; i < 3; ++i) {
            pairs.push_back({t[i], t[(i + 1) % 3]});
            pairs.push_back({t[(i + 1) % 3], t[i]});
        }
    std::sort(pairs.begin(), pairs.end());
    pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
    csr(nv_, pairs, vv_start_, vv_);
    pairs.clear();
    for (uint32_t t = 0; t < nt_; ++t)
        for (uint32_t v : m.triangles[t]) pairs.push_back({v, t});
    csr(nv_, pairs, vt_start_, vt_);
    ocentre_.resize(nt_);
    oradius_.resize(nt_);
    for (uint32_t t = 0; t < nt_; ++t) {
        const Vec3 a = m.positions[m.triangles[t][0]], b = m.positions[m.triangles[t][1]], c = m.positions[m.triangles[t][2]];
        ocentre_[t] = (a + b + c) * (1.0 / 3);
        const Vec3 da = a - ocentre_[t], db = b - ocentre_[t], dc = c - ocentre_[t];
        // a hair larger than the farthest corner, so that rounding never culls a triangle that counts
        oradius_[t] = std::sqrt(std::max({dot(da, da), dot(db, db), dot(dc, dc)})) * (1 + 1e-12);
    }
    tt_.assign(nt_, {kNone, kNone, kNone});
    for (uint32_t t = 0; t < nt_; ++t)
        for (int i = 0; i < 3; ++i) {
            const uint32_t u = m.triangles[t][i], w = m.triangles[t][(i + 1) % 3];
            // the triangle holding the reversed edge w -> u (a manifold has at most one)
            for (uint32_t k = vt_start_[w]; k < vt_start_[w + 1]; ++k) {
                const Triangle& o = m.triangles[vt_[k]];
                for (int j = 0; j < 3; ++j)
                    if (o[j] == w && o[(j + 1) % 3] == u) tt_[t][i] = vt_[k];
            }
        }

    const int n = o_.backward_level;
    // Rows in alternating direction: consecutive samples are grid neighbours, so each walk starts
    // where the previous one ended (see backward_of).
    for (int i = 0; i <= n; ++i)
        for (int jj = 0; i + jj <= n; ++jj) {
            const int j = i % 2 == 0 ? jj : n - i - jj;
            const int k = n - i - j;
            if (i == n || j == n || k == n) continue;  // corners: original vertices, distance 0
            bary_.push_back({double(k) / n, double(i) / n, double(j) / n});
        }
    if (bary_.empty()) bary_.push_back({1.0 / 3, 1.0 / 3, 1.0 / 3});  // level 1 and 2 have no inner point: centroid

    leaf_d2_.assign(nv_, 0);
    leaf_arg_.assign(nv_, kNone);
    img_.assign(nt_, {kNone, kNone, kNone});
    fwd_slots_ = terrain_ ? nt_ : nv_;
    if (terrain_) {
        head_.assign(nt_, kNone);
        next_.assign(nv_, kNone);
    }
    seg_n_ = 1;
    while (seg_n_ < size_t(fwd_slots_) + nt_) seg_n_ *= 2;
    seg_max_.assign(2 * seg_n_, 0);
    seg_sum_.assign(2 * seg_n_, 0);
    changed_mark_.assign(nt_, 0);
    recompute_all();
}

double SaEnergy::to_term(double d2) const {
    const double x = d2 / scale2_;
    if (int_half_p_ > 0) {
        double r = 1, b = x;
        for (int e = int_half_p_; e; e >>= 1, b *= b)
            if (e & 1) r *= b;
        return r;
    }
    return std::pow(x, half_p_);
}

void SaEnergy::fill_geo(uint32_t t, TriGeo& g) const {
    const auto c = pm_.current_triangle(t);
    g.a = pm_.position(c[0]);
    g.b = pm_.position(c[1]);
    g.c = pm_.position(c[2]);
    g.centre = (g.a + g.b + g.c) * (1.0 / 3);
    const Vec3 da = g.a - g.centre, db = g.b - g.centre, dc = g.c - g.centre;
    g.radius = std::sqrt(std::max({dot(da, da), dot(db, db), dot(dc, dc)})) * (1 + 1e-12);
}

// general: squared 3D distance; terrain: squared vertical distance to the triangle's plane, with
// `inside` = the smallest xy barycentric coordinate (>= 0 when the triangle holds p in xy).
double SaEnergy::leaf_value(Vec3 p, const TriGeo& g, double& inside) const {
    ++work_;
    if (!terrain_) return sq_dist(p, g.a, g.b, g.c);
    const double area = signed_area2_xy(g.a, g.b, g.c);
    if (!(area > 0)) {
        inside = -INFINITY;
        return INFINITY;
    }
    const double l0 = signed_area2_xy(g.b, g.c, p) / area, l1 = signed_area2_xy(g.c, g.a, p) / area;
    const double l2 = 1 - l0 - l1;
    inside = std::min({l0, l1, l2});
    const double dz = l0 * g.a.z + l1 * g.b.z + l2 * g.c.z - p.z;
    return dz * dz;
}

void SaEnergy::collect_leaves(uint32_t v) {
    leaves_.clear();
    stack_.assign(1, v);
    while (!stack_.empty()) {
        const uint32_t x = stack_.back();
        stack_.pop_back();
        if (pm_.is_leaf(x)) {
            leaves_.push_back(x);
            continue;
        }
        const CollapseNode& nd = pm_.node(x);
        // child[1] last so that it is visited first: any fixed order will do, it only has to be
        // the same for the incremental and the from-scratch sums.
        for (uint32_t c : nd.child)
            if (c != kNone && pm_.node(c).parent == x) stack_.push_back(c);
    }
}

void SaEnergy::set_leaf(uint32_t l, double d2, uint32_t a) {
    if (leaf_d2_[l] == d2 && leaf_arg_[l] == a) return;
    if (recording_) log_.push_back({Kind::leaf, l, leaf_d2_[l], double(leaf_arg_[l]), {}});
    leaf_d2_[l] = d2;
    leaf_arg_[l] = a;
}

void SaEnergy::set_slot(uint32_t slot, double max2, double sum) {
    size_t i = seg_n_ + slot;
    if (seg_max_[i] == max2 && seg_sum_[i] == sum) return;
    if (recording_) log_.push_back({Kind::slot, slot, seg_max_[i], seg_sum_[i], {}});
    seg_max_[i] = max2;
    seg_sum_[i] = sum;
    for (i /= 2; i >= 1; i /= 2) {
        seg_max_[i] = std::max(seg_max_[2 * i], seg_max_[2 * i + 1]);
        seg_sum_[i] = seg_sum_[2 * i] + seg_sum_[2 * i + 1];
    }
}

// Descent over edge-adjacent original triangles from `at` while a neighbour is closer to s.
double SaEnergy::descend(Vec3 s, uint32_t at, double r) const {
    const Mesh& m = pm_.original();
    for (size_t step = 0; at != kNone && step < nt_; ++step) {
        uint32_t next = kNone;
        const double d = std::sqrt(r);
        for (uint32_t u : tt_[at]) {
            if (u == kNone) continue;
            const Vec3 e = s - ocentre_[u];
            const double reach = oradius_[u] + d;
            if (dot(e, e) >= reach * reach) continue;
            const Triangle& t = m.triangles[u];
            const double d2 = sq_dist(s, m.positions[t[0]], m.positions[t[1]], m.positions[t[2]]);
            if (d2 < r) r = d2, next = u;
        }
        if (next == kNone) break;
        at = next;
    }
    return r;
}

// Distance of sample s to the original surface, an upper bound found locally: (1) the original
// triangle `home` whose image the sample's triangle is (its corners lie in the trees of the
// current corners, so it is on the piece of original surface the triangle stands for; at the
// original mesh it holds the sample: distance 0); (2) a greedy descent over the original vertex
// graph towards s, from the nearest of home's corners and the current corners' position leaves,
// then the triangles around the vertex reached and a descent across their edges (the nearest
// vertex need not be a corner of the nearest triangle). The vertex walk moves one edge per step
// for a handful of point distances, which is why it does the long way and triangles the last bit.
double SaEnergy::walk(Vec3 s, const uint32_t* seeds, int nseeds, uint32_t home, uint32_t& reached) const {
    const Mesh& m = pm_.original();
    const Triangle& h = m.triangles[home];
    const double dh = sq_dist(s, m.positions[h[0]], m.positions[h[1]], m.positions[h[2]]);
    uint32_t v = seeds[0];
    double dv = INFINITY;
    for (int i = 0; i < nseeds; ++i) {
        const Vec3 d = s - m.positions[seeds[i]];
        const double di = dot(d, d);
        if (di < dv) dv = di, v = seeds[i];
    }
    for (size_t step = 0; step < nv_; ++step) {
        uint32_t best = v;
        for (uint32_t k = vv_start_[v]; k < vv_start_[v + 1]; ++k) {
            const uint32_t u = vv_[k];
            const Vec3 e = s - m.positions[u];
            const double du = dot(e, e);
            if (du < dv) dv = du, best = u;
        }
        if (best == v) break;
        v = best;
    }
    reached = v;
    if (!(dh > 0)) return dh;
    double r = std::min(dv, dh);
    uint32_t at = kNone;
    double d = std::sqrt(r);
    for (uint32_t k = vt_start_[v]; k < vt_start_[v + 1]; ++k) {
        const uint32_t u = vt_[k];
        const Vec3 e = s - ocentre_[u];
        const double reach = oradius_[u] + d;
        if (dot(e, e) >= reach * reach) continue;  // its bounding sphere is farther than the best
        const Triangle& t = m.triangles[u];
        const double d2 = sq_dist(s, m.positions[t[0]], m.positions[t[1]], m.positions[t[2]]);
        if (d2 < r) r = d2, at = u, d = std::sqrt(r);
    }
    return at == kNone ? r : descend(s, at, r);
}

void SaEnergy::backward_of(uint32_t t, double& max2, double& sum) const {
    max2 = 0;
    sum = 0;
    if (!pm_.is_alive(t)) return;
    const auto c = pm_.current_triangle(t);
    work_ += bary_.size();
    const Vec3 a = pm_.position(c[0]), b = pm_.position(c[1]), d = pm_.position(c[2]);
    const Triangle& h = pm_.original().triangles[t];
    const uint32_t seeds[6] = {pm_.node(c[0]).position_leaf, pm_.node(c[1]).position_leaf,
                               pm_.node(c[2]).position_leaf, h[0], h[1], h[2]};
    uint32_t reached = kNone;
    for (const auto& w : bary_) {
        const Vec3 s = a * w[0] + b * w[1] + d * w[2];
        // the first sample starts from the nearest corner, each next one where the previous ended
        const double d2 = reached == kNone ? walk(s, seeds, 6, t, reached) : walk(s, &reached, 1, t, reached);
        max2 = std::max(max2, d2);
        sum += to_term(d2);
    }
}

void SaEnergy::recompute_all() {
    const bool rec = recording_;
    recording_ = false;
    std::fill(seg_max_.begin(), seg_max_.end(), 0.0);
    std::fill(seg_sum_.begin(), seg_sum_.end(), 0.0);
    std::fill(leaf_d2_.begin(), leaf_d2_.end(), 0.0);
    std::fill(leaf_arg_.begin(), leaf_arg_.end(), kNone);
    for (uint32_t t = 0; t < nt_; ++t) {
        if (!pm_.is_alive(t)) {
            img_[t] = {kNone, kNone, kNone};
            continue;
        }
        const auto c = pm_.current_triangle(t);
        img_[t] = {pm_.node(c[0]).position_leaf, pm_.node(c[1]).position_leaf, pm_.node(c[2]).position_leaf};
        double mx, sm;
        backward_of(t, mx, sm);
        seg_max_[seg_n_ + fwd_slots_ + t] = mx;
        seg_sum_[seg_n_ + fwd_slots_ + t] = sm;
    }
    if (++epoch_ == 0) {
        std::fill(changed_mark_.begin(), changed_mark_.end(), 0);
        epoch_ = 1;
    }
    if (terrain_) {
        std::fill(head_.begin(), head_.end(), kNone);
        std::fill(next_.begin(), next_.end(), kNone);
        // Each post goes to the alive triangle that holds it most deeply in xy (as locate() picks),
        // found by scanning the posts in every triangle's xy box through the region grid (a post
        // is hit by each box that covers it: a few on a fine cut, more under long coarse triangles),
        // where a walk per post from its representative costs rings that grow with the collapsed
        // area (blanca's 16.9 k-triangle level: 4.3 s walking, 0.12 s scanning). A post no triangle holds (none in a valid TIN) walks.
        // (The bucket update after an operation keeps the first holder; ties only arise on shared
        // edges, where both triangles give the post the same height.)
        const Mesh& m = pm_.original();
        std::vector<double> depth(nv_, -INFINITY);
        std::vector<uint32_t> in_box;
        for (uint32_t t = 0; t < nt_; ++t) {
            if (!pm_.is_alive(t)) continue;
            TriGeo g;
            fill_geo(t, g);
            const XYBox box{std::min({g.a.x, g.b.x, g.c.x}), std::min({g.a.y, g.b.y, g.c.y}),
                            std::max({g.a.x, g.b.x, g.c.x}), std::max({g.a.y, g.b.y, g.c.y})};
            pm_.leaves_in(box, in_box);
            for (uint32_t l : in_box) {
                double inside = 0;
                leaf_value(m.positions[l], g, inside);
                if (inside > depth[l]) depth[l] = inside, leaf_arg_[l] = t;
            }
        }
        // Posts in increasing id order, each pushed to the front of its bucket.
        for (uint32_t l = 0; l < nv_; ++l) {
            if (!(depth[l] >= kHeld)) leaf_arg_[l] = outside_triangle(l);
            const uint32_t t = leaf_arg_[l];
            if (t == kNone) continue;
            next_[l] = head_[t];
            head_[t] = l;
        }
        for (uint32_t t = 0; t < nt_; ++t)
            if (pm_.is_alive(t)) bucket_slot(t);
    } else {
        // Every visible node in full; nothing is marked changed, and no leaf has a valid argument yet.
        std::vector<uint32_t> all(pm_.visible_nodes().begin(), pm_.visible_nodes().end());
        std::sort(all.begin(), all.end());
        update_nodes(all, {});
    }
    for (size_t i = seg_n_ - 1; i >= 1; --i) {
        seg_max_[i] = std::max(seg_max_[2 * i], seg_max_[2 * i + 1]);
        seg_sum_[i] = seg_sum_[2 * i] + seg_sum_[2 * i + 1];
    }
    recording_ = rec;
    log_.clear();
    held_valid_ = false;  // the log that led back to a checkpoint is gone
    move_mark_ = 0;
}

// Forward values of the trees of `full` (every leaf checked unless the shortcut below applies) and
// `partial` (visible nodes whose tree is unchanged but whose star lost, gained or changed triangles).
// Shortcut (exact): a leaf whose attaining triangle is unchanged and still in the node's star keeps
// its value unless one of the changed triangles of the star is closer (terrain: unless it is no
// longer held in xy by its triangle, in which case its value is recomputed). This holds because
// every unchanged triangle of the new star was in the leaf's old star (one operation at a time).
void SaEnergy::update_nodes(const std::vector<uint32_t>& full, const std::vector<uint32_t>& partial) {
    for (int pass = 0; pass < 2; ++pass) {
        const std::vector<uint32_t>& list = pass == 0 ? full : partial;
        for (uint32_t w : list) {
            const auto star = pm_.star(w);
            geo_.resize(star.size());
            ctr2_.resize(star.size());
            geo_id_.assign(star.begin(), star.end());
            cgeo_.clear();
            cgeo_id_.clear();
            for (size_t i = 0; i < star.size(); ++i) {
                fill_geo(star[i], geo_[i]);
                if (changed_mark_[star[i]] == epoch_) {
                    cgeo_.push_back(geo_[i]);
                    cgeo_id_.push_back(star[i]);
                }
            }
            collect_leaves(w);
            visited_ += leaves_.size();
            const Mesh& m = pm_.original();
            double mx = 0, sm = 0;
            for (uint32_t l : leaves_) {
                const Vec3 p = m.positions[l];
                double d2 = leaf_d2_[l];
                uint32_t arg = leaf_arg_[l];
                bool fullscan = arg == kNone || changed_mark_[arg] == epoch_ || !pm_.is_alive(arg);
                if (!fullscan) {
                    const auto c = pm_.current_triangle(arg);
                    fullscan = c[0] != w && c[1] != w && c[2] != w;
                }
                if (!fullscan && terrain_) {
                    // Held in xy by an unchanged triangle: no other triangle can hold it (a TIN does
                    // not overlap itself), so the value stands. Otherwise look again.
                    TriGeo g;
                    fill_geo(arg, g);
                    double inside = 0;
                    leaf_value(p, g, inside);
                    fullscan = !(inside >= 0);
                } else if (!fullscan) {
                    const double d = std::sqrt(d2);
                    for (size_t i = 0; i < cgeo_.size(); ++i) {
                        const TriGeo& g = cgeo_[i];
                        const Vec3 e = p - g.centre;
                        const double r = g.radius + d;
                        if (dot(e, e) > r * r) continue;
                        double inside = 0;
                        const double v = leaf_value(p, g, inside);
                        if (v < d2) d2 = v, arg = cgeo_id_[i];
                    }
                }
                if (fullscan) {
                    if (geo_.empty()) {
                        d2 = 0;
                        arg = kNone;
                    } else if (terrain_) {
                        double best_in = -INFINITY;
                        d2 = 0;
                        arg = kNone;
                        for (size_t i = 0; i < geo_.size(); ++i) {
                            double inside = 0;
                            const double v = leaf_value(p, geo_[i], inside);
                            if (inside > best_in) best_in = inside, d2 = v, arg = geo_id_[i];
                            if (inside >= 0) break;
                        }
                        if (arg == kNone) d2 = 0;
                    } else {
                        // The triangle with the nearest centre first; then only the triangles
                        // whose bounding sphere comes closer than the best so far.
                        size_t first = 0;
                        double e_first = INFINITY;
                        for (size_t i = 0; i < geo_.size(); ++i) {
                            const Vec3 e = p - geo_[i].centre;
                            ctr2_[i] = dot(e, e);
                            if (ctr2_[i] < e_first) e_first = ctr2_[i], first = i;
                        }
                        double inside = 0;
                        d2 = leaf_value(p, geo_[first], inside);
                        arg = geo_id_[first];
                        double d = std::sqrt(d2);
                        for (size_t i = 0; i < geo_.size(); ++i) {
                            if (i == first) continue;
                            const double r = geo_[i].radius + d;
                            if (ctr2_[i] > r * r) continue;
                            const double v = leaf_value(p, geo_[i], inside);
                            if (v < d2) d2 = v, arg = geo_id_[i], d = std::sqrt(d2);
                        }
                    }
                }
                set_leaf(l, d2, arg);
                mx = std::max(mx, d2);
                sm += to_term(d2);
            }
            set_slot(pm_.node(w).position_leaf, fw2_ * mx, fwp_ * sm);
        }
    }
}

void SaEnergy::update(const uint32_t* full, size_t nfull, const uint32_t* removed, size_t nremoved, uint32_t side_node) {
    if (++epoch_ == 0) {
        std::fill(changed_mark_.begin(), changed_mark_.end(), 0);
        epoch_ = 1;
    }
    nodes_full_.clear();
    for (size_t i = 0; i < nfull; ++i)
        if (pm_.is_visible(full[i])) nodes_full_.push_back(full[i]);
    // Candidate triangles: the stars of the new nodes, and the side triangles of side_node (dead
    // after a collapse, alive after an expansion: then they are in the stars already).
    cand_.clear();
    for (uint32_t v : nodes_full_)
        for (uint32_t t : pm_.star(v)) cand_.push_back(t);
    for (uint32_t t : pm_.node(side_node).side)
        if (t != kNone) cand_.push_back(t);
    std::sort(cand_.begin(), cand_.end());
    cand_.erase(std::unique(cand_.begin(), cand_.end()), cand_.end());
    nodes_partial_.clear();
    changed_.clear();
    for (uint32_t t : cand_) {
        std::array<uint32_t, 3> now{kNone, kNone, kNone};
        const bool alive = pm_.is_alive(t);
        if (alive) {
            const auto c = pm_.current_triangle(t);
            now = {pm_.node(c[0]).position_leaf, pm_.node(c[1]).position_leaf, pm_.node(c[2]).position_leaf};
        }
        if (now == img_[t]) continue;
        changed_mark_[t] = epoch_;
        changed_.push_back(t);
        if (recording_) log_.push_back({Kind::img, t, 0, 0, img_[t]});
        for (uint32_t l : img_[t])
            if (l != kNone) nodes_partial_.push_back(pm_.representative(l));
        img_[t] = now;
        if (alive)
            for (uint32_t c : pm_.current_triangle(t)) nodes_partial_.push_back(c);
        double mx, sm;
        backward_of(t, mx, sm);
        set_slot(fwd_slots_ + t, mx, sm);
    }
    if (terrain_) {
        update_buckets();
        return;
    }
    std::sort(nodes_partial_.begin(), nodes_partial_.end());
    nodes_partial_.erase(std::unique(nodes_partial_.begin(), nodes_partial_.end()), nodes_partial_.end());
    nodes_partial_.erase(std::remove_if(nodes_partial_.begin(), nodes_partial_.end(),
                                        [&](uint32_t v) {
                                            return !pm_.is_visible(v) ||
                                                   std::find(nodes_full_.begin(), nodes_full_.end(), v) != nodes_full_.end();
                                        }),
                         nodes_partial_.end());
    // Slots of nodes that left the cut, unless a visible node now carries the same position.
    for (size_t i = 0; i < nremoved; ++i) {
        const uint32_t l = pm_.node(removed[i]).position_leaf;
        const uint32_t owner = pm_.representative(l);
        if (owner == kNone || pm_.node(owner).position_leaf != l) set_slot(l, 0, 0);
    }
    update_nodes(nodes_full_, nodes_partial_);
}

void SaEnergy::set_head(uint32_t t, uint32_t l) {
    if (head_[t] == l) return;
    if (recording_) log_.push_back({Kind::head, t, double(head_[t]), 0, {}});
    head_[t] = l;
}

void SaEnergy::set_next(uint32_t l, uint32_t n) {
    if (next_[l] == n) return;
    if (recording_) log_.push_back({Kind::next, l, double(next_[l]), 0, {}});
    next_[l] = n;
}

// The triangle that measures post `leaf` when no current triangle holds it in xy, by one rule for
// the from-scratch build and the update (so that both give the post the same value):
//  - a post that is a current vertex: a triangle of its star (distance 0);
//  - an original border post: the triangle of the current border edge that stands for it (the
//    original border walked forward to the first post that is a current vertex r, then the
//    border edge into r), so a post cut off by a simplified border is measured on the plane of
//    the triangle whose edge cut it off;
//  - any other post (off the border but within the tolerance of a border chord, which scattered
//    data allows): locate(). Such a post can keep a triangle that a from-scratch build would not
//    pick after a sliver next to it changes (no test of ours reaches one: grid posts stand a
//    whole cell inside the border).
uint32_t SaEnergy::outside_triangle(uint32_t leaf) {
    // the visible node standing at post l with at least one triangle, or kNone
    auto vertex_at = [&](uint32_t l) {
        const uint32_t v = pm_.representative(l);
        return v != kNone && pm_.node(v).position_leaf == l && !pm_.star(v).empty() ? v : kNone;
    };
    if (const uint32_t v = vertex_at(leaf); v != kNone) return pm_.star(v)[0];
    uint32_t r = pm_.border_successor(leaf);
    for (size_t steps = 0; r != kNone && r != leaf && steps < nv_; ++steps, r = pm_.border_successor(r)) {
        const uint32_t v = vertex_at(r);
        if (v == kNone) continue;
        for (uint32_t t : pm_.star(v)) {
            const auto c = pm_.current_triangle(t);
            for (int i = 0; i < 3; ++i)
                if (c[i] == v && pm_.triangle_across(t, c[(i + 2) % 3], v) == kNone) return t;
        }
        break;  // r is a vertex of no border edge: not a border this post stands on
    }
    return locate(leaf);
}

// A current triangle holding post `leaf` in xy: the star of its representative first, then rings
// around it (a post can lie in a triangle its own tree does not touch), the least-outside one when
// rounding leaves it in none. Only for posts no triangle holds (outside_triangle()).
uint32_t SaEnergy::locate(uint32_t leaf) {
    const Vec3 p = pm_.original().positions[leaf];
    uint32_t best = kNone;
    double best_in = -INFINITY;
    leaves_.assign(1, pm_.representative(leaf));  // the nodes of the current ring
    std::vector<uint32_t> seen = leaves_, ring;
    for (int depth = 0; depth < 64 && !leaves_.empty(); ++depth) {
        std::vector<uint32_t> next_ring;
        bool closer = false;
        for (uint32_t v : leaves_) {
            for (uint32_t t : pm_.star(v)) {
                TriGeo g;
                fill_geo(t, g);
                double inside = 0;
                leaf_value(p, g, inside);
                if (inside > best_in) best_in = inside, best = t, closer = true;
            }
            pm_.neighbours(v, ring);
            for (uint32_t w : ring)
                if (std::find(seen.begin(), seen.end(), w) == seen.end()) seen.push_back(w), next_ring.push_back(w);
        }
        // Held; or a ring that came no closer: the post lies outside the mesh (a border post
        // within the border tolerance, progressive_mesh.h), and the nearest triangle is the best
        // so far (the rings only go farther from it).
        if (best_in >= 0 || (!closer && best != kNone)) break;
        leaves_ = std::move(next_ring);
    }
    return best;
}

void SaEnergy::bucket_slot(uint32_t t) {
    TriGeo g;
    fill_geo(t, g);
    const Mesh& m = pm_.original();
    double mx = 0, sm = 0;
    for (uint32_t l = head_[t]; l != kNone; l = next_[l]) {
        double inside = 0;
        const double d2 = leaf_value(m.positions[l], g, inside);
        set_leaf(l, d2, t);
        mx = std::max(mx, d2);
        sm += to_term(d2);
    }
    set_slot(t, fw2_ * mx, fwp_ * sm);
}

void SaEnergy::unlink(uint32_t t, uint32_t l) {
    if (head_[t] == l) {
        set_head(t, next_[l]);
        return;
    }
    for (uint32_t x = head_[t]; x != kNone; x = next_[x])
        if (next_[x] == l) {
            set_next(x, next_[l]);
            return;
        }
}

// Inside the mesh, the changed triangles before the operation covered the same polygon as the
// changed (alive) triangles after it: their posts go to whichever of the new ones holds them. At
// the border the polygon can change by slivers: a collapse that removes an ear leaves the ear's
// posts to no changed triangle (they go to outside_triangle(), perhaps an unchanged one), and an
// expansion that revives a sliver outside an unchanged triangle takes over posts from its bucket
// (the posts the sliver's border edges stand for, unless that triangle still holds them).
void SaEnergy::update_buckets() {
    moved_.clear();
    touched_.clear();  // unchanged triangles whose bucket gains or loses a post
    for (uint32_t t : changed_) {
        for (uint32_t l = head_[t]; l != kNone; l = next_[l]) moved_.push_back(l);
        set_head(t, kNone);
    }
    const Mesh& m = pm_.original();
    cgeo_.clear();
    cgeo_id_.clear();
    for (uint32_t t : changed_) {
        if (!pm_.is_alive(t)) continue;
        TriGeo g;
        fill_geo(t, g);
        cgeo_.push_back(g);
        cgeo_id_.push_back(t);
        const auto c = pm_.current_triangle(t);
        for (int i = 0; i < 3; ++i) {
            const uint32_t first = pm_.node(c[i]).position_leaf, last = pm_.node(c[(i + 1) % 3]).position_leaf;
            if (pm_.border_successor(first) == kNone || pm_.triangle_across(t, c[i], c[(i + 1) % 3]) != kNone) continue;
            // the original border posts from the edge's start (a post that has just become a vertex
            // may sit in the bucket of the triangle whose border edge stood for it) to before its end
            uint32_t l = first;
            for (size_t steps = 0; l != kNone && l != last && steps < nv_; ++steps, l = pm_.border_successor(l)) {
                const uint32_t u = leaf_arg_[l];
                if (u == kNone || changed_mark_[u] == epoch_ || !pm_.is_alive(u)) continue;  // moved already
                TriGeo gu;
                fill_geo(u, gu);
                double inside = 0;
                leaf_value(m.positions[l], gu, inside);
                if (inside >= kHeld) continue;  // still held where it is
                unlink(u, l);
                touched_.push_back(u);
                set_leaf(l, leaf_d2_[l], kNone);
                moved_.push_back(l);
            }
        }
    }
    for (uint32_t l : moved_) {
        uint32_t best = kNone;
        double best_in = -INFINITY;
        for (size_t i = 0; i < cgeo_.size(); ++i) {
            double inside = 0;
            leaf_value(m.positions[l], cgeo_[i], inside);
            if (inside > best_in) best_in = inside, best = cgeo_id_[i];
            if (inside >= 0) break;
        }
        if (!(best_in >= kHeld)) best = outside_triangle(l);
        if (best == kNone) {  // no triangle at all (not in a valid TIN): as the from-scratch build
            set_leaf(l, 0, kNone);
            continue;
        }
        set_next(l, head_[best]);
        set_head(best, l);
        if (changed_mark_[best] != epoch_) touched_.push_back(best);
    }
    visited_ += moved_.size();
    for (uint32_t t : changed_) {
        if (pm_.is_alive(t)) bucket_slot(t);
        else set_slot(t, 0, 0);
    }
    std::sort(touched_.begin(), touched_.end());
    touched_.erase(std::unique(touched_.begin(), touched_.end()), touched_.end());
    for (uint32_t t : touched_) bucket_slot(t);
}

void SaEnergy::after_expand(uint32_t p) {
    const CollapseNode& n = pm_.node(p);
    update(n.child.data(), 2, &p, 1, p);
}

void SaEnergy::after_expansions(const uint32_t* expanded, size_t n) {
    if (n == 0) return;
    // The nodes they made visible; every triangle whose image changed has one as a corner (an
    // expansion only renames corners and revives side triangles, two of whose corners are new).
    batch_.clear();
    for (size_t i = 0; i < n; ++i)
        for (uint32_t c : pm_.node(expanded[i]).child)
            if (pm_.is_visible(c)) batch_.push_back(c);
    update(batch_.data(), batch_.size(), expanded, n, expanded[0]);
}

void SaEnergy::after_collapse(uint32_t q) {
    const CollapseNode& n = pm_.node(q);
    update(&q, 1, n.child.data(), 2, q);
}

void SaEnergy::begin() {
    if (held_) {  // inside a checkpoint: this operation's changes start here, the earlier ones stay
        move_mark_ = log_.size();
        return;
    }
    log_.clear();
    recording_ = true;
}

void SaEnergy::commit() {
    if (held_) {  // kept for restore_checkpoint(), up to about as many entries as samples
        // (beyond that, replaying the log back costs about what recompute_all() does, and it would
        // keep growing for as long as no better state comes)
        if (log_.size() > size_t(nv_) + nt_ + 65536) {
            log_.clear();
            held_valid_ = false;
            move_mark_ = 0;
        }
        return;
    }
    log_.clear();
    recording_ = false;
}

void SaEnergy::checkpoint() {
    log_.clear();
    recording_ = true;
    held_ = held_valid_ = true;
    move_mark_ = 0;
}

bool SaEnergy::restore_checkpoint() {
    if (!held_ || !held_valid_) return false;
    rollback_to(0);
    move_mark_ = 0;
    return true;
}

void SaEnergy::drop_checkpoint() {
    held_ = held_valid_ = false;
    log_.clear();
    recording_ = false;
    move_mark_ = 0;
}

void SaEnergy::rollback_to(size_t mark) {
    const bool rec = recording_;
    recording_ = false;
    for (; log_.size() > mark; log_.pop_back()) {
        const LogEntry& it = log_.back();
        switch (it.kind) {
            case Kind::leaf:
                leaf_d2_[it.index] = it.v0;
                leaf_arg_[it.index] = uint32_t(it.v1);
                break;
            case Kind::slot:
                set_slot(it.index, it.v0, it.v1);
                break;
            case Kind::img:
                img_[it.index] = it.img;
                break;
            case Kind::head:
                head_[it.index] = uint32_t(it.v0);
                break;
            case Kind::next:
                next_[it.index] = uint32_t(it.v0);
                break;
        }
    }
    recording_ = rec;
}

void SaEnergy::rollback() {
    if (held_) {
        rollback_to(move_mark_);
        return;
    }
    rollback_to(0);
    recording_ = false;
}

double SaEnergy::energy() const {
    const double n = double(nv_) + double(pm_.face_count()) * double(bary_.size());
    return std::sqrt(scale2_) * std::pow(std::max(0.0, seg_sum_[1]) / n, 1.0 / o_.power);
}

double SaEnergy::max_error() const { return std::sqrt(seg_max_[1]); }

double SaEnergy::forward_max() const {
    double m = 0;
    for (uint32_t i = 0; i < fwd_slots_; ++i) m = std::max(m, seg_max_[seg_n_ + i]);
    return std::sqrt(m);
}

double SaEnergy::backward_max() const {
    double m = 0;
    for (uint32_t t = 0; t < nt_; ++t) m = std::max(m, seg_max_[seg_n_ + fwd_slots_ + t]);
    return std::sqrt(m);
}

SaEnergy::Worst SaEnergy::worst() const {
    size_t i = 1;
    while (i < seg_n_) i = seg_max_[2 * i] >= seg_max_[2 * i + 1] ? 2 * i : 2 * i + 1;
    const uint32_t slot = uint32_t(i - seg_n_);
    Worst w;
    w.value = std::sqrt(seg_max_[i]);
    if (slot >= fwd_slots_) w.triangle = slot - fwd_slots_;
    else if (terrain_) w.triangle = slot;
    else w.node = pm_.representative(slot);
    return w;
}

uint32_t SaEnergy::worst_leaf() const {
    const Worst w = worst();
    uint32_t best = kNone;
    double best_d2 = -1;
    auto consider = [&](uint32_t l) {
        if (leaf_d2_[l] > best_d2) best_d2 = leaf_d2_[l], best = l;
    };
    if (terrain_) {
        if (w.triangle == kNone || w.triangle >= nt_ || seg_max_[seg_n_ + fwd_slots_ + w.triangle] >= seg_max_[seg_n_ + w.triangle])
            return kNone;  // the worst slot is backward
        for (uint32_t l = head_[w.triangle]; l != kNone; l = next_[l]) consider(l);
        return best;
    }
    if (w.node == kNone) return kNone;
    std::vector<uint32_t> stack(1, w.node);
    while (!stack.empty()) {
        const uint32_t x = stack.back();
        stack.pop_back();
        if (pm_.is_leaf(x)) {
            consider(x);
            continue;
        }
        for (uint32_t c : pm_.node(x).child)
            if (c != kNone && pm_.node(c).parent == x) stack.push_back(c);
    }
    return best;
}

double SaEnergy::leaf_distance(uint32_t leaf) const { return std::sqrt(leaf_d2_[leaf]); }

double SaEnergy::node_error(uint32_t v) const {
    double e = terrain_ ? 0 : seg_max_[seg_n_ + pm_.node(v).position_leaf];
    for (uint32_t t : pm_.star(v)) {
        e = std::max(e, seg_max_[seg_n_ + fwd_slots_ + t]);
        if (terrain_) e = std::max(e, seg_max_[seg_n_ + t]);
    }
    return std::sqrt(e);
}

double SaEnergy::triangle_max(uint32_t t) const { return std::sqrt(seg_max_[seg_n_ + fwd_slots_ + t]); }

}  // namespace terrain
