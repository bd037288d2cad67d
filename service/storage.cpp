#include "service/storage.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <chrono>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <stdexcept>

#include "api/validate.h"

namespace fs = std::filesystem;

namespace terrain::service {

std::string new_id() {
    static thread_local std::random_device rd;  // /dev/urandom on Linux
    static const char* hex = "0123456789abcdef";
    std::string id(32, '0');
    for (int word = 0; word < 4; ++word) {
        uint32_t r = rd();
        for (int i = 0; i < 8; ++i, r >>= 4) id[word * 8 + i] = hex[r & 15];
    }
    return id;
}

double now_seconds() {
    return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

std::string iso_time(double t) {
    if (t <= 0) return "";
    const std::time_t s = static_cast<std::time_t>(t);
    std::tm tm{};
    gmtime_r(&s, &tm);
    char buf[40];
    std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
    char out[48];
    std::snprintf(out, sizeof out, "%s.%03dZ", buf, static_cast<int>((t - static_cast<double>(s)) * 1000));
    return out;
}

static std::runtime_error sys_error(const std::string& what, const std::string& path) {
    return std::runtime_error(what + " " + path + ": " + std::strerror(errno));
}

void fsync_dir(const std::string& dir) {
    const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd < 0) throw sys_error("cannot open directory", dir);
    const int rc = ::fsync(fd);
    ::close(fd);
    if (rc != 0) throw sys_error("cannot fsync directory", dir);
}

static std::string parent_of(const std::string& path) {
    const fs::path p = fs::path(path).parent_path();
    return p.empty() ? "." : p.string();
}

void write_file_atomic(const std::string& path, const std::string& data) {
    const std::string dir = parent_of(path);
    const std::string tmp = dir + "/.tmp-" + new_id();
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    if (fd < 0) throw sys_error("cannot create", tmp);
    size_t done = 0;
    while (done < data.size()) {
        const ssize_t n = ::write(fd, data.data() + done, data.size() - done);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) {
            const auto err = sys_error("cannot write", tmp);
            ::close(fd);
            ::unlink(tmp.c_str());
            throw err;
        }
        done += static_cast<size_t>(n);
    }
    if (::fsync(fd) != 0) {
        const auto err = sys_error("cannot fsync", tmp);
        ::close(fd);
        ::unlink(tmp.c_str());
        throw err;
    }
    ::close(fd);
    if (::rename(tmp.c_str(), path.c_str()) != 0) {
        const auto err = sys_error("cannot rename onto", path);
        ::unlink(tmp.c_str());
        throw err;
    }
    fsync_dir(dir);
}

void rename_durable(const std::string& from, const std::string& to) {
    if (::rename(from.c_str(), to.c_str()) != 0) throw sys_error("cannot rename " + from + " to", to);
    fsync_dir(parent_of(to));
    if (parent_of(from) != parent_of(to)) fsync_dir(parent_of(from));
}

DataDirLock::DataDirLock(const std::string& dir) {
    std::error_code ec;
    fs::create_directories(dir, ec);
    const std::string path = dir + "/.lock";
    fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) throw sys_error("cannot open", path);
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
        char buf[32] = {0};
        const ssize_t n = ::pread(fd_, buf, sizeof buf - 1, 0);
        ::close(fd_);
        fd_ = -1;
        std::string holder = n > 0 ? std::string(buf, size_t(n)) : "unknown";
        while (!holder.empty() && (holder.back() == '\n' || holder.back() == ' ')) holder.pop_back();
        throw std::runtime_error("data dir " + dir + " is in use by another terrain-lod serve (pid " + holder + ")");
    }
    const std::string pid = std::to_string(::getpid()) + "\n";
    if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, pid.data(), pid.size(), 0) != ssize_t(pid.size()))
        std::fprintf(stderr, "data dir lock: cannot write the pid to %s\n", path.c_str());
}

DataDirLock::~DataDirLock() {
    if (fd_ >= 0) ::close(fd_);  // closing releases the flock
}

Storage::Storage(std::string root) : root_(std::move(root)) {
    while (root_.size() > 1 && root_.back() == '/') root_.pop_back();
    std::error_code ec;
    for (const char* sub : {"", "/uploads", "/jobs", "/terrains", "/tmp"}) {
        fs::create_directories(root_ + sub, ec);
        if (!fs::is_directory(root_ + sub)) throw std::runtime_error("data dir: cannot create " + root_ + sub);
    }
    if (::access(root_.c_str(), W_OK) != 0) throw std::runtime_error("data dir " + root_ + " is not writable");
}

std::string Storage::upload_path(const std::string& id) const { return root_ + "/uploads/" + id + ".upload"; }
std::string Storage::terrain_dir(const std::string& id) const { return root_ + "/terrains/" + id; }
std::string Storage::terrain_record_path(const std::string& id) const { return terrain_dir(id) + "/terrain.json"; }
std::string Storage::job_path(const std::string& id) const { return root_ + "/jobs/" + id + ".json"; }
std::string Storage::tmp_path(const std::string& prefix) const { return tmp_dir() + "/" + prefix + "-" + new_id(); }

std::string Storage::make_tmp_dir(const std::string& prefix) const {
    const std::string dir = tmp_path(prefix);
    if (::mkdir(dir.c_str(), 0755) != 0) throw sys_error("cannot create", dir);
    return dir;
}

void Storage::write_json(const std::string& path, const nlohmann::json& j) const { write_file_atomic(path, j.dump(1) + "\n"); }

std::optional<nlohmann::json> Storage::read_json(const std::string& path) const {
    std::ifstream in(path, std::ios::binary);
    if (!in) return std::nullopt;
    try {
        return nlohmann::json::parse(in);
    } catch (const nlohmann::json::exception&) {
        return std::nullopt;
    }
}

std::vector<std::string> Storage::terrain_ids() const {
    std::vector<std::string> ids;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(root_ + "/terrains", ec)) {
        const std::string name = e.path().filename().string();
        if (e.is_directory() && api::is_valid_id(name)) ids.push_back(name);
    }
    return ids;
}

std::vector<nlohmann::json> Storage::load_jobs() const {
    std::vector<nlohmann::json> jobs;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(root_ + "/jobs", ec)) {
        const std::string name = e.path().filename().string();
        if (name.size() != 37 || name.substr(32) != ".json" || !api::is_valid_id(name.substr(0, 32))) continue;
        if (auto j = read_json(e.path().string()); j && j->is_object()) jobs.push_back(*j);
    }
    return jobs;
}

void Storage::remove_tree_atomic(const std::string& dir) const {
    std::error_code ec;
    if (!fs::exists(dir, ec)) return;
    const std::string grave = tmp_path("deleted");
    rename_durable(dir, grave);
    fs::remove_all(grave, ec);
}

Storage::Recovery Storage::recover(int max_attempts) {
    Recovery r;
    std::error_code ec;
    auto remove = [&](const fs::path& p) {
        fs::remove_all(p, ec);
        r.removed.push_back(p.string());
    };
    // 1. Work dirs and temp files: never complete by construction.
    for (const auto& e : fs::directory_iterator(tmp_dir(), ec)) remove(e.path());
    for (const char* sub : {"/uploads", "/jobs"})
        for (const auto& e : fs::directory_iterator(root_ + sub, ec))
            if (e.path().filename().string().rfind(".tmp-", 0) == 0) remove(e.path());

    // 2. Terrains: a directory without a readable record is a partial one.
    std::set<std::string> terrains;
    for (const auto& e : fs::directory_iterator(root_ + "/terrains", ec)) {
        const std::string id = e.path().filename().string();
        auto rec = api::is_valid_id(id) ? read_json(terrain_record_path(id)) : std::nullopt;
        if (!rec || !rec->is_object()) {
            remove(e.path());
            continue;
        }
        // Directories not referenced by the record: a publish interrupted between rename and record.
        std::set<std::string> referenced;
        if (rec->contains("base") && (*rec)["base"].is_string()) referenced.insert("base-" + (*rec)["base"].get<std::string>());
        for (const auto& l : rec->value("layers", nlohmann::json::array())) referenced.insert("layer-" + l.value("layer", std::string()));
        for (const auto& sub : fs::directory_iterator(e.path(), ec)) {
            const std::string name = sub.path().filename().string();
            if (name == "terrain.json") continue;
            if (name.rfind(".tmp-", 0) == 0 || (sub.is_directory() && !referenced.count(name))) remove(sub.path());
        }
        const std::string state = rec->value("state", "");
        if (state == "ready" && !fs::is_directory(e.path() / ("base-" + rec->value("base", "")))) {
            (*rec)["state"] = "failed";
            (*rec)["error"] = "the built tiles are missing from the data dir";
            write_json(terrain_record_path(id), *rec);
        }
        if ((*rec)["state"] == "ready") r.ready_terrains.push_back(id);
        terrains.insert(id);
    }

    // 3. Jobs interrupted by the crash.
    std::set<std::string> live_terrains;  // terrains with a job that will run
    for (nlohmann::json job : load_jobs()) {
        const std::string state = job.value("state", "");
        if (state != "queued" && state != "running") continue;
        const std::string id = job.value("id", ""), tid = job.value("terrain_id", "");
        auto rec = terrains.count(tid) ? read_json(terrain_record_path(tid)) : std::nullopt;
        const int attempts = job.value("attempts", 0) + (state == "running" ? 1 : 0);
        std::string why;
        if (!rec) why = "interrupted by a restart; its terrain no longer exists";
        else if (!fs::exists(upload_path(tid), ec)) why = "interrupted by a restart; the upload is missing";
        else if (attempts >= max_attempts)
            why = "interrupted by a restart " + std::to_string(attempts) + " times; not run again";
        if (why.empty()) {
            job["state"] = "queued";
            job["stage"] = "";
            job["progress"] = 0.0;
            job["attempts"] = attempts;
            job["started_at"] = nullptr;
            write_json(job_path(id), job);
            (*rec)["state"] = "queued";
            write_json(terrain_record_path(tid), *rec);
            live_terrains.insert(tid);
            r.requeued_jobs.push_back(id);
        } else {
            job["state"] = "failed";
            job["error"] = why;
            job["finished_at"] = iso_time(now_seconds());
            write_json(job_path(id), job);
            if (rec) {
                (*rec)["state"] = "failed";
                (*rec)["error"] = why;
                write_json(terrain_record_path(tid), *rec);
            }
            r.failed_jobs.push_back(id);
        }
    }
    // 4. Terrains left "queued"/"building" without a job to finish them.
    for (const auto& tid : terrains) {
        auto rec = read_json(terrain_record_path(tid));
        const std::string state = rec->value("state", "");
        if ((state == "queued" || state == "building") && !live_terrains.count(tid)) {
            (*rec)["state"] = "failed";
            (*rec)["error"] = "the build was interrupted and has no job to re-run it";
            write_json(terrain_record_path(tid), *rec);
        }
    }
    // 5. Uploads without a terrain record: accepted by nobody (crash before the record was written).
    for (const auto& e : fs::directory_iterator(root_ + "/uploads", ec)) {
        const std::string name = e.path().filename().string();
        const std::string tid = name.size() > 32 ? name.substr(0, 32) : "";
        if (!terrains.count(tid)) remove(e.path());
    }
    return r;
}

}  // namespace terrain::service
