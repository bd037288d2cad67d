// `serve` flags and TERRAIN_LOD_* environment variables.
#include <gtest/gtest.h>

#include <map>

#include "service/args.h"
#include "service/config.h"

using namespace terrain::service;

static Getenv env(std::map<std::string, std::string> vars) {
    auto shared = std::make_shared<std::map<std::string, std::string>>(std::move(vars));
    return [shared](const char* name) -> const char* {
        auto it = shared->find(name);
        return it == shared->end() ? nullptr : it->second.c_str();
    };
}

TEST(Config, DefaultsFlagsAndEnvironment) {
    const ServeConfig d = parse_serve_config({"--data", "/d"}, env({}));
    EXPECT_EQ(d.data_dir, "/d");
    EXPECT_EQ(d.bind, "127.0.0.1");
    EXPECT_EQ(d.port, 8080);
    EXPECT_EQ(d.max_upload, 512ull << 20);
    EXPECT_EQ(d.max_jobs, 1);
    EXPECT_EQ(d.token, "");
    EXPECT_EQ(d.cors_origins, std::vector<std::string>{"*"});

    const ServeConfig e = parse_serve_config(
        {"--port", "9000"},
        env({{"TERRAIN_LOD_DATA", "/env"}, {"TERRAIN_LOD_PORT", "1234"}, {"TERRAIN_LOD_TOKEN", "t0k"},
             {"TERRAIN_LOD_MAX_UPLOAD", "2G"}, {"TERRAIN_LOD_CORS_ORIGINS", "https://a.example,https://b.example"}}));
    EXPECT_EQ(e.data_dir, "/env");
    EXPECT_EQ(e.port, 9000);  // the flag wins over the variable
    EXPECT_EQ(e.token, "t0k");
    EXPECT_EQ(e.max_upload, 2ull << 30);
    EXPECT_EQ(e.cors_origins, (std::vector<std::string>{"https://a.example", "https://b.example"}));
    EXPECT_FALSE(parse_serve_config({"--data", "x", "--quiet"}, env({})).log_requests);
}

TEST(Config, BadValuesAreUsageErrorsNamingTheSource) {
    using terrain::cli::UsageError;
    EXPECT_THROW(parse_serve_config({}, env({})), UsageError);
    EXPECT_THROW(parse_serve_config({"--data", "d", "--port", "70000"}, env({})), UsageError);
    EXPECT_THROW(parse_serve_config({"--data", "d", "--port", "80x"}, env({})), UsageError);
    EXPECT_THROW(parse_serve_config({"--data", "d", "--max-upload", "12Q"}, env({})), UsageError);
    EXPECT_THROW(parse_serve_config({"--data", "d", "--max-upload", "0"}, env({})), UsageError);
    EXPECT_THROW(parse_serve_config({"--data", "d", "--threads", "0"}, env({})), UsageError);
    EXPECT_THROW(parse_serve_config({"--data", "d", "--bogus", "1"}, env({})), UsageError);
    try {
        parse_serve_config({"--data", "d"}, env({{"TERRAIN_LOD_MAX_JOBS", "many"}}));
        FAIL();
    } catch (const UsageError& e) {
        EXPECT_NE(std::string(e.what()).find("TERRAIN_LOD_MAX_JOBS"), std::string::npos) << e.what();
    }
    EXPECT_EQ(parse_size("64K"), 65536u);
    EXPECT_EQ(parse_size("3M"), 3u << 20);
    EXPECT_EQ(parse_size("100"), 100u);
}
