// Sutherland-Hodgman clipping of each triangle against the four sides of a tile rectangle, with
// every polygon vertex and edge remembering what it lies on, so that crossings are computed from
// the global edge rather than from an already clipped piece of it (see clip.h for why).
#include "terrain/tiles/clip.h"

#include <algorithm>
#include <map>
#include <tuple>

namespace terrain {
namespace {

// What a clipped-polygon edge lies on: a global mesh edge (a < b) or one of the rectangle's sides.
struct Support {
    uint32_t a = kNoGlobal, b = kNoGlobal;  // global edge, a < b
    int side = -1;                          // 0 west, 1 south, 2 east, 3 north
};

// Identity of a polygon vertex, used to share vertices within the tile.
struct Key {
    uint32_t a = kNoGlobal, b = kNoGlobal;  // global vertex (b == kNoGlobal) or global edge of a crossing
    int side = -1;                          // crossing's side, or -2 - corner index for a corner
    bool operator<(const Key& o) const { return std::tie(a, b, side) < std::tie(o.a, o.b, o.side); }
};

struct PolyVertex {
    LonLatHeight p;
    Key key;
    Support next;  // support of the edge from this vertex to the next one
};

// Signed distance to side s, >= 0 inside: west lon>=W, south lat>=S, east lon<=E, north lat<=N.
double inside_distance(const LonLatHeight& p, const GeoRect& r, int s) {
    switch (s) {
        case 0: return p.x - r.west;
        case 1: return p.y - r.south;
        case 2: return r.east - p.x;
        default: return r.north - p.y;
    }
}

double side_value(const GeoRect& r, int s) {
    return s == 0 ? r.west : s == 1 ? r.south : s == 2 ? r.east : r.north;
}

// Corner shared by sides s and t (one vertical, one horizontal).
int corner_index(int s, int t) {
    const int v = (s == 0 || s == 2) ? s : t, h = (s == 1 || s == 3) ? s : t;
    return (v == 0 ? 0 : 1) + (h == 1 ? 0 : 2);  // 0 SW, 1 SE, 2 NW, 3 NE
}

LonLatHeight corner_point(const GeoRect& r, int c) {
    return {(c & 1) ? r.east : r.west, (c & 2) ? r.north : r.south, 0.0};
}

// Crossing of side s by the global edge (a, b), computed from the canonical endpoints only.
LonLatHeight edge_crossing(const std::vector<LonLatHeight>& v, uint32_t a, uint32_t b, const GeoRect& r, int s) {
    const LonLatHeight& p = v[a];
    const LonLatHeight& q = v[b];
    const double L = side_value(r, s);
    LonLatHeight out;
    if (s == 0 || s == 2) {
        const double t = (L - p.x) / (q.x - p.x);
        out = {L, p.y + t * (q.y - p.y), p.z + t * (q.z - p.z)};
    } else {
        const double t = (L - p.y) / (q.y - p.y);
        out = {p.x + t * (q.x - p.x), L, p.z + t * (q.z - p.z)};
    }
    return out;
}

}  // namespace

ClippedTile clip_to_rect(const std::vector<LonLatHeight>& vertices, const std::vector<Triangle>& triangles,
                         const std::vector<uint32_t>& candidates, const GeoRect& rect) {
    ClippedTile tile;
    std::map<Key, uint32_t> index;  // tile vertex per key
    std::vector<PolyVertex> poly, next;
    std::vector<uint32_t> ids;

    for (uint32_t f : candidates) {
        const Triangle& t = triangles[f];
        const LonLatHeight &p0 = vertices[t[0]], &p1 = vertices[t[1]], &p2 = vertices[t[2]];
        if (std::max({p0.x, p1.x, p2.x}) < rect.west || std::min({p0.x, p1.x, p2.x}) > rect.east ||
            std::max({p0.y, p1.y, p2.y}) < rect.south || std::min({p0.y, p1.y, p2.y}) > rect.north)
            continue;
        poly.clear();
        for (int i = 0; i < 3; ++i) {
            const uint32_t a = t[i], b = t[(i + 1) % 3];
            poly.push_back({vertices[a], {a, kNoGlobal, -1}, {std::min(a, b), std::max(a, b), -1}});
        }
        for (int s = 0; s < 4 && !poly.empty(); ++s) {
            next.clear();
            for (size_t i = 0; i < poly.size(); ++i) {
                const PolyVertex& cur = poly[i];
                const PolyVertex& nxt = poly[(i + 1) % poly.size()];
                const double dc = inside_distance(cur.p, rect, s), dn = inside_distance(nxt.p, rect, s);
                if (dc >= 0) next.push_back(cur);
                if ((dc > 0 && dn < 0) || (dc < 0 && dn > 0)) {
                    PolyVertex x;
                    if (cur.next.side < 0) {
                        x.p = edge_crossing(vertices, cur.next.a, cur.next.b, rect, s);
                        x.key = {cur.next.a, cur.next.b, s};
                    } else {
                        const int c = corner_index(cur.next.side, s);
                        x.p = corner_point(rect, c);
                        x.key = {kNoGlobal, kNoGlobal, -2 - c};
                    }
                    // Leaving the inside: the edge after the crossing runs along side s.
                    // Entering: it continues on the edge the crossing lies on.
                    if (dc > 0) {
                        next.back().next = cur.next;  // cur -> x keeps cur's support
                        x.next = {kNoGlobal, kNoGlobal, s};
                    } else {
                        x.next = cur.next;
                    }
                    next.push_back(x);
                } else if (dc >= 0 && dn < 0) {
                    // cur lies on the line and the edge leaves: what follows runs along side s.
                    next.back().next = {kNoGlobal, kNoGlobal, s};
                }
            }
            poly.swap(next);
        }
        if (poly.size() < 3) continue;

        // Corners get their height from the global surface: interpolate within this triangle.
        ids.clear();
        const double area = signed_area2_xy(p0, p1, p2);
        for (PolyVertex& pv : poly) {
            const double w0 = signed_area2_xy(pv.p, p1, p2) / area, w1 = signed_area2_xy(p0, pv.p, p2) / area;
            if (pv.key.side <= -2) pv.p.z = w0 * p0.z + w1 * p1.z + (1 - w0 - w1) * p2.z;
            auto [it, fresh] = index.try_emplace(pv.key, uint32_t(tile.vertices.size()));
            if (fresh) {
                const bool global = pv.key.b == kNoGlobal && pv.key.side == -1;
                tile.vertices.push_back(pv.p);
                tile.global_id.push_back(global ? pv.key.a : kNoGlobal);
                tile.source_triangle.push_back(f);
                tile.weights.push_back(global ? Vec3{pv.key.a == t[0] ? 1.0 : 0.0, pv.key.a == t[1] ? 1.0 : 0.0,
                                                     pv.key.a == t[2] ? 1.0 : 0.0}
                                              : Vec3{w0, w1, 1 - w0 - w1});
            }
            if (ids.empty() || ids.back() != it->second) ids.push_back(it->second);
        }
        if (ids.size() > 1 && ids.front() == ids.back()) ids.pop_back();
        for (size_t i = 1; i + 1 < ids.size(); ++i) {
            const Triangle tri{ids[0], ids[i], ids[i + 1]};
            if (signed_area2_xy(tile.vertices[tri[0]], tile.vertices[tri[1]], tile.vertices[tri[2]]) > 0)
                tile.triangles.push_back(tri);
        }
    }
    return tile;
}

}  // namespace terrain
