// Plain indexed triangle mesh shared by every module: positions plus vertex-index triples.
// Triangles are counter-clockwise seen from +z (terrain) or from outside (closed meshes).
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

namespace terrain {

struct Vec3 {
    double x = 0, y = 0, z = 0;
};

inline Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline Vec3 operator*(Vec3 a, double s) { return {a.x * s, a.y * s, a.z * s}; }
inline double dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline Vec3 cross(Vec3 a, Vec3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
inline double length(Vec3 a) { return std::sqrt(dot(a, a)); }

// Twice the signed area of triangle abc projected on the xy plane; > 0 when counter-clockwise.
inline double signed_area2_xy(Vec3 a, Vec3 b, Vec3 c) {
    return (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
}

using Triangle = std::array<uint32_t, 3>;

struct Box3 {
    Vec3 min{INFINITY, INFINITY, INFINITY};
    Vec3 max{-INFINITY, -INFINITY, -INFINITY};
    void add(Vec3 p);
    double diagonal() const;
    bool empty() const { return min.x > max.x; }
};

struct Mesh {
    std::vector<Vec3> positions;
    std::vector<Triangle> triangles;

    size_t vertex_count() const { return positions.size(); }
    size_t face_count() const { return triangles.size(); }
    Box3 bounds() const;
};

// Unnormalised face normal (length = twice the area).
Vec3 face_normal(const Mesh& mesh, const Triangle& t);

// Checks the structural invariants every module relies on: indices in range, no triangle with a
// repeated vertex, no duplicate face (same vertex set), every edge used at most twice and with
// opposite orientations (an oriented 2-manifold with border). Returns an empty string when valid,
// else the first problem found.
std::string validate_manifold(const Mesh& mesh);

// Euler characteristic V - E + F over the vertices that are used by at least one triangle.
long euler_characteristic(const Mesh& mesh);

// Number of triangles whose signed xy area is <= 0 (flipped or degenerate in a terrain TIN).
size_t count_non_ccw_xy(const Mesh& mesh);

// How far (in xy) a terrain's simplified border may stray from its original border: 1/1000 of
// the median xy length of the original border edges (0 without border). A grid triangulated in a
// metric frame (ENU, UTM) has curved borders: its rows and columns of posts are arcs there (the
// crop of the benchmarks turns by 9e-6 rad per post), so a border held exactly could never lose a
// post. Within this tolerance a 73 m grid's border may be simplified to chords of about 2 km.
double border_tolerance_xy(const Mesh& mesh);
// The same from border_successors(mesh), for a caller that has them.
double border_tolerance_xy(const Mesh& mesh, const std::vector<uint32_t>& successors);

// Per vertex, the next vertex along the border with the mesh on its left (the head of its border
// edge: a directed edge whose reverse no triangle holds; the highest head where a pinched vertex
// has several); UINT32_MAX for a vertex off the border. Indices must be in range.
std::vector<uint32_t> border_successors(const Mesh& mesh);

// Drops vertices no triangle uses and renumbers the rest, keeping their order.
Mesh compact(const Mesh& mesh);

}  // namespace terrain
