#include "terrain/tiles/fill.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <stdexcept>
#include <unordered_map>
#include <unordered_set>

#include "terrain/triangulate/constrained.h"

namespace terrain {
namespace {

constexpr double kEps = 1e-9;  // in units of the tile's side
constexpr uint32_t kNew = UINT32_MAX;  // a fill point that is no data vertex

uint64_t edge_key(uint32_t a, uint32_t b) { return (uint64_t(a) << 32) | b; }
uint64_t undirected_key(uint32_t a, uint32_t b) { return a < b ? edge_key(a, b) : edge_key(b, a); }

// Sides of the unit square a point lies on: bit 0 west (u = 0), 1 south (v = 0), 2 east, 3 north.
int sides_of(const Vec3& p) {
    return (std::abs(p.x) <= kEps ? 1 : 0) | (std::abs(p.y) <= kEps ? 2 : 0) | (std::abs(p.x - 1) <= kEps ? 4 : 0) |
           (std::abs(p.y - 1) <= kEps ? 8 : 0);
}

// Position along side s (0 W, 1 S, 2 E, 3 N) of a point on it.
double along(const Vec3& p, int s) { return (s == 0 || s == 2) ? p.y : p.x; }

double segment_distance2(const Vec3& p, const Vec3& a, const Vec3& b) {
    const double dx = b.x - a.x, dy = b.y - a.y, len2 = dx * dx + dy * dy;
    const double t = len2 > 0 ? std::clamp(((p.x - a.x) * dx + (p.y - a.y) * dy) / len2, 0.0, 1.0) : 0.0;
    const double ex = a.x + t * dx - p.x, ey = a.y + t * dy - p.y;
    return ex * ex + ey * ey;
}

struct UnionFind {
    std::vector<uint32_t> up;
    explicit UnionFind(size_t n) : up(n) { std::iota(up.begin(), up.end(), 0u); }
    uint32_t find(uint32_t x) {
        while (up[x] != x) x = up[x] = up[up[x]];
        return x;
    }
    void join(uint32_t a, uint32_t b) { up[find(a)] = find(b); }
};

}  // namespace

size_t fill_tile(const GeoRect& rect, std::vector<Vec3>& vertices, std::vector<Triangle>& triangles, double height,
                 int subdivisions) {
    const double w = rect.east - rect.west, h = rect.north - rect.south;
    if (!(w > 0) || !(h > 0) || subdivisions < 1) throw std::invalid_argument("fill_tile: bad rectangle or subdivisions");
    // Everything below runs in the unit square of the tile (u east, v north): tolerances are then
    // fractions of the tile, at every level.
    auto unit = [&](const Vec3& p) { return Vec3{(p.x - rect.west) / w, (p.y - rect.south) / h, 0}; };

    // One index per position (the clip may give a border point to several triangles), then the
    // data's border: its directed edges whose reverse is missing.
    std::map<std::pair<double, double>, uint32_t> at;
    std::vector<uint32_t> canon(vertices.size());
    for (uint32_t i = 0; i < vertices.size(); ++i) canon[i] = at.try_emplace({vertices[i].x, vertices[i].y}, i).first->second;
    std::unordered_set<uint64_t> directed;
    for (const Triangle& t : triangles)
        for (int k = 0; k < 3; ++k) directed.insert(edge_key(canon[t[k]], canon[t[(k + 1) % 3]]));
    std::vector<std::pair<uint32_t, uint32_t>> border;
    for (const Triangle& t : triangles)
        for (int k = 0; k < 3; ++k) {
            const uint32_t a = canon[t[k]], b = canon[t[(k + 1) % 3]];
            if (!directed.count(edge_key(b, a))) border.push_back({a, b});
        }
    // The data covers the rectangle exactly when all of its border runs along the sides.
    bool open = triangles.empty();
    for (const auto& [a, b] : border)
        if ((sides_of(unit(vertices[a])) & sides_of(unit(vertices[b]))) == 0) open = true;
    if (!open) return 0;

    // Points of the constrained triangulation: the data's border vertices, then the fill's own.
    std::vector<Vec3> pts;
    std::vector<uint32_t> source;  // data vertex, or kNew
    std::unordered_map<uint32_t, uint32_t> point_of;
    auto data_point = [&](uint32_t v) {
        auto [it, fresh] = point_of.try_emplace(v, uint32_t(pts.size()));
        if (fresh) {
            pts.push_back(unit(vertices[v]));
            source.push_back(v);
        }
        return it->second;
    };
    std::vector<std::pair<uint32_t, uint32_t>> constraints;
    std::unordered_set<uint64_t> constrained;
    std::vector<std::pair<double, double>> covered[4];  // stretches of each side the data runs along
    for (const auto& [a, b] : border) {
        const uint32_t pa = data_point(a), pb = data_point(b);
        constraints.push_back({pa, pb});
        constrained.insert(undirected_key(pa, pb));
        const int common = sides_of(pts[pa]) & sides_of(pts[pb]);
        for (int s = 0; s < 4; ++s)
            if (common & (1 << s)) covered[s].push_back(std::minmax(along(pts[pa], s), along(pts[pb], s)));
    }
    const size_t data_points = pts.size();
    auto add_new = [&](double u, double v) {
        const Vec3 p{u, v, 0};
        const int sides = sides_of(p);
        for (int s = 0; s < 4; ++s)
            if (sides & (1 << s))
                for (const auto& [lo, hi] : covered[s])
                    if (along(p, s) >= lo - kEps && along(p, s) <= hi + kEps) return;  // the data is there
        for (size_t i = 0; i < data_points; ++i)
            if (std::abs(pts[i].x - u) <= kEps && std::abs(pts[i].y - v) <= kEps) return;
        // Not on (or a hair from) a border edge: it would split a constraint, and the data there
        // has no vertex to meet it.
        for (const auto& [a, b] : constraints)
            if (segment_distance2(p, pts[a], pts[b]) <= kEps * kEps) return;
        pts.push_back(p);
        source.push_back(kNew);
    };
    const int n = subdivisions;
    for (int j = 0; j <= n; ++j)
        for (int i = 0; i <= n; ++i) add_new(double(i) / n, double(j) / n);

    std::vector<Triangle> cdt;
    try {
        cdt = constrained_delaunay_xy(pts, constraints);
    } catch (const std::invalid_argument&) {
        return 0;  // a data border the triangulation cannot take as it is: leave the tile open
    }

    // Regions: faces joined across edges that are not data border.
    UnionFind regions(cdt.size());
    std::unordered_map<uint64_t, uint32_t> first_face;
    for (uint32_t f = 0; f < cdt.size(); ++f)
        for (int k = 0; k < 3; ++k) {
            const uint32_t a = cdt[f][k], b = cdt[f][(k + 1) % 3];
            const uint64_t key = undirected_key(a, b);
            if (constrained.count(key)) continue;
            auto [it, fresh] = first_face.try_emplace(key, f);
            if (!fresh) regions.join(f, it->second);
        }
    // Per region: does it reach a side (a face edge along one), and is it outside the data (its
    // largest face's centroid is in no data triangle)?
    std::unordered_map<uint32_t, bool> reaches_side;
    std::unordered_map<uint32_t, uint32_t> largest;
    auto area2 = [&](const Triangle& t) { return signed_area2_xy(pts[t[0]], pts[t[1]], pts[t[2]]); };
    for (uint32_t f = 0; f < cdt.size(); ++f) {
        const uint32_t r = regions.find(f);
        bool& side = reaches_side[r];
        for (int k = 0; k < 3; ++k)
            if (sides_of(pts[cdt[f][k]]) & sides_of(pts[cdt[f][(k + 1) % 3]])) side = true;
        auto [it, fresh] = largest.try_emplace(r, f);
        if (!fresh && area2(cdt[f]) > area2(cdt[it->second])) it->second = f;
    }
    auto in_data = [&](const Vec3& p) {
        for (const Triangle& t : triangles) {
            const Vec3 a = unit(vertices[t[0]]), b = unit(vertices[t[1]]), c = unit(vertices[t[2]]);
            const double d = signed_area2_xy(a, b, c);
            if (!(d > 0)) continue;
            if (signed_area2_xy(p, b, c) / d >= -1e-12 && signed_area2_xy(a, p, c) / d >= -1e-12 &&
                signed_area2_xy(a, b, p) / d >= -1e-12)
                return true;
        }
        return false;
    };
    std::unordered_map<uint32_t, bool> filled;
    for (const auto& [r, f] : largest) {
        const Triangle& t = cdt[f];
        const Vec3 c = (pts[t[0]] + pts[t[1]] + pts[t[2]]) * (1.0 / 3);
        filled[r] = reaches_side[r] && !in_data(c);
    }

    std::vector<uint32_t> vertex_of(pts.size(), kNew);
    size_t added = 0;
    for (uint32_t f = 0; f < cdt.size(); ++f) {
        if (!filled[regions.find(f)]) continue;
        Triangle out;
        for (int k = 0; k < 3; ++k) {
            const uint32_t p = cdt[f][k];
            if (vertex_of[p] == kNew) {
                if (source[p] != kNew) {
                    vertex_of[p] = source[p];
                } else {
                    vertex_of[p] = uint32_t(vertices.size());
                    // The sides exactly, so a neighbour computes the same coordinates.
                    const double u = pts[p].x, v = pts[p].y;
                    vertices.push_back({u == 1 ? rect.east : rect.west + u * w, v == 1 ? rect.north : rect.south + v * h, height});
                }
            }
            out[k] = vertex_of[p];
        }
        triangles.push_back(out);
        ++added;
    }
    return added;
}

}  // namespace terrain
