// See region_mesh.h.
#include "terrain/pm/region_mesh.h"

#include <algorithm>
#include <cmath>
#include <unordered_map>
#include <unordered_set>

namespace terrain {

namespace {

bool meets(const ProgressiveMesh& pm, uint32_t t, const XYBox& r) {
    const auto c = pm.current_triangle(t);
    const Vec3 a = pm.position(c[0]), b = pm.position(c[1]), d = pm.position(c[2]);
    return std::max({a.x, b.x, d.x}) >= r.min_x && std::min({a.x, b.x, d.x}) <= r.max_x &&
           std::max({a.y, b.y, d.y}) >= r.min_y && std::min({a.y, b.y, d.y}) <= r.max_y;
}

}  // namespace

Mesh region_mesh(const ProgressiveMesh& pm, const XYBox& region, std::vector<uint32_t>* visible_out) {
    if (visible_out) visible_out->clear();
    Mesh out;
    if (pm.face_count() == 0) return out;

    // Seeds. The margin doubles from a tenth of the region (or of the whole data set for a
    // degenerate region) until the grown region holds an original vertex; past the data's own
    // extent there is nothing to find.
    std::vector<uint32_t> leaves;
    XYBox grown = region;
    pm.leaves_in(grown, leaves);
    double margin = 0.1 * std::max(region.max_x - region.min_x, region.max_y - region.min_y);
    for (int i = 0; leaves.empty() && i < 64; ++i) {
        if (!(margin > 0) || !std::isfinite(margin)) margin = 1e-6 * (1 + std::fabs(region.min_x) + std::fabs(region.min_y));
        grown = {region.min_x - margin, region.min_y - margin, region.max_x + margin, region.max_y + margin};
        pm.leaves_in(grown, leaves);
        margin *= 2;
    }

    // Where the mesh is coarse a vertex's representative can lie far from it: the flood runs over
    // the rectangle holding the region and the representatives, which is convex, so the triangles
    // meeting it are edge-connected (where no hole cuts them) and the seeds are among them.
    std::unordered_set<uint32_t> reps;
    for (uint32_t leaf : leaves) {
        const uint32_t r = pm.representative(leaf);
        if (r == kNone || !reps.insert(r).second) continue;
        const Vec3 p = pm.position(r);
        grown = {std::min(grown.min_x, p.x), std::min(grown.min_y, p.y), std::max(grown.max_x, p.x), std::max(grown.max_y, p.y)};
    }
    std::unordered_set<uint32_t> seen;
    std::vector<uint32_t> queue;
    std::vector<uint32_t> sorted_reps(reps.begin(), reps.end());
    std::sort(sorted_reps.begin(), sorted_reps.end());
    for (uint32_t r : sorted_reps)
        for (uint32_t t : pm.star(r))
            if (seen.insert(t).second) queue.push_back(t);
    for (size_t q = 0; q < queue.size(); ++q) {
        const uint32_t t = queue[q];
        const auto c = pm.current_triangle(t);
        for (int k = 0; k < 3; ++k) {
            const uint32_t n = pm.triangle_across(t, c[k], c[(k + 1) % 3]);
            if (n != kNone && !seen.count(n) && meets(pm, n, grown)) {
                seen.insert(n);
                queue.push_back(n);
            }
        }
    }

    // Keep the triangles meeting the region itself, closed under the stars of their corners.
    std::unordered_set<uint32_t> keep;
    for (uint32_t t : queue) {
        if (!meets(pm, t, region)) continue;
        for (uint32_t v : pm.current_triangle(t))
            for (uint32_t s : pm.star(v)) keep.insert(s);
    }
    std::vector<uint32_t> tris(keep.begin(), keep.end());
    std::sort(tris.begin(), tris.end());
    std::vector<uint32_t> nodes;
    for (uint32_t t : tris)
        for (uint32_t v : pm.current_triangle(t)) nodes.push_back(v);
    std::sort(nodes.begin(), nodes.end());
    nodes.erase(std::unique(nodes.begin(), nodes.end()), nodes.end());
    std::unordered_map<uint32_t, uint32_t> index;
    index.reserve(nodes.size());
    for (uint32_t v : nodes) {
        index.emplace(v, uint32_t(out.positions.size()));
        out.positions.push_back(pm.position(v));
    }
    out.triangles.reserve(tris.size());
    for (uint32_t t : tris) {
        const auto c = pm.current_triangle(t);
        out.triangles.push_back({index[c[0]], index[c[1]], index[c[2]]});
    }
    if (visible_out) *visible_out = std::move(nodes);
    return out;
}

}  // namespace terrain
