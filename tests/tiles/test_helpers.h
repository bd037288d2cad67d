// Shared test helpers for the tiles tests: file reading and an occlusion check written from the
// definition of horizon culling, independent of the CesiumJS formula the library implements.
#pragma once

#include <cmath>
#include <cstdint>
#include <fstream>
#include <iterator>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "terrain/mesh/mesh.h"

namespace terrain::test {

inline std::vector<uint8_t> read_bytes(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw std::runtime_error("cannot open " + path);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

inline std::string qmesh_path(const std::string& name) { return std::string(TERRAIN_TEST_DATA) + "/qmesh/" + name; }

// In ellipsoid-scaled space the ellipsoid is the unit sphere. X is visible from camera C when the
// segment C-X does not pass through the open unit ball. Points below the surface are treated as
// on it (as CesiumJS does), so they are visible from above their tangent plane.
inline bool visible_from(Vec3 c, Vec3 x) {
    const double lx = length(x);
    if (lx < 1) x = x * (1.0 / lx);
    const Vec3 d = x - c;
    const double dd = dot(d, d);
    double t = dd > 0 ? -dot(c, d) / dd : 0;
    t = std::fmin(1.0, std::fmax(0.0, t));
    const Vec3 q = c + d * t;
    return dot(q, q) >= 1.0 - 1e-12;
}

// Samples cameras above the surface near `around` (scaled space, within `max_angle` radians,
// heights log-uniform from 10 m to 20,000 km) and counts those that see some vertex but not the
// occlusion point: each one is a camera for which CesiumJS would wrongly cull the tile.
inline int occlusion_violations(const std::vector<Vec3>& scaled_vertices, Vec3 point, Vec3 around, double max_angle,
                                int cameras, uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> uni(0, 1);
    const Vec3 a = around * (1.0 / length(around));
    // An orthonormal frame around `a`.
    const Vec3 helper = std::abs(a.z) < 0.9 ? Vec3{0, 0, 1} : Vec3{1, 0, 0};
    Vec3 e1 = cross(a, helper);
    e1 = e1 * (1.0 / length(e1));
    const Vec3 e2 = cross(a, e1);
    int violations = 0;
    for (int k = 0; k < cameras; ++k) {
        const double ang = max_angle * std::sqrt(uni(rng)), az = 2 * M_PI * uni(rng);
        const Vec3 dir = a * std::cos(ang) + (e1 * std::cos(az) + e2 * std::sin(az)) * std::sin(ang);
        const double height_m = 10.0 * std::pow(2e6, uni(rng));
        const Vec3 c = dir * (1.0 + height_m / 6378137.0);
        if (visible_from(c, point)) continue;
        for (const Vec3& v : scaled_vertices)
            if (visible_from(c, v)) {
                ++violations;
                break;
            }
    }
    return violations;
}

}  // namespace terrain::test
