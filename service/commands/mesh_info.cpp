// `terrain-lod mesh-info MESH`: counts and structural checks of a triangle mesh file.
#include <nlohmann/json.hpp>
#include <iostream>

#include "service/args.h"
#include "service/commands/commands.h"
#include "terrain/mesh/mesh_io.h"

namespace terrain::cli {

static int run_mesh_info(const std::vector<std::string>& argv) {
    Args args(argv, {}, {});
    const Mesh mesh = read_mesh(args.positional(0, "MESH file"));
    const Box3 box = mesh.bounds();
    const std::string problem = validate_manifold(mesh);
    nlohmann::json out = {
        {"vertices", mesh.vertex_count()},
        {"faces", mesh.face_count()},
        {"bbox_min", {box.min.x, box.min.y, box.min.z}},
        {"bbox_max", {box.max.x, box.max.y, box.max.z}},
        {"bbox_diagonal", box.diagonal()},
        {"euler_characteristic", euler_characteristic(mesh)},
        {"manifold", problem.empty()},
    };
    if (!problem.empty()) out["problem"] = problem;
    std::cout << out.dump(2) << std::endl;
    return 0;
}

extern const Command mesh_info_command = {
    "mesh-info", "counts, bounding box and manifold check of a mesh file (OFF, PLY, OBJ)",
    "usage: terrain-lod mesh-info MESH\n\n"
    "Reads MESH (.off, .ply or .obj) and prints JSON: vertices, faces, bbox, bbox_diagonal,\n"
    "euler_characteristic and whether it is an oriented 2-manifold (with border).",
    run_mesh_info};

}  // namespace terrain::cli
