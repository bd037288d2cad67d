// `terrain-lod tile INPUT --out DIR`: the whole pipeline from a terrain file to a Cesium
// quantized-mesh pyramid on disk: ingest -> Delaunay TIN in the data's geographic plane ->
// progressive mesh simplified by QEM to its coarsest state -> per level, the cut at that level's
// vertical error, clipped to every tile.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "service/args.h"
#include "service/commands/commands.h"
#include "terrain/ingest/ingest.h"
#include "terrain/tiles/layer_json.h"
#include "terrain/tiles/pyramid.h"
#include "terrain/tiles/terrain_model.h"

namespace terrain::cli {

namespace fs = std::filesystem;

static void write_file(const fs::path& path, const void* data, size_t size) {
    fs::create_directories(path.parent_path());
    std::ofstream out(path, std::ios::binary);
    out.write(static_cast<const char*>(data), std::streamsize(size));
    if (!out) throw std::runtime_error("cannot write " + path.string());
}

static int run_tile(const std::vector<std::string>& argv) {
    Args args(argv, {"out", "max-zoom", "crs", "format", "z-units", "quality", "max-edge-factor", "anneal-seconds"}, {"quiet"});
    const std::string input = args.positional(0, "INPUT file");
    const auto out = args.get("out");
    if (!out) throw UsageError("missing --out DIR");
    const double quality = args.get_double("quality", 1.0);
    if (!(quality > 0)) throw UsageError("--quality must be > 0");
    const bool quiet = args.has("quiet");
    const auto t0 = std::chrono::steady_clock::now();
    auto seconds = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };

    IngestOptions io;
    io.crs = args.get("crs", "");
    io.format = args.get("format", "");
    io.z_units = args.get("z-units", "");
    const IngestResult data = ingest(input, io);
    TerrainModel model = build_terrain_model(data, args.get_double("max-edge-factor", 3.0));
    ProgressiveMesh& pm = model.pm;  // cut in place: a copy held a second forest (trinidad.nc peak 2.84 -> 2.13 GB)
    const double simplify_s = seconds();

    PyramidOptions po;
    po.max_zoom = int(args.get_int("max-zoom", -1));
    if (po.max_zoom > kMaxTileLevel) throw UsageError("--max-zoom must be <= " + std::to_string(kMaxTileLevel));
    po.post_spacing_m = data.post_spacing_m;
    po.quality = quality;
    po.anneal_seconds = args.get_double("anneal-seconds", 0);
    if (!(po.anneal_seconds >= 0)) throw UsageError("--anneal-seconds must be >= 0");
    po.progress = [&](double f, const char*) {
        if (quiet) return;
        const int width = 40, done = int(f * width + 0.5);
        std::fprintf(stderr, "\rtiles [%s%s] %3d%%", std::string(done, '#').c_str(),
                     std::string(width - done, ' ').c_str(), int(f * 100 + 0.5));
        if (f >= 1) std::fputc('\n', stderr);
    };
    const fs::path dir = *out;
    const PyramidResult pyramid = build_pyramid(pm, model.plane, po, [&](const TileId& id, const std::vector<uint8_t>& b) {
        write_file(dir / std::to_string(id.z) / std::to_string(id.x) / (std::to_string(id.y) + ".terrain"), b.data(),
                   b.size());
    });

    LayerSpec spec;
    spec.name = fs::path(input).stem().string();
    spec.maxzoom = pyramid.max_zoom;
    spec.bounds = pyramid.bounds;
    spec.available = pyramid.available;
    spec.extensions = ExtensionSet::all();
    spec.attribution = "terrain-lod from " + fs::path(input).filename().string();
    const std::string layer = make_layer_json(spec).dump(2);
    write_file(dir / "layer.json", layer.data(), layer.size());

    nlohmann::json levels = nlohmann::json::array();
    size_t tiles = 0;
    for (const LevelReport& l : pyramid.levels) {
        tiles += l.tiles;
        levels.push_back({{"z", l.z}, {"target_error_m", l.target_error}, {"measured_error_m", l.measured_error},
                          {"greedy_error_m", l.greedy_error}, {"annealed", l.annealed},
                          {"anneal", {{"moves", l.anneal_moves}, {"accepted", l.anneal_accepted}, {"seconds", l.anneal_seconds}}},
                          {"posts_over_target", l.posts_over}, {"mesh_triangles", l.mesh_triangles},
                          {"tiles", l.tiles}, {"tile_triangles", l.tile_triangles}, {"bytes", l.bytes}});
    }
    nlohmann::json summary = {
        {"input", input}, {"out", dir.string()}, {"points", data.enu.size()}, {"triangles", model.tin_triangles},
        {"coarsest_faces", model.coarsest_faces}, {"max_zoom", pyramid.max_zoom}, {"tiles", tiles},
        {"bounds", {pyramid.bounds.west, pyramid.bounds.south, pyramid.bounds.east, pyramid.bounds.north}},
        {"simplify_s", simplify_s}, {"total_s", seconds()}, {"levels", levels},
    };
    std::cout << summary.dump(2) << std::endl;
    return 0;
}

extern const Command tile_command = {
    "tile", "build a quantized-mesh-1.0 tile pyramid with layer.json from a terrain file",
    "usage: terrain-lod tile INPUT --out DIR [--max-zoom Z] [--quality Q] [--crs EPSG:N] [--format F]\n"
    "                        [--z-units m|ft|us-ft] [--max-edge-factor F] [--anneal-seconds S] [--quiet]\n\n"
    "Ingests INPUT (LAS, PCD, PLY, XYZ/CSV or any GDAL raster), triangulates it, simplifies it into a\n"
    "collapse-tree progressive mesh and writes DIR/layer.json and DIR/{z}/{x}/{y}.terrain (gzip,\n"
    "quantized-mesh-1.0 with octvertexnormals, watermask and metadata extensions, TMS scheme).\n"
    "Each level z is cut so that no original post is farther vertically from the surface than\n"
    "Q x CesiumJS's geometric error for z (77,067 m at level 0, halving per level; Q = --quality,\n"
    "default 1). Levels run from 0 to the level matching the data's post spacing (65 posts per\n"
    "tile side), or to --max-zoom. --anneal-seconds S (default 0) shares S seconds of simulated\n"
    "annealing among the levels: each level's greedy cut is annealed at its size and kept when that\n"
    "lowers its max vertical error (greedy_error_m vs measured_error_m in the summary).\n"
    "Heights are metres above the WGS84 ellipsoid. Prints a JSON\n"
    "summary with triangles, tiles, bytes and the measured error per level; a progress bar on stderr.",
    run_tile};

}  // namespace terrain::cli
