// Simulated annealing over collapse trees (see anneal.h; paper section IV, steps 1-7).
#include "terrain/simplify/anneal.h"

#include <algorithm>
#include <chrono>
#include <memory>
#include <cmath>
#include <random>
#include <stdexcept>
#include <unordered_map>

#include "terrain/error/hausdorff.h"
#include "terrain/simplify/qem.h"
#include "terrain/simplify/sa_energy.h"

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

class Annealer {
public:
    Annealer(ProgressiveMesh& pm, SaEnergy& energy, const AnnealOptions& o)
        : pm_(pm), en_(energy), o_(o), rng_(o.seed),
          own_q_(o.leaf_quadrics ? std::vector<Quadric>() : vertex_quadrics(pm.original(), pm.kind())),
          leaf_q_(o.leaf_quadrics ? *o.leaf_quadrics : own_q_) {}

    double energy() const { return o_.energy == AnnealEnergy::max ? en_.max_error() : en_.energy(); }
    double field_max() const { return en_.max_error(); }

    // Applies a random move and updates the energy, recording its undo log; false when no legal
    // pair was found (nothing changed).
    bool propose(Move& mv, AnnealProposal kind) {
        const size_t f0 = pm_.face_count();
        for (int attempt = 0; attempt < 8; ++attempt) {
            const uint32_t p = pick_expand(kind);
            if (p == kNone || !pm_.expand(p)) continue;
            en_.begin();
            en_.after_expand(p);
            const size_t added = pm_.face_count() - f0;
            const uint32_t a = pm_.node(p).child[0], b = pm_.node(p).child[1];
            pick_collapses(kind, added == 1, a, b);
            // When the collapse takes a child of p, p's children belong to the new node and the undo
            // re-makes p's collapse as a new node (close()), whose check must pass; the state it
            // will be made in is this one, so ask now (once).
            int closable = -1;
            for (const auto& [from, to] : edges_) {
                if (!revivable(from, to)) continue;
                if (from == a || from == b || to == a || to == b) {
                    if (closable < 0) closable = pm_.why_not_collapse(a, b).empty() ? 1 : 0;
                    if (!closable) continue;
                }
                const uint32_t q = pm_.collapse(from, to);
                if (q == kNone) continue;
                if (pm_.face_count() != f0) {
                    if (!pm_.expand(q)) throw std::logic_error("anneal: cannot undo a collapse: " + pm_.why_not_expand(q));
                    forget(q);
                    continue;
                }
                en_.after_collapse(q);
                mv = {p, q, from, to};
                return true;
            }
            if (try_close(p) != kNone) {
                en_.rollback();
                continue;
            }
            // Rare: p cannot be closed again (see reject). Any legal collapse of the right kind
            // restores the size; the move is then evaluated like any other.
            std::pair<uint32_t, uint32_t> e;
            for (int k = 0; k < 4096; ++k) {
                if (!random_edge(added == 1, a, b, e) || !revivable(e.first, e.second)) continue;
                const uint32_t q = pm_.collapse(e.first, e.second);
                if (q == kNone) continue;
                if (pm_.face_count() != f0) {
                    if (!pm_.expand(q)) throw std::logic_error("anneal: cannot undo a collapse: " + pm_.why_not_expand(q));
                    forget(q);
                    continue;
                }
                en_.after_collapse(q);
                mv = {p, q, e.first, e.second};
                return true;
            }
            throw std::logic_error("anneal: cannot undo an expansion and no collapse restores the size");
        }
        return false;
    }

    // Rejected move: the mesh goes back (same cut) and the energy restores its logged values. Rarely
    // the split cannot be closed again once q is expanded (the expansion of q may restore p's side
    // triangles in the other valid configuration, paper fig. 3, where p's collapse would flip a
    // triangle): then q is collapsed again (legal: the very state it was made in) and the move is
    // kept. Returns false in that case.
    bool reject(const Move& mv) {
        if (!pm_.expand(resolve(mv.q))) throw std::logic_error("anneal: cannot undo a collapse: " + pm_.why_not_expand(resolve(mv.q)));
        if (!take_back(mv)) {
            en_.commit();
            return false;
        }
        en_.rollback();
        return true;
    }

    // q's collapse has just been taken back by expand(q): the forest forgets the node when it can
    // (ProgressiveMesh::discard), so rejected moves do not grow it, and q's id, taken by the next
    // collapse, loses its memoised quadric. True when forgotten.
    bool forget(uint32_t q) {
        if (!pm_.discard(q)) return false;
        forget_dropped_ids();
        return true;
    }
    // Memoised quadrics of ids the forest has dropped (discard, undo) are stale once a collapse
    // takes the id again.
    void forget_dropped_ids() { node_q_ok_.resize(std::min(node_q_ok_.size(), pm_.node_count())); }

    // After expand(q) of a move: closes p again. q is forgotten first when it can be, which also
    // gives p back the children q's collapse took from it (p then closes under its own id, where
    // otherwise p's collapse is made again as a new node). When p cannot be closed the collapse is
    // made again, in the state it was made in (under q's id, also when q was forgotten), and false
    // is returned: the move stays.
    bool take_back(const Move& mv) {
        const uint32_t q = resolve(mv.q);
        const bool forgotten = forget(q);
        if (try_close(resolve(mv.p)) != kNone) return true;
        if (forgotten ? pm_.collapse(mv.from, mv.to) != q : !pm_.recollapse(q))
            throw std::logic_error("anneal: cannot redo a collapse: " +
                                   (forgotten ? pm_.why_not_collapse(mv.from, mv.to) : pm_.why_not_recollapse(q)));
        return false;
    }
    void accept() { en_.commit(); }

    // Undo of an accepted move (roll back to the best state); the caller restores the energy.
    // False (the move stays) when it cannot be undone (see reject).
    bool undo_mesh(const Move& mv) {
        if (!pm_.expand(resolve(mv.q))) return false;
        return take_back(mv);
    }

    // Large-neighbourhood move (a "repair"; not in the paper). A single move cannot leave a state
    // whose worst sample needs several splits at once: its tree's split is blocked by neighbours,
    // or one split does not bring the sample closer, and each split must be paid for at once by a
    // collapse elsewhere (cow at 2 %: the sample max stays at 0.0673 for 60,000 moves). So: split
    // the trees down to the worst sample (a blocked split first opens its neighbours one by one,
    // then is forced; see max_forced) until the sample max drops below where it was, at most 64
    // faces more; then collapse back to the size, each time taking the candidate that leaves the
    // smallest (sample max, energy). Candidates: every edge around the split area and 32 random
    // ones, each measured and undone (journal, energy marks). Kept only when the pair improved,
    // else undone exactly. Dropped when `deadline` passes. True when kept.
    bool repair(size_t& evaluated, Clock::time_point deadline) {
        const size_t f0 = pm_.face_count();
        const double m0 = en_.max_error(), e0 = energy();
        const uint32_t leaf = en_.worst_leaf();
        const SaEnergy::Worst w = en_.worst();
        alias_.clear();  // the move log is empty: no old move needs its ids resolved
        // The repair is undone through the journal from mark j0: the caller's when one is set (a tile
        // level that may undo its whole annealing keeps the repair's operations that way), else ours.
        std::vector<ProgressiveMesh::Change>* const outer = pm_.current_journal();
        std::vector<ProgressiveMesh::Change>& journal = outer ? *outer : journal_;
        const size_t j0 = journal.size();
        pm_.set_journal(&journal);
        en_.begin();
        bool rebuilt = false;
        size_t forced = 0;
        // Forced splits per repair: a million forward samples' worth (the cow: every split may be
        // forced; a terrain crop's 263 k posts: three). Set when each forced split rebuilt the
        // energy; kept since, as the repairs' schedule and results were tuned with it.
        const size_t max_forced = std::max<size_t>(1, 1000000 / std::max<size_t>(1, en_.forward_samples()));
        auto split = [&](uint32_t v) {
            if (pm_.expand(v)) {
                en_.after_expand(v);
                return true;
            }
            // the blocker is a neighbour: the relevant vertex both side triangles share, or a corner
            // of a triangle that would flip
            pm_.neighbours(v, around_);
            for (uint32_t u : around_) {
                if (pm_.is_leaf(u) || !pm_.expand(u)) continue;
                en_.after_expand(u);
                if (pm_.expand(v)) {
                    en_.after_expand(v);
                    return true;
                }
            }
            // else force_expand: its expansions come in one call (valid at the end, not in between),
            // so the energy takes them in one update, read off the journal. Were there a collapse
            // among them, the energy is rebuilt (and an undone repair then rebuilds it again
            // instead of rolling back).
            const size_t jf = journal.size();
            if (forced >= max_forced || !pm_.force_expand(v)) return false;
            ++forced;
            expanded_.clear();
            bool only_expansions = true;
            for (size_t i = jf; i < journal.size(); ++i) {
                only_expansions &= journal[i].expanded;
                expanded_.push_back(journal[i].node);
            }
            if (only_expansions) {
                en_.after_expansions(expanded_.data(), expanded_.size());
            } else {
                en_.recompute_all();
                rebuilt = true;
            }
            return true;
        };
        const size_t limit = f0 + 64;
        if (leaf != kNone) {
            for (int k = 0; k < 64 && pm_.face_count() < limit; ++k) {
                const uint32_t rep = pm_.representative(leaf);
                if (rep == kNone || pm_.is_leaf(rep) || !split(rep)) break;
                if (en_.max_error() < m0) break;
            }
        } else if (w.triangle != kNone && pm_.is_alive(w.triangle)) {
            // A backward sample: its triangle changes only when a corner's tree is split down to
            // the original corner it stands for, which may take several splits (far from a greedy
            // start, deep trees): split the corners' representatives in turn until the max drops.
            const Triangle& h = pm_.original().triangles[w.triangle];
            for (int k = 0; k < 64 && pm_.face_count() < limit; ++k) {
                bool any = false;
                for (int i = 0; i < 3 && !any; ++i) {
                    const uint32_t rep = pm_.representative(h[(k + i) % 3]);
                    any = rep != kNone && !pm_.is_leaf(rep) && split(rep);
                }
                if (!any || en_.max_error() < m0) break;
            }
        }
        std::pair<uint32_t, uint32_t> e;
        // A forced split may cascade into thousands of expansions far from a greedy start (a random
        // cut of the cow: 2,400-2,900 faces; of the bunny: 24,000; of a large terrain: more).
        // Collapsing those back one measured candidate set at a time is quadratic in the overshoot,
        // and each trial leaves a node behind (the terrain crop reached 17 GB). Such a repair is
        // dropped. (On the cow that collapse-back is what took SA from random collapses below QEM,
        // at ten times the time and a GB of dead nodes: docs/benchmarks.md.)
        const bool small = pm_.face_count() <= limit;
        while (small && pm_.face_count() > f0) {
            const bool border = pm_.face_count() - f0 == 1;
            // the visible nodes the splits made, and their rings
            near_.clear();
            for (size_t i = j0; i < journal.size(); ++i)
                if (journal[i].expanded)
                    for (uint32_t c : pm_.node(journal[i].node).child)
                        if (pm_.is_visible(c)) near_.push_back(c);
            const size_t n0 = near_.size();
            for (size_t i = 0; i < n0; ++i) {
                pm_.neighbours(near_[i], ring_);
                near_.insert(near_.end(), ring_.begin(), ring_.end());
            }
            std::sort(near_.begin(), near_.end());
            near_.erase(std::unique(near_.begin(), near_.end()), near_.end());
            edges_.clear();
            for (uint32_t v : near_) {
                pm_.neighbours(v, ring_);
                for (uint32_t u : ring_) edges_.push_back({v, u});
            }
            for (int i = 0; i < 32; ++i)
                if (random_edge(border, kNone, kNone, e)) edges_.push_back(e);
            double best_m = INFINITY, best_e = INFINITY;
            std::pair<uint32_t, uint32_t> best{kNone, kNone};
            bool late = false;
            for (const auto& [v, u] : edges_) {
                if ((evaluated & 15) == 0 && Clock::now() > deadline) {
                    late = true;  // a time budget ends inside the repair: drop it
                    break;
                }
                if (pm_.is_boundary_edge(v, u) != border) continue;
                const size_t jm = journal.size(), em = en_.mark();
                const uint32_t q = pm_.collapse(v, u);
                if (q == kNone) continue;
                ++evaluated;
                en_.after_collapse(q);
                const double m = en_.max_error(), en = energy();
                if (pm_.face_count() >= f0 && (m < best_m || (m == best_m && en < best_e))) best_m = m, best_e = en, best = {v, u};
                pm_.undo(journal, jm);
                forget_dropped_ids();
                en_.rollback_to(em);
            }
            if (late || best.first == kNone) break;
            const uint32_t q = pm_.collapse(best.first, best.second);
            if (q == kNone) break;
            en_.after_collapse(q);
        }
        const double m1 = en_.max_error(), e1 = energy();
        const bool kept = pm_.face_count() == f0 && (m1 < m0 || (m1 == m0 && e1 < e0));
        if (kept) {
            en_.commit();
        } else {
            pm_.undo(journal, j0);
            forget_dropped_ids();
            if (rebuilt) {
                en_.commit();
                en_.recompute_all();
            } else {
                en_.rollback();
            }
        }
        pm_.set_journal(outer);
        journal_.clear();
        return kept;
    }

    std::mt19937_64& rng() { return rng_; }

private:
    // The node that stands for `id` now (see close()).
    uint32_t resolve(uint32_t id) const {
        for (auto it = alias_.find(id); it != alias_.end(); it = alias_.find(id)) id = it->second;
        return id;
    }

    // Undoes the expansion of p: recollapse(p) when the forest still allows it (same id); once a
    // child was collapsed elsewhere in the meantime (and expanded again) it belongs to that node, so
    // the same collapse is made as a new node with the same geometry and cut, and p is aliased to it.
    uint32_t close(uint32_t p) {
        const uint32_t p2 = try_close(p);
        if (p2 == kNone)
            throw std::logic_error("anneal: cannot undo an expansion: " + pm_.why_not_recollapse(p));
        return p2;
    }
    uint32_t try_close(uint32_t p) {
        if (pm_.recollapse(p)) return p;
        // The children may stand under other ids themselves (closed the same way by a later undo).
        // (A visible child is itself, whatever an old alias of its id says.)
        auto now = [&](uint32_t c) { return pm_.is_visible(c) ? c : resolve(c); };
        const uint32_t a = now(pm_.node(p).child[0]), b = now(pm_.node(p).child[1]);
        const uint32_t p2 = pm_.collapse(a, b);
        if (p2 == kNone) return kNone;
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

    // Quadric of a forest node (sum over its leaves), memoised: a node's children never change.
    const Quadric& quadric(uint32_t v) {
        if (v < leaf_q_.size()) return leaf_q_[v];
        if (node_q_ok_.size() < pm_.node_count()) {
            if (node_q_.size() < pm_.node_count()) node_q_.resize(pm_.node_count());
            node_q_ok_.resize(pm_.node_count(), 0);
        }
        if (node_q_ok_[v]) return node_q_[v];
        // iterative post-order: children are older (smaller ids), so compute bottom-up
        stack_.assign(1, v);
        while (!stack_.empty()) {
            const uint32_t x = stack_.back();
            bool ready = true;
            for (uint32_t c : pm_.node(x).child)
                if (c >= leaf_q_.size() && !node_q_ok_[c]) stack_.push_back(c), ready = false;
            if (!ready) continue;
            stack_.pop_back();
            if (node_q_ok_[x]) continue;
            Quadric q = quadric_of_child(pm_.node(x).child[0]);
            q += quadric_of_child(pm_.node(x).child[1]);
            node_q_[x] = q;
            node_q_ok_[x] = 1;
        }
        return node_q_[v];
    }
    const Quadric& quadric_of_child(uint32_t c) const { return c < leaf_q_.size() ? leaf_q_[c] : node_q_[c]; }

    // Normalised quadric cost of from -> to (the QEM baseline's default cost).
    double collapse_cost(uint32_t from, uint32_t to) {
        const Quadric& q = quadric(from);
        return q.evaluate(pm_.position(to)) / std::max(q.weight, 1e-300);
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

    // Local error around v (SaEnergy::node_error).
    double local_error(uint32_t v) const {
        return en_.node_error(v);
    }

    double unit() { return std::uniform_real_distribution<double>(0.0, 1.0)(rng_); }

    uint32_t pick_expand(AnnealProposal kind) {
        if (kind == AnnealProposal::uniform) return random_collapse_point();
        if (unit() < o_.local_share) {
            // Around the worst sample: its tree, or the corners of its triangle, and their rings.
            const SaEnergy::Worst w = en_.worst();
            near_.clear();
            if (w.node != kNone || w.triangle != kNone) {
                if (w.node != kNone) near_.push_back(w.node);
                else if (pm_.is_alive(w.triangle))
                    for (uint32_t c : pm_.current_triangle(w.triangle)) near_.push_back(c);
                const size_t n0 = near_.size();
                for (size_t i = 0; i < n0; ++i) {
                    pm_.neighbours(near_[i], ring_);
                    near_.insert(near_.end(), ring_.begin(), ring_.end());
                }
                near_.erase(std::remove_if(near_.begin(), near_.end(), [&](uint32_t v) { return pm_.is_leaf(v); }),
                            near_.end());
            }
            if (!near_.empty()) return near_[std::uniform_int_distribution<size_t>(0, near_.size() - 1)(rng_)];
        }
        uint32_t best = kNone;
        double best_e = -1;
        for (size_t i = 0; i < std::max<size_t>(1, o_.candidates); ++i) {
            const uint32_t v = random_collapse_point();
            if (v == kNone) continue;
            const double e = local_error(v);
            if (e > best_e) best_e = e, best = v;
        }
        return best;
    }

    // A random directed edge out of a random visible node (border edges only when `border`).
    bool random_edge(bool border, uint32_t a, uint32_t b, std::pair<uint32_t, uint32_t>& e) {
        for (int i = 0; i < (border ? 256 : 16); ++i) {
            const uint32_t v = random_visible();
            if (v == kNone) return false;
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

    void pick_collapses(AnnealProposal kind, bool border, uint32_t a, uint32_t b) {
        edges_.clear();
        std::pair<uint32_t, uint32_t> e;
        if (kind == AnnealProposal::uniform) {
            for (int i = 0; i < 4; ++i)
                if (random_edge(border, a, b, e)) edges_.push_back(e);
            return;
        }
        scored_.clear();
        // Border splits pair with border collapses, which a random edge almost never is: those
        // always look in the split's two-ring.
        if (border || unit() < o_.local_share) {
            // Local: every directed edge out of the split's two-ring.
            near_.assign({a, b});
            for (uint32_t x : {a, b}) {
                pm_.neighbours(x, ring_);
                near_.insert(near_.end(), ring_.begin(), ring_.end());
            }
            std::sort(near_.begin(), near_.end());
            near_.erase(std::unique(near_.begin(), near_.end()), near_.end());
            for (uint32_t v : near_) {
                pm_.neighbours(v, ring_);
                for (uint32_t w : ring_) {
                    if ((v == a && w == b) || (v == b && w == a)) continue;
                    if (pm_.is_boundary_edge(v, w) != border) continue;
                    scored_.push_back({collapse_cost(v, w), {v, w}});
                }
            }
        } else {
            for (size_t i = 0; i < std::max<size_t>(1, o_.candidates); ++i)
                if (random_edge(border, a, b, e)) scored_.push_back({collapse_cost(e.first, e.second), e});
        }
        std::stable_sort(scored_.begin(), scored_.end(), [](const auto& l, const auto& r) { return l.first < r.first; });
        for (size_t i = 0; i < scored_.size() && i < 8; ++i) edges_.push_back(scored_[i].second);
    }

    ProgressiveMesh& pm_;
    SaEnergy& en_;
    const AnnealOptions& o_;
    std::mt19937_64 rng_;
    std::vector<Quadric> own_q_;         // leaf quadrics when the options bring none
    const std::vector<Quadric>& leaf_q_;
    std::vector<Quadric> node_q_;
    std::vector<uint8_t> node_q_ok_;
    std::vector<uint32_t> stack_, near_, ring_, around_;
    std::unordered_map<uint32_t, uint32_t> alias_;
    std::vector<std::pair<uint32_t, uint32_t>> edges_;
    std::vector<std::pair<double, std::pair<uint32_t, uint32_t>>> scored_;
    std::vector<ProgressiveMesh::Change> journal_;  // of the repair under way, when the caller set none
    std::vector<uint32_t> expanded_;                // a forced split's expansions
};

}  // namespace

AnnealResult anneal(ProgressiveMesh& pm, SaEnergy& energy, const AnnealOptions& o) {
    if (o.max_moves == 0 && o.time_limit <= 0 && o.target_error <= 0)
        throw std::invalid_argument("anneal: give a move budget, a time limit or a target error");
    if (o.energy == AnnealEnergy::power_mean && !(o.power >= 1))
        throw std::invalid_argument("anneal: the power mean needs p >= 1");
    AnnealResult r;
    r.faces = pm.face_count();
    r.diagonal = bbox_diagonal(pm.original());
    const auto t_setup = Clock::now();
    // The guard restores this copy (the move log cannot always be undone to the end: see reject).
    std::unique_ptr<ProgressiveMesh> start;
    HausdorffResult initial_measure;
    if (o.guard_true_hausdorff) {
        initial_measure = hausdorff(pm.original(), pm.current_mesh(), o.guard_sampling);
        r.initial_hausdorff = initial_measure.hausdorff;
        if (o.keep_best) start = std::make_unique<ProgressiveMesh>(pm);
    }

    Annealer an(pm, energy, o);
    // Revived triangles must face like their originals while annealing (see set_sides_face_originals);
    // the caller's setting comes back however this returns.
    struct SidesGuard {
        ProgressiveMesh& pm;
        bool was;
        ~SidesGuard() { pm.set_sides_face_originals(was); }
    } sides_guard{pm, pm.sides_face_originals()};
    pm.set_sides_face_originals(true);
    double e = an.energy();
    r.initial_energy = e;
    r.initial_field_hausdorff = an.field_max();

    // Automatic T0: |dE| of random moves (each undone), so that a median uphill move is accepted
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
            if (!an.reject(mv)) e = an.energy();  // kept (see reject)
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
    const size_t work_start = energy.work();
    if (o.watch_error > 0 && best_max <= o.watch_error) r.watch_seconds = 0;
    double next_report = 1.0, temperature = t0, elapsed = 0;
    const size_t L = std::max<size_t>(1, o.moves_per_temperature);
    // Back to the best state: the moves since, undone; the energy from its checkpoint at that state
    // (recomputed when that is gone, or when a move could not be undone and the state differs).
    auto roll_back_to = [&](size_t len) {
        if (log.size() <= len) return;
        bool all = true;
        while (log.size() > len) {
            if (!an.undo_mesh(log.back())) {  // rare: keep the state reached so far
                all = false;
                break;
            }
            log.pop_back();
            ++r.rolled_back;
        }
        if (!all || !energy.restore_checkpoint()) energy.recompute_all();
    };
    const bool repairs = o.repair_every > 0 && o.keep_best && o.proposal == AnnealProposal::tuned;
    size_t next_repair = o.repair_every;
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    if (o.keep_best) energy.checkpoint();  // the best state so far: the start
    for (size_t iter = 0;; ++iter) {
        // The clock is read every 64 proposals: at 1e5 moves/s a steady_clock call is not free.
        if ((iter & 63) == 0) elapsed = seconds_since(t_start);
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
        if (!accept && an.reject(mv)) continue;
        if (accept) an.accept();
        else ++r.forced;
        ++r.accepted;
        e = e_new;
        const double m = an.field_max();
        if (o.watch_error > 0 && r.watch_seconds < 0 && m <= o.watch_error) r.watch_seconds = seconds_since(t_start);
        if (o.keep_best) {
            log.push_back(mv);
            if (m < best_max || (m == best_max && e < best_e)) {
                best_max = m, best_e = e, best_len = log.size();
                r.best_seconds = seconds_since(t_start);
                energy.checkpoint();
            }
        }
        if (repairs && r.moves >= next_repair) {
            // From the best state: after a repair the move log starts again (the repair's own
            // undo is its journal), so the state it leaves is the best one met so far.
            const size_t work_repair = energy.work();
            roll_back_to(best_len);
            log.clear();
            ++r.repairs;
            const auto deadline = o.time_limit > 0 ? t_start + std::chrono::duration_cast<Clock::duration>(
                                                                   std::chrono::duration<double>(o.time_limit))
                                                   : Clock::time_point::max();
            const bool kept = an.repair(r.repair_collapses_evaluated, deadline);
            r.repairs_kept += kept;
            e = an.energy();
            best_max = an.field_max(), best_e = e, best_len = 0;
            energy.checkpoint();
            if (kept) r.best_seconds = seconds_since(t_start);
            // Repairs take at most about half the work: the next one waits at least as many moves
            // as this one cost (a repair measures hundreds of collapses; on a large mesh that is
            // more than repair_every moves). Counted in distance evaluations, not seconds: a clock
            // would make the schedule, and so the result of a fixed seed, depend on the machine's load.
            const double repair_w = double(energy.work() - work_repair);
            const double move_w = double(energy.work() - work_start) / double(r.moves);
            next_repair = r.moves + std::max<size_t>(o.repair_every, size_t(repair_w / std::max(move_w, 1e-9)));
        }
    }
    r.final_temperature = temperature;
    r.seconds = seconds_since(t_start);
    r.distances_per_move = r.moves ? double(energy.work() - work_start) / double(r.moves) : 0;
    if (o.keep_best) roll_back_to(best_len);
    energy.drop_checkpoint();
    if (o.guard_true_hausdorff) {
        r.final_measure = hausdorff(pm.original(), pm.current_mesh(), o.guard_sampling);
        r.final_hausdorff = r.final_measure.hausdorff;
        if (r.final_hausdorff > r.initial_hausdorff && o.keep_best) {
            pm = *start;
            energy.recompute_all();
            r.rolled_back += log.size();
            log.clear();
            r.reverted = true;
            r.final_hausdorff = r.initial_hausdorff;
            r.final_measure = initial_measure;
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
    SaEnergyOptions eo;
    eo.power = o.power;
    eo.backward_level = o.backward_level;
    eo.forward_weight = o.forward_weight;
    SaEnergy energy(pm, eo);
    return anneal(pm, energy, o);
}

SimplifyResult simplify_random(ProgressiveMesh& pm, size_t target_faces, uint64_t seed) {
    RandomCost cost(seed);
    return greedy_simplify(pm, target_faces, cost);
}

}  // namespace terrain
