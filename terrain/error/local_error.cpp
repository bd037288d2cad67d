// Incremental forward/backward sample error over a progressive mesh (see local_error.h).
#include "terrain/error/local_error.h"

#include <algorithm>
#include <cmath>

namespace terrain {

namespace {

// Max, sum, sum of squares and count of one set of distances; combined in a fixed-shape tree.
struct Acc {
    double max = 0, sum = 0, sum2 = 0;
    size_t count = 0;
};

Acc combine(const Acc& a, const Acc& b) {
    return {std::max(a.max, b.max), a.sum + b.sum, a.sum2 + b.sum2, a.count + b.count};
}

// Complete binary tree over `n` leaves (padded to a power of two); the root depends on the leaf
// values only, never on the order in which they were set.
struct ReductionTree {
    size_t leaves = 1;
    std::vector<Acc> node;

    void reset(size_t n) {
        leaves = 1;
        while (leaves < n) leaves *= 2;
        node.assign(2 * leaves, Acc{});
    }
    void set(size_t i, const Acc& a, bool propagate) {
        size_t k = leaves + i;
        node[k] = a;
        if (!propagate) return;
        for (k /= 2; k >= 1; k /= 2) node[k] = combine(node[2 * k], node[2 * k + 1]);
    }
    void rebuild() {
        for (size_t k = leaves - 1; k >= 1; --k) node[k] = combine(node[2 * k], node[2 * k + 1]);
    }
    const Acc& leaf(size_t i) const { return node[leaves + i]; }
    const Acc& root() const { return node[1]; }
};

DistanceStats to_stats(const Acc& a) {
    DistanceStats s;
    s.max = a.max;
    s.samples = a.count;
    if (a.count > 0) {
        s.mean = a.sum / static_cast<double>(a.count);
        s.rms = std::sqrt(a.sum2 / static_cast<double>(a.count));
    }
    return s;
}

void add(Acc& a, double d) {
    a.max = std::max(a.max, d);
    a.sum += d;
    a.sum2 += d * d;
    ++a.count;
}

}  // namespace

struct LocalErrorField::Impl {
    const ProgressiveMesh& pm;
    std::vector<SurfaceSample> samples;  // sorted by original triangle
    std::vector<size_t> sample_start;    // CSR by original triangle
    std::vector<uint32_t> vt_start, vt;  // original vertex -> incident original triangles
    SurfaceDistance to_original;
    double density = 0;  // samples per unit area
    ReductionTree forward, backward;
    std::vector<std::array<uint32_t, 3>> image;  // current corners each backward value was computed for
    // scratch
    std::vector<uint32_t> stamp;
    uint32_t epoch = 0;
    std::vector<uint32_t> tris, stack, ring, cand;
    mutable std::vector<uint32_t> star_buf;
    std::vector<Vec3> points;
    std::vector<double> dist;

    Impl(const ProgressiveMesh& m, size_t budget) : pm(m), to_original(m.original()) {
        const Mesh& o = pm.original();
        const size_t nt = o.triangles.size();
        if (budget == 0) budget = 10 * nt;
        std::vector<SurfaceSample> raw = sample_surface(o, budget);
        double area = 0;
        for (const Triangle& t : o.triangles) area += 0.5 * length(face_normal(o, t));
        density = area > 0 ? static_cast<double>(raw.size()) / area : 0;
        // Counting sort by triangle, stable.
        sample_start.assign(nt + 1, 0);
        for (const SurfaceSample& s : raw) ++sample_start[s.triangle + 1];
        for (size_t i = 0; i < nt; ++i) sample_start[i + 1] += sample_start[i];
        samples.resize(raw.size());
        std::vector<size_t> fill(sample_start.begin(), sample_start.end() - 1);
        for (const SurfaceSample& s : raw) samples[fill[s.triangle]++] = s;

        vt_start.assign(o.positions.size() + 1, 0);
        for (const Triangle& t : o.triangles)
            for (uint32_t v : t) ++vt_start[v + 1];
        for (size_t i = 0; i < o.positions.size(); ++i) vt_start[i + 1] += vt_start[i];
        vt.resize(vt_start.back());
        std::vector<uint32_t> vfill(vt_start.begin(), vt_start.end() - 1);
        for (uint32_t t = 0; t < nt; ++t)
            for (uint32_t v : o.triangles[t]) vt[vfill[v]++] = t;

        forward.reset(nt);
        backward.reset(nt);
        image.assign(nt, {kNone, kNone, kNone});
        stamp.assign(nt, 0);
    }

    void candidates(uint32_t t, std::vector<uint32_t>& out) const {
        out.clear();
        for (uint32_t c : pm.original().triangles[t]) {
            pm.star(pm.representative(c), star_buf);
            out.insert(out.end(), star_buf.begin(), star_buf.end());
        }
        std::sort(out.begin(), out.end());
        out.erase(std::unique(out.begin(), out.end()), out.end());
    }

    Acc forward_of(uint32_t t) {
        candidates(t, cand);
        if (cand.empty()) {  // cannot happen on a valid cut; fall back to every alive triangle
            for (uint32_t u = 0; u < pm.original().triangles.size(); ++u)
                if (pm.is_alive(u)) cand.push_back(u);
        }
        std::vector<std::array<Vec3, 3>> geo(cand.size());
        for (size_t i = 0; i < cand.size(); ++i) {
            const auto c = pm.current_triangle(cand[i]);
            geo[i] = {pm.position(c[0]), pm.position(c[1]), pm.position(c[2])};
        }
        Acc a;
        for (size_t s = sample_start[t]; s < sample_start[t + 1]; ++s) {
            double best = INFINITY;
            for (const auto& g : geo) best = std::min(best, point_triangle_distance(samples[s].p, g[0], g[1], g[2]));
            add(a, best);
        }
        return a;
    }

    void backward_points(uint32_t t, std::vector<Vec3>& out) const {
        out.clear();
        const auto c = pm.current_triangle(t);
        const Vec3 a = pm.position(c[0]), b = pm.position(c[1]), d = pm.position(c[2]);
        const double area = 0.5 * length(cross(b - a, d - a));
        // The full grid of level n has (n+1)(n+2)/2 points.
        const long n = std::max(1L, std::lround(std::sqrt(2.0 * area * density)));
        const double inv = 1.0 / static_cast<double>(n);
        for (long i = 0; i <= n; ++i)
            for (long j = 0; i + j <= n; ++j)
                out.push_back(a + (b - a) * (static_cast<double>(i) * inv) + (d - a) * (static_cast<double>(j) * inv));
    }

    Acc backward_of(uint32_t t) {
        Acc a;
        if (!pm.is_alive(t)) {
            image[t] = {kNone, kNone, kNone};
            return a;
        }
        image[t] = pm.current_triangle(t);
        backward_points(t, points);
        to_original.distances(points, dist, 1);
        for (double d : dist) add(a, d);
        return a;
    }

    std::array<uint32_t, 3> image_now(uint32_t t) const {
        return pm.is_alive(t) ? pm.current_triangle(t) : std::array<uint32_t, 3>{kNone, kNone, kNone};
    }
};

LocalErrorField::LocalErrorField(const ProgressiveMesh& pm, size_t forward_samples)
    : impl_(std::make_unique<Impl>(pm, forward_samples)) {
    recompute_all();
}

LocalErrorField::~LocalErrorField() = default;

void LocalErrorField::recompute_all() {
    Impl& m = *impl_;
    const uint32_t nt = static_cast<uint32_t>(m.pm.original().triangles.size());
    for (uint32_t t = 0; t < nt; ++t) {
        m.forward.set(t, m.forward_of(t), false);
        m.backward.set(t, m.backward_of(t), false);
    }
    m.forward.rebuild();
    m.backward.rebuild();
}

size_t LocalErrorField::update_around(const std::vector<uint32_t>& nodes) {
    Impl& m = *impl_;
    const uint32_t n_leaves = static_cast<uint32_t>(m.pm.original().positions.size());
    if (++m.epoch == 0) {  // wrapped: clear the stamps
        std::fill(m.stamp.begin(), m.stamp.end(), 0);
        m.epoch = 1;
    }
    // The visible nodes whose stars may have changed: the given ones and their rings.
    std::vector<uint32_t> changed;
    for (uint32_t v : nodes) {
        if (v >= m.pm.node_count() || !m.pm.is_visible(v)) continue;
        changed.push_back(v);
        m.pm.neighbours(v, m.ring);
        changed.insert(changed.end(), m.ring.begin(), m.ring.end());
    }
    std::sort(changed.begin(), changed.end());
    changed.erase(std::unique(changed.begin(), changed.end()), changed.end());
    // Original triangles with a corner in those trees.
    m.tris.clear();
    for (uint32_t v : changed) {
        m.stack.assign(1, v);
        while (!m.stack.empty()) {
            const uint32_t x = m.stack.back();
            m.stack.pop_back();
            if (x < n_leaves) {
                for (uint32_t k = m.vt_start[x]; k < m.vt_start[x + 1]; ++k) {
                    const uint32_t t = m.vt[k];
                    if (m.stamp[t] == m.epoch) continue;
                    m.stamp[t] = m.epoch;
                    m.tris.push_back(t);
                }
                continue;
            }
            const CollapseNode& node = m.pm.node(x);
            for (uint32_t c : node.child)
                if (c != kNone) m.stack.push_back(c);
        }
    }
    const std::vector<uint32_t> tris = m.tris;  // forward_of() reuses scratch buffers
    for (uint32_t t : tris) {
        m.forward.set(t, m.forward_of(t), true);
        if (m.image_now(t) != m.image[t]) m.backward.set(t, m.backward_of(t), true);
    }
    return tris.size();
}

FieldTotals LocalErrorField::totals() const {
    FieldTotals r;
    r.forward = to_stats(impl_->forward.root());
    r.backward = to_stats(impl_->backward.root());
    r.hausdorff = std::max(r.forward.max, r.backward.max);
    return r;
}

size_t LocalErrorField::triangle_count() const { return impl_->pm.original().triangles.size(); }
double LocalErrorField::forward_max(uint32_t t) const { return impl_->forward.leaf(t).max; }
double LocalErrorField::backward_max(uint32_t t) const { return impl_->backward.leaf(t).max; }
const std::vector<SurfaceSample>& LocalErrorField::samples() const { return impl_->samples; }
std::pair<size_t, size_t> LocalErrorField::sample_range(uint32_t t) const {
    return {impl_->sample_start[t], impl_->sample_start[t + 1]};
}
void LocalErrorField::candidates(uint32_t t, std::vector<uint32_t>& out) const { impl_->candidates(t, out); }
void LocalErrorField::backward_points(uint32_t t, std::vector<Vec3>& out) const { impl_->backward_points(t, out); }

}  // namespace terrain
