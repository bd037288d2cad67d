// The data's local geographic plane: x, y metres proportional to longitude and latitude
// (equirectangular about the data's centre, scaled by the WGS84 radii of curvature there), z the
// ellipsoidal height itself.
//
// Why tiles are cut in this plane and not in the ENU frame: quantized-mesh tiles are rectangles in
// lon/lat and CesiumJS interpolates linearly in lon/lat, so a mesh that is straight-edged here is
// served exactly as it was simplified. A straight ENU edge is a curve in lon/lat: under the long
// triangles of a coarse level its chord moves by metres (the sagitta), enough to fold thin fans
// over each other and to add the frame's curvature drop (12 m at 12 km) to every height. Raster
// borders are straight here, too, so they simplify. The horizontal scale is exact at the centre and
// off by tan(lat) x (the latitude offset in radians) away from it: 0.3 % across Blanca's 0.25 deg.
#pragma once

#include <vector>

#include "terrain/mesh/mesh.h"

namespace terrain {

class GeoPlane {
public:
    GeoPlane() = default;
    GeoPlane(double lon0, double lat0);  // the plane's origin (degrees), e.g. the data's centre

    double lon0() const { return lon0_; }
    double lat0() const { return lat0_; }
    double metres_per_degree_lon() const { return mx_; }
    double metres_per_degree_lat() const { return my_; }

    Vec3 forward(Vec3 lonlath) const { return {(lonlath.x - lon0_) * mx_, (lonlath.y - lat0_) * my_, lonlath.z}; }
    Vec3 reverse(Vec3 p) const { return {lon0_ + p.x / mx_, lat0_ + p.y / my_, p.z}; }
    std::vector<Vec3> forward(const std::vector<Vec3>& lonlath) const;
    std::vector<Vec3> reverse(const std::vector<Vec3>& points) const;

private:
    double lon0_ = 0, lat0_ = 0, mx_ = 1, my_ = 1;
};

}  // namespace terrain
