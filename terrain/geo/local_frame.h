// Local east-north-up frame: a tangent plane at the data's centre, metres. Meshes are built and
// simplified in this frame (x east, y north, z up); tiles go back to WGS 84 through reverse().
// The ENU <-> geodetic conversion is GeographicLib::LocalCartesian on the WGS 84 ellipsoid.
#pragma once

#include <memory>
#include <vector>

#include "terrain/mesh/mesh.h"

namespace terrain {

class LocalFrame {
public:
    LocalFrame();  // origin 0 N 0 E, h 0
    LocalFrame(double lon0, double lat0, double h0);
    // Origin at the centre of the lon/lat bounds of the points, height = their lowest height.
    static LocalFrame centred_on(const std::vector<Vec3>& lonlath);

    double lon0() const { return lon0_; }
    double lat0() const { return lat0_; }
    double h0() const { return h0_; }

    // lon/lat degrees and ellipsoidal height (x = lon, y = lat, z = h) -> ENU metres, and back.
    Vec3 forward(Vec3 lonlath) const;
    Vec3 reverse(Vec3 enu) const;
    std::vector<Vec3> forward(const std::vector<Vec3>& lonlath) const;
    std::vector<Vec3> reverse(const std::vector<Vec3>& enu) const;

private:
    struct Impl;
    double lon0_ = 0, lat0_ = 0, h0_ = 0;
    std::shared_ptr<const Impl> impl_;  // immutable, so copies may share it
};

}  // namespace terrain
