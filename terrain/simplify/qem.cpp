// Garland-Heckbert quadrics with endpoint placement (see qem.h).
#include "terrain/simplify/qem.h"

#include <algorithm>
#include <memory>
#include <vector>

namespace terrain {

void Quadric::add_plane(Vec3 n, double d, double w) {
    q[0] += w * n.x * n.x;
    q[1] += w * n.x * n.y;
    q[2] += w * n.x * n.z;
    q[3] += w * n.y * n.y;
    q[4] += w * n.y * n.z;
    q[5] += w * n.z * n.z;
    q[6] += w * n.x * d;
    q[7] += w * n.y * d;
    q[8] += w * n.z * d;
    q[9] += w * d * d;
    weight += w;
}

Quadric& Quadric::operator+=(const Quadric& o) {
    for (size_t i = 0; i < q.size(); ++i) q[i] += o.q[i];
    weight += o.weight;
    return *this;
}

double Quadric::evaluate(Vec3 v) const {
    // v^T A v + 2 b.v + c
    const double ax = q[0] * v.x + q[1] * v.y + q[2] * v.z;
    const double ay = q[1] * v.x + q[3] * v.y + q[4] * v.z;
    const double az = q[2] * v.x + q[4] * v.y + q[5] * v.z;
    return v.x * ax + v.y * ay + v.z * az + 2 * (q[6] * v.x + q[7] * v.y + q[8] * v.z) + q[9];
}

std::vector<Quadric> vertex_quadrics(const Mesh& mesh, SurfaceKind kind, double border_weight, size_t capacity) {
    std::vector<Quadric> out;
    out.reserve(std::max(capacity, mesh.positions.size()));
    out.resize(mesh.positions.size());
    const auto& P = mesh.positions;
    // Border edges (used by one triangle) through a counting sort by lower endpoint, each lower
    // endpoint's few edges then sorted by the higher one: linear, where one global sort of all the
    // half-edges took a fifth of QEM's time on the bunny. The border planes are added in (lo, hi)
    // order, as by a global sort, so the sums are the same to the bit.
    struct HalfEdge {
        uint32_t hi, face;
        uint8_t k;
    };
    const size_t n = P.size();
    std::vector<uint32_t> off(n + 1, 0);
    for (const Triangle& t : mesh.triangles)
        for (uint8_t k = 0; k < 3; ++k) ++off[std::min(t[k], t[(k + 1) % 3]) + 1];
    for (size_t v = 0; v < n; ++v) off[v + 1] += off[v];
    const std::unique_ptr<HalfEdge[]> edges(new HalfEdge[off[n]]);  // every entry is written: no zeroing
    std::vector<uint32_t> fill(off.begin(), off.end() - 1);
    for (uint32_t f = 0; f < mesh.triangles.size(); ++f) {
        const Triangle& t = mesh.triangles[f];
        const Vec3 n2 = face_normal(mesh, t);  // length = 2 * area
        const double len = length(n2);
        if (len > 0) {
            const Vec3 nu = n2 * (1.0 / len);
            const double d = -dot(nu, P[t[0]]);
            Quadric fq;
            fq.add_plane(nu, d, 0.5 * len);
            for (uint32_t v : t) out[v] += fq;
        }
        for (uint8_t k = 0; k < 3; ++k)
            edges[fill[std::min(t[k], t[(k + 1) % 3])]++] = {std::max(t[k], t[(k + 1) % 3]), f, k};
    }
    for (uint32_t lo = 0; lo < n; ++lo) {
        HalfEdge* const first = edges.get() + off[lo];
        HalfEdge* const last = edges.get() + off[lo + 1];
        std::sort(first, last, [](const HalfEdge& a, const HalfEdge& b) { return a.hi < b.hi; });
        for (auto i = first; i != last;) {
            auto j = i + 1;
            while (j != last && j->hi == i->hi) ++j;
            if (j - i == 1) {  // a border edge: a plane through it (see qem.h)
                const Triangle& t = mesh.triangles[i->face];
                const Vec3 a = P[t[i->k]], b = P[t[(i->k + 1) % 3]], e = b - a;
                const Vec3 across = kind == SurfaceKind::terrain ? Vec3{e.y, -e.x, 0} : face_normal(mesh, t);
                Vec3 m = cross(e, across);
                const double ml = length(m);
                if (ml > 0) {
                    m = m * (1.0 / ml);
                    Quadric bq;
                    bq.add_plane(m, -dot(m, a), border_weight * dot(b - a, b - a));
                    out[lo] += bq;
                    out[i->hi] += bq;
                }
            }
            i = j;
        }
    }
    return out;
}

namespace {

struct QuadricCost : CollapseCost {
    std::vector<Quadric> q;  // by forest node id
    QemOptions options;

    double cost(const ProgressiveMesh& pm, uint32_t from, uint32_t to) override {
        Quadric sum = q[from];
        if (options.include_kept_quadric) sum += q[to];
        return finish(sum, sum.evaluate(pm.position(to)));
    }
    bool by_target_position() const override { return !options.include_kept_quadric; }
    void costs_from(const ProgressiveMesh& pm, uint32_t from, const uint32_t* to, size_t k, double* out) override {
        if (options.include_kept_quadric) return CollapseCost::costs_from(pm, from, to, k, out);
        for (size_t i = 0; i < k; ++i) pm.prefetch_position(to[i]);  // scattered: their misses overlap
        const Quadric& own = q[from];
        for (size_t i = 0; i < k; ++i) out[i] = finish(own, own.evaluate(pm.position(to[i])));
    }
    double finish(const Quadric& sum, double e) const {
        e = std::max(0.0, e);
        return options.normalise && sum.weight > 0 ? e / sum.weight : e;
    }
    void prefetch(uint32_t node) const override {
        const char* at = reinterpret_cast<const char*>(&q[node]);
        __builtin_prefetch(at);
        __builtin_prefetch(at + sizeof(Quadric) - 1);  // 88 bytes: usually two cache lines
    }
    void collapsed(const ProgressiveMesh&, uint32_t node, uint32_t from, uint32_t to) override {
        if (q.size() == node) {
            q.push_back(q[from]);  // room was reserved (simplify_qem); a resize would zero it first
        } else {
            if (q.size() < node) q.resize(node + 1);
            q[node] = q[from];
        }
        q[node] += q[to];
    }
};

}  // namespace

SimplifyResult simplify_qem(ProgressiveMesh& pm, size_t target_faces, const QemOptions& options) {
    QuadricCost cost;
    cost.options = options;
    // Leaves carry the original vertices' quadrics; internal nodes already made (a mesh that was
    // simplified before) get the sum of their children, in creation order.
    // Room for a whole forest (fewer internal nodes than leaves, per simplification): growing one
    // node at a time copied and page-faulted the array a dozen times on the bunny.
    cost.q = vertex_quadrics(pm.original(), pm.kind(), options.border_weight, pm.node_count() + pm.original().positions.size());
    cost.q.resize(std::max(cost.q.size(), pm.node_count()));
    for (uint32_t id = static_cast<uint32_t>(pm.original().positions.size()); id < pm.node_count(); ++id) {
        const CollapseNode& n = pm.node(id);
        cost.q[id] = cost.q[n.child[0]];
        cost.q[id] += cost.q[n.child[1]];
    }
    return greedy_simplify(pm, target_faces, cost);
}

}  // namespace terrain
