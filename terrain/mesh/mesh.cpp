#include "terrain/mesh/mesh.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <vector>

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

// Keys in buckets by vertex instead of one global sort (every build validates its TIN; hash sets
// of strings first took 5.4 s on a 1.6 M-triangle TIN, and one sort of all the 64-bit keys was
// still over half of building its progressive mesh): a counting sort puts each vertex's keys in
// flat offset + data arrays, and each bucket, a handful of keys, is sorted alone. The message is
// the one an in-order scan stops at: the first triangle with a problem, and within it an index or
// repeat problem first, then a duplicate face, then its first repeated directed edge (the second
// occurrence of a key is where such a scan would stop).
namespace {
struct Key {
    uint64_t rest;  // a directed edge's head, or a face's two larger vertices
    uint32_t at;    // triangle * 3 + edge
    bool operator<(const Key& o) const { return rest != o.rest ? rest < o.rest : at < o.at; }
};
// The earliest second occurrence of any key, as triangle * 3 + edge (SIZE_MAX: none). emit(f)
// calls f(bucket vertex, key) for every key in scan order; it runs twice (count, then place), so
// no array of all the keys exists beside the bucketed one.
template <class Emit>
size_t first_repeat(size_t n, Emit emit) {
    std::vector<uint32_t> off(n + 1, 0);
    emit([&](uint32_t v, const Key&) { ++off[v + 1]; });
    for (size_t v = 0; v < n; ++v) off[v + 1] += off[v];
    std::vector<Key> sorted(off[n]);
    std::vector<uint32_t> fill(off.begin(), off.end() - 1);
    emit([&](uint32_t v, const Key& k) { sorted[fill[v]++] = k; });
    size_t best = SIZE_MAX;
    for (size_t v = 0; v < n; ++v) {
        const auto first = sorted.begin() + off[v], last = sorted.begin() + off[v + 1];
        if (last - first < 2) continue;
        std::sort(first, last);
        for (auto i = first + 1; i != last; ++i) {
            const bool second = i->rest == (i - 1)->rest && (i - 1 == first || (i - 2)->rest != i->rest);
            if (second) best = std::min<size_t>(best, i->at);
        }
    }
    return best;
}
}  // namespace

std::string validate_manifold(const Mesh& mesh) {
    const size_t n = mesh.positions.size(), nt = mesh.triangles.size();
    if (nt > UINT32_MAX / 3) return "more than " + std::to_string(UINT32_MAX / 3) + " triangles";
    size_t first_bad = nt;
    for (size_t f = 0; f < nt && first_bad == nt; ++f) {
        const Triangle& t = mesh.triangles[f];
        if (t[0] >= n || t[1] >= n || t[2] >= n || t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) first_bad = f;
    }
    // Keys of the triangles before first_bad only: a scan never gets past it.
    const size_t dup_face = first_repeat(n, [&](auto&& f) {
        for (size_t i = 0; i < first_bad; ++i) {
            Triangle s = mesh.triangles[i];
            std::sort(s.begin(), s.end());
            f(s[0], Key{edge_key(s[1], s[2]), uint32_t(3 * i)});
        }
    });
    const size_t scan_end = std::min(first_bad, dup_face == SIZE_MAX ? nt : dup_face / 3 + 1);
    const size_t dup_edge = first_repeat(n, [&](auto&& f) {
        for (size_t i = 0; i < scan_end; ++i) {
            const Triangle& t = mesh.triangles[i];
            for (uint32_t k = 0; k < 3; ++k) f(t[k], Key{t[(k + 1) % 3], uint32_t(3 * i + k)});
        }
    });

    const size_t f_face = dup_face == SIZE_MAX ? nt : dup_face / 3, f_edge = dup_edge == SIZE_MAX ? nt : dup_edge / 3;
    if (first_bad < nt && first_bad <= f_face && first_bad <= f_edge) {
        const Triangle& t = mesh.triangles[first_bad];
        for (uint32_t v : t)
            if (v >= n) return "triangle " + std::to_string(first_bad) + " has vertex index out of range";
        return "triangle " + std::to_string(first_bad) + " repeats a vertex";
    }
    if (f_face < nt && f_face <= f_edge) {
        Triangle s = mesh.triangles[f_face];
        std::sort(s.begin(), s.end());
        return "duplicate face " + std::to_string(s[0]) + "," + std::to_string(s[1]) + "," + std::to_string(s[2]);
    }
    if (f_edge < nt) {
        const Triangle& t = mesh.triangles[f_edge];
        const uint32_t i = uint32_t(dup_edge % 3);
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

// Each vertex's outgoing edges in flat offset + data arrays (a counting sort by start vertex);
// a -> b is a border edge when b's few outgoing edges do not include b -> a. Linear, where one
// sort of every half-edge and a binary search per edge took a tenth of a terrain's preparation.
std::vector<uint32_t> border_successors(const Mesh& mesh) {
    const size_t n = mesh.positions.size();
    std::vector<uint32_t> off(n + 1, 0);
    for (const Triangle& t : mesh.triangles)
        for (uint32_t v : t) ++off[v + 1];
    for (size_t v = 0; v < n; ++v) off[v + 1] += off[v];
    std::vector<uint32_t> out(off[n]);
    std::vector<uint32_t> fill(off.begin(), off.end() - 1);
    for (const Triangle& t : mesh.triangles)
        for (int k = 0; k < 3; ++k) out[fill[t[k]]++] = t[(k + 1) % 3];
    std::vector<uint32_t> next(n, UINT32_MAX);
    for (uint32_t a = 0; a < n; ++a)
        for (uint32_t i = off[a]; i < off[a + 1]; ++i) {
            const uint32_t b = out[i];
            const auto b_first = out.begin() + off[b], b_last = out.begin() + off[b + 1];
            const bool twin = std::find(b_first, b_last, a) != b_last;
            // several border edges from one vertex (a pinched border): the highest end, as before
            if (!twin && (next[a] == UINT32_MAX || b > next[a])) next[a] = b;
        }
    return next;
}

double border_tolerance_xy(const Mesh& mesh, const std::vector<uint32_t>& successors) {
    std::vector<double> lengths;
    for (uint32_t a = 0; a < successors.size(); ++a) {
        if (successors[a] == UINT32_MAX) continue;
        const Vec3 d = mesh.positions[successors[a]] - mesh.positions[a];
        lengths.push_back(std::sqrt(d.x * d.x + d.y * d.y));
    }
    if (lengths.empty()) return 0;
    std::nth_element(lengths.begin(), lengths.begin() + long(lengths.size() / 2), lengths.end());
    return 1e-3 * lengths[lengths.size() / 2];
}

double border_tolerance_xy(const Mesh& mesh) { return border_tolerance_xy(mesh, border_successors(mesh)); }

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
