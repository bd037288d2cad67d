// Request validation of the REST API: every query parameter, path segment and JSON body field is
// parsed here into api/types.h, or rejected with an ApiError naming the parameter and the reason.
// Pure functions (no HTTP, no storage), so each rule is unit-tested on its own.
#pragma once

#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "api/problem.h"
#include "api/types.h"

namespace terrain::api {

using Params = std::multimap<std::string, std::string>;

// Ids are random 128-bit numbers written as 32 lowercase hex digits. Anything else cannot name a
// stored object, so it never reaches the filesystem ("..", "%2e%2e", "/" are all rejected here).
bool is_valid_id(const std::string& id);
// 404 not-found naming `what` ("terrain", "job", "refinement") when `id` is not a valid id.
void require_id(const std::string& what, const std::string& id);

// A finite decimal number ("nan", "inf", "1e999", "", "1,5", " 1" are rejected).
double parse_number(const std::string& parameter, const std::string& text);
// parse_number within [lo, hi].
double parse_number(const std::string& parameter, const std::string& text, double lo, double hi);
// A whole decimal number within [lo, hi] (no sign other than a leading '-', no spaces, no "1.0").
long long parse_integer(const std::string& parameter, const std::string& text, long long lo, long long hi);

// "w,s,e,n" in WGS84 degrees: four finite numbers, |lon| <= 180, |lat| <= 90, w < e, s < n.
Bbox parse_bbox(const std::string& parameter, const std::string& text);
// The same rules for a JSON array [w, s, e, n].
Bbox parse_bbox_json(const std::string& parameter, const nlohmann::json& value);

// z/x/y of a tile path: non-negative integers (400 otherwise); z <= kMaxZoomLimit, x < 2^(z+1),
// y < 2^z (404 "outside the pyramid" otherwise).
TileId parse_tile(const std::string& z, const std::string& x, const std::string& y);

// las|pcd|ply|xyz|raster
std::string parse_format(const std::string& text);
// "EPSG:N" or "EPSG:N+M" (compound: horizontal + vertical), N in 1..2^31. Returns the codes
// (one or two). Whether the codes exist is checked separately (service TerrainOps::validate_crs).
std::vector<int> parse_crs_syntax(const std::string& text);

// Query parameters of the upload: name, format (required), crs, target_error, max_zoom,
// anneal_seconds. Unknown or repeated parameters are errors, so a typo is not silently ignored.
BuildOptions parse_build_options(const Params& params);
// Query of GET /v1/terrains/{id}/mesh: bbox (required), max_error (required), format (json|ply).
MeshQuery parse_mesh_query(const Params& params);
// JSON body of POST /v1/terrains/{id}/refinements: {"bbox": [w,s,e,n], "max_error": M}.
RefineQuery parse_refine_body(const std::string& body);

// Quantized-mesh extensions a client asks for in its Accept header, as CesiumJS sends it:
// "application/vnd.quantized-mesh;extensions=octvertexnormals-watermask-metadata,...;q=0.9".
// Only the known names (octvertexnormals, watermask, metadata) are kept; a media range with q=0
// is ignored. No quantized-mesh range (e.g. "*/*") = no extensions.
std::set<std::string> select_extensions(const std::string& accept);
// A stable text form of an extension set ("" or e.g. "metadata-octvertexnormals"), for cache keys
// and ETags.
std::string extensions_key(const std::set<std::string>& extensions);

}  // namespace terrain::api
