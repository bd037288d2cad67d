// The REST API (documented in api/openapi.yaml) on a cpp-httplib server: one small handler per
// endpoint that validates (api/validate.h), checks the bearer token on writes, calls the Backend
// and writes JSON, problem+json or tile bytes. Also CORS, request logs and /metrics.
#pragma once

#include <cstddef>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "api/backend.h"
#include "api/metrics.h"

namespace httplib {
class Server;
}

namespace terrain::api {

struct RouteConfig {
    std::string token;                      // "" = writes need no token; reads never need one
    std::vector<std::string> cors_origins{"*"};  // "*" = any origin
    size_t max_upload_bytes = 512ull << 20;
    size_t max_json_bytes = 1 << 20;        // refinement bodies
    int tile_max_age = 86400;               // Cache-Control max-age of a tile URL that names the current version
    std::string viewer_dir;                 // browser viewer served at /viewer/ and /cesium/ (api/static_files.h); "" = none
    FILE* log = stderr;                     // one JSON line per request; nullptr = no request log
    // Set by the HTTP server: true while the current request came on a connection its worker pool
    // had no room for (--max-queue). Such requests get 503 overloaded with Retry-After and the
    // connection is closed; empty = never.
    std::function<bool()> overloaded;
};

// Registers every route and the error/log/expect handlers on `server`. `backend` and `metrics`
// must outlive the server.
void install_routes(httplib::Server& server, Backend& backend, Metrics& metrics, const RouteConfig& config);

// gzip helpers for tiles (quantized-mesh is not in cpp-httplib's auto-compression list, and a
// tile stored gzip-compressed is sent as is to clients that accept gzip).
std::string gunzip(const std::string& data);
bool is_gzip(const std::string& data);

}  // namespace terrain::api
