// The seam between the service and the terrain pipeline. The service owns HTTP, storage, jobs and
// publishing; the pipeline is plugged in as a few functions:
//
//  - BuildFn: one build job. Reads ctx.input_path (the upload, format and options in ctx.options),
//    writes the built terrain into ctx.out_dir (an empty temp dir in the data dir's filesystem):
//        layer.json              Cesium layer.json (format quantized-mesh-1.0, available, extensions...)
//        {z}/{x}/{y}.terrain     gzip-compressed quantized-mesh tiles (geographic TMS, y from the south)
//        any other files it needs later (the progressive mesh for /mesh and refinements...)
//    and returns a BuildSummary; the service then writes terrain.json from it and publishes out_dir
//    atomically. Progress: ctx.report(stage, overall 0..1) with stage ingest|triangulate|simplify|
//    anneal|tile. Cancellation: poll ctx.cancelled and throw JobCancelled (service/jobs.h). Any
//    other exception fails the job with its message (name the file and the problem).
//  - TerrainOps: what a built terrain answers beyond static tiles (/mesh, refinements) plus the
//    upload checks. Every member may be empty: the route then answers 503 "pipeline-not-wired".
//
// service/default_pipeline.cpp holds the production wiring (default_pipeline()).
#pragma once

#include <array>
#include <atomic>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "api/types.h"

namespace terrain::service {

struct BuildSummary {
    std::array<double, 4> bounds{};  // WGS84 degrees w, s, e, n of the data
    std::string crs;                 // the source CRS as resolved, e.g. "EPSG:3645"
    uint64_t input_points = 0;       // points read
    uint64_t vertices = 0;           // of the full-resolution TIN
    uint64_t triangles = 0;
    int min_zoom = 0, max_zoom = 0;  // levels of the pyramid
    double measured_error = 0;       // metres: measured error of the deepest served level
    nlohmann::json extra = nlohmann::json::object();  // anything else worth showing in GET /v1/terrains/{id}
};

struct BuildContext {
    std::string input_path;
    api::BuildOptions options;
    std::string out_dir;
    std::function<void(const std::string& stage, double progress)> report;
    const std::atomic<bool>& cancelled;
    // Resource bounds (0 = none): the build checks its point count as soon as it is known (after
    // ingest, before triangulation) with build_limit_error and fails the job with that message.
    uint64_t max_points = 0;
    uint64_t max_job_memory = 0;
};

// Peak resident memory of a build from its input point count: measured peak RSS of
// `terrain-lod tile` was 96 MB for 21,932 points (Haystack_Rock.las), 168 MB for 90,000 (blanca.asc)
// and 1.42 GB for 1,442,401 (N57E011.hgt), i.e. about 0.95 KiB per point over a ~70 MB base;
// the estimate rounds both up (docs/hardening.md).
constexpr uint64_t kBuildBaseBytes = 64ull << 20;
constexpr uint64_t kBuildBytesPerPoint = 1024;
inline uint64_t estimate_build_bytes(uint64_t points) { return kBuildBaseBytes + points * kBuildBytesPerPoint; }
// "" when `points` fits both bounds (0 = no bound), else the reason naming the limit and its flag.
std::string build_limit_error(uint64_t points, uint64_t max_points, uint64_t max_job_memory);

using BuildFn = std::function<BuildSummary(BuildContext&)>;

// A published terrain as the pipeline sees it: its record and its directories. Layers are
// refinement overlays, oldest first; a file in a newer layer hides the same path below it.
struct TerrainView {
    std::string id;
    nlohmann::json record;                // terrain.json (summary, options, version...)
    std::string base_dir;                 // the build's out_dir as published
    std::vector<std::string> layer_dirs;  // overlays, oldest first
    // The path of `relative` ("12/345/678.terrain", "layer.json") in the newest layer holding it,
    // then base_dir; nullopt when no layer has it.
    std::optional<std::string> find(const std::string& relative) const;
};

struct Refinement {
    std::string id;
    api::Bbox bbox;
    double max_error = 0;
};

// One refinement overlay to compute. `refinements` are all the refinements active after this
// one, in order, the last one being the overlay to write: the function writes into out_dir every
// tile touching the last box (cut with all the active refinements applied, so overlapping boxes
// keep each other's detail) and the new layer.json (available ranges and metadata grown). Tiles not
// written stay as the layers below serve them. The service bumps the terrain version itself.
struct RefineContext {
    const TerrainView& terrain;
    std::vector<Refinement> refinements;
    std::string out_dir;
};

struct TerrainOps {
    using ProbeFn = std::function<void(const std::string& path, const std::string& format)>;
    // GET /mesh. The route has validated the query and checked that the bbox meets the terrain.
    std::function<api::MeshResponse(const TerrainView&, const api::MeshQuery&)> mesh;
    std::function<void(const RefineContext&)> refine;
    // Optional: cut a stored tile (gzip, all extensions) down to the extensions a client asked for
    // (api::select_extensions of its Accept header); returns gzip bytes. Empty = serve as stored.
    std::function<std::string(const std::string& stored_tile, const std::set<std::string>& extensions)> select_extensions;
    // Upload checks before anything is stored; both throw api::ApiError (400/415) naming the problem.
    std::function<void(const std::string& crs)> validate_crs;
    ProbeFn probe_upload;
};

struct Pipeline {
    BuildFn build;
    TerrainOps ops;
    bool wired() const { return static_cast<bool>(build); }
};

// The production pipeline (service/default_pipeline.cpp, linked by terrain_service_pipeline).
Pipeline default_pipeline();
// "EPSG:N[+M]" known to the PROJ database, else ApiError 400 invalid-crs (syntax: api::parse_crs_syntax).
void validate_crs_with_proj(const std::string& crs);

}  // namespace terrain::service
