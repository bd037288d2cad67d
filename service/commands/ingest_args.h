// Options shared by the subcommands that read terrain files (info, triangulate): how to read the
// file and which CRS, z unit and vertical datum to assume. Values are checked here so that a typo
// is a usage error (exit 2), not a failure halfway through the work.
#pragma once

#include <nlohmann/json.hpp>

#include <set>
#include <string>

#include "service/args.h"
#include "terrain/ingest/ingest.h"

namespace terrain::cli {

inline const std::set<std::string>& ingest_value_options() {
    static const std::set<std::string> names = {"crs", "format", "z-units", "vertical-datum", "duplicates"};
    return names;
}

#define TERRAIN_INGEST_OPTIONS_HELP                                                                 \
    "  --crs CRS             CRS of the file (EPSG:N, EPSG:H+V, WKT or PROJ); overrides the file's\n" \
    "                        own; required when the file has none\n"                                 \
    "  --format F            las, pcd, ply, xyz or raster (default: detect)\n"                       \
    "  --z-units U           m, ft or us-ft: the unit of z when the file does not say (or is wrong)\n" \
    "  --vertical-datum D    auto (default: the file's vertical CRS), egm96, egm2008 or ellipsoid:\n" \
    "                        geoid heights are turned into WGS 84 ellipsoidal heights with PROJ's\n" \
    "                        grids; a grid that is not installed is reported, heights kept\n"       \
    "  --duplicates R        points with the same x, y: highest (default), lowest or mean\n"

inline IngestOptions ingest_options_from(const Args& args) {
    IngestOptions o;
    o.format = args.get("format", "");
    if (!o.format.empty() && o.format != "las" && o.format != "pcd" && o.format != "ply" && o.format != "xyz" &&
        o.format != "raster")
        throw UsageError("--format must be las, pcd, ply, xyz or raster, got '" + o.format + "'");
    o.crs = args.get("crs", "");
    o.z_units = args.get("z-units", "");
    if (!o.z_units.empty() && o.z_units != "m" && o.z_units != "ft" && o.z_units != "us-ft")
        throw UsageError("--z-units must be m, ft or us-ft, got '" + o.z_units + "'");
    try {
        o.vertical_datum = parse_vertical_datum(args.get("vertical-datum", "auto"));
    } catch (const std::invalid_argument& e) {
        throw UsageError(e.what());
    }
    const std::string dup = args.get("duplicates", "highest");
    if (dup == "highest") o.duplicates = DuplicateRule::Highest;
    else if (dup == "lowest") o.duplicates = DuplicateRule::Lowest;
    else if (dup == "mean") o.duplicates = DuplicateRule::Mean;
    else throw UsageError("--duplicates must be highest, lowest or mean, got '" + dup + "'");
    return o;
}

inline nlohmann::json vertical_datum_json(const VerticalDatumReport& v) {
    nlohmann::json j = {{"mode", v.mode}, {"source", v.source}, {"applied", v.applied}, {"converted", v.converted}};
    if (!v.source_name.empty()) j["source_name"] = v.source_name;
    if (v.converted) j["geoid_offset_m"] = {v.offset_min_m, v.offset_max_m};
    return j;
}

}  // namespace terrain::cli
