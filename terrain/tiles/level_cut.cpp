#include "terrain/tiles/level_cut.h"

#include <algorithm>
#include <cmath>

namespace terrain {

PostLocator::PostLocator(const ProgressiveMesh& pm, const std::vector<Vec3>* geographic)
    : pm_(pm),
      geo_(geographic),
      tri_(pm.original().positions.size(), kNone),
      corners_(pm.original().positions.size()),
      err_(pm.original().positions.size(), 0.f) {}

bool PostLocator::still_valid(uint32_t post) const {
    const uint32_t t = tri_[post];
    return t != kNone && pm_.is_alive(t) && pm_.current_triangle(t) == corners_[post];
}

// Visibility walk towards the post: from the triangle that held it last (still alive, and a
// piece of the surface that held it, so the walk is short), else from a triangle of the post's
// representative's star (the climb to the representative was a fifth of a large tile build). A
// triangle whose corners all see the post on their inner side contains it. Choosing among
// several crossable edges at random keeps the walk from cycling in a non-Delaunay mesh.
uint32_t PostLocator::locate(uint32_t post) {
    const Vec3 q = point(post);
    uint32_t t = tri_[post];
    if (t == kNone || !pm_.is_alive(t)) {
        auto star = pm_.star(pm_.representative(post));
        if (star.empty()) return kNone;
        t = star[0];
    }
    for (int steps = 0; steps < 1 << 16; ++steps) {
        const auto c = pm_.current_triangle(t);
        int crossable[3], n = 0;
        for (int i = 0; i < 3; ++i)
            if (signed_area2_xy(node_point(c[i]), node_point(c[(i + 1) % 3]), q) < 0) crossable[n++] = i;
        if (n == 0) return t;
        rng_ = rng_ * 1664525u + 1013904223u;
        const int i = crossable[(rng_ >> 16) % n];
        const uint32_t next = pm_.triangle_across(t, c[i], c[(i + 1) % 3]);
        if (next == kNone) return search(post);  // at a border of a non-convex domain: search instead
        t = next;
    }
    return search(post);
}

// Breadth-first search over triangles from the representative's star, for posts the walk cannot
// reach straight (domains with concave borders or holes). Bounded: a post farther than that from
// its representative is reported outside.
uint32_t PostLocator::search(uint32_t post) {
    const Vec3 q = point(post);
    // triangles seen by this search carry its stamp (a list searched linearly made the search
    // quadratic in its queue, up to 8,192 triangles)
    if (seen_.size() < pm_.original().triangles.size()) seen_.assign(pm_.original().triangles.size(), 0);
    if (++stamp_ == 0) std::fill(seen_.begin(), seen_.end(), 0), stamp_ = 1;
    std::vector<uint32_t>& queue = queue_;
    queue.clear();
    for (uint32_t t : pm_.star(pm_.representative(post))) queue.push_back(t), seen_[t] = stamp_;
    for (size_t head = 0; head < queue.size() && head < 8192; ++head) {
        const uint32_t t = queue[head];
        const auto c = pm_.current_triangle(t);
        bool inside = true;
        for (int i = 0; i < 3; ++i)
            if (signed_area2_xy(node_point(c[i]), node_point(c[(i + 1) % 3]), q) < 0) inside = false;
        if (inside) return t;
        for (int i = 0; i < 3; ++i) {
            const uint32_t n = pm_.triangle_across(t, c[i], c[(i + 1) % 3]);
            if (n != kNone && seen_[n] != stamp_) {
                seen_[n] = stamp_;
                queue.push_back(n);
            }
        }
    }
    return kNone;
}

uint32_t PostLocator::containing_triangle(uint32_t post) {
    if (still_valid(post)) return tri_[post];
    const uint32_t t = locate(post);
    tri_[post] = t;
    if (t == kNone) {
        err_[post] = -1;
        return kNone;
    }
    const auto c = pm_.current_triangle(t);
    corners_[post] = c;
    const Vec3 a = node_point(c[0]), b = node_point(c[1]), d = node_point(c[2]);
    const Vec3 q = point(post);
    const double area = signed_area2_xy(a, b, d);
    const double wa = signed_area2_xy(q, b, d) / area, wb = signed_area2_xy(a, q, d) / area;
    const double z = wa * a.z + wb * b.z + (1 - wa - wb) * d.z;
    err_[post] = float(std::abs(q.z - z));
    return t;
}

double PostLocator::vertical_error(uint32_t post) {
    if (pm_.is_visible(post)) return 0;  // the post is a vertex of the current mesh
    containing_triangle(post);
    return err_[post];
}

CutStats cut_to_vertical_error(ProgressiveMesh& pm, PostLocator& locator, const std::vector<uint32_t>& posts,
                               double max_error) {
    CutStats stats;
    std::vector<uint32_t> work(posts), over, next;
    std::vector<uint32_t> expand;
    while (!work.empty()) {
        ++stats.rounds;
        over.clear();
        next.clear();
        for (uint32_t p : work) {
            if (pm.is_visible(p)) continue;  // exact from now on: expansions never hide a vertex
            ++stats.checked;
            // At error 0 every post must become a vertex, also one that happens to lie on the surface.
            const double e = max_error > 0 ? locator.vertical_error(p) : -1;
            next.push_back(p);
            if (e > max_error || e < 0) over.push_back(p);
        }
        if (over.empty()) break;
        expand.clear();
        for (uint32_t p : over) expand.push_back(pm.representative(p));
        std::sort(expand.begin(), expand.end());
        expand.erase(std::unique(expand.begin(), expand.end()), expand.end());
        size_t done = 0;
        // Newest trees first: they were collapsed last, so expanding them is closest to the
        // recorded order and least often blocked.
        for (auto it = expand.rbegin(); it != expand.rend(); ++it)
            if (pm.is_visible(*it) && !pm.is_leaf(*it) && pm.force_expand(*it)) ++done;
        stats.expansions += done;
        if (done == 0) break;  // every over-error post is blocked: report, do not loop
        work.swap(next);
    }
    stats.max_error = 0;
    stats.posts_over = 0;
    for (uint32_t p : posts) {
        const double e = locator.vertical_error(p);
        stats.max_error = std::max(stats.max_error, e);
        if (e > max_error || e < 0 || (max_error <= 0 && !pm.is_visible(p))) ++stats.posts_over;
    }
    return stats;
}

}  // namespace terrain
