// Request validation rules of the REST API, one rule per test, with inputs a client really sends.
#include <gtest/gtest.h>

#include <cmath>

#include "api/validate.h"

using namespace terrain::api;

// The ApiError a call throws (fails the test when it throws nothing).
template <class F>
static ApiError error_of(F&& f) {
    try {
        f();
    } catch (const ApiError& e) {
        return e;
    }
    ADD_FAILURE() << "no ApiError thrown";
    return ApiError(0, "", "", "");
}

TEST(Validate, IdsAre32LowercaseHex) {
    EXPECT_TRUE(is_valid_id("0123456789abcdef0123456789abcdef"));
    EXPECT_FALSE(is_valid_id("0123456789ABCDEF0123456789abcdef"));
    EXPECT_FALSE(is_valid_id("0123456789abcdef0123456789abcde"));
    EXPECT_FALSE(is_valid_id("doesnotexist123"));
    EXPECT_FALSE(is_valid_id("../../etc/passwd"));
    EXPECT_FALSE(is_valid_id("%2e%2e%2f%2e%2e0123456789abcdef0"));
    EXPECT_FALSE(is_valid_id(""));
    EXPECT_FALSE(is_valid_id("12345"));
    EXPECT_EQ(error_of([] { require_id("terrain", "../x"); }).status, 404);
}

TEST(Validate, NumbersMustBeFinite) {
    EXPECT_DOUBLE_EQ(parse_number("m", "1.5"), 1.5);
    EXPECT_DOUBLE_EQ(parse_number("m", "-2e3"), -2000);
    for (const char* bad : {"nan", "NaN", "inf", "-inf", "1e999", "", "1,5", " 1", "1 ", "0x10", "+1", "abc"}) {
        const ApiError e = error_of([&] { parse_number("max_error", bad); });
        EXPECT_EQ(e.status, 400) << bad;
        EXPECT_EQ(e.parameter, "max_error") << bad;
    }
    EXPECT_EQ(error_of([] { parse_number("t", "5", 0, 4); }).status, 400);
    EXPECT_EQ(parse_integer("z", "12", 0, 20), 12);
    EXPECT_EQ(error_of([] { parse_integer("z", "1.0", 0, 20); }).status, 400);
    EXPECT_EQ(error_of([] { parse_integer("z", "-1", 0, 20); }).status, 400);
}

TEST(Validate, BboxRules) {
    const Bbox b = parse_bbox("bbox", "-105.5,37.5,-105.4,37.6");
    EXPECT_DOUBLE_EQ(b.w, -105.5);
    EXPECT_DOUBLE_EQ(b.n, 37.6);
    struct Case {
        const char* text;
        const char* says;
    } cases[] = {
        {"2,0,1,1", "west must be less than east"},
        {"0,1,1,0", "south must be less than north"},
        {"0,0,1,95", "latitude beyond"},
        {"0,-91,1,1", "latitude beyond"},
        {"-181,0,1,1", "longitude beyond"},
        {"a,b,c,d", "west must be a finite number"},
        {"0,0,1", "four comma-separated numbers"},
        {"0,0,1,1,2", "four comma-separated numbers"},
        {"0,nan,1,1", "south must be a finite number"},
        {"1,1,1,2", "west must be less than east"},
    };
    for (const Case& c : cases) {
        const ApiError e = error_of([&] { parse_bbox("bbox", c.text); });
        EXPECT_EQ(e.status, 400) << c.text;
        EXPECT_EQ(e.parameter, "bbox") << c.text;
        EXPECT_NE(std::string(e.what()).find(c.says), std::string::npos) << c.text << ": " << e.what();
    }
    EXPECT_EQ(error_of([] { parse_bbox_json("bbox", nlohmann::json::array({0, 0, 1})); }).status, 400);
    EXPECT_EQ(error_of([] { parse_bbox_json("bbox", nlohmann::json::array({0, 0, "1", 1})); }).status, 400);
    EXPECT_EQ(parse_bbox_json("bbox", nlohmann::json::array({0, 0, 1, 1})).e, 1);
}

TEST(Validate, TileAddressesFollowTheGeographicPyramid) {
    // Level z has 2^(z+1) columns and 2^z rows (two root tiles, CesiumJS GeographicTilingScheme).
    const TileId t = parse_tile("3", "15", "7");
    EXPECT_EQ(t.z, 3);
    EXPECT_EQ(t.x, 15u);
    EXPECT_EQ(t.y, 7u);
    EXPECT_EQ(error_of([] { parse_tile("3", "16", "0"); }).status, 404);
    EXPECT_EQ(error_of([] { parse_tile("3", "0", "8"); }).status, 404);
    EXPECT_EQ(error_of([] { parse_tile("3", "99", "99"); }).status, 404);
    EXPECT_EQ(parse_tile("0", "1", "0").x, 1u);  // the eastern root tile exists
    EXPECT_EQ(error_of([] { parse_tile("0", "2", "0"); }).status, 404);
    EXPECT_EQ(error_of([] { parse_tile("25", "0", "0"); }).status, 404);
    EXPECT_EQ(error_of([] { parse_tile("-1", "0", "0"); }).status, 400);
    EXPECT_EQ(error_of([] { parse_tile("a", "0", "0"); }).status, 400);
    EXPECT_EQ(error_of([] { parse_tile("1", "0x1", "0"); }).status, 400);
    EXPECT_EQ(error_of([] { parse_tile("1", "0", "99999999999999999999999"); }).status, 400);
}

TEST(Validate, FormatAndCrsSyntax) {
    for (const char* f : {"las", "pcd", "ply", "xyz", "raster"}) EXPECT_EQ(parse_format(f), f);
    for (const char* f : {"docx", "LAS", "", "laz", "tif"}) EXPECT_EQ(error_of([&] { parse_format(f); }).status, 400);
    EXPECT_EQ(parse_crs_syntax("EPSG:4326"), std::vector<int>{4326});
    EXPECT_EQ(parse_crs_syntax("EPSG:3645+5703"), (std::vector<int>{3645, 5703}));
    for (const char* c : {"4326", "EPSG:", "EPSG:abc", "EPSG:-1", "EPSG:0", "epsg:4326", "EPSG:1+2+3", "EPSG:4326+", "WGS84"}) {
        const ApiError e = error_of([&] { parse_crs_syntax(c); });
        EXPECT_EQ(e.status, 400) << c;
        EXPECT_EQ(e.parameter, "crs") << c;
    }
}

TEST(Validate, BuildOptionsDefaultsAndErrors) {
    const BuildOptions o = parse_build_options({{"format", "las"}, {"name", "rock"}});
    EXPECT_EQ(o.format, "las");
    EXPECT_EQ(o.name, "rock");
    EXPECT_EQ(o.crs, "");
    EXPECT_DOUBLE_EQ(o.target_error, kDefaultTargetError);
    EXPECT_EQ(o.max_zoom, -1);
    EXPECT_DOUBLE_EQ(o.anneal_seconds, kDefaultAnnealSeconds);
    const BuildOptions p = parse_build_options(
        {{"format", "raster"}, {"crs", "EPSG:4326"}, {"target_error", "0.5"}, {"max_zoom", "14"}, {"anneal_seconds", "0"}});
    EXPECT_DOUBLE_EQ(p.target_error, 0.5);
    EXPECT_EQ(p.max_zoom, 14);
    EXPECT_DOUBLE_EQ(p.anneal_seconds, 0);

    struct Case {
        Params params;
        const char* parameter;
    } cases[] = {
        {{}, "format"},
        {{{"format", "docx"}}, "format"},
        {{{"format", "xyz"}}, "crs"},  // a text file cannot name its CRS
        {{{"format", "las"}, {"crs", "EPSG:x"}}, "crs"},
        {{{"format", "las"}, {"target_error", "-1"}}, "target_error"},
        {{{"format", "las"}, {"target_error", "0"}}, "target_error"},
        {{{"format", "las"}, {"target_error", "nan"}}, "target_error"},
        {{{"format", "las"}, {"max_zoom", "99"}}, "max_zoom"},
        {{{"format", "las"}, {"anneal_seconds", "1e9"}}, "anneal_seconds"},
        {{{"format", "las"}, {"formt", "las"}}, "formt"},
        {{{"format", "las"}, {"format", "ply"}}, "format"},
        {{{"format", "las"}, {"name", std::string(201, 'a')}}, "name"},
        {{{"format", "las"}, {"name", "a\nb"}}, "name"},
    };
    for (const Case& c : cases) {
        const ApiError e = error_of([&] { parse_build_options(c.params); });
        EXPECT_EQ(e.status, 400);
        EXPECT_EQ(e.parameter, c.parameter) << e.what();
    }
}

TEST(Validate, MeshQueryAndRefineBody) {
    const MeshQuery q = parse_mesh_query({{"bbox", "0,0,1,1"}, {"max_error", "0"}});
    EXPECT_EQ(q.format, "json");
    EXPECT_DOUBLE_EQ(q.max_error, 0);
    EXPECT_EQ(error_of([] { parse_mesh_query({{"bbox", "0,0,1,1"}, {"max_error", "-1"}}); }).parameter, "max_error");
    EXPECT_EQ(error_of([] { parse_mesh_query({{"bbox", "0,0,1,1"}, {"max_error", "nan"}}); }).parameter, "max_error");
    EXPECT_EQ(error_of([] { parse_mesh_query({{"bbox", "0,0,1,1"}}); }).parameter, "max_error");
    EXPECT_EQ(error_of([] { parse_mesh_query({{"max_error", "1"}}); }).parameter, "bbox");
    EXPECT_EQ(error_of([] { parse_mesh_query({{"bbox", "0,0,1,1"}, {"max_error", "1"}, {"format", "obj"}}); }).parameter, "format");

    const RefineQuery r = parse_refine_body(R"({"bbox":[1,2,3,4],"max_error":0.25})");
    EXPECT_DOUBLE_EQ(r.bbox.n, 4);
    EXPECT_DOUBLE_EQ(r.max_error, 0.25);
    EXPECT_EQ(error_of([] { parse_refine_body("{bbox"); }).type, "invalid-body");
    EXPECT_EQ(error_of([] { parse_refine_body("[1,2]"); }).type, "invalid-body");
    EXPECT_EQ(error_of([] { parse_refine_body(R"({"bbox":[1,2,3,4]})"); }).parameter, "max_error");
    EXPECT_EQ(error_of([] { parse_refine_body(R"({"bbox":[1,2,3,4],"max_error":-1})"); }).parameter, "max_error");
    EXPECT_EQ(error_of([] { parse_refine_body(R"({"bbox":[3,2,1,4],"max_error":1})"); }).parameter, "bbox");
    EXPECT_EQ(error_of([] { parse_refine_body(R"({"bbox":[1,2,3,4],"max_error":"1"})"); }).parameter, "max_error");
    EXPECT_EQ(error_of([] { parse_refine_body(R"({"bbox":[1,2,3,4],"max_error":1,"x":1})"); }).parameter, "x");
}

TEST(Validate, ExtensionsFromCesiumAcceptHeader) {
    // What CesiumJS 1.1xx sends for a terrain provider with requestVertexNormals, requestWaterMask
    // and metadata.
    const std::string cesium =
        "application/vnd.quantized-mesh;extensions=octvertexnormals-watermask-metadata,application/octet-stream;q=0.9,*/*;q=0.01";
    EXPECT_EQ(select_extensions(cesium), (std::set<std::string>{"metadata", "octvertexnormals", "watermask"}));
    EXPECT_EQ(select_extensions("application/vnd.quantized-mesh;extensions=metadata"), std::set<std::string>{"metadata"});
    EXPECT_TRUE(select_extensions("*/*").empty());
    EXPECT_TRUE(select_extensions("").empty());
    EXPECT_TRUE(select_extensions("application/vnd.quantized-mesh").empty());
    EXPECT_TRUE(select_extensions("application/vnd.quantized-mesh;extensions=bogus-thing").empty());
    EXPECT_TRUE(select_extensions("application/vnd.quantized-mesh;extensions=metadata;q=0").empty());
    EXPECT_EQ(extensions_key({"watermask", "metadata"}), "metadata-watermask");
}
