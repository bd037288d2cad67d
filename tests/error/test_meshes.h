// Small meshes built in the tests: boxes, unit squares, and a terrain TIN from an ESRI ASCII grid.
#pragma once

#include <cmath>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "terrain/mesh/mesh.h"

namespace terrain::testing {

// Axis-aligned box [lo, hi] as a closed mesh of 12 outward-facing triangles.
inline Mesh box_mesh(Vec3 lo, Vec3 hi) {
    Mesh m;
    for (int i = 0; i < 8; ++i)
        m.positions.push_back({(i & 1) ? hi.x : lo.x, (i & 2) ? hi.y : lo.y, (i & 4) ? hi.z : lo.z});
    // Quads (outward, counter-clockwise seen from outside), each split into two triangles.
    const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    for (const auto& q : quads) {
        m.triangles.push_back({uint32_t(q[0]), uint32_t(q[1]), uint32_t(q[2])});
        m.triangles.push_back({uint32_t(q[0]), uint32_t(q[2]), uint32_t(q[3])});
    }
    return m;
}

// Unit square [0,1]^2 at height z, two counter-clockwise triangles.
inline Mesh unit_square(double z) {
    Mesh m;
    m.positions = {{0, 0, z}, {1, 0, z}, {1, 1, z}, {0, 1, z}};
    m.triangles = {{0, 1, 2}, {0, 2, 3}};
    return m;
}

// A window of an ESRI ASCII grid (6 header lines, then rows from the north) as a TIN in a local
// metric frame: x = col * cellsize * cos(lat) * 111320, y = row-from-south * cellsize * 110574, two
// counter-clockwise triangles per cell. The window starts at the grid's south-west corner.
inline Mesh ascii_grid_tin(const std::string& path, int cols, int rows) {
    std::ifstream in(path);
    if (!in) throw std::runtime_error(path + ": cannot open");
    std::string key;
    double ncols = 0, nrows = 0, xll = 0, yll = 0, cell = 0, nodata = 0;
    in >> key >> ncols >> key >> nrows >> key >> xll >> key >> yll >> key >> cell >> key >> nodata;
    const int nc = int(ncols), nr = int(nrows);
    if (!in || cols > nc || rows > nr) throw std::runtime_error(path + ": bad header or window too large");
    std::vector<double> z(size_t(nc) * size_t(nr));
    for (double& v : z) in >> v;
    if (!in) throw std::runtime_error(path + ": truncated grid");
    const double pi = std::acos(-1.0);
    const double lat = (yll + 0.5 * nr * cell) * pi / 180;
    const double sx = cell * std::cos(lat) * 111320, sy = cell * 110574;
    Mesh m;
    for (int r = 0; r < rows; ++r)        // r = row from the south
        for (int c = 0; c < cols; ++c) {
            const int file_row = nr - 1 - r;
            m.positions.push_back({c * sx, r * sy, z[size_t(file_row) * size_t(nc) + size_t(c)]});
        }
    auto id = [&](int c, int r) { return uint32_t(r * cols + c); };
    for (int r = 0; r + 1 < rows; ++r)
        for (int c = 0; c + 1 < cols; ++c) {
            m.triangles.push_back({id(c, r), id(c + 1, r), id(c + 1, r + 1)});
            m.triangles.push_back({id(c, r), id(c + 1, r + 1), id(c, r + 1)});
        }
    return m;
}

}  // namespace terrain::testing
