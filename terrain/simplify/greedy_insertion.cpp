// Greedy insertion (Garland & Heckbert 1995, algorithm III): see greedy_insertion.h.
//
// Design:
// - The Delaunay triangulation (CGAL, exact predicates) runs on scaled integer post coordinates
//   (i sx, j sy) with sx : sy ~ dx : dy, so it is Delaunay for the grid's true aspect, every
//   coordinate is an exact double, and three collinear posts stay exactly collinear (no sliver
//   appears where the grid has a straight line of posts).
// - Containment and interpolation run in integer grid indices: a post is in a face when its three
//   edge orientations (int64, exact) are >= 0. Linear interpolation is affine-invariant, so the
//   index-space surface is the (x, y) surface.
// - err[p] always holds the current error of every post not yet inserted: inserting a vertex
//   replaces the faces of its conflict zone by its star, so rescanning the faces incident to the
//   new vertex rewrites every post whose surface changed (the paper's "update the candidates of the
//   changed triangles"). A post on an edge is interpolated along that edge alone, from its
//   endpoints in grid-index order, so both faces sharing the edge write the same bits.
// - One heap entry per scanned face, its worst post; an entry is stale when its post was inserted
//   or its error is no longer err[post] (lazy invalidation). A valid top is a true global maximum:
//   the worst post's face pushed it when last scanned and its error has not changed since.
#include "terrain/simplify/greedy_insertion.h"

#include <CGAL/Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <stdexcept>
#include <string>

namespace terrain {

namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Vb = CGAL::Triangulation_vertex_base_with_info_2<uint32_t, K>;  // output vertex index
using Fb = CGAL::Triangulation_face_base_2<K>;
using Tds = CGAL::Triangulation_data_structure_2<Vb, Fb>;
using Dt = CGAL::Delaunay_triangulation_2<K, Tds>;

struct Candidate {
    double err;
    uint32_t post;
};
// Max-heap order: larger error first, then lower grid index.
struct Lower {
    bool operator()(const Candidate& a, const Candidate& b) const {
        return a.err < b.err || (a.err == b.err && a.post > b.post);
    }
};

bool better(double err, uint32_t post, double best_err, uint32_t best_post) {
    return err > best_err || (err == best_err && post < best_post);
}

class Inserter {
public:
    Inserter(const HeightGrid& g) : g_(g), w_(g.width) {
        const size_t n = size_t(g.width) * size_t(g.height);
        err_.assign(n, 0.0);
        inserted_.assign(n, 0);
        // Integer scales in the ratio of the spacings (1024 steps on the shorter side: the
        // triangulation's aspect is off by at most 0.05 %, which only matters for exact ties).
        const double r = g.dy / g.dx;
        constexpr double kSteps = 1024, kMax = double(1 << 20);
        sx_ = r >= 1 ? kSteps : std::clamp(std::round(kSteps / r), 1.0, kMax);
        sy_ = r >= 1 ? std::clamp(std::round(kSteps * r), 1.0, kMax) : kSteps;
    }

    GreedyInsertionResult run(size_t target, double stop_error) {
        const uint32_t W = uint32_t(w_), H = uint32_t(g_.height);
        const size_t max_faces = 2 * size_t(W - 1) * size_t(H - 1);
        target = std::clamp<size_t>(target, 2, max_faces);
        for (uint32_t p : {0u, W - 1, (H - 1) * W, (H - 1) * W + W - 1}) insert(p);
        for (auto f = dt_.finite_faces_begin(); f != dt_.finite_faces_end(); ++f) scan(f);

        while (dt_.number_of_faces() < target) {
            while (!heap_.empty() && stale(heap_.top())) heap_.pop();
            if (heap_.empty()) break;  // every post is a vertex (cannot happen below max_faces)
            if (heap_.top().err <= stop_error) break;  // the top is the worst post: all are within
            uint32_t post = heap_.top().post;
            if (target - dt_.number_of_faces() == 1 && !on_border(post)) {
                // An interior post would overshoot by one: take the worst border post instead.
                double best = -1;
                uint32_t best_post = UINT32_MAX;
                auto consider = [&](uint32_t p) {
                    if (!inserted_[p] && better(err_[p], p, best, best_post)) best = err_[p], best_post = p;
                };
                for (uint32_t i = 0; i < W; ++i) consider(i), consider((H - 1) * W + i);
                for (uint32_t j = 0; j < H; ++j) consider(j * W), consider(j * W + W - 1);
                if (best_post == UINT32_MAX) break;
                post = best_post;
            } else {
                heap_.pop();
            }
            const Dt::Vertex_handle v = insert(post);
            Dt::Face_circulator f = dt_.incident_faces(v), end = f;
            do {
                if (!dt_.is_infinite(f)) scan(f);
            } while (++f != end);
        }

        GreedyInsertionResult r;
        r.target_triangles = target;
        r.vertex_posts = order_;
        r.mesh.positions.reserve(order_.size());
        for (uint32_t p : order_)
            r.mesh.positions.push_back({g_.x0 + g_.dx * double(p % W), g_.y0 + g_.dy * double(p / W), g_.heights[p]});
        r.mesh.triangles.reserve(dt_.number_of_faces());
        for (auto f = dt_.finite_faces_begin(); f != dt_.finite_faces_end(); ++f)
            r.mesh.triangles.push_back({f->vertex(0)->info(), f->vertex(1)->info(), f->vertex(2)->info()});
        for (size_t p = 0; p < err_.size(); ++p)
            if (!inserted_[p]) r.max_error = std::max(r.max_error, err_[p]);
        r.exact = r.mesh.face_count() == target;
        return r;
    }

private:
    bool stale(const Candidate& c) const { return inserted_[c.post] || err_[c.post] != c.err; }
    bool on_border(uint32_t p) const {
        const uint32_t i = p % uint32_t(w_), j = p / uint32_t(w_);
        return i == 0 || j == 0 || i + 1 == uint32_t(w_) || j + 1 == uint32_t(g_.height);
    }

    Dt::Vertex_handle insert(uint32_t p) {
        const double i = double(p % uint32_t(w_)), j = double(p / uint32_t(w_));
        const Dt::Vertex_handle v = dt_.insert(K::Point_2(i * sx_, j * sy_));
        v->info() = uint32_t(order_.size());
        order_.push_back(p);
        inserted_[p] = 1;
        return v;
    }

    // Interpolated height at post (pi, pj) on edge u-v (grid indices), computed from the endpoint
    // with the lower index, so the two faces of the edge agree exactly.
    double on_edge(uint32_t u, uint32_t v, int64_t pi, int64_t pj) const {
        if (u > v) std::swap(u, v);
        const int64_t ui = u % uint32_t(w_), uj = u / uint32_t(w_), vi = v % uint32_t(w_), vj = v / uint32_t(w_);
        const double t = double((pi - ui) * (vi - ui) + (pj - uj) * (vj - uj)) /
                         double((vi - ui) * (vi - ui) + (vj - uj) * (vj - uj));
        return g_.heights[u] + t * (g_.heights[v] - g_.heights[u]);
    }

    void scan(Dt::Face_handle f) {
        const uint32_t W = uint32_t(w_);
        const uint32_t a = order_[f->vertex(0)->info()], b = order_[f->vertex(1)->info()], c = order_[f->vertex(2)->info()];
        const int64_t ai = a % W, aj = a / W, bi = b % W, bj = b / W, ci = c % W, cj = c / W;
        const double ha = g_.heights[a], hb = g_.heights[b], hc = g_.heights[c];
        const double area = double((bi - ai) * (cj - aj) - (bj - aj) * (ci - ai));  // > 0: CCW
        const int64_t i0 = std::min({ai, bi, ci}), i1 = std::max({ai, bi, ci});
        const int64_t j0 = std::min({aj, bj, cj}), j1 = std::max({aj, bj, cj});
        double best = -1;
        uint32_t best_post = UINT32_MAX;
        for (int64_t j = j0; j <= j1; ++j)
            for (int64_t i = i0; i <= i1; ++i) {
                const int64_t wa = (ci - bi) * (j - bj) - (cj - bj) * (i - bi);  // orient(b, c, p)
                const int64_t wb = (ai - ci) * (j - cj) - (aj - cj) * (i - ci);  // orient(c, a, p)
                const int64_t wc = (bi - ai) * (j - aj) - (bj - aj) * (i - ai);  // orient(a, b, p)
                if (wa < 0 || wb < 0 || wc < 0) continue;
                const uint32_t p = uint32_t(j) * W + uint32_t(i);
                if (inserted_[p]) continue;
                double z;
                if (wa == 0) z = on_edge(b, c, i, j);
                else if (wb == 0) z = on_edge(c, a, i, j);
                else if (wc == 0) z = on_edge(a, b, i, j);
                else z = (double(wa) * ha + double(wb) * hb + double(wc) * hc) / area;
                const double e = std::abs(g_.heights[p] - z);
                err_[p] = e;
                if (better(e, p, best, best_post)) best = e, best_post = p;
            }
        if (best_post != UINT32_MAX) heap_.push({best, best_post});
    }

    const HeightGrid& g_;
    int w_;
    double sx_ = 1, sy_ = 1;
    Dt dt_;
    std::vector<double> err_;
    std::vector<uint8_t> inserted_;
    std::vector<uint32_t> order_;  // post of each output vertex
    std::priority_queue<Candidate, std::vector<Candidate>, Lower> heap_;
};

}  // namespace

GreedyInsertionResult greedy_insertion(const HeightGrid& grid, size_t target_triangles, double stop_error) {
    auto fail = [](const std::string& what) { throw std::invalid_argument("greedy_insertion: " + what); };
    if (grid.width < 2 || grid.height < 2)
        fail("grid of " + std::to_string(grid.width) + " x " + std::to_string(grid.height) + " posts (need 2 x 2)");
    const size_t n = size_t(grid.width) * size_t(grid.height);
    if (n > size_t(std::numeric_limits<uint32_t>::max())) fail("grid of more than 2^32 - 1 posts");
    if (grid.heights.size() != n)
        fail(std::to_string(grid.heights.size()) + " heights for " + std::to_string(n) + " posts");
    if (!(grid.dx > 0) || !(grid.dy > 0) || !std::isfinite(grid.dx) || !std::isfinite(grid.dy))
        fail("post spacing must be positive and finite");
    if (!std::isfinite(grid.x0) || !std::isfinite(grid.y0)) fail("grid origin must be finite");
    for (size_t p = 0; p < n; ++p)
        if (!std::isfinite(grid.heights[p]))
            fail("non-finite height at post " + std::to_string(p % size_t(grid.width)) + ", " +
                 std::to_string(p / size_t(grid.width)));
    if (std::isnan(stop_error)) fail("stop_error is NaN");
    return Inserter(grid).run(target_triangles, stop_error);
}

}  // namespace terrain
