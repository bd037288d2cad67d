// `terrain-lod info` and `terrain-lod triangulate` run as a user runs them (the built binary,
// TERRAIN_CLI): JSON on stdout, exit codes, messages on stderr, the PLY they write.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <sys/wait.h>

#include <cstdio>
#include <fstream>

#include "terrain/mesh/mesh_io.h"
#include "tests/ingest/bad_inputs.h"

using namespace terrain;

namespace {

const std::string kData = TERRAIN_TEST_DATA;
const std::string kSamples = TERRAIN_SAMPLES;

struct CliRun {
    int code = -1;
    std::string out, err;
};

std::string quote(const std::string& s) {
    std::string q = "'";
    for (char c : s) {
        if (c == '\'') q.append("'\\''");
        else q.push_back(c);
    }
    q.push_back('\'');
    return q;
}

CliRun run(const std::vector<std::string>& args) {
    static test::TempDir dir;
    const std::string err_file = dir.file("stderr.txt");
    std::string cmd = quote(TERRAIN_CLI);
    for (const std::string& a : args) {
        cmd.push_back(' ');
        cmd.append(quote(a));
    }
    cmd.append(" 2>");
    cmd.append(quote(err_file));
    CliRun r;
    FILE* p = popen(cmd.c_str(), "r");
    if (!p) return r;
    char buf[4096];
    size_t n;
    while ((n = fread(buf, 1, sizeof buf, p)) > 0) r.out.append(buf, n);
    const int status = pclose(p);
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    r.err = test::read_bytes(err_file);
    return r;
}

}  // namespace

TEST(CliInfo, HaystackRock) {
    const CliRun r = run({"info", kSamples + "/Haystack_Rock.las"});
    ASSERT_EQ(r.code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["format"], "las");
    EXPECT_EQ(j["points"], 21932);
    EXPECT_EQ(j["crs"], "EPSG:3645");
    const std::vector<double> want = {-123.96984, 45.88298, -123.96532, 45.88617};
    ASSERT_EQ(j["bounds"].size(), 4u);
    for (int i = 0; i < 4; ++i) EXPECT_NEAR(j["bounds"][i].get<double>(), want[i], 0.001) << i;
    EXPECT_EQ(j["vertical_datum"]["source"], "EPSG:5703");
    EXPECT_TRUE(j["vertical_datum"].contains("applied"));
    EXPECT_EQ(j["nodata_cells"], 0);
    EXPECT_TRUE(j.contains("duplicates_merged"));
    EXPECT_GT(j["post_spacing_m"].get<double>(), 0.1);
    EXPECT_FALSE(j.contains("driver"));  // rasters only
}

TEST(CliInfo, TrinidadNeedsCrsAndFeet) {
    const CliRun missing = run({"info", kData + "/trinidad.nc"});
    EXPECT_EQ(missing.code, 1);
    EXPECT_NE(missing.err.find("no CRS in " + kData + "/trinidad.nc; give one with --crs EPSG:NNNN"), std::string::npos)
        << missing.err;
    EXPECT_TRUE(missing.out.empty());

    const CliRun r = run({"info", kData + "/trinidad.nc", "--crs", "EPSG:4326", "--z-units", "ft"});
    ASSERT_EQ(r.code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["driver"], "netCDF");
    EXPECT_EQ(j["points"], 2883601);
    EXPECT_NEAR(j["z_range"][0].get<double>(), 4457.52 * 0.3048, 0.05);
    EXPECT_NEAR(j["z_range"][1].get<double>(), 14176.16 * 0.3048, 0.05);
    EXPECT_EQ(j["raster"]["width"], 2401);
    EXPECT_EQ(j["raster"]["height"], 1201);
    EXPECT_EQ(j["z_units"]["source"], "option");
}

TEST(CliInfo, Egm96OnHgtRaisesHeights) {
    const CliRun plain = run({"info", kData + "/N57E011.hgt"});
    const CliRun geoid = run({"info", kData + "/N57E011.hgt", "--vertical-datum", "egm96"});
    ASSERT_EQ(plain.code, 0) << plain.err;
    ASSERT_EQ(geoid.code, 0) << geoid.err;
    const auto a = nlohmann::json::parse(plain.out), b = nlohmann::json::parse(geoid.out);
    EXPECT_EQ(a["z_range"][1], 163.0);  // PROVENANCE: -6 .. 163 m
    EXPECT_TRUE(b["vertical_datum"]["converted"].get<bool>());
    EXPECT_EQ(b["z_reference"], "WGS 84 ellipsoidal height");
    const double lift = b["z_range"][1].get<double>() - 163.0;
    EXPECT_GT(lift, 30.0);  // EGM96 is 30-40 m above the ellipsoid here
    EXPECT_LT(lift, 40.0);
}

TEST(CliTriangulate, LuxembourgPly) {
    test::TempDir dir;
    const std::string out = dir.file("lux.ply");
    const CliRun r = run({"triangulate", kData + "/luxembourg.asc", "--out", out});
    ASSERT_EQ(r.code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    const Mesh m = read_ply(out);
    EXPECT_EQ(j["triangles"].get<size_t>(), m.face_count());
    EXPECT_EQ(j["vertices"].get<size_t>(), m.vertex_count());
    // A raster is cut cell by cell: no edge is longer than a cell's diagonal, none is dropped.
    EXPECT_EQ(j["method"], "grid");
    EXPECT_EQ(j["dropped_long_triangles"].get<size_t>(), 0u);
    EXPECT_TRUE(j.contains("time_ms"));
    EXPECT_EQ(j["bounds"].size(), 4u);
    EXPECT_EQ(validate_manifold(m), "");
    EXPECT_EQ(count_non_ccw_xy(m), 0u);
    const std::string head = test::read_bytes(out).substr(0, 1500);
    EXPECT_NE(head.find("\nelement face "), std::string::npos);
    const auto comments = read_ply_comments(out);
    bool origin = false, crs = false;
    for (const std::string& c : comments) {
        if (c.rfind("frame_origin ", 0) == 0) {
            double lat = 0, lon = 0, h = 0;
            ASSERT_EQ(std::sscanf(c.c_str(), "frame_origin %lf %lf %lf", &lat, &lon, &h), 3) << c;
            EXPECT_NEAR(lat, 49.82, 0.01);  // Luxembourg's centre
            EXPECT_NEAR(lon, 6.14, 0.01);
            EXPECT_EQ(h, 141.0);            // lowest post (PROVENANCE: 141-547 m)
            origin = true;
        }
        if (c == "crs EPSG:4326") crs = true;
    }
    EXPECT_TRUE(origin);
    EXPECT_TRUE(crs);
    // ENU metres: the country is about 57 km east-west and 82 km north-south.
    const Box3 b = m.bounds();
    EXPECT_NEAR(b.max.x - b.min.x, 55000, 3000);
    EXPECT_NEAR(b.max.y - b.min.y, 80000, 3000);
}

TEST(CliTriangulate, HaystackWithFilters) {
    test::TempDir dir;
    const std::string out = dir.file("hs.ply");
    const CliRun r = run({"triangulate", kSamples + "/Haystack_Rock.las", "--out", out, "--outlier-k", "8",
                       "--outlier-stddev", "3", "--voxel", "2", "--max-edge-factor", "4"});
    ASSERT_EQ(r.code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_GT(j["thinned"].get<size_t>(), 0u);
    EXPECT_EQ(j["points"].get<size_t>() + j["thinned"].get<size_t>() + j["outliers_removed"].get<size_t>(), 21932u);
    // 2 m columns over a ~360 x 330 m area hold at most 180 x 165 points.
    EXPECT_LT(j["points"].get<size_t>(), 181u * 166u);
    const Mesh m = read_ply(out);
    EXPECT_EQ(m.face_count(), j["triangles"].get<size_t>());
    EXPECT_EQ(validate_manifold(m), "");
}

TEST(CliHelp, BothCommands) {
    for (const char* cmd : {"info", "triangulate"}) {
        const CliRun r = run({cmd, "--help"});
        EXPECT_EQ(r.code, 0);
        EXPECT_NE(r.out.find(std::string("usage: terrain-lod ") + cmd), std::string::npos) << r.out;
        EXPECT_NE(r.out.find("--vertical-datum"), std::string::npos);
    }
}

TEST(CliUsage, BadCommandLinesExitTwo) {
    EXPECT_EQ(run({"info"}).code, 2);
    EXPECT_EQ(run({"triangulate", kData + "/luxembourg.asc"}).code, 2);  // no --out
    EXPECT_EQ(run({"info", kData + "/luxembourg.asc", "--vertical-datum", "navd88"}).code, 2);
    EXPECT_EQ(run({"info", kData + "/luxembourg.asc", "--z-units", "yd"}).code, 2);
    EXPECT_EQ(run({"info", kData + "/luxembourg.asc", "--bogus", "1"}).code, 2);
    EXPECT_EQ(run({"triangulate", kData + "/luxembourg.asc", "--out", "/tmp/x.ply", "--max-edge-factor", "x"}).code, 2);
}

TEST(CliErrors, BadInputExitsOneWithTheMessage) {
    test::TempDir dir;
    const auto cases = test::make_bad_inputs(dir, kSamples, kData);
    for (const auto& c : cases) {
        SCOPED_TRACE(c.name);
        // Collinear points pass `info` (it does not triangulate): check them with triangulate.
        const bool tin = c.expect == "collinear";
        std::vector<std::string> args = {tin ? "triangulate" : "info", c.path};
        if (tin) args.insert(args.end(), {"--out", dir.file("out.ply")});
        if (!c.crs.empty()) args.insert(args.end(), {"--crs", c.crs});
        const CliRun r = run(args);
        EXPECT_EQ(r.code, 1) << r.err;
        EXPECT_NE(r.err.find(c.expect), std::string::npos) << r.err;
        EXPECT_NE(r.err.find("error:"), std::string::npos) << r.err;
        EXPECT_TRUE(r.out.empty()) << r.out;
    }
}
