// Quadric error metric simplification (Garland and Heckbert, "Surface Simplification Using Quadric
// Error Metrics", 1997) restricted to endpoint placement: each edge offers both half-edge directions.
// Plane quadrics are area-weighted; every border edge adds a plane through it (Garland's boundary
// constraint; on terrain a horizontal-normal variant, see vertex_quadrics) with a large weight, so
// borders are kept unless collapsing along them is free. A node's quadric is the sum of its children's.
//
// The cost of from -> to, by default, is Q_from(p_to) / w_from: the area-averaged squared distance
// of the kept position from the planes that `from` stands for (the normalised form meshoptimizer
// uses). Measured with our Metro-style measurer on the bunny at 1000 faces: 0.93 % of the diagonal
// (Metro 4.07 on meshoptimizer: 0.949 %), where the plain (Q_from + Q_to)(p_to) of the paper gives
// 1.31 % and its normalised form 1.37 %: the plain sum favours collapses next to already coarse
// regions. Both variants stay available through QemOptions.
#pragma once

#include <array>

#include "terrain/simplify/greedy.h"

namespace terrain {

// Symmetric 4x4 quadric: the upper triangle of [A b; b^T c] as 10 doubles.
struct Quadric {
    std::array<double, 10> q{};  // a00 a01 a02 a11 a12 a22 b0 b1 b2 c
    double weight = 0;           // sum of the planes' weights

    // Adds w * (n.x + d)^2 for the plane n.x + d = 0 (n of unit length).
    void add_plane(Vec3 n, double d, double w);
    Quadric& operator+=(const Quadric& o);
    double evaluate(Vec3 v) const;
};

// Per original vertex: its faces' area-weighted plane quadrics plus the border penalty planes.
// General meshes: Garland's border plane, through the edge and perpendicular to its face. Terrain:
// the plane through the edge and the border's horizontal normal. Garland's plane stands nearly
// upright along a terrain border, so it sees where the border runs in xy (which the border rule
// already bounds, progressive_mesh.h) but not its height profile: on the Blanca crop at 10 %, QEM's
// eight worst posts (30.0-30.9 m) all lay on the eastern edge; with the horizontal plane the crop's
// max read 29.12 m 3D / 27.38 m vertical against 31.23 / 30.94 m, and its worst post lay inside.
// `capacity`: room reserved for a caller that appends the forest's internal nodes.
std::vector<Quadric> vertex_quadrics(const Mesh& mesh, SurfaceKind kind, double border_weight = 100.0,
                                     size_t capacity = 0);

struct QemOptions {
    bool include_kept_quadric = false;  // cost with Q_from + Q_to instead of Q_from
    bool normalise = true;              // divide by the quadric's total weight
    double border_weight = 100.0;       // border planes weigh border_weight * edge length^2
};

SimplifyResult simplify_qem(ProgressiveMesh& pm, size_t target_faces, const QemOptions& options = {});

}  // namespace terrain
