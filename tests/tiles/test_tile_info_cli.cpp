// `terrain-lod tile-info` on the real tiles: JSON fields, gzip input, and exit 1 on a corrupt file.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <sys/wait.h>

#include "terrain/tiles/gzip.h"
#include "tests/tiles/test_helpers.h"

namespace terrain {
namespace {

struct CliResult {
    int exit_code = -1;
    std::string out;
};

// Runs `terrain-lod tile-info ARGS` with stderr folded into the captured output only when asked.
CliResult run_cli(const std::string& args, bool with_stderr = false) {
    const std::string cmd = std::string(TERRAIN_CLI) + " tile-info " + args + (with_stderr ? " 2>&1" : " 2>/dev/null");
    FILE* p = popen(cmd.c_str(), "r");
    CliResult r;
    if (!p) return r;
    char buf[4096];
    size_t got;
    while ((got = fread(buf, 1, sizeof buf, p)) > 0) r.out.append(buf, got);
    const int status = pclose(p);
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return r;
}

std::filesystem::path temp_file(const std::string& name, const std::vector<uint8_t>& bytes) {
    const auto path = std::filesystem::temp_directory_path() / ("tile_info_" + std::to_string(::getpid()) + "_" + name);
    std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
    return path;
}

TEST(TileInfoCli, RealTileWithExtensions) {
    const CliResult r = run_cli(test::qmesh_path("tile-with-extensions.terrain"));
    ASSERT_EQ(r.exit_code, 0) << r.out;
    const nlohmann::json j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j.at("vertices"), 627);
    EXPECT_EQ(j.at("triangles"), 1175);
    EXPECT_EQ(j.at("index_bits"), 16);
    EXPECT_FALSE(j.at("gzip").get<bool>());
    EXPECT_NEAR(j.at("decoded_height_range")[0].get<double>(), 4599.5, 0.1);
    EXPECT_NEAR(j.at("max_height").get<double>(), 6162.9, 0.1);
    EXPECT_EQ(j.at("edge_vertices").at("north"), 12);
    EXPECT_EQ(j.at("extensions").at("octvertexnormals").at("bytes"), 1254);
    EXPECT_TRUE(j["extensions"].contains("watermask"));
    EXPECT_FALSE(j["extensions"].contains("metadata"));
    EXPECT_EQ(j.at("horizon_occlusion_point").size(), 3u);
}

TEST(TileInfoCli, MetadataParsedAndGzipInput) {
    const auto gz = temp_file("meta.terrain.gz",
                              gzip_compress(test::read_bytes(test::qmesh_path("tile-with-metadata-extension.terrain"))));
    const CliResult r = run_cli(gz.string());
    std::filesystem::remove(gz);
    ASSERT_EQ(r.exit_code, 0) << r.out;
    const nlohmann::json j = nlohmann::json::parse(r.out);
    EXPECT_TRUE(j.at("gzip").get<bool>());
    EXPECT_EQ(j.at("vertices"), 488);
    EXPECT_NEAR(j.at("extensions").at("metadata").at("geometricerror").get<double>(), 1232.34, 0.01);
}

TEST(TileInfoCli, CorruptFileExitsOne) {
    std::vector<uint8_t> bytes = test::read_bytes(test::qmesh_path("tile-with-extensions.terrain"));
    bytes.resize(5000);
    const auto cut = temp_file("cut.terrain", bytes);
    const CliResult r = run_cli(cut.string(), true);
    std::filesystem::remove(cut);
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.out.find("truncated"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("cut.terrain"), std::string::npos) << r.out;
    EXPECT_EQ(run_cli("/nonexistent/x.terrain").exit_code, 1);
    EXPECT_EQ(run_cli("").exit_code, 2);  // missing FILE is a usage error
}

}  // namespace
}  // namespace terrain
