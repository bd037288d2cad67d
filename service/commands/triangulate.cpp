// `terrain-lod triangulate FILE --out MESH.ply`: ingest and Delaunay TIN, written as binary PLY in
// the local ENU frame (metres), with the frame origin and CRS in the header comments.
#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <iostream>

#include "service/args.h"
#include "service/commands/commands.h"
#include "service/commands/ingest_args.h"
#include "terrain/ingest/ingest.h"
#include "terrain/mesh/mesh_io.h"
#include "terrain/triangulate/delaunay.h"

namespace terrain::cli {

static int run_triangulate(const std::vector<std::string>& argv) {
    std::set<std::string> values = ingest_value_options();
    values.insert({"out", "max-edge-factor", "outlier-k", "outlier-stddev", "voxel"});
    const Args args(argv, values, {});
    const std::string path = args.positional(0, "FILE");
    if (args.positional().size() > 1) throw UsageError("one FILE only");
    const auto out_path = args.get("out");
    if (!out_path || out_path->empty()) throw UsageError("--out MESH.ply is required");

    IngestOptions io = ingest_options_from(args);
    io.outlier_removal = args.get("outlier-k").has_value() || args.get("outlier-stddev").has_value();
    io.outlier_k = static_cast<int>(args.get_int("outlier-k", io.outlier_k));
    io.outlier_stddev = args.get_double("outlier-stddev", io.outlier_stddev);
    if (io.outlier_k < 1 || io.outlier_k > 1000) throw UsageError("--outlier-k must be 1..1000");
    if (io.outlier_stddev <= 0) throw UsageError("--outlier-stddev must be positive");
    io.voxel_size = args.get_double("voxel", 0);
    if (io.voxel_size < 0) throw UsageError("--voxel must be >= 0 metres");
    TriangulateOptions to;
    to.max_edge_factor = args.get_double("max-edge-factor", to.max_edge_factor);
    if (to.max_edge_factor < 0) throw UsageError("--max-edge-factor must be >= 0 (0 keeps every triangle)");

    using clock = std::chrono::steady_clock;
    const auto t0 = clock::now();
    const IngestResult r = ingest(path, io);
    const auto t1 = clock::now();
    // Rasters: one spacing, the cell size. Clouds (and thinned rasters): local spacing per vertex.
    if (r.is_raster() && io.voxel_size <= 0) to.post_spacing = r.post_spacing_m;
    if (!r.raster_cells.empty()) to.grid_width = r.raster_width, to.grid_cells = &r.raster_cells;
    TriangulateStats st;
    const Mesh tin = triangulate(r.enu, to, &st);
    const auto t2 = clock::now();
    if (tin.triangles.empty())
        throw std::runtime_error(path + ": no triangle survives the hole rule (--max-edge-factor " +
                                 std::to_string(to.max_edge_factor) + ")");
    // Points the hole rule left in no triangle are not written: the file is a clean TIN.
    const Mesh mesh = st.unused_vertices ? compact(tin) : tin;

    char origin[128];
    std::snprintf(origin, sizeof origin, "frame_origin %.10f %.10f %.4f", r.frame.lat0(), r.frame.lon0(), r.frame.h0());
    std::vector<std::string> comments = {
        origin,
        "crs " + r.crs_name,
        "frame ENU metres (x east, y north, z up) on WGS 84; origin lat lon h",
        "vertical_datum " + r.vertical.applied,
        "source " + path,
    };
    write_ply(*out_path, mesh, comments);
    const auto t3 = clock::now();
    auto ms = [](auto a, auto b) { return std::chrono::duration<double, std::milli>(b - a).count(); };

    nlohmann::json out = {
        {"file", path},
        {"out", *out_path},
        {"points", r.enu.size()},
        {"vertices", mesh.vertex_count()},
        {"triangles", mesh.face_count()},
        {"method", st.method},
        {"dropped_long_triangles", st.dropped_long_triangles},
        {"isolated_points_dropped", st.unused_vertices},
        {"hole_rule", to.max_edge_factor <= 0 ? nlohmann::json("off")
                      : to.post_spacing > 0
                          ? nlohmann::json({{"max_edge_m", st.fixed_max_edge}, {"spacing", "raster cell size"}})
                          : nlohmann::json({{"factor", to.max_edge_factor},
                                            {"spacing", "median incident edge per vertex"},
                                            {"median_spacing_m", st.median_local_spacing}})},
        {"bounds", {r.bounds[0], r.bounds[1], r.bounds[2], r.bounds[3]}},
        {"z_range", {r.z_range[0], r.z_range[1]}},
        {"crs", r.crs_name},
        {"frame_origin", {{"lat", r.frame.lat0()}, {"lon", r.frame.lon0()}, {"h", r.frame.h0()}}},
        {"vertical_datum", vertical_datum_json(r.vertical)},
        {"outliers_removed", r.counts.outliers_removed},
        {"thinned", r.counts.thinned},
        {"duplicates_merged", r.counts.duplicates_merged},
        {"time_ms", ms(t0, t3)},
        {"ingest_ms", ms(t0, t1)},
        {"triangulate_ms", ms(t1, t2)},
    };
    std::cout << out.dump(2) << std::endl;
    return 0;
}

extern const Command triangulate_command = {
    "triangulate", "Delaunay TIN of a terrain file, written as binary PLY in local ENU metres",
    "usage: terrain-lod triangulate FILE --out MESH.ply [options]\n\n"
    "Ingests FILE (see `terrain-lod info`), triangulates the points in the xy plane of a local\n"
    "east-north-up frame centred on the data (CGAL Delaunay), drops triangles that span gaps,\n"
    "and writes MESH.ply (binary, x y z double, ENU metres) whose header comments give\n"
    "`frame_origin LAT LON H` and `crs NAME`. Prints a JSON summary: points, triangles,\n"
    "dropped_long_triangles, time_ms, bounds.\n\n"
    "options:\n"
    "  --out MESH.ply        output mesh (required)\n"
    "  --max-edge-factor F   hole rule: drop triangles with an edge longer than F times the post\n"
    "                        spacing (rasters: the cell size; clouds: the median length of each\n"
    "                        vertex's Delaunay edges, the larger of an edge's two ends); default 3,\n"
    "                        0 keeps every triangle of the convex hull\n"
    "  --outlier-k K         statistical outlier removal with K neighbours (default 16 when\n"
    "  --outlier-stddev S    either is given) and threshold mean + S sigma (default 2)\n"
    "  --voxel M             thin to one point per M x M metre column (centroid)\n" TERRAIN_INGEST_OPTIONS_HELP
    "\nexit status: 0 done, 1 the file cannot be used (message on stderr), 2 bad command line",
    run_triangulate};

}  // namespace terrain::cli
