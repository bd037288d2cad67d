// Synchronous checks of an uploaded file before it is accepted: the cheap, certain rejections
// (wrong signature, truncated LAS, LAZ, binary bytes in a text format) answer 400/415 at once and
// nothing is stored. Anything subtler is the pipeline's job and fails the build job with its message.
// LAS header layout: ASPRS LAS 1.0-1.4 specifications (public header block, point data formats 0-10).
#pragma once

#include <cstdint>
#include <string>

namespace terrain::api {

// Throws ApiError (400 invalid-upload, 415 unsupported-media-type) naming the problem.
// `path` holds the complete upload, `format` is las|pcd|ply|xyz|raster.
void probe_upload(const std::string& path, const std::string& format);

// The number of points an upload holds as its header says (LAS point count, PLY "element vertex",
// PCD "POINTS"), or its line count for xyz (an upper bound: header and comment lines count too);
// 0 when unknown before reading it (rasters: GDAL opens them in the build). For the service's
// --max-points and --max-job-memory checks, after probe_upload accepted the file.
uint64_t probe_point_count(const std::string& path, const std::string& format);

}  // namespace terrain::api
