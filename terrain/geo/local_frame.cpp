// ENU tangent frame through GeographicLib::LocalCartesian (see local_frame.h).
#include "terrain/geo/local_frame.h"

#include <GeographicLib/LocalCartesian.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace terrain {

struct LocalFrame::Impl {
    GeographicLib::LocalCartesian lc;
    Impl(double lat, double lon, double h) : lc(lat, lon, h, GeographicLib::Geocentric::WGS84()) {}
};

LocalFrame::LocalFrame() : LocalFrame(0, 0, 0) {}

LocalFrame::LocalFrame(double lon0, double lat0, double h0) : lon0_(lon0), lat0_(lat0), h0_(h0) {
    if (!std::isfinite(lon0) || !std::isfinite(lat0) || !std::isfinite(h0) || std::abs(lat0) > 90)
        throw std::invalid_argument("local frame origin out of range");
    impl_ = std::make_shared<const Impl>(lat0, lon0, h0);
}

LocalFrame LocalFrame::centred_on(const std::vector<Vec3>& lonlath) {
    if (lonlath.empty()) throw std::invalid_argument("local frame: no points");
    double w = INFINITY, e = -INFINITY, s = INFINITY, n = -INFINITY, h = INFINITY;
    for (const Vec3& p : lonlath) {
        w = std::min(w, p.x);
        e = std::max(e, p.x);
        s = std::min(s, p.y);
        n = std::max(n, p.y);
        h = std::min(h, p.z);
    }
    return LocalFrame(0.5 * (w + e), 0.5 * (s + n), h);
}

Vec3 LocalFrame::forward(Vec3 g) const {
    Vec3 out;
    impl_->lc.Forward(g.y, g.x, g.z, out.x, out.y, out.z);
    return out;
}

Vec3 LocalFrame::reverse(Vec3 enu) const {
    Vec3 g;
    impl_->lc.Reverse(enu.x, enu.y, enu.z, g.y, g.x, g.z);
    return g;
}

std::vector<Vec3> LocalFrame::forward(const std::vector<Vec3>& lonlath) const {
    std::vector<Vec3> out(lonlath.size());
    for (size_t i = 0; i < lonlath.size(); ++i) out[i] = forward(lonlath[i]);
    return out;
}

std::vector<Vec3> LocalFrame::reverse(const std::vector<Vec3>& enu) const {
    std::vector<Vec3> out(enu.size());
    for (size_t i = 0; i < enu.size(); ++i) out[i] = reverse(enu[i]);
    return out;
}

}  // namespace terrain
