#include "service/jobs.h"

#include <chrono>
#include <cstdio>

namespace terrain::service {

nlohmann::json JobRecord::to_json() const {
    nlohmann::json stages = nlohmann::json::object();
    for (const auto& [name, s] : stage_seconds) stages[name] = s;
    auto time_or_null = [](double t) { return t > 0 ? nlohmann::json(iso_time(t)) : nlohmann::json(nullptr); };
    nlohmann::json j = {{"id", id},
                        {"terrain_id", terrain_id},
                        {"terrain", "/v1/terrains/" + terrain_id},
                        {"state", state},
                        {"stage", stage},
                        {"progress", progress},
                        {"queued_at", time_or_null(queued_at)},
                        {"started_at", time_or_null(started_at)},
                        {"finished_at", time_or_null(finished_at)},
                        {"stage_seconds", stages},
                        {"attempts", attempts},
                        // Unix seconds, so a restart restores the exact timings
                        {"t", {queued_at, started_at, finished_at}}};
    j["error"] = error.empty() ? nlohmann::json(nullptr) : nlohmann::json(error);
    return j;
}

JobRecord JobRecord::from_json(const nlohmann::json& j) {
    JobRecord r;
    r.id = j.value("id", "");
    r.terrain_id = j.value("terrain_id", "");
    r.state = j.value("state", "failed");
    r.stage = j.value("stage", "");
    r.progress = j.value("progress", 0.0);
    if (j.contains("t") && j["t"].is_array() && j["t"].size() == 3) {
        r.queued_at = j["t"][0].get<double>();
        r.started_at = j["t"][1].get<double>();
        r.finished_at = j["t"][2].get<double>();
    }
    if (j.contains("stage_seconds") && j["stage_seconds"].is_object())
        for (auto it = j["stage_seconds"].begin(); it != j["stage_seconds"].end(); ++it)
            r.stage_seconds.emplace_back(it.key(), it.value().get<double>());
    r.error = j.contains("error") && j["error"].is_string() ? j["error"].get<std::string>() : "";
    r.attempts = j.value("attempts", 0);
    return r;
}

JobQueue::JobQueue(const Storage& storage, int workers, Runner runner) : storage_(storage), runner_(std::move(runner)) {
    for (int i = 0; i < workers; ++i) workers_.emplace_back([this] { work(); });
}

JobQueue::~JobQueue() { shutdown(); }

void JobQueue::persist(const JobRecord& r) const { storage_.write_json(storage_.job_path(r.id), r.to_json()); }

void JobQueue::submit(JobRecord job) {
    job.state = "queued";
    if (job.queued_at == 0) job.queued_at = now_seconds();
    persist(job);
    {
        std::lock_guard<std::mutex> lock(mutex_);
        const std::string id = job.id;
        jobs_[id].record = std::move(job);
        queue_.push_back(id);
    }
    wake_.notify_one();
}

void JobQueue::restore(const JobRecord& job) {
    std::lock_guard<std::mutex> lock(mutex_);
    jobs_[job.id].record = job;
    if (job.state == "queued") queue_.push_back(job.id);
    wake_.notify_one();
}

std::optional<JobRecord> JobQueue::get(const std::string& id) const {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = jobs_.find(id);
    if (it == jobs_.end()) return std::nullopt;
    return it->second.record;
}

std::optional<JobRecord> JobQueue::cancel(const std::string& id) {
    std::unique_lock<std::mutex> lock(mutex_);
    auto it = jobs_.find(id);
    if (it == jobs_.end()) return std::nullopt;
    Entry& e = it->second;
    if (e.record.state == "queued") {
        for (auto q = queue_.begin(); q != queue_.end(); ++q)
            if (*q == id) {
                queue_.erase(q);
                break;
            }
        e.record.state = "cancelled";
        e.record.finished_at = now_seconds();
        e.record.error = "cancelled before it started";
        persist(e.record);
        idle_.notify_all();
    } else if (e.record.state == "running") {
        e.cancel->store(true);
    }
    return e.record;
}

std::map<std::string, int> JobQueue::count_by_state() const {
    std::map<std::string, int> counts{{"queued", 0}, {"running", 0}, {"done", 0}, {"failed", 0}, {"cancelled", 0}};
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& [id, e] : jobs_) ++counts[e.record.state];
    return counts;
}

size_t JobQueue::pending() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return queue_.size();
}

void JobQueue::shutdown() {
    {
        std::lock_guard<std::mutex> lock(mutex_);
        stopping_ = true;
        for (auto& [id, e] : jobs_)
            if (e.record.state == "running") e.cancel->store(true);
    }
    wake_.notify_all();
    for (auto& t : workers_)
        if (t.joinable()) t.join();
}

bool JobQueue::wait_idle(double seconds) const {
    std::unique_lock<std::mutex> lock(mutex_);
    return idle_.wait_for(lock, std::chrono::duration<double>(seconds), [&] { return queue_.empty() && running_ == 0; });
}

void JobQueue::work() {
    for (;;) {
        std::string id;
        JobRecord job;
        std::shared_ptr<std::atomic<bool>> cancel;
        {
            std::unique_lock<std::mutex> lock(mutex_);
            wake_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
            if (stopping_) return;
            id = queue_.front();
            queue_.pop_front();
            Entry& e = jobs_[id];
            e.record.state = "running";
            e.record.started_at = now_seconds();
            e.record.finished_at = 0;
            e.record.stage.clear();
            e.record.stage_seconds.clear();
            e.record.progress = 0;
            e.cancel->store(false);
            job = e.record;
            cancel = e.cancel;
            ++running_;
        }
        persist(job);

        double stage_start = now_seconds();
        // The build reports stage and overall progress; a new stage closes the previous one's timer
        // and is persisted (progress alone is only kept in memory: it changes too often to fsync).
        auto report = [&, id](const std::string& stage, double progress) {
            std::lock_guard<std::mutex> lock(mutex_);
            JobRecord& r = jobs_[id].record;
            if (progress == progress) r.progress = std::min(1.0, std::max(r.progress, progress));
            if (stage != r.stage) {
                const double now = now_seconds();
                if (!r.stage.empty()) r.stage_seconds.emplace_back(r.stage, now - stage_start);
                stage_start = now;
                r.stage = stage;
                try {
                    persist(r);
                } catch (const std::exception& e) {
                    std::fprintf(stderr, "job %s: cannot persist its record: %s\n", id.c_str(), e.what());
                }
            }
        };

        std::string state = "done", error;
        try {
            runner_(job, report, *cancel);
            if (cancel->load() && stopping_) state = "interrupted";
        } catch (const JobCancelled&) {
            state = stopping_ ? "interrupted" : "cancelled";
            error = stopping_ ? "" : "cancelled while running";
        } catch (const std::exception& e) {
            state = stopping_ && cancel->load() ? "interrupted" : "failed";
            error = e.what();
        }
        {
            std::lock_guard<std::mutex> lock(mutex_);
            JobRecord& r = jobs_[id].record;
            const double now = now_seconds();
            if (state == "interrupted") {
                // Shutdown: leave it queued in the data dir so the next start runs it again.
                r.state = "queued";
                r.stage.clear();
                r.progress = 0;
                r.started_at = 0;
            } else {
                if (!r.stage.empty()) r.stage_seconds.emplace_back(r.stage, now - stage_start);
                r.state = state;
                r.error = error;
                r.finished_at = now;
                if (state == "done") r.progress = 1;
            }
            try {
                persist(r);
            } catch (const std::exception& e) {
                std::fprintf(stderr, "job %s: cannot persist its record: %s\n", id.c_str(), e.what());
            }
            --running_;
        }
        idle_.notify_all();
    }
}

}  // namespace terrain::service
