// layer.json (the TileJSON-like tileset description CesiumTerrainProvider reads first) and
// Accept-header negotiation of quantized-mesh extensions.
// References: CesiumGS/quantized-mesh README; CesiumJS CesiumTerrainProvider (requestLayerJson,
// which throws without "format": "quantized-mesh-1.0" and substitutes {z} {x} {y} {version}).
#pragma once

#include <array>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "terrain/tiles/quantized_mesh.h"
#include "terrain/tiles/tms.h"

namespace terrain {

struct LayerSpec {
    std::string name = "terrain";
    // Substituted by CesiumJS for {version} in the tile URL template, so bumping it (see
    // bump_patch_version) is how changed tiles bust HTTP caches: CesiumJS's availability only
    // grows, so replaced tiles must get new URLs.
    std::string version = "1.0.0";
    int minzoom = 0, maxzoom = 0;
    GeoRect bounds{-180, -90, 180, 90};
    // available[z] = ranges at level z, for z = 0..available.size()-1 (at most maxzoom + 1 levels).
    std::vector<std::vector<TileRange>> available;
    ExtensionSet extensions;
    // Levels between metadata-carried availability (only written when extensions.metadata).
    int metadata_availability = 10;
    std::string attribution;
    // Prefixed to the fixed statement of the vertical datum in "description".
    std::string description;
};

// The tile URL template we serve: "{z}/{x}/{y}.terrain?v={version}".
inline constexpr const char* kTileUrlTemplate = "{z}/{x}/{y}.terrain?v={version}";

// Builds layer.json. Throws std::invalid_argument for inconsistent zooms, bounds, or an available
// range outside its level or above maxzoom.
nlohmann::json make_layer_json(const LayerSpec& spec);

// For each level 0..maxzoom, the one range of tiles covering `bounds` (what a tiler that fills its
// bounding rectangle at every level makes available).
std::vector<std::vector<TileRange>> covering_availability(const GeoRect& bounds, int maxzoom);

// "1.0.7" -> "1.0.8" (the last dot-separated number); throws when it does not end in a number.
std::string bump_patch_version(const std::string& version);

// Extensions a client asks for in its Accept header: the `extensions=` parameter (names joined by
// '-') of every `application/vnd.quantized-mesh` media range whose q is not 0. Media types and
// parameter names are case-insensitive; unknown extension names are ignored. CesiumJS sends
// "application/vnd.quantized-mesh;extensions=octvertexnormals-watermask-metadata,
//  application/octet-stream;q=0.9,*/*;q=0.01".
ExtensionSet parse_requested_extensions(std::string_view accept_header);

}  // namespace terrain
