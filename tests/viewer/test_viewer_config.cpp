// Where `serve` finds the viewer: --viewer DIR, else TERRAIN_LOD_VIEWER, else the installed or
// source-tree viewer/ (service/config.h default_viewer_dir()). A named folder without index.html
// is a usage error (a typo must not start a server without its viewer).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "service/args.h"
#include "service/config.h"

using namespace terrain::service;
namespace fs = std::filesystem;

static const char* no_env(const char*) { return nullptr; }

TEST(ViewerConfig, DefaultIsTheSourceTreeViewer) {
    // The test binary lives in the build tree: no share/terrain-lod/viewer beside it, so the
    // default is the source tree's viewer/, whose index.html is in the repository.
    const std::string d = default_viewer_dir();
    ASSERT_FALSE(d.empty());
    EXPECT_TRUE(fs::is_regular_file(fs::path(d) / "index.html")) << d;
    EXPECT_EQ(fs::canonical(d), fs::canonical(fs::path(TERRAIN_SAMPLES).parent_path() / "viewer"));
    EXPECT_EQ(parse_serve_config({"--data", "/d"}, no_env).viewer_dir, d);
}

TEST(ViewerConfig, FlagAndVariable) {
    const fs::path dir = fs::temp_directory_path() / ("terrain-viewer-config-" + std::to_string(::getpid()));
    fs::create_directories(dir);
    std::ofstream(dir / "index.html") << "<!doctype html>";
    const std::string other = (dir / "other").string();
    fs::create_directories(other);  // a folder, but no index.html in it

    EXPECT_EQ(parse_serve_config({"--data", "/d", "--viewer", dir.string()}, no_env).viewer_dir, dir.string());
    auto env = [&](const char* name) -> const char* {
        static std::string value;
        value = dir.string();
        return std::string(name) == "TERRAIN_LOD_VIEWER" ? value.c_str() : nullptr;
    };
    EXPECT_EQ(parse_serve_config({"--data", "/d"}, env).viewer_dir, dir.string());
    try {
        parse_serve_config({"--data", "/d", "--viewer", other}, env);  // the flag wins, and is checked
        FAIL() << "a viewer folder without index.html was accepted";
    } catch (const terrain::cli::UsageError& e) {
        EXPECT_NE(std::string(e.what()).find("--viewer"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("index.html"), std::string::npos) << e.what();
    }
    EXPECT_THROW(parse_serve_config({"--data", "/d", "--viewer", "/nonexistent/viewer"}, no_env), terrain::cli::UsageError);
    fs::remove_all(dir);
}
