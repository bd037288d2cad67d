// Coordinate reference systems: parse a CRS given by a file or a user ("EPSG:NNNN", WKT, PROJ string)
// and carry points to WGS 84 geographic longitude/latitude. A thin wrapper over GDAL's
// OGRSpatialReference / OGRCoordinateTransformation (PROJ underneath) so no GDAL header leaks out.
// Axis order is always x = longitude (or easting), y = latitude (or northing): GDAL's
// OAMS_TRADITIONAL_GIS_ORDER, whatever order the EPSG definition states.
#pragma once

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "terrain/mesh/mesh.h"

namespace terrain {

// Thrown for a CRS that cannot be parsed or transformed; the message quotes the CRS text.
struct CrsError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

// A parsed CRS (horizontal, or compound horizontal + vertical).
class Crs {
public:
    // "EPSG:NNNN", "EPSG:H+V", WKT 1/2, PROJ strings, anything GDAL's SetFromUserInput accepts.
    // Throws CrsError("unknown CRS 'EPSG:999999'") for unknown codes and unparseable text.
    static Crs parse(const std::string& text);

    Crs();
    ~Crs();
    Crs(const Crs&);
    Crs& operator=(const Crs&);
    Crs(Crs&&) noexcept;
    Crs& operator=(Crs&&) noexcept;

    bool valid() const;
    bool is_geographic() const;  // horizontal part in angular units
    bool is_compound() const;
    // "EPSG:3645" when the horizontal part has an authority code, else its name.
    std::string name() const;
    // "EPSG:5703" of the vertical part of a compound CRS, "" when none or no code.
    std::string vertical_code() const;
    std::string wkt() const;  // WKT2 of the whole CRS

    struct Impl;
    const Impl& impl() const { return *impl_; }

private:
    std::unique_ptr<Impl> impl_;
};

// Horizontal transform from a CRS (vertical part ignored) to WGS 84 lon/lat degrees.
// Heights are not touched: vertical datums are geoid.h's job.
class ToWgs84 {
public:
    explicit ToWgs84(const Crs& source);
    ~ToWgs84();
    ToWgs84(ToWgs84&&) noexcept;
    ToWgs84& operator=(ToWgs84&&) noexcept;

    // Replaces x, y of every point by lon, lat (degrees); z unchanged. Throws CrsError naming
    // the first point the transform rejects.
    void apply(std::vector<Vec3>& points) const;
    Vec3 apply(Vec3 p) const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace terrain
