// Terrain source readers: every supported input (LAS point clouds, PCD/PLY point clouds, XYZ/CSV
// text, GDAL rasters) becomes one flat list of points in the file's own CRS, plus what the file
// says about that CRS and its z unit. Reprojection, dedup and triangulation happen downstream.
#pragma once

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "terrain/mesh/mesh.h"

namespace terrain {

struct SourcePoints {
    std::vector<Vec3> points;      // coordinates in the file's own CRS and units (LAS scale/offset applied)
    std::string format;            // "las", "pcd", "ply", "xyz" or "raster"
    std::string driver;            // rasters: GDAL driver short name (GTiff, netCDF, SRTMHGT, AAIGrid...)
    std::string crs_wkt;           // horizontal or compound CRS from the file as WKT; "" when the file has none
    std::string crs_name;          // short description, e.g. "EPSG:3645" when an authority code is known
    std::string vertical_crs;      // e.g. "EPSG:5703" (NAVD88) when the file names one; "" otherwise
    double z_to_metres = 1.0;      // factor from the file's z unit to metres (0.3048 for feet)
    bool z_units_known = false;    // true when the file states its z unit (CRS, GeoKeys, netCDF units attribute)
    // rasters only (0 for point clouds): grid shape and cell size in CRS units
    int raster_width = 0, raster_height = 0;
    double cell_size_x = 0, cell_size_y = 0;
    size_t nodata_cells = 0;       // cells skipped as nodata (they become holes, never points)
    // rasters only: the cell of each point, row * raster_width + column (the grid the TIN is cut from)
    std::vector<uint32_t> raster_cells;
    size_t declared_points = 0;    // point count the header declares (LAS), else points.size()
};

struct ReadError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

// format: "" = detect from extension and magic bytes; else las|pcd|ply|xyz|raster (from the upload API).
SourcePoints read_points(const std::string& path, const std::string& format = "");

}  // namespace terrain
