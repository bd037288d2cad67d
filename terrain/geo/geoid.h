// Vertical datums: orthometric heights (above a geoid: EGM96, EGM2008, NAVD88, ...) to heights above
// the WGS 84 ellipsoid, which is what the local ENU frame and Cesium's terrain expect.
// The geoid model comes from PROJ's grids (proj-data): the transform is the compound CRS
// "WGS 84 + <vertical CRS>" -> EPSG:4979. PROJ quietly falls back to a no-op ("ballpark") when the
// grid is missing, so we check whether any height actually moved and report the truth.
#pragma once

#include <string>
#include <vector>

#include "terrain/mesh/mesh.h"

namespace terrain {

enum class VerticalDatum {
    Auto,       // the file's own vertical CRS if it names one; none otherwise
    Ellipsoid,  // heights are already ellipsoidal: leave them
    Egm96,      // EPSG:5773 EGM96 height
    Egm2008,    // EPSG:3855 EGM2008 height
};

// "auto", "ellipsoid", "egm96", "egm2008"; throws std::invalid_argument for anything else.
VerticalDatum parse_vertical_datum(const std::string& text);
const char* to_string(VerticalDatum d);

// What was done to the heights, for `info` and the PLY header.
struct VerticalDatumReport {
    std::string mode;          // "auto", "ellipsoid", "egm96", "egm2008"
    std::string source;        // vertical CRS of the input heights: "EPSG:5703", "ellipsoid", "unknown"
    std::string source_name;   // its name, e.g. "NAVD88 height", when known
    std::string applied;       // e.g. "geoid EPSG:5773 -> WGS 84 ellipsoid" or "none: ..."
    bool converted = false;    // heights are now ellipsoidal through a geoid model
    double offset_min_m = 0;   // range of (ellipsoidal - input) height over the points (geoid undulation)
    double offset_max_m = 0;
};

// Converts the heights of WGS 84 lon/lat/h points in place. `file_vertical_crs` is the file's vertical
// CRS ("EPSG:5703", WKT, or ""), used in Auto mode. Auto with a missing grid keeps the heights and says
// so in the report; an explicit Egm96/Egm2008 request whose grid is missing throws CrsError.
VerticalDatumReport apply_vertical_datum(std::vector<Vec3>& lonlath, VerticalDatum mode,
                                         const std::string& file_vertical_crs);

}  // namespace terrain
