// Local ENU frame, checked against closed-form ellipsoid geometry.
#include <gtest/gtest.h>

#include <cmath>

#include "terrain/geo/local_frame.h"

using namespace terrain;

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kA = 6378137.0, kF = 1 / 298.257223563;
const double kE2 = kF * (2 - kF);
// Radii of curvature: meridian M and prime vertical N at latitude lat (degrees).
double meridian_radius(double lat) {
    const double s = std::sin(lat * kPi / 180);
    return kA * (1 - kE2) / std::pow(1 - kE2 * s * s, 1.5);
}
double prime_vertical_radius(double lat) {
    const double s = std::sin(lat * kPi / 180);
    return kA / std::sqrt(1 - kE2 * s * s);
}
}  // namespace

TEST(LocalFrame, OriginMapsToZero) {
    const LocalFrame f(-123.967, 45.885, 10);
    const Vec3 o = f.forward(Vec3{-123.967, 45.885, 10});
    EXPECT_NEAR(o.x, 0, 1e-9);
    EXPECT_NEAR(o.y, 0, 1e-9);
    EXPECT_NEAR(o.z, 0, 1e-9);
    const Vec3 up = f.forward(Vec3{-123.967, 45.885, 110});
    EXPECT_NEAR(up.z, 100, 1e-9);
    EXPECT_NEAR(length(Vec3{up.x, up.y, 0}), 0, 1e-9);
}

TEST(LocalFrame, SmallStepsMatchRadiiOfCurvature) {
    const double lat = 57.7, lon = 11.9;
    const LocalFrame f(lon, lat, 0);
    const double d = 0.001;  // degrees: about 111 m north, 60 m east
    const Vec3 n = f.forward(Vec3{lon, lat + d, 0});
    EXPECT_NEAR(n.y, meridian_radius(lat) * d * kPi / 180, 0.01);
    EXPECT_NEAR(n.x, 0, 1e-6);
    EXPECT_LT(n.z, 0);  // the ellipsoid falls away from the tangent plane
    const Vec3 e = f.forward(Vec3{lon + d, lat, 0});
    EXPECT_NEAR(e.x, prime_vertical_radius(lat) * std::cos(lat * kPi / 180) * d * kPi / 180, 0.01);
}

TEST(LocalFrame, RoundTrip) {
    const LocalFrame f(5.9, 49.8, 200);
    for (double dlon : {-0.5, 0.0, 0.3})
        for (double dlat : {-0.4, 0.0, 0.2}) {
            const Vec3 g{5.9 + dlon, 49.8 + dlat, 350.0};
            const Vec3 back = f.reverse(f.forward(g));
            EXPECT_NEAR(back.x, g.x, 1e-10);
            EXPECT_NEAR(back.y, g.y, 1e-10);
            EXPECT_NEAR(back.z, g.z, 1e-6);
        }
}

TEST(LocalFrame, CentredOnBoundsAndLowestHeight) {
    const std::vector<Vec3> pts = {{10, 50, 300}, {12, 51, 120}, {11, 50.2, 500}};
    const LocalFrame f = LocalFrame::centred_on(pts);
    EXPECT_DOUBLE_EQ(f.lon0(), 11);
    EXPECT_DOUBLE_EQ(f.lat0(), 50.5);
    EXPECT_DOUBLE_EQ(f.h0(), 120);
    const std::vector<Vec3> enu = f.forward(pts);
    ASSERT_EQ(enu.size(), 3u);
    EXPECT_LT(enu[0].x, 0);
    EXPECT_GT(enu[1].x, 0);
    const std::vector<Vec3> back = f.reverse(enu);
    EXPECT_NEAR(back[2].y, 50.2, 1e-10);
    EXPECT_THROW(LocalFrame::centred_on({}), std::invalid_argument);
    EXPECT_THROW(LocalFrame(0, 91, 0), std::invalid_argument);
}
