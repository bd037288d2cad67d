// The ingest pipeline: any supported terrain file -> clean points in a local ENU frame.
//   read_points (terrain/io) -> z to metres -> CRS (file or override) -> exact xy duplicate merge
//   -> WGS 84 lon/lat + vertical datum (terrain/geo) -> ENU at the data's centre
//   -> optional statistical outlier removal and voxel thinning (PCL) -> IngestResult.
// Everything downstream (triangulation, simplification, tiles) works on IngestResult::enu and goes
// back to WGS 84 through IngestResult::frame.
#pragma once

#include <array>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

#include "terrain/geo/geoid.h"
#include "terrain/geo/local_frame.h"
#include "terrain/io/point_source.h"
#include "terrain/mesh/mesh.h"

namespace terrain {

// Input that reads but cannot be used: non-finite coordinates, too few points, no CRS.
// The message names the file and the problem.
struct IngestError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

// Which z survives when several points share exactly the same source x and y.
enum class DuplicateRule {
    Highest,  // default: keep the highest (first surface return: roofs and canopy win over ground)
    Lowest,   // keep the lowest (ground)
    Mean,     // replace by one point at the mean z
};

struct IngestOptions {
    std::string format;      // "" detects from extension and content; else las|pcd|ply|xyz|raster
    std::string crs;         // overrides the file's CRS ("EPSG:4326", "EPSG:3645+5703", WKT, PROJ)
    std::string z_units;     // "" (the file's), "m", "ft" (0.3048 m) or "us-ft" (1200/3937 m)
    VerticalDatum vertical_datum = VerticalDatum::Auto;
    DuplicateRule duplicates = DuplicateRule::Highest;
    bool outlier_removal = false;  // PCL StatisticalOutlierRemoval on the ENU points
    int outlier_k = 16;            // neighbours for the mean distance
    double outlier_stddev = 2.0;   // drop points whose mean distance > mean + stddev * sigma
    double voxel_size = 0;         // metres; > 0 thins to one point (centroid) per vertical column
};

struct IngestCounts {
    size_t read = 0;               // points the reader returned
    size_t nodata = 0;             // raster cells skipped as nodata (never points)
    size_t duplicates_merged = 0;  // points removed by the exact-xy merge
    size_t outliers_removed = 0;
    size_t thinned = 0;            // points removed by voxel thinning
};

struct IngestResult {
    std::vector<Vec3> enu;      // east, north, up metres in `frame`
    std::vector<Vec3> lonlath;  // same points: WGS 84 lon, lat degrees, height metres
    LocalFrame frame;
    std::array<double, 4> bounds{};   // west, south, east, north (WGS 84 degrees)
    std::array<double, 2> z_range{};  // min, max height in metres (see vertical.converted)
    std::string path;
    std::string format, driver;       // as read_points reports them
    std::string crs_name, crs_wkt;
    std::string crs_source;           // "file" or "option"
    double z_to_metres = 1.0;
    std::string z_units_source;       // "file", "option" or "assumed" (file says nothing: taken as given)
    int raster_width = 0, raster_height = 0;
    // Rasters whose posts were not filtered: the cell (row * raster_width + column) of each point,
    // so the TIN can be cut cell by cell (TriangulateOptions::grid_cells). Empty otherwise.
    std::vector<uint32_t> raster_cells;
    IngestCounts counts;
    VerticalDatumReport vertical;
    // Typical distance between neighbouring posts, metres: for rasters the larger cell side at the
    // centre; for clouds (and thinned rasters) the median nearest-neighbour distance.
    double post_spacing_m = 0;
    std::string post_spacing_source;  // "raster cell size" or "median nearest-neighbour distance"

    bool is_raster() const { return format == "raster"; }
};

IngestResult ingest(const std::string& path, const IngestOptions& options = {});

// The same pipeline from points already read; `label` stands for the file name in messages.
IngestResult ingest_points(SourcePoints source, const IngestOptions& options, const std::string& label);

// Metres per z unit for "m", "ft", "us-ft"; throws std::invalid_argument otherwise.
double z_unit_to_metres(const std::string& name);

// Median distance from a point to its nearest neighbour in xy, estimated on a deterministic
// sample of at most `sample` points; 0 when fewer than 2 points.
double median_nn_distance_xy(const std::vector<Vec3>& points, size_t sample = 20000);

}  // namespace terrain
