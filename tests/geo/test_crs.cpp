// CRS parsing and transforms to WGS 84, checked against closed-form projections (not PROJ's output).
#include <gtest/gtest.h>

#include <cmath>

#include "terrain/geo/crs.h"

using namespace terrain;

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kWgs84A = 6378137.0;
}  // namespace

TEST(Crs, ParsesEpsgCodes) {
    const Crs wgs = Crs::parse("EPSG:4326");
    EXPECT_TRUE(wgs.is_geographic());
    EXPECT_EQ(wgs.name(), "EPSG:4326");
    const Crs oregon = Crs::parse("EPSG:3645");
    EXPECT_FALSE(oregon.is_geographic());
    EXPECT_EQ(oregon.name(), "EPSG:3645");
    EXPECT_FALSE(oregon.is_compound());
}

TEST(Crs, CompoundCodeKeepsItsVerticalPart) {
    const Crs c = Crs::parse("EPSG:3645+5703");
    EXPECT_TRUE(c.is_compound());
    EXPECT_EQ(c.name(), "EPSG:3645");
    EXPECT_EQ(c.vertical_code(), "EPSG:5703");
}

TEST(Crs, UnknownCodeIsAClearError) {
    try {
        Crs::parse("EPSG:999999");
        FAIL() << "no exception";
    } catch (const CrsError& e) {
        EXPECT_NE(std::string(e.what()).find("unknown CRS 'EPSG:999999'"), std::string::npos) << e.what();
    }
    EXPECT_THROW(Crs::parse("not a crs at all"), CrsError);
    EXPECT_THROW(Crs::parse(""), CrsError);
}

TEST(Crs, RefusesToReadFilesNamedAsCrs) {
    // SetFromUserInput would read a WKT file by name; our parser must not touch the file system.
    EXPECT_THROW(Crs::parse("/etc/passwd"), CrsError);
}

TEST(Crs, VerticalOnlyCrsIsRejected) { EXPECT_THROW(Crs::parse("EPSG:5703"), CrsError); }

TEST(Crs, WktRoundTrip) {
    const Crs a = Crs::parse("EPSG:32633");
    const Crs b = Crs::parse(a.wkt());
    EXPECT_EQ(b.name(), "EPSG:32633");
}

TEST(ToWgs84, WebMercatorMatchesClosedForm) {
    // EPSG:3857: x = a * lon, y = a * ln(tan(pi/4 + lat/2)) on the sphere of radius a.
    const ToWgs84 t(Crs::parse("EPSG:3857"));
    for (double lon : {-123.96, 0.0, 11.9, 179.0})
        for (double lat : {-60.0, 0.0, 45.88, 57.7}) {
            const double x = kWgs84A * lon * kPi / 180;
            const double y = kWgs84A * std::log(std::tan(kPi / 4 + lat * kPi / 360));
            const Vec3 g = t.apply(Vec3{x, y, 123.0});
            EXPECT_NEAR(g.x, lon, 1e-9);
            EXPECT_NEAR(g.y, lat, 1e-9);
            EXPECT_EQ(g.z, 123.0);  // heights are not touched by the horizontal step
        }
}

TEST(ToWgs84, UtmCentralMeridianAndEquator) {
    // UTM zone 33N: false easting 500000 on the central meridian 15 E; northing 0 on the equator.
    const ToWgs84 t(Crs::parse("EPSG:32633"));
    const Vec3 g = t.apply(Vec3{500000, 0, 0});
    EXPECT_NEAR(g.x, 15.0, 1e-9);
    EXPECT_NEAR(g.y, 0.0, 1e-9);
    // On the central meridian, northing = k0 * meridian arc; 1 degree of arc at the equator is
    // a(1-e^2) * pi/180 * (1 + ...) ~ 110574.4 m, so northing 0.9996 * 110574.4 is about 1 degree N.
    const Vec3 g1 = t.apply(Vec3{500000, 0.9996 * 110574.4, 0});
    EXPECT_NEAR(g1.x, 15.0, 1e-9);
    EXPECT_NEAR(g1.y, 1.0, 1e-4);
}

TEST(ToWgs84, GeographicIsLonLatOrder) {
    // EPSG:4326 is lat/lon by definition; we always work in lon/lat (traditional GIS order).
    const ToWgs84 t(Crs::parse("EPSG:4326"));
    const Vec3 g = t.apply(Vec3{11.9, 57.7, 13});
    EXPECT_NEAR(g.x, 11.9, 1e-12);
    EXPECT_NEAR(g.y, 57.7, 1e-12);
}

TEST(ToWgs84, BatchEqualsSinglePoints) {
    const ToWgs84 t(Crs::parse("EPSG:3645"));
    std::vector<Vec3> pts;
    for (int i = 0; i < 70000; ++i) pts.push_back({2278000.0 + i * 0.1, 298000.0 + i * 0.05, 1.0 * i});
    std::vector<Vec3> batch = pts;
    t.apply(batch);
    for (size_t i : {size_t(0), size_t(65535), size_t(65536), size_t(69999)}) {
        const Vec3 one = t.apply(pts[i]);
        EXPECT_EQ(one.x, batch[i].x);
        EXPECT_EQ(one.y, batch[i].y);
        EXPECT_EQ(batch[i].z, pts[i].z);
    }
}

TEST(ToWgs84, UntransformablePointNamesItsIndex) {
    // Lambert azimuthal equal-area (Europe): a point 1e8 m from the centre is off the globe.
    const ToWgs84 t(Crs::parse("EPSG:3035"));
    std::vector<Vec3> pts = {{4321000, 3210000, 0}, {4000000, 3000000, 0}, {1e8, 1e8, 0}};
    try {
        t.apply(pts);
        FAIL() << "no exception";
    } catch (const CrsError& e) {
        EXPECT_NE(std::string(e.what()).find("point 2"), std::string::npos) << e.what();
    }
}
