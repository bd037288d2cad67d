// Simulated annealing over collapse trees (see anneal.h; paper section IV, steps 1-7).
#include "terrain/simplify/anneal.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <stdexcept>
#include <unordered_map>

#include "terrain/error/hausdorff.h"
#include "terrain/error/local_error.h"

namespace terrain {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

double bbox_diagonal(const Mesh& m) {
    if (m.positions.empty()) return 0;
    Vec3 lo = m.positions[0], hi = lo;
    for (const Vec3& p : m.positions) {
        lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
        hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
    }
    return length(hi - lo);
}

// splitmix64: a seeded hash for the random initial collapse order (independent of visiting order).
uint64_t mix(uint64_t x) {
    x += 0x9e3779b97f4a7c15ULL;
    x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
    x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
    return x ^ (x >> 31);
}

struct RandomCost : CollapseCost {
    uint64_t seed;
    explicit RandomCost(uint64_t s) : seed(s) {}
    double cost(const ProgressiveMesh&, uint32_t from, uint32_t to) override {
        // Keyed by the undirected edge's current endpoints: any order of evaluation gives the same value.
        const uint64_t h = mix(seed ^ mix((uint64_t(from) << 32) | to));
        return double(h >> 11) * 0x1.0p-53;
    }
    void collapsed(const ProgressiveMesh&, uint32_t, uint32_t, uint32_t) override {}
};

// One move: p expanded (recollapse(p) undoes it), q created by the collapse (expand(q) undoes it).
struct Move {
    uint32_t p = kNone, q = kNone;
    uint32_t from = kNone, to = kNone;
};

// The annealer's incremental state: per-triangle surrogate terms and their sum.
class Annealer {
public:
    Annealer(ProgressiveMesh& pm, LocalErrorField& field, const AnnealOptions& o)
        : pm_(pm), field_(field), o_(o), rng_(o.seed) {
        const Mesh& m = pm.original();
        nt_ = m.triangles.size();
        scale_ = bbox_diagonal(m);
        if (!(scale_ > 0)) scale_ = 1;
        vt_start_.assign(m.positions.size() + 1, 0);
        for (const Triangle& t : m.triangles)
            for (uint32_t v : t) ++vt_start_[v + 1];
        for (size_t i = 0; i < m.positions.size(); ++i) vt_start_[i + 1] += vt_start_[i];
        vt_.resize(vt_start_.back());
        std::vector<uint32_t> fill(vt_start_.begin(), vt_start_.end() - 1);
        for (uint32_t t = 0; t < nt_; ++t)
            for (uint32_t v : m.triangles[t]) vt_[fill[v]++] = t;
        stamp_.assign(nt_, 0);
        term_.assign(nt_, 0);
        resum();
    }

    double energy() const {
        if (o_.energy == AnnealEnergy::max) return field_.totals().hausdorff;
        return scale_ * std::pow(std::max(0.0, sum_) / double(2 * nt_), 1.0 / o_.power);
    }
    double field_max() const { return field_.totals().hausdorff; }

    void resum() {
        sum_ = 0;
        for (uint32_t t = 0; t < nt_; ++t) {
            term_[t] = term_of(t);
            sum_ += term_[t];
        }
    }

    // Applies a random move; false when no legal pair was found (nothing changed).
    bool propose(Move& mv, AnnealProposal kind) {
        const size_t f0 = pm_.face_count();
        for (int attempt = 0; attempt < 8; ++attempt) {
            const uint32_t p = pick_expand(kind);
            if (p == kNone || !pm_.expand(p)) continue;
            const size_t added = pm_.face_count() - f0;
            const uint32_t a = pm_.node(p).child[0], b = pm_.node(p).child[1];
            pick_collapses(kind, added == 1, a, b);
            for (const auto& [from, to] : edges_) {
                if (!revivable(from, to)) continue;
                const uint32_t q = pm_.collapse(from, to);
                if (q == kNone) continue;
                if (pm_.face_count() != f0) {
                    if (!pm_.expand(q)) throw std::logic_error("anneal: cannot undo a collapse: " + pm_.why_not_expand(q));
                    continue;
                }
                mv = {p, q, from, to};
                touch({a, b, q});
                return true;
            }
            close(p);
        }
        return false;
    }

    void undo(const Move& mv) {
        const uint32_t q = resolve(mv.q);
        if (!pm_.expand(q)) throw std::logic_error("anneal: cannot undo a collapse: " + pm_.why_not_expand(q));
        const uint32_t p = close(resolve(mv.p));
        touch({p, resolve(mv.from), resolve(mv.to)});
    }

    // The node that stands for `id` now (see close()).
    uint32_t resolve(uint32_t id) const {
        for (auto it = alias_.find(id); it != alias_.end(); it = alias_.find(id)) id = it->second;
        return id;
    }

    std::mt19937_64& rng() { return rng_; }

private:
    // Undoes the expansion of p: recollapse(p) when the forest still allows it (same id); once a
    // child was collapsed elsewhere in the meantime (and expanded again) it belongs to that node, so
    // the same collapse is made as a new node with the same geometry and cut, and p is aliased to it.
    uint32_t close(uint32_t p) {
        if (pm_.recollapse(p)) return p;
        // The children may stand under other ids themselves (closed the same way by a later undo).
        const uint32_t a = resolve(pm_.node(p).child[0]), b = resolve(pm_.node(p).child[1]);
        const uint32_t p2 = pm_.collapse(a, b);
        if (p2 == kNone) throw std::logic_error("anneal: cannot undo an expansion: " + pm_.why_not_collapse(a, b));
        alias_[p] = p2;
        return p2;
    }

    // The triangles on edge from-to die at its collapse and come back at expand(q), which checks them
    // against their ORIGINAL normal (the collapse check compares with the current one): take only
    // collapses whose undo will be accepted.
    bool revivable(uint32_t from, uint32_t to) const {
        if (pm_.kind() == SurfaceKind::terrain) return true;  // xy orientation is kept by every alive triangle
        const Mesh& o = pm_.original();
        for (uint32_t t : pm_.star(from)) {
            const auto c = pm_.current_triangle(t);
            if (c[0] != to && c[1] != to && c[2] != to) continue;
            const Vec3 a = pm_.position(c[0]), b = pm_.position(c[1]), d = pm_.position(c[2]);
            const Triangle& ot = o.triangles[t];
            const Vec3 n = cross(b - a, d - a);
            const Vec3 nb = cross(o.positions[ot[1]] - o.positions[ot[0]], o.positions[ot[2]] - o.positions[ot[0]]);
            const double l2 = std::max({dot(b - a, b - a), dot(d - a, d - a), dot(d - b, d - b)});
            const bool same_shape = pm_.node(c[0]).position_leaf == ot[0] && pm_.node(c[1]).position_leaf == ot[1] &&
                                    pm_.node(c[2]).position_leaf == ot[2];
            if (!same_shape && !(dot(n, n) > 1e-16 * l2 * l2 && dot(n, nb) > 0)) return false;
        }
        return true;
    }

    double term_of(uint32_t t) const {
        if (o_.energy == AnnealEnergy::max) return 0;
        const double f = field_.forward_max(t) / scale_, g = field_.backward_max(t) / scale_;
        return std::pow(f, o_.power) + std::pow(g, o_.power);
    }

    // The field and the terms of the original triangles with a corner in the trees of `nodes` and
    // their one-rings (the set LocalErrorField::update_around recomputes).
    void touch(const std::vector<uint32_t>& nodes) {
        field_.update_around(nodes);
        if (o_.energy == AnnealEnergy::max) return;
        if (++epoch_ == 0) {
            std::fill(stamp_.begin(), stamp_.end(), 0);
            epoch_ = 1;
        }
        changed_.clear();
        for (uint32_t v : nodes) {
            if (v >= pm_.node_count() || !pm_.is_visible(v)) continue;
            changed_.push_back(v);
            pm_.neighbours(v, ring_);
            changed_.insert(changed_.end(), ring_.begin(), ring_.end());
        }
        std::sort(changed_.begin(), changed_.end());
        changed_.erase(std::unique(changed_.begin(), changed_.end()), changed_.end());
        const uint32_t n_leaves = uint32_t(pm_.original().positions.size());
        for (uint32_t v : changed_) {
            stack_.assign(1, v);
            while (!stack_.empty()) {
                const uint32_t x = stack_.back();
                stack_.pop_back();
                if (x < n_leaves) {
                    for (uint32_t k = vt_start_[x]; k < vt_start_[x + 1]; ++k) {
                        const uint32_t t = vt_[k];
                        if (stamp_[t] == epoch_) continue;
                        stamp_[t] = epoch_;
                        const double nv = term_of(t);
                        sum_ += nv - term_[t];
                        term_[t] = nv;
                    }
                    continue;
                }
                for (uint32_t c : pm_.node(x).child)
                    if (c != kNone) stack_.push_back(c);
            }
        }
    }

    uint32_t random_visible() {
        const auto& vis = pm_.visible_nodes();
        if (vis.empty()) return kNone;
        return vis[std::uniform_int_distribution<size_t>(0, vis.size() - 1)(rng_)];
    }

    uint32_t random_collapse_point() {
        for (int i = 0; i < 64; ++i) {
            const uint32_t v = random_visible();
            if (v != kNone && !pm_.is_leaf(v) && !pm_.star(v).empty()) return v;
        }
        return kNone;
    }

    // Local error around v: the largest per-triangle value of its star.
    double star_error(uint32_t v) const {
        double e = 0;
        for (uint32_t t : pm_.star(v)) e = std::max({e, field_.backward_max(t), field_.forward_max(t)});
        return e;
    }

    uint32_t pick_expand(AnnealProposal kind) {
        if (kind == AnnealProposal::uniform) return random_collapse_point();
        uint32_t best = kNone;
        double best_e = -1;
        for (size_t i = 0; i < std::max<size_t>(1, o_.candidates); ++i) {
            const uint32_t v = random_collapse_point();
            if (v == kNone) continue;
            const double e = star_error(v);
            if (e > best_e) best_e = e, best = v;
        }
        return best;
    }

    // A random directed edge out of a random visible node (border edges only when `border`).
    bool random_edge(bool border, uint32_t a, uint32_t b, std::pair<uint32_t, uint32_t>& e) {
        for (int i = 0; i < 256; ++i) {
            const uint32_t v = random_visible();
            if (v == kNone) return false;
            if (border && !pm_.is_boundary(v)) continue;
            const auto star = pm_.star(v);
            if (star.empty()) continue;
            const uint32_t t = star[std::uniform_int_distribution<size_t>(0, star.size() - 1)(rng_)];
            const auto c = pm_.current_triangle(t);
            const int k = c[0] == v ? 0 : c[1] == v ? 1 : 2;
            const uint32_t w = c[(k + 1 + std::uniform_int_distribution<int>(0, 1)(rng_)) % 3];
            if ((v == a && w == b) || (v == b && w == a)) continue;  // would just undo the expansion
            if (pm_.is_boundary_edge(v, w) != border) continue;
            e = {v, w};
            return true;
        }
        return false;
    }

    // Estimated cost of from -> to: the error already around `from` plus the distance from `from`
    // to the star of `to` (where the surface near `from` goes).
    double collapse_score(uint32_t from, uint32_t to) const {
        const Vec3 p = pm_.position(from);
        double d = INFINITY;
        for (uint32_t t : pm_.star(to)) {
            const auto c = pm_.current_triangle(t);
            if (c[0] == from || c[1] == from || c[2] == from) continue;
            d = std::min(d, point_triangle_distance(p, pm_.position(c[0]), pm_.position(c[1]), pm_.position(c[2])));
        }
        if (!std::isfinite(d)) d = length(p - pm_.position(to));
        return star_error(from) + d;
    }

    void pick_collapses(AnnealProposal kind, bool border, uint32_t a, uint32_t b) {
        edges_.clear();
        const size_t n = kind == AnnealProposal::uniform ? 4 : std::max<size_t>(1, o_.candidates);
        std::pair<uint32_t, uint32_t> e;
        for (size_t i = 0; i < n; ++i)
            if (random_edge(border, a, b, e)) edges_.push_back(e);
        if (kind == AnnealProposal::tuned) {
            scored_.clear();
            for (const auto& x : edges_) scored_.push_back({collapse_score(x.first, x.second), x});
            std::stable_sort(scored_.begin(), scored_.end(),
                             [](const auto& l, const auto& r) { return l.first < r.first; });
            for (size_t i = 0; i < scored_.size(); ++i) edges_[i] = scored_[i].second;
        }
    }

    ProgressiveMesh& pm_;
    LocalErrorField& field_;
    const AnnealOptions& o_;
    std::mt19937_64 rng_;
    size_t nt_ = 0;
    double scale_ = 1, sum_ = 0;
    std::vector<uint32_t> vt_start_, vt_, stamp_, changed_, ring_, stack_;
    uint32_t epoch_ = 0;
    std::vector<double> term_;
    std::unordered_map<uint32_t, uint32_t> alias_;
    std::vector<std::pair<uint32_t, uint32_t>> edges_;
    std::vector<std::pair<double, std::pair<uint32_t, uint32_t>>> scored_;
};

}  // namespace

double anneal_energy(const ProgressiveMesh& pm, const LocalErrorField& field, const AnnealOptions& o) {
    if (o.energy == AnnealEnergy::max) return field.totals().hausdorff;
    double scale = bbox_diagonal(pm.original());
    if (!(scale > 0)) scale = 1;
    const size_t nt = field.triangle_count();
    double s = 0;
    for (uint32_t t = 0; t < nt; ++t)
        s += std::pow(field.forward_max(t) / scale, o.power) + std::pow(field.backward_max(t) / scale, o.power);
    return scale * std::pow(s / double(2 * nt), 1.0 / o.power);
}

AnnealResult anneal(ProgressiveMesh& pm, LocalErrorField& field, const AnnealOptions& o) {
    if (o.max_moves == 0 && o.time_limit <= 0 && o.target_error <= 0)
        throw std::invalid_argument("anneal: give a move budget, a time limit or a target error");
    if (o.energy == AnnealEnergy::power_mean && !(o.power >= 1))
        throw std::invalid_argument("anneal: the power mean needs p >= 1");
    AnnealResult r;
    r.faces = pm.face_count();
    r.diagonal = bbox_diagonal(pm.original());
    const auto t_setup = Clock::now();
    if (o.guard_true_hausdorff) r.initial_hausdorff = hausdorff(pm.original(), pm.current_mesh()).hausdorff;

    Annealer an(pm, field, o);
    double e = an.energy();
    r.initial_energy = e;
    r.initial_field_hausdorff = an.field_max();

    // Automatic T0: |dE| of random moves (each undone), so that an average uphill move is accepted
    // with probability initial_acceptance.
    double t0 = o.t0;
    if (o.fixed_temperature >= 0) {
        t0 = o.fixed_temperature;
    } else if (t0 <= 0) {
        // The median uphill |dE|, not the mean: a few moves that wreck the surface dominate the mean
        // and would make T0 so hot that almost every move is taken.
        std::vector<double> up;
        Move mv;
        for (size_t i = 0; i < o.calibration_moves; ++i) {
            if (!an.propose(mv, AnnealProposal::uniform)) continue;
            const double d = an.energy() - e;
            an.undo(mv);
            if (d > 0) up.push_back(d);
        }
        double typical = 1e-6 * r.diagonal;
        if (!up.empty()) {
            std::nth_element(up.begin(), up.begin() + up.size() / 2, up.end());
            typical = up[up.size() / 2];
        }
        t0 = typical / std::log(1.0 / std::clamp(o.initial_acceptance, 1e-6, 1 - 1e-6));
        e = an.energy();
    }
    r.initial_temperature = t0;
    r.setup_seconds = seconds_since(t_setup);

    std::vector<Move> log;
    double best_max = an.field_max(), best_e = e;
    size_t best_len = 0;
    const auto t_start = Clock::now();
    double next_report = 1.0, temperature = t0;
    const size_t L = std::max<size_t>(1, o.moves_per_temperature);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    size_t proposals = 0;
    for (;;) {
        const double elapsed = seconds_since(t_start);
        if (o.max_moves > 0 && r.moves >= o.max_moves) break;
        if (o.time_limit > 0 && elapsed >= o.time_limit) break;
        if (o.target_error > 0 && an.field_max() <= o.target_error) break;
        if (r.failed_proposals > 1000 && r.failed_proposals > 10 * (r.moves + 1)) break;  // nothing movable
        // Geometric cooling, one step per L moves, spread over the budget (moves or time).
        if (o.fixed_temperature < 0 && r.moves % L == 0) {
            double f = 0;
            if (o.max_moves > 0) f = std::max(f, double(r.moves) / double(o.max_moves));
            if (o.time_limit > 0) f = std::max(f, elapsed / o.time_limit);
            temperature = t0 * std::pow(o.final_ratio, std::min(1.0, f));
        }
        if (o.progress && elapsed >= next_report) {
            next_report = elapsed + 1.0;
            o.progress({r.moves, r.accepted, temperature, e, an.field_max(), elapsed});
        }
        ++proposals;
        Move mv;
        if (!an.propose(mv, o.proposal)) {
            ++r.failed_proposals;
            continue;
        }
        ++r.moves;
        const double e_new = an.energy();
        const double de = e_new - e;
        bool accept = de <= 0;
        if (!accept && temperature > 0) accept = unit(an.rng()) < std::exp(-de / temperature);
        if (!accept) {
            an.undo(mv);
            continue;
        }
        ++r.accepted;
        e = e_new;
        if (o.keep_best) {
            log.push_back(mv);
            const double m = an.field_max();
            if (m < best_max || (m == best_max && e < best_e)) best_max = m, best_e = e, best_len = log.size();
        }
    }
    r.final_temperature = temperature;
    r.seconds = seconds_since(t_start);
    (void)proposals;
    auto roll_back_to = [&](size_t len) {
        while (log.size() > len) {
            an.undo(log.back());
            log.pop_back();
            ++r.rolled_back;
        }
    };
    if (o.keep_best) roll_back_to(best_len);
    if (o.guard_true_hausdorff) {
        r.final_hausdorff = hausdorff(pm.original(), pm.current_mesh()).hausdorff;
        if (r.final_hausdorff > r.initial_hausdorff && o.keep_best) {
            roll_back_to(0);
            r.reverted = true;
            r.final_hausdorff = r.initial_hausdorff;
        }
    }
    r.final_energy = an.energy();
    r.final_field_hausdorff = an.field_max();
    r.acceptance_rate = r.moves ? double(r.accepted) / double(r.moves) : 0;
    r.moves_per_second = r.seconds > 0 ? double(r.moves) / r.seconds : 0;
    if (pm.face_count() != r.faces) throw std::logic_error("anneal: the face count changed");
    return r;
}

AnnealResult anneal(ProgressiveMesh& pm, const AnnealOptions& o) {
    // 2 samples per original face by default: every move recomputes the trees it touches, and at
    // 1-2 % of the faces those hold most of the mesh (Metro's 10 x is kept for the final measurement).
    LocalErrorField field(pm, o.field_samples ? o.field_samples : 2 * pm.original().face_count());
    return anneal(pm, field, o);
}

SimplifyResult simplify_random(ProgressiveMesh& pm, size_t target_faces, uint64_t seed) {
    RandomCost cost(seed);
    return greedy_simplify(pm, target_faces, cost);
}

}  // namespace terrain
