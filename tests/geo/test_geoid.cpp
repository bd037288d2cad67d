// Vertical datums through PROJ grids. Reference values: the EGM96 geoid undulation at 0 N 0 E is
// +17.16 m (NGA's published EGM96 value); proj-data 9.1 ships the EGM96 grid but not EGM2008 nor
// the NAVD88 (GEOID18/12B) grids, so those report "none".
#include <gtest/gtest.h>

#include <filesystem>

#include "terrain/geo/crs.h"
#include "terrain/geo/geoid.h"

using namespace terrain;

namespace {
bool proj_grid_installed(const char* name) {
    for (const char* dir : {"/usr/share/proj", "/usr/local/share/proj"})
        if (std::filesystem::exists(std::string(dir) + "/" + name)) return true;
    return false;
}
}  // namespace

TEST(Geoid, ParsesModes) {
    EXPECT_EQ(parse_vertical_datum("auto"), VerticalDatum::Auto);
    EXPECT_EQ(parse_vertical_datum("egm96"), VerticalDatum::Egm96);
    EXPECT_EQ(parse_vertical_datum("egm2008"), VerticalDatum::Egm2008);
    EXPECT_EQ(parse_vertical_datum("ellipsoid"), VerticalDatum::Ellipsoid);
    EXPECT_THROW(parse_vertical_datum("navd88"), std::invalid_argument);
}

TEST(Geoid, Egm96AtOriginIsSeventeenMetres) {
    ASSERT_TRUE(proj_grid_installed("egm96_15.gtx") || proj_grid_installed("us_nga_egm96_15.tif"));
    std::vector<Vec3> pts = {{0, 0, 100}, {0, 0, 0}};
    const VerticalDatumReport r = apply_vertical_datum(pts, VerticalDatum::Egm96, "");
    EXPECT_TRUE(r.converted);
    EXPECT_EQ(r.source, "EPSG:5773");
    EXPECT_NEAR(pts[0].z, 117.16, 0.05);  // ellipsoidal = orthometric + N
    EXPECT_NEAR(pts[1].z, 17.16, 0.05);
    EXPECT_NEAR(r.offset_min_m, 17.16, 0.05);
    EXPECT_NEAR(r.offset_max_m, 17.16, 0.05);
}

TEST(Geoid, AutoUsesTheFilesVerticalCrs) {
    std::vector<Vec3> pts = {{0, 0, 10}};
    const VerticalDatumReport r = apply_vertical_datum(pts, VerticalDatum::Auto, "EPSG:5773");
    EXPECT_TRUE(r.converted);
    EXPECT_NEAR(pts[0].z, 27.16, 0.05);
}

TEST(Geoid, AutoWithoutVerticalCrsKeepsHeights) {
    std::vector<Vec3> pts = {{11.9, 57.7, 13}};
    const VerticalDatumReport r = apply_vertical_datum(pts, VerticalDatum::Auto, "");
    EXPECT_FALSE(r.converted);
    EXPECT_EQ(pts[0].z, 13);
    EXPECT_EQ(r.applied.rfind("none", 0), 0u) << r.applied;
}

TEST(Geoid, EllipsoidKeepsHeights) {
    std::vector<Vec3> pts = {{0, 0, 10}};
    const VerticalDatumReport r = apply_vertical_datum(pts, VerticalDatum::Ellipsoid, "EPSG:5773");
    EXPECT_FALSE(r.converted);
    EXPECT_EQ(pts[0].z, 10);
}

TEST(Geoid, Navd88WithoutGridIsReportedNotFaked) {
    // Haystack Rock, Oregon. GEOID18 there is about -23 m; without the grid heights must stay put.
    std::vector<Vec3> pts = {{-123.967, 45.885, 5.0}};
    const VerticalDatumReport r = apply_vertical_datum(pts, VerticalDatum::Auto, "EPSG:5703");
    EXPECT_EQ(r.source, "EPSG:5703");
    if (proj_grid_installed("us_noaa_g2018u0.tif") || proj_grid_installed("us_noaa_g2012bu0.tif")) {
        EXPECT_TRUE(r.converted);
        EXPECT_NEAR(pts[0].z, 5.0 - 23.0, 3.0);
    } else {
        EXPECT_FALSE(r.converted);
        EXPECT_EQ(pts[0].z, 5.0);
        EXPECT_NE(r.applied.find("none: no geoid grid for EPSG:5703"), std::string::npos) << r.applied;
        EXPECT_NE(r.applied.find("NAVD88"), std::string::npos) << r.applied;
    }
}

TEST(Geoid, ExplicitRequestWithoutGridThrows) {
    if (proj_grid_installed("us_nga_egm08_25.tif")) GTEST_SKIP() << "EGM2008 grid installed";
    std::vector<Vec3> pts = {{0, 0, 10}};
    EXPECT_THROW(apply_vertical_datum(pts, VerticalDatum::Egm2008, ""), CrsError);
    EXPECT_EQ(pts[0].z, 10);
}

TEST(Geoid, UnknownVerticalNameInAutoModeIsReported) {
    std::vector<Vec3> pts = {{0, 0, 10}};
    const VerticalDatumReport r = apply_vertical_datum(pts, VerticalDatum::Auto, "some local datum");
    EXPECT_FALSE(r.converted);
    EXPECT_EQ(pts[0].z, 10);
    EXPECT_NE(r.applied.find("some local datum"), std::string::npos) << r.applied;
}
