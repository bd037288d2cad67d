#include "terrain/mesh/distance.h"

#include <algorithm>
#include <cmath>

namespace terrain {
namespace {

Vec3 closest_on_segment(Vec3 p, Vec3 a, Vec3 b) {
    const Vec3 ab = b - a;
    const double len2 = dot(ab, ab);
    if (len2 <= 0) return a;
    const double t = std::clamp(dot(p - a, ab) / len2, 0.0, 1.0);
    return a + ab * t;
}

}  // namespace

double point_triangle_distance(Vec3 p, Vec3 a, Vec3 b, Vec3 c) {
    // Ericson, Real-Time Collision Detection 5.1.5: find the Voronoi region of p.
    const Vec3 ab = b - a, ac = c - a, bc = c - b;
    const Vec3 n = cross(ab, ac);
    const double scale = std::max({dot(ab, ab), dot(ac, ac), dot(bc, bc)});
    if (dot(n, n) <= 1e-24 * scale * scale) {
        // Degenerate (a segment or a point): the closest of the three sides.
        const double d0 = length(p - closest_on_segment(p, a, b));
        const double d1 = length(p - closest_on_segment(p, b, c));
        const double d2 = length(p - closest_on_segment(p, c, a));
        return std::min({d0, d1, d2});
    }
    const Vec3 ap = p - a;
    const double d1 = dot(ab, ap), d2 = dot(ac, ap);
    if (d1 <= 0 && d2 <= 0) return length(ap);
    const Vec3 bp = p - b;
    const double d3 = dot(ab, bp), d4 = dot(ac, bp);
    if (d3 >= 0 && d4 <= d3) return length(bp);
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) return length(p - (a + ab * (d1 / (d1 - d3))));
    const Vec3 cp = p - c;
    const double d5 = dot(ab, cp), d6 = dot(ac, cp);
    if (d6 >= 0 && d5 <= d6) return length(cp);
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) return length(p - (a + ac * (d2 / (d2 - d6))));
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
        return length(p - (b + bc * ((d4 - d3) / ((d4 - d3) + (d5 - d6)))));
    // Inside the face: the distance to the plane.
    return std::abs(dot(ap, n)) / length(n);
}

}  // namespace terrain
