// What the HTTP routes need from the service behind them. api/routes.cpp parses and validates a
// request, calls one of these, and writes the answer; service/service.cpp implements it on the
// data dir, the job queue and the pipeline. Every method reports "not found", "conflict" and the
// like by throwing ApiError; JSON documents are returned as nlohmann::json (schemas in openapi.yaml).
#pragma once

#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "api/types.h"

namespace terrain::api {

// An upload being streamed to disk. write() returns false to stop reading (limit reached,
// disk error); finish() checks the complete file and either accepts it (returns
// {"id": terrain id, "job": "/v1/jobs/<job id>"}) or throws ApiError after removing it.
// Destroying an unfinished Upload removes what was written.
class Upload {
public:
    virtual ~Upload() = default;
    virtual bool write(const char* data, size_t size) = 0;
    virtual nlohmann::json finish() = 0;
};

class Backend {
public:
    virtual ~Backend() = default;

    virtual std::unique_ptr<Upload> begin_upload(const BuildOptions& options) = 0;

    virtual nlohmann::json job(const std::string& job_id) = 0;
    virtual nlohmann::json cancel_job(const std::string& job_id) = 0;

    virtual nlohmann::json list_terrains() = 0;
    virtual nlohmann::json terrain(const std::string& terrain_id) = 0;
    virtual void delete_terrain(const std::string& terrain_id) = 0;

    // layer.json of a built terrain with its "version" and "tiles" set by the service; `etag` gets
    // a strong ETag of that document.
    virtual nlohmann::json layer_json(const std::string& terrain_id, std::string& etag) = 0;
    // `version` is the ?v= query ("" when absent); extensions from select_extensions(Accept).
    virtual TileResponse tile(const std::string& terrain_id, const TileId& tile, const std::set<std::string>& extensions,
                              const std::string& version) = 0;

    virtual MeshResponse mesh(const std::string& terrain_id, const MeshQuery& query) = 0;
    virtual nlohmann::json add_refinement(const std::string& terrain_id, const RefineQuery& query) = 0;
    virtual nlohmann::json list_refinements(const std::string& terrain_id) = 0;
    virtual nlohmann::json delete_refinement(const std::string& terrain_id, const std::string& refinement_id) = 0;

    // /readyz: {"ready": bool, "reason": "...", ...}; not ready while the service cannot take work
    // (data dir not writable, shutting down).
    virtual nlohmann::json readiness() = 0;
    // Extra Prometheus lines (jobs by state, terrains...) appended to the route metrics.
    virtual std::string metrics_text() = 0;
};

}  // namespace terrain::api
