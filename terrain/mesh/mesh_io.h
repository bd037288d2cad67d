// Reading and writing triangle meshes: OFF, PLY (ASCII and binary little-endian) and OBJ in;
// binary little-endian PLY out. Polygons with more than three corners are fan-triangulated.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

#include "terrain/mesh/mesh.h"

namespace terrain {

// Thrown for unreadable or malformed mesh files; the message names the file and the problem.
struct MeshFormatError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

// Chooses the reader from the file extension (.off, .ply, .obj, case-insensitive).
Mesh read_mesh(const std::string& path);
Mesh read_off(const std::string& path);
Mesh read_ply(const std::string& path);
Mesh read_obj(const std::string& path);

// Writes binary little-endian PLY with double coordinates; each comment becomes a `comment` line.
void write_ply(const std::string& path, const Mesh& mesh, const std::vector<std::string>& comments = {});

// The `comment` lines of a PLY header, in order (for frame origins and CRS written by write_ply).
std::vector<std::string> read_ply_comments(const std::string& path);

}  // namespace terrain
