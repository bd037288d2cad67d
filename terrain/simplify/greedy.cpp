// The greedy half-edge-collapse driver shared by the QEM and shortest-edge baselines.
#include "terrain/simplify/greedy.h"

#include <algorithm>
#include <stdexcept>
#include <vector>

namespace terrain {

namespace {

// One candidate per visible node: its cheapest legal-looking outgoing collapse (from -> to). 12
// bytes: the heap is the hot loop. A float cost orders as well as the double it rounds.
struct Entry {
    float cost;
    uint32_t from, to;
};

// A refused target stays refused until the moving node's one-ring changes; a target skipped by
// the end-game rule (kEndGame set) until the next full rescan.
constexpr uint32_t kEndGame = 0x80000000u;

// The heap holds one entry per node (its best outgoing collapse), indexed by node, so a collapse
// updates the few nodes around it in place. The cheapest directed edge of the mesh is the cheapest
// node's best: the pop order is that of a queue of every directed edge. Such a queue with lazy
// invalidation pops about nine stale entries per collapse on the bunny, each a sift through a heap
// several times larger than the L2 cache; this one sifts a few entries of a heap a third the size.
class Driver {
public:
    Driver(ProgressiveMesh& pm, CollapseCost& cost) : pm_(pm), cost_(cost), by_position_(cost.by_target_position()) {}

    SimplifyResult run(size_t target) {
        SimplifyResult r;
        r.input_faces = pm_.face_count();
        r.target_faces = target;
        size_t goal = target;
        std::string why;
        if (target < r.input_faces && (r.input_faces - target) % 2 == 1 && !has_border()) {
            goal = target + 1;
            why = "a mesh without border loses faces in pairs: stopped at the nearest count above the target";
        }
        // every node a run can make: fewer collapses than visible nodes
        const size_t capacity = pm_.node_count() + pm_.visible_nodes().size();
        if (capacity >= kEndGame) throw std::length_error("greedy simplification: too many nodes");
        node_.assign(capacity, NodeState{});
        blocked_.resize(capacity);
        fill_all();
        bool rescanned = false;
        // Set once a run got stuck one face above the goal: then the last border collapse is undone
        // and, two faces above the goal, only interior collapses are taken.
        bool interior_finish = false;
        while (pm_.face_count() > goal) {
            if (heap_.empty()) {
                if (rescanned) {  // a full rescan found nothing legal
                    if (pm_.face_count() - goal == 1 && !interior_finish && undo_border_collapse()) {
                        ++r.expansions;
                        interior_finish = true;
                        rescanned = false;
                        fill_all();
                        continue;
                    }
                    break;
                }
                fill_all();
                rescanned = true;
                continue;
            }
            const Entry e = heap_[0];
            // The next top is one of the root's two children four times in five (QEM, bunny): their
            // stars' references now, their lists after this collapse's check, so that the next
            // check's walks start in cache.
            uint32_t next[4];
            int nnext = 0;
            for (uint32_t c = 1; c <= 2 && c < heap_.size(); ++c) {
                for (uint32_t v : {heap_[c].from, heap_[c].to}) pm_.prefetch_star_ref(next[nnext++] = v);
                cost_.prefetch(heap_[c].from);  // read by its next evaluation or its collapse
            }
            if (!pm_.is_visible(e.to)) {  // a best left behind by a collapse (see after_collapse)
                evaluate(e.from);
                continue;
            }
            const size_t left = pm_.face_count() - goal;
            // Only the last two faces care which kind of collapse comes next.
            const bool border = left <= 2 ? pm_.is_boundary_edge(e.from, e.to) : false;
            if ((left == 1 && !border) || (left == 2 && border && interior_finish)) {
                refuse(e, kEndGame);
                continue;
            }
            const size_t faces_before = pm_.face_count();
            cost_.prefetch(e.from);  // the model's collapsed() reads both: their misses overlap the check
            cost_.prefetch(e.to);
            // so does that of to's heap entry (a random place in a heap larger than the L2), which
            // remove(e.to) reads after the check
            if (const uint32_t at = node_[e.to].pos; at != kNone) __builtin_prefetch(&heap_[at]);
            const uint32_t node = pm_.collapse(e.from, e.to, &collapsed_ring_);  // checks legality once; kNone = refused
            for (int i = 0; i < nnext; ++i) pm_.prefetch_star_list(next[i]);
            if (node == kNone) {
                refuse(e, 0);
                continue;
            }
            ++r.collapses;
            if (left <= 2 ? border : pm_.face_count() + 1 == faces_before) border_nodes_.push_back(node);
            rescanned = false;
            remove(e.from);
            remove(e.to);
            unblock(e.from);
            unblock(e.to);
            cost_.collapsed(pm_, node, e.from, e.to);
            after_collapse(node, e.to);
        }
        r.output_faces = pm_.face_count();
        r.exact = r.output_faces == target;
        if (r.exact)
            r.note.clear();
        else if (target > r.input_faces)
            r.note = "the target is above the input face count";
        else if (r.output_faces == goal)
            r.note = why;
        else if (r.output_faces == goal + 1)
            r.note = "one face above the target: no legal border collapse was left";
        else
            r.note = "no legal collapse was left before the target";
        return r;
    }

private:
    // Cheapest first; ties: the lower moved id, then (among one node's own candidates) the target
    // whose position leaf is lower. A leaf, not the target's id: a collapse renames the kept node
    // but keeps its leaf, so an entry onto it keeps its key under the new name (after_collapse).
    // Heap entries differ in `from`, so only a node's own candidates ever read a leaf.
    bool before(const Entry& a, const Entry& b) const {
        if (a.cost != b.cost) return a.cost < b.cost;
        if (a.from != b.from) return a.from < b.from;
        return pm_.node(a.to).position_leaf < pm_.node(b.to).position_leaf;
    }

    bool has_border() {
        for (uint32_t v : pm_.visible_nodes())
            if (pm_.is_boundary(v)) return true;
        return false;
    }

    // Expands the most recent border collapse that can be expanded (one face back).
    bool undo_border_collapse() {
        for (size_t i = border_nodes_.size(); i-- > 0;) {
            const uint32_t node = border_nodes_[i];
            if (!pm_.is_visible(node) || !pm_.why_not_expand(node).empty()) continue;
            if (pm_.expand(node)) {
                border_nodes_.erase(border_nodes_.begin() + static_cast<long>(i));
                return true;
            }
        }
        return false;
    }

    void unblock(uint32_t v) {
        if (node_[v].refused) blocked_[v].clear(), node_[v].refused = 0;
    }
    bool is_blocked(uint32_t v, uint32_t to) const {
        for (uint32_t b : blocked_[v])
            if ((b & ~kEndGame) == to) return true;
        return false;
    }

    // v's best over its whole one-ring (not blocked), into the heap; out of it when there is none.
    void evaluate(uint32_t v) {
        const Entry best = best_outgoing(v);
        if (best.from == kNone)
            remove(v);
        else
            set(v, best);
    }

    // e, the best of e.from, is refused (flag kEndGame: skipped by the end-game rule): the next best.
    void refuse(const Entry& e, uint32_t flag) {
        blocked_[e.from].push_back(e.to | flag);
        node_[e.from].refused = uint32_t(blocked_[e.from].size());
        evaluate(e.from);
    }

    // v's cheapest collapse onto a neighbour that has not refused it (from = kNone: none). All of
    // v's costs in one call: a model reads v's own data once (QEM: its 88-byte quadric).
    Entry best_outgoing(uint32_t v) {
        pm_.neighbours(v, ring_);
        costs_.resize(ring_.size());
        cost_.costs_from(pm_, v, ring_.data(), ring_.size(), costs_.data());
        Entry best{0, kNone, kNone};
        const bool refused = node_[v].refused;
        for (size_t i = 0; i < ring_.size(); ++i)
            if (!refused || !is_blocked(v, ring_[i])) offer(best, {static_cast<float>(costs_[i]), v, ring_[i]});
        return best;
    }

    // Every visible node's best, heapified once; every block lifted.
    void fill_all() {
        for (const Entry& e : heap_) node_[e.from].pos = kNone;
        heap_.clear();
        for (uint32_t v = 0; v < node_.size(); ++v) unblock(v);
        for (uint32_t v : pm_.visible_nodes()) {
            const Entry best = best_outgoing(v);
            if (best.from != kNone) heap_.push_back(best);
        }
        std::make_heap(heap_.begin(), heap_.end(), [this](const Entry& a, const Entry& b) { return before(b, a); });
        for (uint32_t i = 0; i < heap_.size(); ++i) node_[heap_[i].from].pos = i;
    }
    void offer(Entry& best, const Entry& c) const {
        if (best.from == kNone || before(c, best)) best = c;
    }

    // Around the new node (its one-ring from the collapse, collapsed_ring_): its own best, and each
    // neighbour's, which changes only by the new edge to the node, unless a refusal of it is lifted
    // (its one-ring changed), which needs its whole one-ring again.
    //
    // A neighbour n of the kept node (the ring's first `kept`) had n -> kept_node, and n's entry
    // was at most that (not refused). With a cost that sees the target's position only
    // (CollapseCost::by_target_position), n -> node costs the same, and its key is the same (the
    // node carries kept_node's position leaf), so it cannot come before n's entry: its cost is not
    // even asked for, and an entry onto kept_node is renamed onto the node in place, still n's best
    // (left pointing at the collapsed node, such entries were half of those that came to the top
    // stale on the bunny, each then costing a walk of n's one-ring). This spares the neighbours' own data (QEM:
    // their quadrics) for all but the moved node's neighbours (the rest of the ring).
    void after_collapse(uint32_t node, uint32_t kept_node) {
        const std::vector<uint32_t>& ring = collapsed_ring_.nodes;
        const size_t k = ring.size();
        // the neighbours' states and, once those are in, their heap entries: scattered, read below
        for (uint32_t n : ring) __builtin_prefetch(&node_[n]);
        for (size_t i = collapsed_ring_.kept; i < k; ++i) cost_.prefetch(ring[i]);
        costs_.resize(k);
        cost_.costs_from(pm_, node, ring.data(), k, costs_.data());
        for (uint32_t n : ring)
            if (const uint32_t at = node_[n].pos; at != kNone) __builtin_prefetch(&heap_[at]);
        Entry best{0, kNone, kNone};
        for (size_t i = 0; i < k; ++i) offer(best, {static_cast<float>(costs_[i]), node, ring[i]});
        if (best.from != kNone) set(node, best);
        for (size_t i = 0; i < k; ++i) {
            const uint32_t n = ring[i];
            // n's heap slot and its refusal count share a cache line: the refusal lists themselves
            // (rare) are read only when there are some.
            const NodeState st = node_[n];
            bool lifted = false;
            if (st.refused) {
                std::vector<uint32_t>& b = blocked_[n];
                b.erase(std::remove_if(b.begin(), b.end(), [](uint32_t x) { return !(x & kEndGame); }), b.end());
                lifted = b.size() != st.refused;
                node_[n].refused = uint32_t(b.size());
            }
            const uint32_t at = st.pos;
            if (lifted || at == kNone) {
                evaluate(n);
                continue;
            }
            // (an end-game refusal of n -> kept_node may remain)
            if (by_position_ && i < collapsed_ring_.kept && !node_[n].refused) {
                if (heap_[at].to == kept_node) heap_[at].to = node;
                continue;
            }
            // A best that pointed at the moved node (or, for n with refusals, the kept one) stays, a
            // lower bound of n's true best (its other candidates are unchanged), until it comes to
            // the top, where the node is evaluated again; many such nodes are collapsed away before
            // that, and their one-ring is not walked (bunny at 1,000 faces: 11.5 k come to the top,
            // 21.7 k before entries onto the kept node were renamed).
            const Entry c{static_cast<float>(cost_.cost(pm_, n, node)), n, node};
            if (before(c, heap_[at])) set(n, c);
        }
    }

    // ---- the indexed heap (node_[node].pos = index of its entry, kNone when it has none)
    void place(uint32_t i, const Entry& e) {
        heap_[i] = e;
        node_[e.from].pos = i;
    }
    void sift_up(uint32_t i, Entry e) {
        while (i > 0) {
            const uint32_t parent = (i - 1) / 2;
            if (!before(e, heap_[parent])) break;
            place(i, heap_[parent]);
            i = parent;
        }
        place(i, e);
    }
    void sift_down(uint32_t i, Entry e) {
        const uint32_t n = uint32_t(heap_.size());
        for (;;) {
            uint32_t c = 2 * i + 1;
            if (c >= n) break;
            if (c + 1 < n && before(heap_[c + 1], heap_[c])) ++c;
            if (!before(heap_[c], e)) break;
            place(i, heap_[c]);
            i = c;
        }
        place(i, e);
    }
    void set(uint32_t v, const Entry& e) {
        const uint32_t at = node_[v].pos;
        if (at == kNone) {
            heap_.push_back(e);
            sift_up(uint32_t(heap_.size() - 1), e);
        } else if (before(e, heap_[at])) {
            sift_up(at, e);
        } else {
            sift_down(at, e);
        }
    }
    void remove(uint32_t v) {
        const uint32_t at = node_[v].pos;
        if (at == kNone) return;
        node_[v].pos = kNone;
        const Entry last = heap_.back();
        heap_.pop_back();
        if (at == heap_.size()) return;
        if (before(last, heap_[at]))
            sift_up(at, last);
        else
            sift_down(at, last);
    }

    ProgressiveMesh& pm_;
    CollapseCost& cost_;
    std::vector<Entry> heap_;
    struct NodeState {
        uint32_t pos = kNone;  // its entry's index in heap_, kNone when it has none
        uint32_t refused = 0;  // = blocked_[node].size()
    };
    std::vector<NodeState> node_;
    std::vector<std::vector<uint32_t>> blocked_;  // by node: targets refused (see kEndGame)
    const bool by_position_;  // the cost model's by_target_position()
    std::vector<uint32_t> ring_;          // a node's one-ring (best_outgoing)
    std::vector<double> costs_;           // costs_[i]: from the ring's node to its i-th neighbour
    CollapseRing collapsed_ring_;         // the last collapse's new node's one-ring (pm_.collapse gives it)
    std::vector<uint32_t> border_nodes_;  // nodes made by border collapses, in order
};

struct EdgeLength : CollapseCost {
    double cost(const ProgressiveMesh& pm, uint32_t from, uint32_t to) override {
        return length(pm.position(from) - pm.position(to));
    }
    bool by_target_position() const override { return true; }
    void collapsed(const ProgressiveMesh&, uint32_t, uint32_t, uint32_t) override {}
};

}  // namespace

SimplifyResult greedy_simplify(ProgressiveMesh& pm, size_t target_faces, CollapseCost& cost) {
    Driver driver(pm, cost);
    return driver.run(target_faces);
}

SimplifyResult simplify_shortest_edge(ProgressiveMesh& pm, size_t target_faces) {
    EdgeLength cost;
    return greedy_simplify(pm, target_faces, cost);
}

}  // namespace terrain
