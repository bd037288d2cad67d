// Bad input through the library: each case fails with an exception whose message names the problem.
#include <gtest/gtest.h>

#include "terrain/ingest/ingest.h"
#include "terrain/triangulate/delaunay.h"
#include "tests/ingest/bad_inputs.h"

using namespace terrain;

TEST(IngestErrors, EveryBadInputGivesAClearError) {
    test::TempDir dir;
    const auto cases = test::make_bad_inputs(dir, TERRAIN_SAMPLES, TERRAIN_TEST_DATA);
    ASSERT_GE(cases.size(), 12u);
    for (const auto& c : cases) {
        SCOPED_TRACE(c.name);
        IngestOptions opt;
        opt.crs = c.crs;
        std::string message;
        try {
            const IngestResult r = ingest(c.path, opt);
            triangulate(r.enu);  // collinear points get through ingest and stop here
        } catch (const std::exception& e) {
            message = e.what();
        }
        EXPECT_NE(message.find(c.expect), std::string::npos) << "message: '" << message << "'";
    }
}

TEST(IngestErrors, NonFiniteSyntheticPointNamesItsIndex) {
    SourcePoints src;
    src.points = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, std::nan("")}};
    IngestOptions opt;
    opt.crs = "EPSG:32633";
    try {
        ingest_points(src, opt, "synthetic");
        FAIL() << "no exception";
    } catch (const IngestError& e) {
        EXPECT_NE(std::string(e.what()).find("synthetic: point 3 has a non-finite coordinate"), std::string::npos)
            << e.what();
    }
}

TEST(IngestErrors, NoSuchFile) {
    try {
        ingest("/nonexistent/terrain.las");
        FAIL() << "no exception";
    } catch (const ReadError& e) {
        EXPECT_NE(std::string(e.what()).find("/nonexistent/terrain.las"), std::string::npos);
    }
}

TEST(IngestErrors, BadZUnitOption) {
    IngestOptions opt;
    opt.z_units = "furlong";
    EXPECT_THROW(ingest(std::string(TERRAIN_SAMPLES) + "/terra_elev_luxembourg.tif", opt), std::invalid_argument);
}
