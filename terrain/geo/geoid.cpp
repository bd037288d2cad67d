// Geoid heights to ellipsoidal heights through PROJ's vertical grid shifts (see geoid.h).
#include "terrain/geo/geoid.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <stdexcept>

#include "terrain/geo/crs.h"
#include "terrain/geo/ogr_util.h"

namespace terrain {

VerticalDatum parse_vertical_datum(const std::string& text) {
    if (text == "auto") return VerticalDatum::Auto;
    if (text == "ellipsoid") return VerticalDatum::Ellipsoid;
    if (text == "egm96") return VerticalDatum::Egm96;
    if (text == "egm2008") return VerticalDatum::Egm2008;
    throw std::invalid_argument("unknown vertical datum '" + text + "' (expected egm96, egm2008, ellipsoid or auto)");
}

const char* to_string(VerticalDatum d) {
    switch (d) {
        case VerticalDatum::Auto: return "auto";
        case VerticalDatum::Ellipsoid: return "ellipsoid";
        case VerticalDatum::Egm96: return "egm96";
        case VerticalDatum::Egm2008: return "egm2008";
    }
    return "?";
}

namespace {

using geo_detail::QuietGdalErrors;

// Applies "WGS 84 + vertical" -> EPSG:4979 to the heights. Returns false (heights untouched) when
// PROJ has no operation that moves heights, i.e. the geoid grid is not installed.
bool shift_heights(std::vector<Vec3>& pts, const std::string& vertical, VerticalDatumReport& report) {
    QuietGdalErrors quiet;
    OGRSpatialReference vert;
    if (vert.SetFromUserInput(vertical.c_str(), OGRSpatialReference::SET_FROM_USER_INPUT_LIMITATIONS) != OGRERR_NONE ||
        !vert.IsVertical())
        throw CrsError("unknown vertical CRS '" + vertical + "'");
    if (const char* name = vert.GetName()) report.source_name = name;
    OGRSpatialReference horiz;
    horiz.importFromEPSG(4326);
    OGRSpatialReference src;
    if (src.SetCompoundCS("WGS 84 + vertical", &horiz, &vert) != OGRERR_NONE)
        throw CrsError("cannot combine WGS 84 with vertical CRS '" + vertical + "'");
    src.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    OGRSpatialReference dst;
    dst.importFromEPSG(4979);
    dst.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    std::unique_ptr<OGRCoordinateTransformation> ct(OGRCreateCoordinateTransformation(&src, &dst));
    if (!ct) return false;
    // Our heights are metres already; the vertical CRS may be in feet, and PROJ converts from its units.
    const double unit = vert.GetLinearUnits(nullptr) > 0 ? vert.GetLinearUnits(nullptr) : 1.0;

    std::vector<Vec3> shifted(pts);
    for (Vec3& p : shifted) p.z /= unit;
    // A point outside the grid fails: treat it like a grid that is not installed.
    if (geo_detail::transform_in_place(*ct, shifted, true) < shifted.size()) return false;
    bool moved = false;
    double lo = INFINITY, hi = -INFINITY;
    for (size_t i = 0; i < pts.size(); ++i) {
        const double d = shifted[i].z - pts[i].z;
        moved = moved || d != 0;
        lo = std::min(lo, d);
        hi = std::max(hi, d);
    }
    if (!moved) return false;
    for (size_t i = 0; i < pts.size(); ++i) pts[i].z = shifted[i].z;
    report.offset_min_m = lo;
    report.offset_max_m = hi;
    return true;
}

}  // namespace

VerticalDatumReport apply_vertical_datum(std::vector<Vec3>& lonlath, VerticalDatum mode,
                                         const std::string& file_vertical_crs) {
    VerticalDatumReport r;
    r.mode = to_string(mode);
    std::string vertical;
    switch (mode) {
        case VerticalDatum::Ellipsoid:
            r.source = "ellipsoid";
            r.applied = "none: heights taken as ellipsoidal (--vertical-datum ellipsoid)";
            return r;
        case VerticalDatum::Egm96: vertical = "EPSG:5773"; break;
        case VerticalDatum::Egm2008: vertical = "EPSG:3855"; break;
        case VerticalDatum::Auto:
            if (file_vertical_crs.empty()) {
                r.source = "unknown";
                r.applied = "none: the file names no vertical datum; heights kept as read";
                return r;
            }
            vertical = file_vertical_crs;
            break;
    }
    r.source = vertical;
    if (lonlath.empty()) {
        r.applied = "none: no points";
        return r;
    }
    bool shifted = false;
    try {
        shifted = shift_heights(lonlath, vertical, r);
    } catch (const CrsError& e) {
        if (mode != VerticalDatum::Auto) throw;
        // A file may name its vertical datum in words PROJ does not know: keep the heights, say why.
        r.applied = std::string("none: ") + e.what() + "; heights kept as read";
        return r;
    }
    if (shifted) {
        r.converted = true;
        r.applied = "geoid " + vertical + " -> WGS 84 ellipsoidal heights (PROJ grid)";
        return r;
    }
    if (mode != VerticalDatum::Auto)
        throw CrsError(std::string("--vertical-datum ") + to_string(mode) + ": no geoid grid for " + vertical +
                       (r.source_name.empty() ? "" : " (" + r.source_name + ")") +
                       " is installed in PROJ's data directory");
    const std::string what = r.source_name.empty() ? vertical : vertical + " (" + r.source_name + ")";
    r.applied = "none: no geoid grid for " + what + " installed; heights kept as read (orthometric)";
    return r;
}

}  // namespace terrain
