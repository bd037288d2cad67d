// The data dir. Layout (every file written atomically: temp file in the same directory, fsync,
// rename, fsync of the directory; so a crash leaves either the old or the new version, never half):
//
//   DIR/uploads/<terrain id>.upload    the uploaded bytes, kept so a build interrupted by a crash re-runs
//   DIR/jobs/<job id>.json             one build job record (state, stage, progress, timings, error)
//   DIR/terrains/<terrain id>/terrain.json   the terrain record; state "ready" is the complete marker
//   DIR/terrains/<terrain id>/base-<layer id>/    build output: layer.json, {z}/{x}/{y}.terrain, pm...
//   DIR/terrains/<terrain id>/layer-<layer id>/   one refinement overlay (changed tiles + layer.json)
//   DIR/tmp/                           work dirs of builds, refinements, uploads and deletions
//
// A directory becomes visible by one rename out of DIR/tmp (same filesystem) followed by the
// rewrite of terrain.json that references it; start-up recovery (recover()) removes whatever a
// crash left in between.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace terrain::service {

// 128 random bits from the OS as 32 lowercase hex digits (api::is_valid_id accepts exactly these).
std::string new_id();
double now_seconds();                    // Unix time
std::string iso_time(double unix_seconds);  // "2026-12-13T18:54:48.123Z"

// Atomic replace of `path` by `data` (temp file + fsync + rename + fsync dir). Throws std::runtime_error.
void write_file_atomic(const std::string& path, const std::string& data);
void fsync_dir(const std::string& dir);
// rename(2) plus fsync of both parent directories.
void rename_durable(const std::string& from, const std::string& to);

// An exclusive lock on DIR/.lock held for the life of the object: two servers on one data dir
// would each recover (delete) the other's work in progress. flock(2), so the kernel releases it on
// any exit, kill -9 included, and a restart never finds a stale lock. The file holds the pid.
class DataDirLock {
public:
    // Creates DIR when missing; throws std::runtime_error naming the holder's pid when locked.
    explicit DataDirLock(const std::string& dir);
    ~DataDirLock();
    DataDirLock(const DataDirLock&) = delete;
    DataDirLock& operator=(const DataDirLock&) = delete;

private:
    int fd_ = -1;
};

class Storage {
public:
    // Creates the layout under `root` when missing. Throws when `root` is not a writable directory.
    explicit Storage(std::string root);

    const std::string& root() const { return root_; }
    std::string upload_path(const std::string& terrain_id) const;
    std::string terrain_dir(const std::string& terrain_id) const;
    std::string terrain_record_path(const std::string& terrain_id) const;
    std::string job_path(const std::string& job_id) const;
    std::string tmp_dir() const { return root_ + "/tmp"; }
    // A new empty directory or file name under DIR/tmp (the caller creates the file).
    std::string make_tmp_dir(const std::string& prefix) const;
    std::string tmp_path(const std::string& prefix) const;

    void write_json(const std::string& path, const nlohmann::json& j) const;
    std::optional<nlohmann::json> read_json(const std::string& path) const;  // nullopt when missing or unparsable

    std::vector<std::string> terrain_ids() const;  // directories under terrains/ named by a valid id
    std::vector<nlohmann::json> load_jobs() const;

    // Removes `dir` without a window in which a half-deleted tree is visible: rename into tmp/ first.
    void remove_tree_atomic(const std::string& dir) const;

    // What start-up recovery did (also logged by serve).
    struct Recovery {
        std::vector<std::string> requeued_jobs;        // interrupted builds that will run again
        std::vector<std::string> failed_jobs;          // interrupted too often, or their terrain is gone
        std::vector<std::string> removed;              // leftovers deleted (tmp entries, partial dirs, orphans)
        std::vector<std::string> ready_terrains;       // served
    };
    // The start-up scan. Interrupted jobs (queued or running in their record) are re-queued with
    // attempts+1, or marked failed once `max_attempts` runs were interrupted (a build that crashes
    // the process must not crash it forever). Terrains whose record is not "ready" are never
    // served; partial directories, temp files and orphan uploads are removed.
    Recovery recover(int max_attempts);

private:
    std::string root_;
};

}  // namespace terrain::service
