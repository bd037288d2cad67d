#include "terrain/geo/geo_plane.h"

#include <algorithm>
#include <cmath>

namespace terrain {

GeoPlane::GeoPlane(double lon0, double lat0) : lon0_(lon0), lat0_(lat0) {
    // WGS84 radii of curvature at lat0: meridian M and prime vertical N.
    const double a = 6378137.0, f = 1 / 298.257223563, e2 = f * (2 - f);
    const double phi = lat0 * M_PI / 180, s = std::sin(phi), w = 1 - e2 * s * s;
    const double m = a * (1 - e2) / (w * std::sqrt(w)), n = a / std::sqrt(w);
    my_ = m * M_PI / 180;
    mx_ = n * std::cos(phi) * M_PI / 180;
}

std::vector<Vec3> GeoPlane::forward(const std::vector<Vec3>& lonlath) const {
    std::vector<Vec3> out(lonlath.size());
    std::transform(lonlath.begin(), lonlath.end(), out.begin(), [&](Vec3 p) { return forward(p); });
    return out;
}

std::vector<Vec3> GeoPlane::reverse(const std::vector<Vec3>& points) const {
    std::vector<Vec3> out(points.size());
    std::transform(points.begin(), points.end(), out.begin(), [&](Vec3 p) { return reverse(p); });
    return out;
}

}  // namespace terrain
