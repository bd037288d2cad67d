// Build jobs: a queue served by N worker threads (N = --max-jobs). A job moves
// queued -> running -> done | failed | cancelled; its record (state, stage, progress, timings,
// error) is rewritten atomically in DIR/jobs/<id>.json at every state or stage change, so a
// restart knows what was interrupted. Cancellation is cooperative: DELETE sets a flag the running
// build polls (BuildContext::cancelled).
#pragma once

#include <atomic>
#include <condition_variable>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "service/storage.h"

namespace terrain::service {

// Thrown by a runner (or a build) that saw its cancel flag.
struct JobCancelled : std::runtime_error {
    JobCancelled() : std::runtime_error("cancelled") {}
};

struct JobRecord {
    std::string id, terrain_id;
    std::string state = "queued";  // queued|running|done|failed|cancelled
    std::string stage;             // ingest|triangulate|simplify|anneal|tile (as the build reports)
    double progress = 0;           // 0..1 over the whole build
    double queued_at = 0, started_at = 0, finished_at = 0;  // Unix seconds; 0 = not yet
    std::vector<std::pair<std::string, double>> stage_seconds;  // in the order the stages ran
    std::string error;
    int attempts = 0;              // runs interrupted by a restart

    bool finished() const { return state == "done" || state == "failed" || state == "cancelled"; }
    nlohmann::json to_json() const;
    static JobRecord from_json(const nlohmann::json& j);
};

class JobQueue {
public:
    using Report = std::function<void(const std::string& stage, double progress)>;
    // Runs one job. Returns on success; throws JobCancelled when it stopped on the flag; any other
    // exception fails the job with its message.
    using Runner = std::function<void(const JobRecord& job, const Report& report, const std::atomic<bool>& cancelled)>;

    JobQueue(const Storage& storage, int workers, Runner runner);
    ~JobQueue();  // shutdown()

    // Persists the record and queues it. Throws when `max_pending` jobs already wait.
    void submit(JobRecord job);
    // Loads a record from the data dir at start: a queued one is queued, others kept for GET.
    void restore(const JobRecord& job);
    std::optional<JobRecord> get(const std::string& id) const;
    // Queued: cancelled at once. Running: flag set, the record turns "cancelled" when the build
    // stops. Finished: unchanged. nullopt when unknown.
    std::optional<JobRecord> cancel(const std::string& id);
    std::map<std::string, int> count_by_state() const;
    size_t pending() const;

    // Stops the workers: running builds see their cancel flag, and their records go back to
    // "queued" so the next start runs them again. Idempotent.
    void shutdown();
    bool shutting_down() const { return stopping_; }
    // Tests: waits until no job is queued or running (false on timeout).
    bool wait_idle(double seconds) const;

private:
    struct Entry {
        JobRecord record;
        std::shared_ptr<std::atomic<bool>> cancel = std::make_shared<std::atomic<bool>>(false);
    };
    void work();
    void persist(const JobRecord& r) const;

    const Storage& storage_;
    Runner runner_;
    mutable std::mutex mutex_;
    mutable std::condition_variable wake_, idle_;
    std::map<std::string, Entry> jobs_;
    std::deque<std::string> queue_;
    int running_ = 0;
    std::atomic<bool> stopping_{false};
    std::vector<std::thread> workers_;
};

}  // namespace terrain::service
