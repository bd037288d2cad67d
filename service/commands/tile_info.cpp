// `terrain-lod tile-info FILE.terrain`: decodes a Cesium quantized-mesh-1.0 tile (gzip or not) and
// prints its header, counts and extensions as JSON.
#include <nlohmann/json.hpp>

#include <algorithm>
#include <fstream>
#include <iostream>
#include <iterator>
#include <stdexcept>

#include "service/args.h"
#include "service/commands/commands.h"
#include "terrain/tiles/gzip.h"
#include "terrain/tiles/quantized_mesh.h"

namespace terrain::cli {

static nlohmann::json vec_json(Vec3 p) { return {p.x, p.y, p.z}; }

static int run_tile_info(const std::vector<std::string>& argv) {
    Args args(argv, {}, {});
    const std::string& path = args.positional(0, "FILE.terrain");
    std::ifstream in(path, std::ios::binary);
    if (!in) throw std::runtime_error(path + ": cannot open");
    const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    QuantizedMeshTile tile;
    try {
        tile = decode(bytes);
    } catch (const std::exception& e) {
        throw std::runtime_error(path + ": " + e.what());
    }
    const QuantizedMeshHeader& h = tile.header;
    const std::vector<double> heights = decoded_heights(tile);
    nlohmann::json out = {
        {"file", path},
        {"bytes", bytes.size()},
        {"gzip", is_gzip(bytes)},
        {"vertices", tile.vertex_count()},
        {"triangles", tile.triangle_count()},
        {"index_bits", index_bytes(tile.vertex_count()) * 8},
        {"min_height", h.min_height},
        {"max_height", h.max_height},
        {"center", vec_json(h.center)},
        {"bounding_sphere", {{"center", vec_json(h.bounding_sphere_center)}, {"radius", h.bounding_sphere_radius}}},
        {"horizon_occlusion_point", vec_json(h.horizon_occlusion_point)},
        {"edge_vertices",
         {{"west", tile.west.size()}, {"south", tile.south.size()}, {"east", tile.east.size()}, {"north", tile.north.size()}}},
    };
    if (!heights.empty())
        out["decoded_height_range"] = {*std::min_element(heights.begin(), heights.end()),
                                       *std::max_element(heights.begin(), heights.end())};
    nlohmann::json ext = nlohmann::json::object();
    if (tile.has_oct_normals) ext["octvertexnormals"] = {{"bytes", tile.oct_normals.size()}};
    if (tile.has_watermask) ext["watermask"] = {{"bytes", tile.watermask.size()}};
    if (tile.has_metadata) {
        nlohmann::json meta = nlohmann::json::parse(tile.metadata_json, nullptr, false);
        if (meta.is_discarded()) throw std::runtime_error(path + ": metadata extension is not valid JSON");
        ext["metadata"] = meta;
    }
    out["extensions"] = ext;
    std::cout << out.dump(2) << std::endl;
    return 0;
}

extern const Command tile_info_command = {
    "tile-info", "header, counts and extensions of a Cesium quantized-mesh-1.0 tile",
    "usage: terrain-lod tile-info FILE.terrain\n\n"
    "Decodes FILE (quantized-mesh-1.0, gzip-compressed or not) and prints JSON: vertices, triangles,\n"
    "index_bits (16/32), min/max height, decoded_height_range of the vertices, center, bounding_sphere,\n"
    "horizon_occlusion_point (ellipsoid-scaled), edge vertex counts and the extensions present (metadata\n"
    "parsed). Exits 1 with a message naming the field and offset when the tile is truncated or corrupt.",
    run_tile_info, /*large_heap=*/false};

}  // namespace terrain::cli
