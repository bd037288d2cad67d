#include "api/static_files.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "api/problem.h"

namespace terrain::api {

namespace fs = std::filesystem;

std::string content_type_for(const std::string& path) {
    static const std::pair<const char*, const char*> types[] = {
        {".html", "text/html; charset=utf-8"},
        {".js", "text/javascript; charset=utf-8"},
        {".mjs", "text/javascript; charset=utf-8"},
        {".css", "text/css; charset=utf-8"},
        {".json", "application/json"},
        {".map", "application/json"},
        {".png", "image/png"},
        {".jpg", "image/jpeg"},
        {".jpeg", "image/jpeg"},
        {".gif", "image/gif"},
        {".svg", "image/svg+xml"},
        {".ico", "image/x-icon"},
        {".wasm", "application/wasm"},  // WebAssembly.instantiateStreaming refuses any other type
        {".ktx2", "image/ktx2"},
        {".glb", "model/gltf-binary"},
        {".gltf", "model/gltf+json"},
        {".woff", "font/woff"},
        {".woff2", "font/woff2"},
        {".txt", "text/plain; charset=utf-8"},
        {".md", "text/plain; charset=utf-8"},
        {".xml", "application/xml"},
    };
    const size_t dot = path.rfind('.'), slash = path.rfind('/');
    if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "application/octet-stream";
    std::string ext = path.substr(dot);
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    for (const auto& [e, type] : types)
        if (ext == e) return type;
    return "application/octet-stream";
}

// Every segment is a plain name: no "", ".", ".." or hidden entries (.git, .env), no backslash
// (a separator on other systems), no NUL (truncates C paths).
static bool safe_relative(const std::string& rel) {
    if (rel.empty() || rel.size() > 1024) return false;
    size_t start = 0;
    while (start <= rel.size()) {
        const size_t slash = rel.find('/', start);
        const std::string seg = rel.substr(start, slash == std::string::npos ? std::string::npos : slash - start);
        if (seg.empty() || seg[0] == '.') return false;
        if (seg.find('\\') != std::string::npos || seg.find('\0') != std::string::npos) return false;
        if (slash == std::string::npos) break;
        start = slash + 1;
    }
    return true;
}

std::string resolve_static(const std::string& root, const std::string& rel) {
    if (root.empty() || !safe_relative(rel)) return "";
    std::error_code ec;
    const fs::path base = fs::canonical(root, ec);
    if (ec) return "";
    const fs::path file = fs::canonical(base / rel, ec);
    if (ec || !fs::is_regular_file(file, ec)) return "";
    // Symlinks are followed by canonical(): the target must still be inside the root.
    const auto [b, f] = std::mismatch(base.begin(), base.end(), file.begin(), file.end());
    if (b != base.end()) return "";
    return file.string();
}

std::string cesium_dir(const std::string& viewer_dir) {
    return viewer_dir.empty() ? "" : viewer_dir + "/node_modules/cesium/Build/Cesium";
}

static StaticFile read_static(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream os;
    os << in.rdbuf();
    if (!in && !in.eof()) throw std::runtime_error("cannot read " + path);
    return {os.str(), content_type_for(path)};
}

static bool is_dir(const std::string& path) {
    std::error_code ec;
    return !path.empty() && fs::is_directory(path, ec);
}

StaticFile viewer_file(const std::string& viewer_dir, const std::string& rel) {
    std::error_code ec;
    if (!is_dir(viewer_dir) || !fs::is_regular_file(viewer_dir + "/index.html", ec))
        throw ApiError(404, "viewer-not-installed", "Viewer not installed",
                       "the browser viewer is not installed on this server (terrain-lod serve --viewer DIR or "
                       "TERRAIN_LOD_VIEWER names the folder with its index.html); the REST API under /v1 works without it");
    // node_modules holds the build tooling; only Cesium's Build/Cesium is served, under /cesium/.
    if (rel == "node_modules" || rel.rfind("node_modules/", 0) == 0) throw not_found("no viewer file " + rel);
    const std::string path = resolve_static(viewer_dir, rel.empty() ? "index.html" : rel);
    if (path.empty()) throw not_found("no viewer file '" + rel + "'");
    return read_static(path);
}

StaticFile cesium_file(const std::string& viewer_dir, const std::string& rel) {
    const std::string root = cesium_dir(viewer_dir);
    if (!is_dir(root))
        throw ApiError(404, "cesium-not-installed", "CesiumJS not installed",
                       "CesiumJS is not installed beside the viewer (scripts/viewer-deps.sh runs npm ci in viewer/)");
    const std::string path = resolve_static(root, rel);
    if (path.empty()) throw not_found("no CesiumJS file '" + rel + "'");
    return read_static(path);
}

}  // namespace terrain::api
