#include "terrain/mesh/mesh.h"

#include <algorithm>
#include <unordered_map>
#include <unordered_set>

namespace terrain {

void Box3::add(Vec3 p) {
    min = {std::min(min.x, p.x), std::min(min.y, p.y), std::min(min.z, p.z)};
    max = {std::max(max.x, p.x), std::max(max.y, p.y), std::max(max.z, p.z)};
}

double Box3::diagonal() const { return empty() ? 0.0 : length(max - min); }

Box3 Mesh::bounds() const {
    Box3 b;
    for (const Vec3& p : positions) b.add(p);
    return b;
}

Vec3 face_normal(const Mesh& mesh, const Triangle& t) {
    const Vec3 a = mesh.positions[t[0]], b = mesh.positions[t[1]], c = mesh.positions[t[2]];
    return cross(b - a, c - a);
}

static uint64_t edge_key(uint32_t a, uint32_t b) { return (uint64_t(a) << 32) | b; }

std::string validate_manifold(const Mesh& mesh) {
    const size_t n = mesh.positions.size();
    std::unordered_set<uint64_t> directed;  // each directed edge at most once
    std::unordered_set<std::string> faces;
    directed.reserve(mesh.triangles.size() * 3);
    for (size_t f = 0; f < mesh.triangles.size(); ++f) {
        const Triangle& t = mesh.triangles[f];
        for (uint32_t v : t)
            if (v >= n) return "triangle " + std::to_string(f) + " has vertex index out of range";
        if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2])
            return "triangle " + std::to_string(f) + " repeats a vertex";
        Triangle s = t;
        std::sort(s.begin(), s.end());
        std::string key = std::to_string(s[0]) + "," + std::to_string(s[1]) + "," + std::to_string(s[2]);
        if (!faces.insert(key).second) return "duplicate face " + key;
        for (int i = 0; i < 3; ++i)
            if (!directed.insert(edge_key(t[i], t[(i + 1) % 3])).second)
                return "directed edge " + std::to_string(t[i]) + "->" + std::to_string(t[(i + 1) % 3]) +
                       " used twice (non-manifold or inconsistent orientation)";
    }
    return {};
}

long euler_characteristic(const Mesh& mesh) {
    std::unordered_set<uint32_t> verts;
    std::unordered_set<uint64_t> edges;
    for (const Triangle& t : mesh.triangles)
        for (int i = 0; i < 3; ++i) {
            verts.insert(t[i]);
            uint32_t a = t[i], b = t[(i + 1) % 3];
            edges.insert(edge_key(std::min(a, b), std::max(a, b)));
        }
    return long(verts.size()) - long(edges.size()) + long(mesh.triangles.size());
}

size_t count_non_ccw_xy(const Mesh& mesh) {
    size_t bad = 0;
    for (const Triangle& t : mesh.triangles)
        if (signed_area2_xy(mesh.positions[t[0]], mesh.positions[t[1]], mesh.positions[t[2]]) <= 0) ++bad;
    return bad;
}

Mesh compact(const Mesh& mesh) {
    std::vector<uint32_t> remap(mesh.positions.size(), UINT32_MAX);
    for (const Triangle& t : mesh.triangles)
        for (uint32_t v : t) remap[v] = 0;
    Mesh out;
    for (size_t v = 0; v < remap.size(); ++v)
        if (remap[v] == 0) {
            remap[v] = uint32_t(out.positions.size());
            out.positions.push_back(mesh.positions[v]);
        }
    out.triangles.reserve(mesh.triangles.size());
    for (const Triangle& t : mesh.triangles) out.triangles.push_back({remap[t[0]], remap[t[1]], remap[t[2]]});
    return out;
}

}  // namespace terrain
