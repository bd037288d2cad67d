// Independent checks of a terrain TIN, written from the definitions (not from CGAL):
// empty circumcircle (Delaunay), counter-clockwise faces, manifoldness, vertex use.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "terrain/mesh/mesh.h"

namespace terrain::test {

// > 0 when d lies strictly inside the circle through a, b, c (a, b, c counter-clockwise): the
// classic 3x3 in-circle determinant on coordinates relative to d, in long double, with a bound on
// its rounding so that cocircular grid posts (exactly 0 in exact arithmetic) do not count.
inline bool strictly_in_circle(Vec3 a, Vec3 b, Vec3 c, Vec3 d) {
    const long double ax = a.x - d.x, ay = a.y - d.y, bx = b.x - d.x, by = b.y - d.y, cx = c.x - d.x, cy = c.y - d.y;
    const long double a2 = ax * ax + ay * ay, b2 = bx * bx + by * by, c2 = cx * cx + cy * cy;
    const long double det = a2 * (bx * cy - cx * by) - b2 * (ax * cy - cx * ay) + c2 * (ax * by - bx * ay);
    const long double mag = a2 * (std::fabs(bx * cy) + std::fabs(cx * by)) + b2 * (std::fabs(ax * cy) + std::fabs(cx * ay)) +
                            c2 * (std::fabs(ax * by) + std::fabs(bx * ay));
    return det > 1e-9L * mag;
}

// Barycentric point-in-triangle test, strictly inside by a relative margin.
inline bool strictly_inside(Vec3 a, Vec3 b, Vec3 c, Vec3 p, double margin = 1e-6) {
    const double area = signed_area2_xy(a, b, c);
    if (area <= 0) return false;
    const double u = signed_area2_xy(b, c, p) / area, v = signed_area2_xy(c, a, p) / area, w = signed_area2_xy(a, b, p) / area;
    return u > margin && v > margin && w > margin;
}

// Checks a mesh from triangulate(): same positions as the input, manifold, CCW, the empty-circle
// property on `samples` random triangles against every input point, and counts unused vertices.
// Returns the number of vertices no triangle uses.
inline size_t check_tin(const Mesh& mesh, const std::vector<Vec3>& input, size_t samples = 300, unsigned seed = 7) {
    EXPECT_EQ(mesh.positions.size(), input.size());
    for (size_t i = 0; i < std::min(mesh.positions.size(), input.size()); i += std::max<size_t>(1, input.size() / 1000)) {
        EXPECT_EQ(mesh.positions[i].x, input[i].x);
        EXPECT_EQ(mesh.positions[i].y, input[i].y);
        EXPECT_EQ(mesh.positions[i].z, input[i].z);
    }
    EXPECT_EQ(validate_manifold(mesh), "");
    EXPECT_EQ(count_non_ccw_xy(mesh), 0u);
    if (!mesh.triangles.empty()) {
        std::mt19937 rng(seed);
        std::uniform_int_distribution<size_t> pick(0, mesh.triangles.size() - 1);
        size_t violations = 0;
        for (size_t s = 0; s < samples; ++s) {
            const Triangle& t = mesh.triangles[pick(rng)];
            const Vec3 a = input[t[0]], b = input[t[1]], c = input[t[2]];
            // Circumcentre (relative to a) and radius, for a cheap box filter before the predicate.
            const double bx = b.x - a.x, by = b.y - a.y, cx = c.x - a.x, cy = c.y - a.y;
            const double dd = 2 * (bx * cy - by * cx);
            const double b2 = bx * bx + by * by, c2 = cx * cx + cy * cy;
            const double ux = a.x + (cy * b2 - by * c2) / dd, uy = a.y + (bx * c2 - cx * b2) / dd;
            const double r = std::hypot(a.x - ux, a.y - uy) * 1.001 + 1e-9;
            for (size_t i = 0; i < input.size(); ++i) {
                const Vec3& p = input[i];
                if (std::abs(p.x - ux) > r || std::abs(p.y - uy) > r) continue;
                if (i == t[0] || i == t[1] || i == t[2]) continue;
                if (strictly_in_circle(a, b, c, p)) ++violations;
            }
        }
        EXPECT_EQ(violations, 0u) << "points inside sampled circumcircles";
    }
    std::vector<char> used(input.size(), 0);
    for (const Triangle& t : mesh.triangles)
        for (uint32_t v : t)
            if (v < used.size()) used[v] = 1;
    return static_cast<size_t>(std::count(used.begin(), used.end(), 0));
}

inline double max_edge_xy(const Mesh& m) {
    double best = 0;
    for (const Triangle& t : m.triangles)
        for (int k = 0; k < 3; ++k) {
            const Vec3 a = m.positions[t[k]], b = m.positions[t[(k + 1) % 3]];
            best = std::max(best, std::hypot(a.x - b.x, a.y - b.y));
        }
    return best;
}

}  // namespace terrain::test
