// Internal to terrain/geo: small helpers over GDAL's OGR shared by crs.cpp and geoid.cpp.
// Includes GDAL headers, so only .cpp files of this module include it.
#pragma once

#include <cpl_error.h>
#include <ogr_spatialref.h>

#include <string>
#include <vector>

#include "terrain/mesh/mesh.h"

namespace terrain::geo_detail {

// GDAL prints failures on stderr by default; while one of these lives they are silent and the
// last message can be put into our exception instead.
struct QuietGdalErrors {
    QuietGdalErrors() {
        CPLPushErrorHandler(CPLQuietErrorHandler);
        CPLErrorReset();
    }
    ~QuietGdalErrors() { CPLPopErrorHandler(); }
    QuietGdalErrors(const QuietGdalErrors&) = delete;
    QuietGdalErrors& operator=(const QuietGdalErrors&) = delete;
    static std::string last() {
        const char* m = CPLGetLastErrorMsg();
        return m ? std::string(m) : std::string();
    }
};

// Transforms x, y (and z when with_z) of every point in place, in chunks (OGR takes an int count
// and separate arrays). Returns the index of the first point that failed or came out non-finite,
// or points.size() when all succeeded; points from that index on are left as they were.
size_t transform_in_place(OGRCoordinateTransformation& ct, std::vector<Vec3>& points, bool with_z);

}  // namespace terrain::geo_detail
