// Internal to terrain/io: one entry point per format plus the CRS/unit helpers they share.
// Kept free of GDAL and PCL headers so only the .cpp that needs a library includes it.
#pragma once

#include <string>

#include "terrain/io/point_source.h"

class OGRSpatialReference;

namespace terrain::io_detail {

SourcePoints read_las(const std::string& path);
SourcePoints read_xyz(const std::string& path);
SourcePoints read_pcd(const std::string& path);
SourcePoints read_ply(const std::string& path);
// Returns false (and leaves `out` alone) when GDAL cannot open the file; `why` gets GDAL's message.
// Throws ReadError for a file GDAL opens but that is unusable (no bands, read failure).
bool read_raster(const std::string& path, SourcePoints& out, std::string& why);

// Metres per unit for a unit name as files write it ("ft", "US survey foot", "metre"...);
// 0 when the name is not a length unit we know.
double unit_name_to_metres(const std::string& name);
// Metres per unit for an EPSG unit-of-measure code (9001 metre, 9002 foot, 9003 US survey foot...);
// 0 when unknown.
double epsg_unit_to_metres(int code);

// Fill crs_wkt / crs_name / vertical_crs from a CRS given as WKT (WKT1 or WKT2) or as EPSG codes.
// When the CRS has a vertical part with a length unit, z_to_metres and z_units_known are set;
// otherwise, z_to_metres falls back to the horizontal linear unit (feet state plane -> feet z),
// with z_units_known left false. Returns false when the WKT cannot be parsed (fields untouched).
bool set_crs_from_wkt(const std::string& wkt, SourcePoints& out);
bool set_crs_from_srs(const OGRSpatialReference& srs, SourcePoints& out);
// vertical_epsg = 0 when there is none. Unknown codes leave crs_wkt empty but name the code.
void set_crs_from_epsg(int horizontal_epsg, int vertical_epsg, SourcePoints& out);

}  // namespace terrain::io_detail
