// Plain request/response types shared by the HTTP routes (api/) and the service behind them
// (service/). No HTTP and no storage here: the routes parse and validate into these types, the
// service acts on them.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <set>
#include <string>

namespace terrain::api {

// Build options of POST /v1/terrains (query parameters). Defaults are documented in api/openapi.yaml.
struct BuildOptions {
    std::string name;            // free text, at most 200 characters
    std::string format;          // las|pcd|ply|xyz|raster
    std::string crs;             // "EPSG:N" or "EPSG:N+M"; "" = take it from the file
    double target_error = 1.0;   // metres: the finest error the default pyramid serves
    int max_zoom = -1;           // -1 = the pipeline chooses from the data resolution
    double anneal_seconds = 2.0; // time budget of simulated annealing; 0 disables it
};

constexpr double kDefaultTargetError = 1.0;
constexpr double kDefaultAnnealSeconds = 2.0;
constexpr int kMaxZoomLimit = 24;         // deepest level a request may name
constexpr double kMaxAnnealSeconds = 3600;

// A WGS84 box in degrees: west, south, east, north (w < e, s < n).
struct Bbox {
    double w = 0, s = 0, e = 0, n = 0;
    bool intersects(const Bbox& o) const { return w < o.e && o.w < e && s < o.n && o.s < n; }
};

// A tile of the geographic TMS pyramid CesiumJS uses: level z has 2^(z+1) x 2^z tiles, x from the
// antimeridian eastwards, y from the south pole northwards.
struct TileId {
    int z = 0;
    uint32_t x = 0, y = 0;
};

// GET /v1/terrains/{id}/mesh
struct MeshQuery {
    Bbox bbox;
    double max_error = 0;        // metres, >= 0
    std::string format = "json"; // json|ply
};

// POST /v1/terrains/{id}/refinements
struct RefineQuery {
    Bbox bbox;
    double max_error = 0;
};

// A tile as the service hands it to the route: the stored (normally gzip) bytes plus what the
// route needs for the conditional GET and caching headers.
struct TileResponse {
    std::string body;
    bool gzip = true;        // body is gzip-compressed quantized-mesh
    std::string etag;        // strong ETag, quoted
    bool current_version = false;  // the request named the terrain's current version (?v=)
};

struct MeshResponse {
    std::string content_type;
    std::string body;
};

}  // namespace terrain::api
