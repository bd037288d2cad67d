// Exact vertical error of a simplified terrain TIN: heights compared at the original posts and at
// every proper crossing of an original edge with a simplified edge (the overlay's vertices).
#include "terrain/error/vertical_error.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>
#include <vector>

namespace terrain {

namespace {

// Uniform grid over xy boxes of items; each item is listed in every cell its box touches (CSR).
struct Grid {
    double x0 = 0, y0 = 0, cell = 1;
    long nx = 1, ny = 1;
    std::vector<uint32_t> start, items;

    long cx(double x) const { return std::clamp(static_cast<long>(std::floor((x - x0) / cell)), 0L, nx - 1); }
    long cy(double y) const { return std::clamp(static_cast<long>(std::floor((y - y0) / cell)), 0L, ny - 1); }

    template <class BoxOf>
    void build(const Box3& bounds, size_t count, BoxOf box_of) {
        x0 = bounds.min.x;
        y0 = bounds.min.y;
        const double w = std::max(bounds.max.x - bounds.min.x, 1e-300);
        const double h = std::max(bounds.max.y - bounds.min.y, 1e-300);
        // About one item per cell.
        cell = std::max(std::sqrt(w * h / static_cast<double>(std::max<size_t>(count, 1))), std::max(w, h) * 1e-6);
        nx = std::clamp(static_cast<long>(std::ceil(w / cell)), 1L, 4096L);
        ny = std::clamp(static_cast<long>(std::ceil(h / cell)), 1L, 4096L);
        cell = std::max(w / static_cast<double>(nx), h / static_cast<double>(ny));
        start.assign(static_cast<size_t>(nx * ny) + 1, 0);
        for (int pass = 0; pass < 2; ++pass) {
            std::vector<uint32_t> fill;
            if (pass == 1) {
                for (size_t i = 1; i < start.size(); ++i) start[i] += start[i - 1];
                items.assign(start.back(), 0);
                fill.assign(start.begin(), start.end() - 1);
            }
            for (uint32_t i = 0; i < count; ++i) {
                const auto [lo, hi] = box_of(i);
                for (long y = cy(lo.y); y <= cy(hi.y); ++y)
                    for (long x = cx(lo.x); x <= cx(hi.x); ++x) {
                        const size_t c = static_cast<size_t>(y * nx + x);
                        if (pass == 0)
                            ++start[c + 1];
                        else
                            items[fill[c]++] = i;
                    }
            }
        }
    }
};

double cross2(double ax, double ay, double bx, double by) { return ax * by - ay * bx; }

double segment_distance_xy(Vec3 p, Vec3 a, Vec3 b) {
    const double dx = b.x - a.x, dy = b.y - a.y, l2 = dx * dx + dy * dy;
    const double t = l2 > 0 ? std::clamp(((p.x - a.x) * dx + (p.y - a.y) * dy) / l2, 0.0, 1.0) : 0.0;
    return std::hypot(p.x - a.x - t * dx, p.y - a.y - t * dy);
}

void check_indices(const Mesh& m, const char* which) {
    if (m.triangles.empty()) throw std::invalid_argument(std::string("vertical_error: the ") + which + " mesh has no triangle");
    for (const Triangle& t : m.triangles)
        for (uint32_t v : t)
            if (v >= m.positions.size())
                throw std::invalid_argument(std::string("vertical_error: ") + which + " mesh triangle index out of range");
}

std::vector<std::pair<uint32_t, uint32_t>> unique_edges(const Mesh& m) {
    std::vector<std::pair<uint32_t, uint32_t>> e;
    e.reserve(m.triangles.size() * 3);
    for (const Triangle& t : m.triangles)
        for (int k = 0; k < 3; ++k) e.emplace_back(std::min(t[k], t[(k + 1) % 3]), std::max(t[k], t[(k + 1) % 3]));
    std::sort(e.begin(), e.end());
    e.erase(std::unique(e.begin(), e.end()), e.end());
    return e;
}

}  // namespace

VerticalError vertical_error(const Mesh& original, const Mesh& simplified) {
    check_indices(original, "original");
    check_indices(simplified, "simplified");
    VerticalError r;
    r.flipped_triangles = count_non_ccw_xy(simplified);
    const std::vector<Vec3>& sp = simplified.positions;
    const std::vector<Vec3>& op = original.positions;
    Box3 bounds = simplified.bounds();
    for (const Triangle& t : original.triangles)
        for (uint32_t v : t) bounds.add(op[v]);

    double sum2_posts = 0, sum2_all = 0;
    auto record = [&](double dz, Vec3 at, bool post) {
        if (dz > r.max) {
            r.max = dz;
            r.max_at = at;
        }
        sum2_all += dz * dz;
        if (post) {
            r.max_at_posts = std::max(r.max_at_posts, dz);
            sum2_posts += dz * dz;
        }
    };

    // --- original posts located in the simplified triangles
    Grid tri_grid;
    // A post may lie outside the simplified border by up to the border tolerance (see
    // progressive_mesh.h): boxes padded by it, so the triangle it is measured on is listed in its cell.
    const double outside_tol = border_tolerance_xy(original);
    tri_grid.build(bounds, simplified.triangles.size(), [&](uint32_t i) {
        const Triangle& t = simplified.triangles[i];
        Box3 b;
        for (uint32_t v : t) b.add(sp[v]);
        b.min.x -= outside_tol, b.min.y -= outside_tol, b.max.x += outside_tol, b.max.y += outside_tol;
        return std::pair{b.min, b.max};
    });
    std::vector<char> used(op.size(), 0);
    for (const Triangle& t : original.triangles)
        for (uint32_t v : t) used[v] = 1;
    for (uint32_t v = 0; v < op.size(); ++v) {
        if (!used[v]) continue;
        const Vec3 p = op[v];
        const size_t c = static_cast<size_t>(tri_grid.cy(p.y) * tri_grid.nx + tri_grid.cx(p.x));
        bool found = false;
        double z = 0, nearest = INFINITY, z_nearest = 0;
        for (uint32_t k = tri_grid.start[c]; k < tri_grid.start[c + 1] && !found; ++k) {
            const Triangle& t = simplified.triangles[tri_grid.items[k]];
            const Vec3 a = sp[t[0]], b = sp[t[1]], cc = sp[t[2]];
            const double area = signed_area2_xy(a, b, cc);
            if (area <= 0) continue;  // flipped: counted, not used for heights
            const double w0 = signed_area2_xy(p, b, cc), w1 = signed_area2_xy(a, p, cc), w2 = signed_area2_xy(a, b, p);
            // A tolerance relative to the triangle's size, so that posts on an edge are found.
            const double tol = -1e-12 * area;
            const double height = (w0 * a.z + w1 * b.z + w2 * cc.z) / (w0 + w1 + w2);
            if (w0 < tol || w1 < tol || w2 < tol) {
                // outside: its xy distance, for a post just outside the border (the plane extended)
                if (outside_tol > 0) {
                    const double dist = std::min({segment_distance_xy(p, a, b), segment_distance_xy(p, b, cc), segment_distance_xy(p, cc, a)});
                    if (dist < nearest) nearest = dist, z_nearest = height;
                }
                continue;
            }
            z = height;
            found = true;
        }
        if (!found && nearest <= outside_tol) z = z_nearest, found = true;
        if (!found) {
            ++r.posts_outside;
            continue;
        }
        ++r.posts;
        record(std::abs(p.z - z), p, true);
    }

    // --- proper crossings of original edges with simplified edges
    const auto s_edges = unique_edges(simplified);
    const auto o_edges = unique_edges(original);
    Grid edge_grid;
    edge_grid.build(bounds, s_edges.size(), [&](uint32_t i) {
        Box3 b;
        b.add(sp[s_edges[i].first]);
        b.add(sp[s_edges[i].second]);
        return std::pair{b.min, b.max};
    });
    std::vector<uint32_t> stamp(s_edges.size(), UINT32_MAX);
    for (uint32_t e = 0; e < o_edges.size(); ++e) {
        const Vec3 p = op[o_edges[e].first], q = op[o_edges[e].second];
        const double rx = q.x - p.x, ry = q.y - p.y;
        for (long y = edge_grid.cy(std::min(p.y, q.y)); y <= edge_grid.cy(std::max(p.y, q.y)); ++y)
            for (long x = edge_grid.cx(std::min(p.x, q.x)); x <= edge_grid.cx(std::max(p.x, q.x)); ++x) {
                const size_t c = static_cast<size_t>(y * edge_grid.nx + x);
                for (uint32_t k = edge_grid.start[c]; k < edge_grid.start[c + 1]; ++k) {
                    const uint32_t se = edge_grid.items[k];
                    if (stamp[se] == e) continue;
                    stamp[se] = e;
                    const Vec3 a = sp[s_edges[se].first], b = sp[s_edges[se].second];
                    const double sx = b.x - a.x, sy = b.y - a.y;
                    const double d = cross2(rx, ry, sx, sy);
                    const double scale = std::sqrt((rx * rx + ry * ry) * (sx * sx + sy * sy));
                    if (std::abs(d) <= 1e-12 * scale) continue;  // parallel: overlaps end at vertices
                    const double t = cross2(a.x - p.x, a.y - p.y, sx, sy) / d;
                    const double u = cross2(a.x - p.x, a.y - p.y, rx, ry) / d;
                    // Proper crossings only; endpoints are posts (simplified vertices are original ones).
                    constexpr double eps = 1e-9;
                    if (t <= eps || t >= 1 - eps || u <= eps || u >= 1 - eps) continue;
                    const double f = p.z + t * (q.z - p.z);
                    const double g = a.z + u * (b.z - a.z);
                    ++r.crossings;
                    record(std::abs(f - g), Vec3{p.x + t * rx, p.y + t * ry, f}, false);
                }
            }
    }
    if (r.posts > 0) r.rms_at_posts = std::sqrt(sum2_posts / static_cast<double>(r.posts));
    const size_t n = r.posts + r.crossings;
    if (n > 0) r.rms = std::sqrt(sum2_all / static_cast<double>(n));
    return r;
}

}  // namespace terrain
