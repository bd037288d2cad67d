// Static files of the browser viewer: viewer/ itself under /viewer/ and CesiumJS's prebuilt
// Build/Cesium (from viewer/node_modules, installed by scripts/viewer-deps.sh) under /cesium/.
// Only regular files inside the root are served: a URL path with an empty, "." or ".." segment,
// a hidden segment, a backslash or a NUL is refused before the file system is touched, and the
// resolved path must still lie inside the root (so a symlink cannot lead out of it).
#pragma once

#include <string>

namespace terrain::api {

struct StaticFile {
    std::string body;
    std::string content_type;
};

// Content-Type by file extension (case-insensitive); application/octet-stream when unknown.
std::string content_type_for(const std::string& path);

// The file `rel` (a percent-decoded URL path below the mount point, without a leading '/') under
// `root`, or "" when `rel` is unsafe, names no regular file, or resolves outside `root`.
std::string resolve_static(const std::string& root, const std::string& rel);

// Where CesiumJS's Build/Cesium lies inside a viewer dir.
std::string cesium_dir(const std::string& viewer_dir);

// Reads the file for GET /viewer/<rel> ("" = index.html) or GET /cesium/<rel>. Throws ApiError:
// 404 viewer-not-installed / cesium-not-installed when the root is missing (the API keeps
// working without the viewer), 404 not-found for a path that names no servable file.
StaticFile viewer_file(const std::string& viewer_dir, const std::string& rel);
StaticFile cesium_file(const std::string& viewer_dir, const std::string& rel);

}  // namespace terrain::api
