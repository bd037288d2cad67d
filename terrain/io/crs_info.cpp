// CRS and unit descriptions shared by the LAS and raster readers, through GDAL's OGR (PROJ).
// Unit codes are the EPSG unit-of-measure codes used by GeoTIFF GeoKeys (GeoTIFF 1.1, OGC 19-008).
#include <algorithm>
#include <cctype>
#include <string>

#include <cpl_conv.h>
#include <cpl_error.h>
#include <ogr_spatialref.h>

#include "terrain/io/readers.h"

namespace terrain::io_detail {

namespace {

// PROJ/OGR print parse failures to stderr; here a failure just means "no usable CRS".
struct QuietOgr {
    QuietOgr() { CPLPushErrorHandler(CPLQuietErrorHandler); }
    ~QuietOgr() { CPLPopErrorHandler(); }
};

constexpr double kFoot = 0.3048;
constexpr double kUsSurveyFoot = 1200.0 / 3937.0;  // 0.3048006096...

std::string normalise_unit(std::string s) {
    std::string r;
    for (char c : s) {
        unsigned char u = static_cast<unsigned char>(c);
        if (std::isalnum(u)) r += static_cast<char>(std::tolower(u));
        else if (!r.empty() && r.back() != ' ') r += ' ';
    }
    while (!r.empty() && r.back() == ' ') r.pop_back();
    return r;
}

std::string export_wkt(const OGRSpatialReference& srs) {
    char* wkt = nullptr;
    const char* options[] = {"FORMAT=WKT2_2018", nullptr};
    std::string s;
    if (srs.exportToWkt(&wkt, options) == OGRERR_NONE && wkt) s = wkt;
    CPLFree(wkt);
    return s;
}

std::string authority(const OGRSpatialReference& srs, const char* node) {
    const char* name = srs.GetAuthorityName(node);
    const char* code = srs.GetAuthorityCode(node);
    if (!name || !code || !*name || !*code) return "";
    return std::string(name) + ":" + code;
}

// Fills crs_name, vertical_crs and the z unit from a parsed CRS.
void describe(const OGRSpatialReference& srs, SourcePoints& out) {
    const bool compound = srs.IsCompound();
    std::string root = authority(srs, nullptr);
    std::string horizontal = authority(srs, srs.IsProjected() ? "PROJCS" : "GEOGCS");
    if (horizontal.empty() && root.empty()) {
        // ESRI .prj files and many WKT1 strings carry no ID; ask PROJ which registered CRS this
        // is, so the caller sees "EPSG:4326" rather than "GCS_WGS_1984". Near-certain matches only.
        int n = 0;
        int* confidence = nullptr;
        OGRSpatialReferenceH* matches = srs.FindMatches(nullptr, &n, &confidence);
        if (n > 0 && confidence && confidence[0] >= 90)
            root = authority(*OGRSpatialReference::FromHandle(matches[0]), nullptr);
        OSRFreeSRSArray(matches);
        CPLFree(confidence);
    }
    if (!root.empty() && !compound) out.crs_name = root;
    else if (!horizontal.empty()) out.crs_name = horizontal;
    else if (!root.empty()) out.crs_name = root;
    else if (const char* n = srs.GetName()) out.crs_name = n;

    if (srs.GetAttrNode("VERT_CS")) {
        out.vertical_crs = authority(srs, "VERT_CS");
        if (out.vertical_crs.empty())
            if (const char* v = srs.GetAttrValue("VERT_CS")) out.vertical_crs = v;
        const char* unit_name = nullptr;
        double f = srs.GetTargetLinearUnits("VERT_CS", &unit_name);
        if (f > 0) {
            out.z_to_metres = f;
            out.z_units_known = true;
            return;
        }
    }
    if (srs.IsProjected()) {
        // No vertical CRS: z conventionally shares the horizontal unit (LAS, GeoTIFF practice),
        // but the file does not say so, hence z_units_known stays false.
        double f = srs.GetLinearUnits(nullptr);
        if (f > 0) out.z_to_metres = f;
    }
}

}  // namespace

double unit_name_to_metres(const std::string& raw) {
    const std::string s = normalise_unit(raw);
    if (s.empty()) return 0;
    if (s == "m" || s == "metre" || s == "meter" || s == "metres" || s == "meters") return 1.0;
    if (s == "ft" || s == "feet" || s == "foot" || s == "international foot" ||
        s == "international feet" || s == "intl foot")
        return kFoot;
    if (s == "us survey foot" || s == "us survey feet" || s == "survey foot" || s == "us ft" ||
        s == "ftus" || s == "us foot" || s == "foot us" || s == "us feet")
        return kUsSurveyFoot;
    if (s == "km" || s == "kilometre" || s == "kilometer" || s == "kilometres" || s == "kilometers")
        return 1000.0;
    if (s == "dm" || s == "decimetre" || s == "decimeter" || s == "decimetres" || s == "decimeters")
        return 0.1;
    if (s == "cm" || s == "centimetre" || s == "centimeter" || s == "centimetres" || s == "centimeters")
        return 0.01;
    if (s == "mm" || s == "millimetre" || s == "millimeter" || s == "millimetres" || s == "millimeters")
        return 0.001;
    return 0;
}

double epsg_unit_to_metres(int code) {
    switch (code) {
        case 9001: return 1.0;            // metre
        case 9002: return kFoot;          // foot (international)
        case 9003: return kUsSurveyFoot;  // US survey foot
        case 9036: return 1000.0;         // kilometre
        default: return 0;
    }
}

bool set_crs_from_srs(const OGRSpatialReference& srs, SourcePoints& out) {
    QuietOgr quiet;
    SourcePoints described = out;
    described.crs_wkt = export_wkt(srs);
    if (described.crs_wkt.empty()) return false;
    describe(srs, described);
    out = std::move(described);
    return true;
}

bool set_crs_from_wkt(const std::string& wkt, SourcePoints& out) {
    QuietOgr quiet;
    OGRSpatialReference srs;
    if (wkt.empty() || srs.importFromWkt(wkt.c_str()) != OGRERR_NONE) return false;
    return set_crs_from_srs(srs, out);
}

void set_crs_from_epsg(int horizontal_epsg, int vertical_epsg, SourcePoints& out) {
    QuietOgr quiet;
    if (vertical_epsg > 0) out.vertical_crs = "EPSG:" + std::to_string(vertical_epsg);
    if (horizontal_epsg <= 0) return;
    out.crs_name = "EPSG:" + std::to_string(horizontal_epsg);
    OGRSpatialReference srs;
    if (srs.importFromEPSG(horizontal_epsg) != OGRERR_NONE) return;  // unknown code: no WKT
    out.crs_wkt = export_wkt(srs);
    if (srs.IsProjected()) {
        double f = srs.GetLinearUnits(nullptr);
        if (f > 0) out.z_to_metres = f;
    }
    if (vertical_epsg > 0) {
        OGRSpatialReference v;
        if (v.importFromEPSG(vertical_epsg) == OGRERR_NONE) {
            double f = v.GetTargetLinearUnits("VERT_CS", nullptr);
            if (f > 0) {
                out.z_to_metres = f;
                out.z_units_known = true;
            }
        }
    }
}

}  // namespace terrain::io_detail
