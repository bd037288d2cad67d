// The service behind the REST API: implements api::Backend on the data dir (service/storage.h),
// the build job queue (service/jobs.h) and the pluggable pipeline (service/pipeline.h).
//
// Terrain lifecycle: upload accepted -> state "queued" -> "building" -> "ready" (or "failed",
// "cancelled"). Only "ready" terrains serve layer.json, tiles, /mesh and refinements. A terrain's
// "version" starts at 1 when it is built and grows by one per refinement added or removed; the
// served layer.json says "version": "1.0.<version>" and its tile template carries ?v={version}.
#pragma once

#include <memory>
#include <mutex>
#include <shared_mutex>
#include <string>
#include <unordered_map>

#include "api/backend.h"
#include "service/jobs.h"
#include "service/pipeline.h"
#include "service/storage.h"

namespace terrain::service {

struct ServiceOptions {
    int max_jobs = 1;                     // builds running at once
    size_t max_pending_jobs = 64;         // queued builds; more uploads get 503
    int max_attempts = 3;                 // runs interrupted by restarts before a build is failed
    size_t tile_cache_bytes = 64ull << 20;
    uint64_t max_points = 0;              // points per terrain (0 = no limit): 413 at upload, else the job fails
    uint64_t max_job_memory = 0;          // bytes a build may need, estimated from its points (0 = no limit)
};

class TileCache;

class Service : public api::Backend {
public:
    // Opens (creates) the data dir, runs start-up recovery and starts the job workers.
    Service(const std::string& data_dir, Pipeline pipeline, ServiceOptions options = {});
    ~Service() override;

    const Storage::Recovery& recovery() const { return recovery_; }
    JobQueue& jobs() { return *jobs_; }
    const Storage& storage() const { return storage_; }
    // Stops the job workers (running builds are re-queued for the next start). Idempotent.
    void shutdown();

    std::unique_ptr<api::Upload> begin_upload(const api::BuildOptions& options) override;
    nlohmann::json job(const std::string& job_id) override;
    nlohmann::json cancel_job(const std::string& job_id) override;
    nlohmann::json list_terrains() override;
    nlohmann::json terrain(const std::string& terrain_id) override;
    void delete_terrain(const std::string& terrain_id) override;
    nlohmann::json layer_json(const std::string& terrain_id, std::string& etag) override;
    api::TileResponse tile(const std::string& terrain_id, const api::TileId& tile,
                           const std::set<std::string>& extensions, const std::string& version) override;
    api::MeshResponse mesh(const std::string& terrain_id, const api::MeshQuery& query) override;
    nlohmann::json add_refinement(const std::string& terrain_id, const api::RefineQuery& query) override;
    nlohmann::json list_refinements(const std::string& terrain_id) override;
    nlohmann::json delete_refinement(const std::string& terrain_id, const std::string& refinement_id) override;
    nlohmann::json readiness() override;
    std::string metrics_text() override;

    // Used by the upload object: moves a checked upload into place and queues its build.
    nlohmann::json accept_upload(const std::string& tmp_path, const api::BuildOptions& options, uint64_t bytes);
    // 413 (too-many-points / job-memory-limit) when the upload's declared point count is over a bound.
    void check_upload_points(const std::string& path, const std::string& format) const;

private:
    struct Terrain;  // in-memory copy of one terrain.json plus what serving needs
    std::shared_ptr<const Terrain> find(const std::string& id) const;
    std::shared_ptr<const Terrain> find_ready(const std::string& id) const;
    // Writes terrain.json (unless !persist) and the in-memory copy; callers hold write_mutex_.
    void store_record(const std::string& id, nlohmann::json record, bool persist = true);
    void forget(const std::string& id);
    TerrainView view_of(const nlohmann::json& record) const;
    void check_box(const Terrain& t, const api::Bbox& box) const;
    std::string compute_overlay(const TerrainView& view, const std::vector<Refinement>& refinements);
    void run_build(const JobRecord& job, const JobQueue::Report& report, const std::atomic<bool>& cancelled);

    Storage storage_;
    Pipeline pipeline_;
    ServiceOptions options_;
    Storage::Recovery recovery_;
    std::mutex write_mutex_;  // one writer of terrain records at a time (publish, refine, delete)
    mutable std::shared_mutex map_mutex_;
    std::unordered_map<std::string, std::shared_ptr<const Terrain>> terrains_;
    std::unique_ptr<TileCache> cache_;
    std::unique_ptr<JobQueue> jobs_;  // last member: its workers stop before the rest goes
};

}  // namespace terrain::service
