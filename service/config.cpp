#include "service/config.h"

#include <charconv>
#include <filesystem>
#include <stdexcept>

#include "service/args.h"

namespace terrain::service {

using cli::UsageError;

const char* const kServeUsage =
    "usage: terrain-lod serve --data DIR [--port P] [--bind ADDR] [options]\n\n"
    "Serves the REST API (api/openapi.yaml): uploads, build jobs, layer.json and quantized-mesh\n"
    "tiles, /mesh and refinements, /healthz /readyz /metrics. Every option also reads an environment\n"
    "variable (the flag wins):\n"
    "  --data DIR           TERRAIN_LOD_DATA          data dir (created if missing)\n"
    "  --port P             TERRAIN_LOD_PORT          TCP port, default 8080; 0 = any free port\n"
    "  --bind ADDR          TERRAIN_LOD_BIND          address to listen on, default 127.0.0.1\n"
    "  --threads N          TERRAIN_LOD_THREADS       HTTP worker threads, default 16 (one per open connection)\n"
    "  --max-queue N        TERRAIN_LOD_MAX_QUEUE     connections waiting for a worker, default 256; beyond,\n"
    "                                                 requests get 503 with Retry-After: 1\n"
    "  --max-upload SIZE    TERRAIN_LOD_MAX_UPLOAD    largest upload, default 512M (K, M, G suffixes); 413 above\n"
    "  --max-jobs N         TERRAIN_LOD_MAX_JOBS      builds running at once, default 1\n"
    "  --max-points N       TERRAIN_LOD_MAX_POINTS    points per terrain, default 10000000; 0 = no limit.\n"
    "                                                 An upload whose header declares more gets 413\n"
    "  --max-job-memory SIZE TERRAIN_LOD_MAX_JOB_MEMORY memory a build may need, default 8G; 0 = no limit.\n"
    "                                                 Estimated from the points (64M + 1K per point) before\n"
    "                                                 the build starts: 413 at upload, else the job fails\n"
    "  --token T            TERRAIN_LOD_TOKEN         bearer token required for POST/DELETE (reads stay public)\n"
    "  --cors ORIGINS       TERRAIN_LOD_CORS_ORIGINS  comma-separated allowed origins, default *\n"
    "  --read-timeout S     TERRAIN_LOD_READ_TIMEOUT  seconds, default 30\n"
    "  --write-timeout S    TERRAIN_LOD_WRITE_TIMEOUT seconds, default 30\n"
    "  --idle-timeout S     TERRAIN_LOD_IDLE_TIMEOUT  keep-alive seconds, default 5\n"
    "  --tile-cache SIZE    TERRAIN_LOD_TILE_CACHE    bytes of tiles cached in memory, default 64M; 0 = off\n"
    "  --viewer DIR         TERRAIN_LOD_VIEWER        browser viewer served at / (default: the installed or source viewer/)\n"
    "  --quiet                                        no per-request log lines on stderr\n\n"
    "Logs one JSON line per request on stderr. SIGINT/SIGTERM stop it; builds still running are\n"
    "run again at the next start.";

std::string default_viewer_dir() {
    namespace fs = std::filesystem;
    std::error_code ec;
    std::vector<fs::path> candidates;
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    if (!ec) candidates.push_back(exe.parent_path().parent_path() / "share" / "terrain-lod" / "viewer");
#ifdef TERRAIN_LOD_VIEWER_SOURCE
    candidates.push_back(TERRAIN_LOD_VIEWER_SOURCE);
#endif
    for (const fs::path& d : candidates)
        if (fs::is_regular_file(d / "index.html", ec)) return d.string();
    return "";
}

size_t parse_size(const std::string& text) {
    if (text.empty()) throw std::invalid_argument("empty size");
    size_t n = 0;
    const char* end = text.data() + text.size();
    auto [ptr, ec] = std::from_chars(text.data(), end, n);
    if (ec != std::errc() || ptr == text.data()) throw std::invalid_argument("not a size: '" + text + "'");
    size_t mult = 1;
    const std::string suffix(ptr, end);
    if (suffix == "K" || suffix == "k" || suffix == "KiB") mult = 1ull << 10;
    else if (suffix == "M" || suffix == "m" || suffix == "MiB") mult = 1ull << 20;
    else if (suffix == "G" || suffix == "g" || suffix == "GiB") mult = 1ull << 30;
    else if (!suffix.empty()) throw std::invalid_argument("unknown size suffix in '" + text + "' (K, M, G)");
    if (n > SIZE_MAX / mult) throw std::invalid_argument("size too large: '" + text + "'");
    return n * mult;
}

ServeConfig parse_serve_config(const std::vector<std::string>& argv, const Getenv& getenv) {
    static const char* names[][2] = {
        {"data", "TERRAIN_LOD_DATA"},         {"port", "TERRAIN_LOD_PORT"},
        {"bind", "TERRAIN_LOD_BIND"},         {"threads", "TERRAIN_LOD_THREADS"},
        {"max-queue", "TERRAIN_LOD_MAX_QUEUE"}, {"max-upload", "TERRAIN_LOD_MAX_UPLOAD"},
        {"max-jobs", "TERRAIN_LOD_MAX_JOBS"}, {"token", "TERRAIN_LOD_TOKEN"},
        {"cors", "TERRAIN_LOD_CORS_ORIGINS"}, {"read-timeout", "TERRAIN_LOD_READ_TIMEOUT"},
        {"write-timeout", "TERRAIN_LOD_WRITE_TIMEOUT"}, {"idle-timeout", "TERRAIN_LOD_IDLE_TIMEOUT"},
        {"tile-cache", "TERRAIN_LOD_TILE_CACHE"}, {"max-points", "TERRAIN_LOD_MAX_POINTS"},
        {"max-job-memory", "TERRAIN_LOD_MAX_JOB_MEMORY"}, {"viewer", "TERRAIN_LOD_VIEWER"},
    };
    std::set<std::string> value_options;
    for (auto& n : names) value_options.insert(n[0]);
    cli::Args args(argv, value_options, {"quiet"});
    if (!args.positional().empty()) throw UsageError("unexpected argument '" + args.positional()[0] + "'");

    // The flag, else the environment variable, else nothing; `source` names where it came from.
    auto value = [&](const std::string& flag, std::string& source) -> std::optional<std::string> {
        if (auto v = args.get(flag)) {
            source = "--" + flag;
            return v;
        }
        for (auto& n : names)
            if (flag == n[0]) {
                const char* e = getenv ? getenv(n[1]) : nullptr;
                if (e && *e) {
                    source = n[1];
                    return std::string(e);
                }
            }
        return std::nullopt;
    };
    auto integer = [&](const std::string& flag, int lo, int hi, int& out) {
        std::string source;
        auto v = value(flag, source);
        if (!v) return;
        int n = 0;
        auto [ptr, ec] = std::from_chars(v->data(), v->data() + v->size(), n);
        if (ec != std::errc() || ptr != v->data() + v->size() || n < lo || n > hi)
            throw UsageError(source + " must be a whole number in " + std::to_string(lo) + ".." + std::to_string(hi) +
                             ", got '" + *v + "'");
        out = n;
    };
    auto size = [&](const std::string& flag, size_t& out) {
        std::string source;
        auto v = value(flag, source);
        if (!v) return;
        try {
            out = parse_size(*v);
        } catch (const std::invalid_argument& e) {
            throw UsageError(source + ": " + e.what());
        }
    };

    ServeConfig c;
    std::string source;
    if (auto v = value("data", source)) c.data_dir = *v;
    if (c.data_dir.empty()) throw UsageError("--data DIR (or TERRAIN_LOD_DATA) is required");
    if (auto v = value("bind", source)) c.bind = *v;
    integer("port", 0, 65535, c.port);
    integer("threads", 1, 1024, c.threads);
    integer("max-queue", 1, 1 << 20, c.max_queue);
    integer("max-jobs", 1, 64, c.max_jobs);
    integer("read-timeout", 1, 3600, c.read_timeout);
    integer("write-timeout", 1, 3600, c.write_timeout);
    integer("idle-timeout", 1, 3600, c.idle_timeout);
    size("max-upload", c.max_upload);
    if (c.max_upload == 0) throw UsageError("--max-upload must be positive");
    size("tile-cache", c.tile_cache);
    size("max-job-memory", c.max_job_memory);
    {
        std::string source;
        if (auto v = value("max-points", source)) {
            uint64_t n = 0;
            auto [ptr, ec] = std::from_chars(v->data(), v->data() + v->size(), n);
            if (v->empty() || ec != std::errc() || ptr != v->data() + v->size())
                throw UsageError(source + " must be a whole number of points (0 = no limit), got '" + *v + "'");
            c.max_points = n;
        }
    }
    if (auto v = value("token", source)) c.token = *v;
    if (auto v = value("cors", source)) {
        c.cors_origins.clear();
        size_t start = 0;
        while (start <= v->size()) {
            const size_t comma = v->find(',', start);
            const std::string o = v->substr(start, comma == std::string::npos ? std::string::npos : comma - start);
            if (!o.empty()) c.cors_origins.push_back(o);
            if (comma == std::string::npos) break;
            start = comma + 1;
        }
        if (c.cors_origins.empty()) throw UsageError(source + " names no origin");
    }
    // A viewer named explicitly must exist (a typo should not start a server without it); the
    // default may be absent: /viewer/ then answers 404 viewer-not-installed.
    if (auto v = value("viewer", source)) {
        std::error_code ec;
        if (!std::filesystem::is_regular_file(std::filesystem::path(*v) / "index.html", ec))
            throw UsageError(source + " '" + *v + "' is not a viewer folder (no index.html in it)");
        c.viewer_dir = *v;
    } else {
        c.viewer_dir = default_viewer_dir();
    }
    c.log_requests = !args.has("quiet");
    return c;
}

}  // namespace terrain::service
