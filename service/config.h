// Configuration of `terrain-lod serve`: command-line flags, each with a TERRAIN_LOD_* environment
// variable as fallback (flags win), so the same binary runs from a shell, systemd or Docker.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace terrain::service {

struct ServeConfig {
    std::string data_dir;                   // --data, TERRAIN_LOD_DATA (required)
    std::string bind = "127.0.0.1";         // --bind, TERRAIN_LOD_BIND
    int port = 8080;                        // --port, TERRAIN_LOD_PORT (0 = any free port, printed at start)
    int threads = 16;                       // --threads: HTTP workers; each open keep-alive connection holds one
    int max_queue = 256;                    // --max-queue: accepted connections waiting for a worker; beyond, accept waits
    size_t max_upload = 512ull << 20;       // --max-upload: bytes; larger bodies get 413 (K/M/G suffixes)
    int max_jobs = 1;                       // --max-jobs: builds running at once
    uint64_t max_points = 10'000'000;       // --max-points: points per terrain (0 = no limit); 413 above
    size_t max_job_memory = 8ull << 30;     // --max-job-memory: estimated bytes per build (0 = no limit)
    std::string token;                      // --token, TERRAIN_LOD_TOKEN: bearer token required for writes
    std::vector<std::string> cors_origins{"*"};  // --cors: comma-separated origins, "*" = any
    int read_timeout = 30;                  // --read-timeout: seconds without bytes from the client
    int write_timeout = 30;                 // --write-timeout
    int idle_timeout = 5;                   // --idle-timeout: keep-alive seconds between requests
    size_t tile_cache = 64ull << 20;        // --tile-cache: bytes of tiles kept in memory (0 = off)
    bool log_requests = true;               // --quiet turns the per-request JSON log off
    std::string viewer_dir;                 // --viewer, TERRAIN_LOD_VIEWER: browser viewer folder; default_viewer_dir() if unset
};

using Getenv = std::function<const char*(const char*)>;

// Throws cli::UsageError naming the flag (or variable) and the problem.
ServeConfig parse_serve_config(const std::vector<std::string>& argv, const Getenv& getenv);
// "512M", "2G", "1048576" -> bytes; throws std::invalid_argument.
size_t parse_size(const std::string& text);

// The viewer folder when --viewer is not given: <exe>/../share/terrain-lod/viewer (cmake --install),
// else the source tree's viewer/ (a build tree binary); "" when neither has an index.html.
std::string default_viewer_dir();

extern const char* const kServeUsage;

}  // namespace terrain::service
