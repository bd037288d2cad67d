// `terrain-lod info FILE`: what a terrain file holds once ingested: format, CRS, WGS 84 bounds,
// height range and datum, nodata and duplicate counts, post spacing.
#include <nlohmann/json.hpp>

#include <iostream>

#include "service/args.h"
#include "service/commands/commands.h"
#include "service/commands/ingest_args.h"
#include "terrain/ingest/ingest.h"

namespace terrain::cli {

static int run_info(const std::vector<std::string>& argv) {
    const Args args(argv, ingest_value_options(), {});
    const std::string path = args.positional(0, "FILE");
    if (args.positional().size() > 1) throw UsageError("one FILE only");
    const IngestResult r = ingest(path, ingest_options_from(args));

    nlohmann::json out = {
        {"file", path},
        {"format", r.format},
        {"points", r.enu.size()},
        {"points_read", r.counts.read},
        {"crs", r.crs_name},
        {"crs_source", r.crs_source},
        {"bounds", {r.bounds[0], r.bounds[1], r.bounds[2], r.bounds[3]}},
        {"z_range", {r.z_range[0], r.z_range[1]}},
        {"z_reference", r.vertical.converted ? "WGS 84 ellipsoidal height"
                                             : "as in the file (" + r.vertical.source + "), not converted"},
        {"z_units", {{"to_metres", r.z_to_metres}, {"source", r.z_units_source}}},
        {"vertical_datum", vertical_datum_json(r.vertical)},
        {"nodata_cells", r.counts.nodata},
        {"duplicates_merged", r.counts.duplicates_merged},
        {"post_spacing_m", r.post_spacing_m},
        {"post_spacing_source", r.post_spacing_source},
        {"frame_origin", {{"lat", r.frame.lat0()}, {"lon", r.frame.lon0()}, {"h", r.frame.h0()}}},
    };
    if (r.is_raster()) {
        out["driver"] = r.driver;
        out["raster"] = {{"width", r.raster_width}, {"height", r.raster_height}};
    }
    std::cout << out.dump(2) << std::endl;
    return 0;
}

extern const Command info_command = {
    "info", "format, CRS, WGS 84 bounds, height range and datum of a terrain file",
    "usage: terrain-lod info FILE [options]\n\n"
    "Reads FILE (LAS, PCD, PLY, XYZ/CSV point cloud or a GDAL raster: GeoTIFF, netCDF, HGT,\n"
    "ESRI ASCII...) through the ingest pipeline and prints JSON: format, driver (rasters), points,\n"
    "crs, bounds [west, south, east, north] in WGS 84 degrees, z_range [min, max] in metres\n"
    "(z_reference says whether ellipsoidal), vertical_datum (what was applied), nodata_cells,\n"
    "duplicates_merged, post_spacing_m.\n\n"
    "options:\n" TERRAIN_INGEST_OPTIONS_HELP
    "\nexit status: 0 done, 1 the file cannot be used (message on stderr), 2 bad command line",
    run_info};

}  // namespace terrain::cli
