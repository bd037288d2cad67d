// Garland-Heckbert quadrics with endpoint placement (see qem.h).
#include "terrain/simplify/qem.h"

#include <algorithm>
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

std::vector<Quadric> vertex_quadrics(const Mesh& mesh, double border_weight) {
    std::vector<Quadric> out(mesh.positions.size());
    const auto& P = mesh.positions;
    struct HalfEdge {
        uint32_t lo, hi, face;
        uint8_t k;
    };
    std::vector<HalfEdge> edges;
    edges.reserve(mesh.triangles.size() * 3);
    for (uint32_t f = 0; f < mesh.triangles.size(); ++f) {
        const Triangle& t = mesh.triangles[f];
        const Vec3 n2 = face_normal(mesh, t);  // length = 2 * area
        const double len = length(n2);
        if (len > 0) {
            const Vec3 n = n2 * (1.0 / len);
            const double d = -dot(n, P[t[0]]);
            Quadric fq;
            fq.add_plane(n, d, 0.5 * len);
            for (uint32_t v : t) out[v] += fq;
        }
        for (uint8_t k = 0; k < 3; ++k)
            edges.push_back({std::min(t[k], t[(k + 1) % 3]), std::max(t[k], t[(k + 1) % 3]), f, k});
    }
    std::sort(edges.begin(), edges.end(),
              [](const HalfEdge& a, const HalfEdge& b) { return a.lo != b.lo ? a.lo < b.lo : a.hi < b.hi; });
    for (size_t i = 0; i < edges.size();) {
        size_t j = i + 1;
        while (j < edges.size() && edges[j].lo == edges[i].lo && edges[j].hi == edges[i].hi) ++j;
        if (j - i == 1) {  // a border edge: the plane through it, perpendicular to its face
            const Triangle& t = mesh.triangles[edges[i].face];
            const Vec3 a = P[t[edges[i].k]], b = P[t[(edges[i].k + 1) % 3]];
            const Vec3 fn = face_normal(mesh, t);
            Vec3 m = cross(b - a, fn);
            const double ml = length(m);
            if (ml > 0) {
                m = m * (1.0 / ml);
                Quadric bq;
                bq.add_plane(m, -dot(m, a), border_weight * dot(b - a, b - a));
                out[edges[i].lo] += bq;
                out[edges[i].hi] += bq;
            }
        }
        i = j;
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
        const double e = std::max(0.0, sum.evaluate(pm.position(to)));
        return options.normalise && sum.weight > 0 ? e / sum.weight : e;
    }
    void collapsed(const ProgressiveMesh&, uint32_t node, uint32_t from, uint32_t to) override {
        if (q.size() <= node) q.resize(node + 1);
        q[node] = q[from];
        q[node] += q[to];
    }
};

}  // namespace

SimplifyResult simplify_qem(ProgressiveMesh& pm, size_t target_faces, const QemOptions& options) {
    QuadricCost cost;
    cost.options = options;
    // Leaves carry the original vertices' quadrics; internal nodes already made (a mesh that was
    // simplified before) get the sum of their children, in creation order.
    cost.q = vertex_quadrics(pm.original(), options.border_weight);
    cost.q.resize(std::max(cost.q.size(), pm.node_count()));
    for (uint32_t id = static_cast<uint32_t>(pm.original().positions.size()); id < pm.node_count(); ++id) {
        const CollapseNode& n = pm.node(id);
        cost.q[id] = cost.q[n.child[0]];
        cost.q[id] += cost.q[n.child[1]];
    }
    return greedy_simplify(pm, target_faces, cost);
}

}  // namespace terrain
