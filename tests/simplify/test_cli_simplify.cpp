// The `simplify` and `hausdorff` subcommands, run as the built binary.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <nlohmann/json.hpp>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "terrain/error/hausdorff.h"
#include "terrain/mesh/mesh_io.h"
#include "tests/error/test_meshes.h"

using namespace terrain;

namespace {

struct CliRun {
    int code = -1;
    std::string out;
};

CliRun run(const std::string& args) {
    const std::string cmd = std::string(TERRAIN_CLI) + " " + args + " 2>/dev/null";
    CliRun r;
    FILE* p = popen(cmd.c_str(), "r");
    if (!p) return r;
    char buf[4096];
    size_t n;
    while ((n = fread(buf, 1, sizeof buf, p)) > 0) r.out.append(buf, n);
    const int status = pclose(p);
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return r;
}

std::string temp_dir() {
    static std::string dir = [] {
        char tmpl[] = "/tmp/terrain-simplify-cli-XXXXXX";
        const char* d = mkdtemp(tmpl);
        return std::string(d ? d : "/tmp");
    }();
    return dir;
}

}  // namespace

TEST(SimplifyCli, TerrainPlyIsDetectedAndMeasuredVertically) {
    const std::string in = temp_dir() + "/blanca.ply", out = temp_dir() + "/blanca-1001.ply";
    write_ply(in, terrain::testing::ascii_grid_tin(TERRAIN_SAMPLES "/blanca.asc", 60, 60),
              {"frame_origin 37.4770000000 -105.5862500000 0.0000", "crs EPSG:4326"});
    const CliRun r = run("simplify " + in + " --faces 1001 --method qem --out " + out);
    ASSERT_EQ(r.code, 0) << r.out;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["kind"], "terrain");
    EXPECT_EQ(j["input"]["faces"], 2 * 59 * 59);
    EXPECT_EQ(j["output"]["faces"], 1001);
    EXPECT_EQ(j["exact"], true);
    EXPECT_EQ(j["vertical"]["posts_outside"], 0);
    EXPECT_EQ(j["vertical"]["flipped_triangles"], 0);
    EXPECT_GT(j["vertical"]["max"].get<double>(), 0);
    // The vertical error bounds the 3D distance; the file written is the mesh measured.
    EXPECT_LE(j["hausdorff"].get<double>(), j["vertical"]["max"].get<double>() * (1 + 1e-9));
    const Mesh written = read_mesh(out);
    EXPECT_EQ(written.face_count(), 1001u);
    EXPECT_EQ(read_ply_comments(out).front(), "frame_origin 37.4770000000 -105.5862500000 0.0000");

    // hausdorff on the same pair agrees with the library.
    const CliRun h = run("hausdorff " + in + " " + out);
    ASSERT_EQ(h.code, 0);
    const auto hj = nlohmann::json::parse(h.out);
    const HausdorffResult lib = hausdorff(read_mesh(in), written);
    EXPECT_DOUBLE_EQ(hj["hausdorff"].get<double>(), lib.hausdorff);
    EXPECT_DOUBLE_EQ(hj["hausdorff_pct"].get<double>(), lib.hausdorff_pct);
    EXPECT_EQ(hj["forward"]["samples"].get<size_t>(), lib.forward.samples);
    EXPECT_DOUBLE_EQ(hj["backward"]["rms"].get<double>(), lib.backward.rms);
}

TEST(SimplifyCli, GeneralMeshAndBadCommandLines) {
    const std::string out = temp_dir() + "/cow.ply";
    const CliRun r = run("simplify " TERRAIN_TEST_DATA "/cgal_cow.off --faces 581 --method shortest --out " + out);
    ASSERT_EQ(r.code, 0) << r.out;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["kind"], "general");
    EXPECT_EQ(j["output"]["faces"], 582);  // closed: faces go in pairs
    EXPECT_EQ(j["exact"], false);
    EXPECT_TRUE(j.contains("note"));
    EXPECT_FALSE(j.contains("vertical"));

    EXPECT_EQ(run("simplify " TERRAIN_TEST_DATA "/cgal_cow.off --faces 500").code, 2);  // no --out
    EXPECT_EQ(run("simplify " TERRAIN_TEST_DATA "/cgal_cow.off --faces 500 --method sa2 --out " + out).code, 2);
    EXPECT_EQ(run("simplify " TERRAIN_TEST_DATA "/cgal_cow.off --faces x --out " + out).code, 2);
    EXPECT_EQ(run("simplify " TERRAIN_TEST_DATA "/cgal_cow.off --faces 500 --kind tin --out " + out).code, 2);
    EXPECT_EQ(run("simplify /nonexistent.off --faces 500 --out " + out).code, 1);
    EXPECT_EQ(run("hausdorff " TERRAIN_TEST_DATA "/cgal_cow.off").code, 2);
    EXPECT_EQ(run("hausdorff " TERRAIN_TEST_DATA "/cgal_cow.off /nonexistent.ply").code, 1);
    std::filesystem::remove_all(temp_dir());
}
