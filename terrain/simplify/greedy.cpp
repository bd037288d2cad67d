// The greedy half-edge-collapse driver shared by the QEM and shortest-edge baselines.
#include "terrain/simplify/greedy.h"

#include <algorithm>
#include <vector>

namespace terrain {

namespace {

// 12 bytes: the heap is the hot loop. A float cost orders as well as the double it rounds.
struct Entry {
    float cost;
    uint32_t from, to;
};

// std heap functions keep the LARGEST on top, so "greater" puts the cheapest first; ties: lower
// kept id, then lower moved id.
bool after(const Entry& a, const Entry& b) {
    if (a.cost != b.cost) return a.cost > b.cost;
    if (a.to != b.to) return a.to > b.to;
    return a.from > b.from;
}

class Driver {
public:
    Driver(ProgressiveMesh& pm, CollapseCost& cost) : pm_(pm), cost_(cost) {}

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
            if (heap_.size() > std::max(2 * pm_.face_count() + 4096, compact_at_)) {
                drop_stale();
                // Live entries alone may exceed the bound (refused collapses queued again, both
                // directions of an edge): compacting then on every pop was quadratic (random
                // collapses on a 178 k-face TIN: 196 s, all in make_heap). Wait for the heap to double.
                compact_at_ = 2 * heap_.size();
            }
            std::pop_heap(heap_.begin(), heap_.end(), after);
            const Entry e = heap_.back();
            heap_.pop_back();
            if (!pm_.is_visible(e.from) || !pm_.is_visible(e.to)) continue;
            const size_t left = pm_.face_count() - goal;
            // Only the last two faces care which kind of collapse comes next.
            const bool border = left <= 2 ? pm_.is_boundary_edge(e.from, e.to) : false;
            if (left == 1 && !border) continue;  // would overshoot by one
            if (left == 2 && border && interior_finish) continue;
            const size_t faces_before = pm_.face_count();
            const uint32_t node = pm_.collapse(e.from, e.to);  // checks legality once; kNone = refused
            if (node == kNone) {
                block(e);
                push_other_direction(e);
                continue;
            }
            ++r.collapses;
            if (left <= 2 ? border : pm_.face_count() + 1 == faces_before) border_nodes_.push_back(node);
            rescanned = false;
            cost_.collapsed(pm_, node, e.from, e.to);
            after_collapse(node, e.from, e.to);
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
    bool has_border() {
        for (uint32_t v : pm_.visible_nodes())
            if (pm_.is_boundary(v)) return true;
        return false;
    }

    // The cheaper direction of edge ab, or the pair of directions' entries ordered cheaper first.
    std::pair<Entry, Entry> directions(uint32_t a, uint32_t b) {
        Entry x{static_cast<float>(cost_.cost(pm_, a, b)), a, b};
        Entry y{static_cast<float>(cost_.cost(pm_, b, a)), b, a};
        if (after(x, y)) std::swap(x, y);
        return {x, y};
    }

    // Only the cheaper direction of an edge is queued; the other one is queued when that fails.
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

    void push_edge(uint32_t a, uint32_t b) {
        heap_.push_back(directions(a, b).first);
        std::push_heap(heap_.begin(), heap_.end(), after);
    }

    void push_other_direction(const Entry& e) {
        const auto [best, other] = directions(e.from, e.to);
        if (best.from != e.from) return;  // e was already the second choice
        heap_.push_back(other);
        std::push_heap(heap_.begin(), heap_.end(), after);
    }

    // Lazy invalidation leaves an entry behind for every edge a collapse removes (nine in ten pops
    // on the bunny were such entries): once the heap holds over two entries per face (a mesh has
    // about 1.5 edges per face, each queued once), a linear pass drops them (an endpoint gone) and
    // re-heapifies. Between two fill_all() calls nodes only disappear, so a dropped entry is one a
    // pop would have skipped: the pop order is unchanged.
    void drop_stale() {
        heap_.erase(std::remove_if(heap_.begin(), heap_.end(),
                                   [&](const Entry& e) { return !pm_.is_visible(e.from) || !pm_.is_visible(e.to); }),
                    heap_.end());
        std::make_heap(heap_.begin(), heap_.end(), after);
    }

    // Every directed edge of the current mesh, heapified once.
    void fill_all() {
        heap_.clear();
        blocked_.clear();
        for (uint32_t v : pm_.visible_nodes()) {
            pm_.neighbours(v, ring_);
            for (uint32_t n : ring_)
                if (n > v) heap_.push_back(directions(v, n).first);
        }
        std::make_heap(heap_.begin(), heap_.end(), after);
    }

    // An illegal collapse may become legal when the neighbourhood of its moving vertex changes;
    // park it there.
    void block(const Entry& e) {
        if (blocked_.size() <= e.from) blocked_.resize(pm_.node_count());
        blocked_[e.from].push_back(e);
    }

    void after_collapse(uint32_t node, uint32_t from, uint32_t to) {
        if (blocked_.size() > from) blocked_[from].clear();
        if (blocked_.size() > to) blocked_[to].clear();
        pm_.neighbours(node, ring_);
        for (uint32_t n : ring_) push_edge(node, n);
        for (uint32_t n : ring_) {
            if (n >= blocked_.size() || blocked_[n].empty()) continue;
            std::vector<Entry> parked;
            parked.swap(blocked_[n]);
            for (const Entry& e : parked)
                if (pm_.is_visible(e.to)) {
                    heap_.push_back(e);  // its cost is unchanged: both endpoints are the same nodes
                    std::push_heap(heap_.begin(), heap_.end(), after);
                }
        }
    }

    ProgressiveMesh& pm_;
    CollapseCost& cost_;
    std::vector<Entry> heap_;
    std::vector<std::vector<Entry>> blocked_;
    std::vector<uint32_t> ring_;
    std::vector<uint32_t> border_nodes_;  // nodes made by border collapses, in order
    size_t compact_at_ = 0;               // heap size that triggers the next drop_stale()
};

struct EdgeLength : CollapseCost {
    double cost(const ProgressiveMesh& pm, uint32_t from, uint32_t to) override {
        return length(pm.position(from) - pm.position(to));
    }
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
