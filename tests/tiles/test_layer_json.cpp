// layer.json keys and types as CesiumTerrainProvider reads them, and Accept-header negotiation.
#include <gtest/gtest.h>

#include <stdexcept>

#include "terrain/tiles/layer_json.h"

namespace terrain {
namespace {

LayerSpec blanca_spec() {
    LayerSpec s;
    s.name = "blanca";
    s.version = "1.0.3";
    s.minzoom = 0;
    s.maxzoom = 12;
    s.bounds = {-105.611, 37.452, -105.361, 37.702};
    s.available = covering_availability(s.bounds, s.maxzoom);
    s.extensions = ExtensionSet::all();
    s.attribution = "USGS 3DEP";
    return s;
}

TEST(LayerJson, RequiredKeysAndTypes) {
    const nlohmann::json j = make_layer_json(blanca_spec());
    ASSERT_TRUE(j.at("tiles").is_array());
    ASSERT_EQ(j["tiles"].size(), 1u);
    const std::string url = j["tiles"][0].get<std::string>();
    EXPECT_EQ(url, "{z}/{x}/{y}.terrain?v={version}");
    EXPECT_EQ(j.at("format"), "quantized-mesh-1.0");
    EXPECT_TRUE(j.at("version").is_string());
    EXPECT_EQ(j["version"], "1.0.3");
    EXPECT_EQ(j.at("scheme"), "tms");
    EXPECT_EQ(j.at("projection"), "EPSG:4326");
    EXPECT_TRUE(j.at("minzoom").is_number_integer());
    EXPECT_EQ(j.at("maxzoom").get<int>(), 12);
    ASSERT_TRUE(j.at("bounds").is_array());
    ASSERT_EQ(j["bounds"].size(), 4u);
    for (const auto& b : j["bounds"]) EXPECT_TRUE(b.is_number());
    EXPECT_DOUBLE_EQ(j["bounds"][0].get<double>(), -105.611);
    EXPECT_DOUBLE_EQ(j["bounds"][3].get<double>(), 37.702);
    EXPECT_EQ(j.at("extensions"), nlohmann::json({"octvertexnormals", "watermask", "metadata"}));
    EXPECT_TRUE(j.at("metadataAvailability").is_number_integer());
    EXPECT_TRUE(j.at("attribution").is_string());
    const std::string desc = j.at("description").get<std::string>();
    EXPECT_NE(desc.find("WGS84 ellipsoid"), std::string::npos);
    EXPECT_NE(desc.find("metres"), std::string::npos);

    // available: one list per level 0..12, each of {startX, startY, endX, endY} unsigned integers.
    const auto& av = j.at("available");
    ASSERT_TRUE(av.is_array());
    ASSERT_EQ(av.size(), 13u);
    for (const auto& level : av) {
        ASSERT_TRUE(level.is_array());
        ASSERT_EQ(level.size(), 1u);
        for (const char* k : {"startX", "startY", "endX", "endY"}) EXPECT_TRUE(level[0].at(k).is_number_unsigned());
    }
    // Level 0: the rectangle is in the west root; level 12: the range worked out in test_tms.
    EXPECT_EQ(av[0][0], nlohmann::json({{"startX", 0}, {"startY", 0}, {"endX", 0}, {"endY", 0}}));
    EXPECT_EQ(av[12][0], nlohmann::json({{"startX", 1692}, {"startY", 2900}, {"endX", 1698}, {"endY", 2905}}));
}

TEST(LayerJson, OptionalPartsAndErrors) {
    LayerSpec s = blanca_spec();
    s.extensions = {};
    const nlohmann::json j = make_layer_json(s);
    EXPECT_TRUE(j.at("extensions").is_array());
    EXPECT_TRUE(j["extensions"].empty());
    EXPECT_FALSE(j.contains("metadataAvailability"));

    LayerSpec bad = blanca_spec();
    bad.minzoom = 13;
    EXPECT_THROW(make_layer_json(bad), std::invalid_argument);
    bad = blanca_spec();
    bad.available.push_back({});  // 14 levels for maxzoom 12
    EXPECT_THROW(make_layer_json(bad), std::invalid_argument);
    bad = blanca_spec();
    bad.available[3][0].end_x = 99;  // outside level 3 (16 tiles wide)
    EXPECT_THROW(make_layer_json(bad), std::invalid_argument);
    bad = blanca_spec();
    bad.bounds = {10, 0, 5, 1};
    EXPECT_THROW(make_layer_json(bad), std::invalid_argument);
}

TEST(LayerJson, BumpVersion) {
    EXPECT_EQ(bump_patch_version("1.0.0"), "1.0.1");
    EXPECT_EQ(bump_patch_version("1.2.99"), "1.2.100");
    EXPECT_EQ(bump_patch_version("7"), "8");
    EXPECT_THROW(bump_patch_version("1.0.x"), std::invalid_argument);
    EXPECT_THROW(bump_patch_version(""), std::invalid_argument);
}

TEST(AcceptHeader, Cases) {
    const ExtensionSet none{}, all = ExtensionSet::all();
    EXPECT_EQ(parse_requested_extensions("application/vnd.quantized-mesh;extensions=octvertexnormals-watermask-metadata,"
                                         "application/octet-stream;q=0.9,*/*;q=0.01"),
              all);
    EXPECT_EQ(parse_requested_extensions("application/vnd.quantized-mesh,application/octet-stream;q=0.9"), none);
    EXPECT_EQ(parse_requested_extensions("application/vnd.quantized-mesh;extensions=watermask"),
              (ExtensionSet{false, true, false}));
    EXPECT_EQ(parse_requested_extensions("*/*"), none);
    EXPECT_EQ(parse_requested_extensions(""), none);
    // Case-insensitive type and parameter name, spaces, unknown names ignored.
    EXPECT_EQ(parse_requested_extensions(" Application/Vnd.Quantized-Mesh ; Extensions=OctVertexNormals-foo-bar "),
              (ExtensionSet{true, false, false}));
    // Quoted value.
    EXPECT_EQ(parse_requested_extensions("application/vnd.quantized-mesh; extensions=\"octvertexnormals-metadata\""),
              (ExtensionSet{true, false, true}));
    // q=0 refuses the range; another type's parameters do not count.
    EXPECT_EQ(parse_requested_extensions("application/vnd.quantized-mesh;extensions=metadata;q=0,application/octet-stream"),
              none);
    EXPECT_EQ(parse_requested_extensions("application/octet-stream;extensions=watermask"), none);
    // Two ranges of our type are merged.
    EXPECT_EQ(parse_requested_extensions("application/vnd.quantized-mesh;extensions=watermask;q=0.5,"
                                         "application/vnd.quantized-mesh;extensions=metadata"),
              (ExtensionSet{false, true, true}));
}

}  // namespace
}  // namespace terrain
