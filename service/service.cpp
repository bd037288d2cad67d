#include "service/service.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <list>
#include <sstream>

#include "api/problem.h"
#include "api/routes.h"
#include "api/upload_probe.h"
#include "api/validate.h"

namespace fs = std::filesystem;

namespace terrain::service {

using api::ApiError;
using nlohmann::json;

// ---------------------------------------------------------------- tile cache
// LRU of tile bodies keyed by terrain, version, tile and extension set. Entries never go stale:
// a new version is a new key, and old keys age out.
class TileCache {
public:
    explicit TileCache(size_t budget) : budget_(budget) {}
    bool get(const std::string& key, api::TileResponse& out) {
        if (budget_ == 0) return false;
        std::lock_guard<std::mutex> lock(mutex_);
        auto it = index_.find(key);
        if (it == index_.end()) {
            ++misses_;
            return false;
        }
        lru_.splice(lru_.begin(), lru_, it->second);
        out = it->second->second;
        ++hits_;
        return true;
    }
    void put(const std::string& key, const api::TileResponse& value) {
        if (budget_ == 0 || value.body.size() > budget_ / 4) return;
        std::lock_guard<std::mutex> lock(mutex_);
        if (index_.count(key)) return;
        lru_.emplace_front(key, value);
        index_[key] = lru_.begin();
        bytes_ += value.body.size();
        while (bytes_ > budget_ && !lru_.empty()) {
            bytes_ -= lru_.back().second.body.size();
            index_.erase(lru_.back().first);
            lru_.pop_back();
        }
    }
    std::string metrics() {
        std::lock_guard<std::mutex> lock(mutex_);
        std::ostringstream os;
        os << "# HELP terrain_tile_cache_requests_total Tile lookups in the in-memory cache.\n"
              "# TYPE terrain_tile_cache_requests_total counter\n"
           << "terrain_tile_cache_requests_total{result=\"hit\"} " << hits_ << "\n"
           << "terrain_tile_cache_requests_total{result=\"miss\"} " << misses_ << "\n"
           << "# HELP terrain_tile_cache_bytes Bytes of tiles held in memory.\n# TYPE terrain_tile_cache_bytes gauge\n"
           << "terrain_tile_cache_bytes " << bytes_ << "\n";
        return os.str();
    }

private:
    size_t budget_, bytes_ = 0;
    uint64_t hits_ = 0, misses_ = 0;
    std::mutex mutex_;
    std::list<std::pair<std::string, api::TileResponse>> lru_;
    std::unordered_map<std::string, decltype(lru_)::iterator> index_;
};

struct Service::Terrain {
    json record;
    TerrainView view;
    std::vector<std::string> layer_ids;  // parallel to view.layer_dirs
    std::string base_id;
    int version = 0;
    std::string version_text;  // as served in layer.json and matched against ?v=
    json layer;                // served layer.json (ready terrains only)
    bool ready() const { return record.value("state", "") == "ready"; }
};

static std::string read_file(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw std::runtime_error("cannot read " + path);
    std::ostringstream os;
    os << in.rdbuf();
    return os.str();
}

static api::BuildOptions options_from(const json& rec) {
    api::BuildOptions o;
    const json& j = rec.at("options");
    o.name = rec.value("name", "");
    o.format = j.value("format", "");
    o.crs = j.value("crs", "");
    o.target_error = j.value("target_error", api::kDefaultTargetError);
    o.max_zoom = j.contains("max_zoom") && j["max_zoom"].is_number_integer() ? j["max_zoom"].get<int>() : -1;
    o.anneal_seconds = j.value("anneal_seconds", api::kDefaultAnnealSeconds);
    return o;
}

static json options_json(const api::BuildOptions& o) {
    return {{"format", o.format},
            {"crs", o.crs},
            {"target_error", o.target_error},
            {"max_zoom", o.max_zoom < 0 ? json(nullptr) : json(o.max_zoom)},
            {"anneal_seconds", o.anneal_seconds}};
}

static json bbox_json(const api::Bbox& b) { return json::array({b.w, b.s, b.e, b.n}); }
static api::Bbox bbox_from(const json& j) { return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>(), j[3].get<double>()}; }

// ---------------------------------------------------------------- upload
namespace {
class FileUpload : public api::Upload {
public:
    FileUpload(Service& service, api::BuildOptions options, std::string path, TerrainOps::ProbeFn probe)
        : service_(service), options_(std::move(options)), path_(std::move(path)), probe_(std::move(probe)) {
        fd_ = ::open(path_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
        if (fd_ < 0) throw std::runtime_error("cannot create " + path_ + ": " + std::strerror(errno));
    }
    ~FileUpload() override {
        if (fd_ >= 0) ::close(fd_);
        if (!accepted_) ::unlink(path_.c_str());
    }
    bool write(const char* data, size_t size) override {
        while (size > 0) {
            const ssize_t n = ::write(fd_, data, size);
            if (n < 0 && errno == EINTR) continue;
            if (n <= 0) return false;
            data += n;
            size -= static_cast<size_t>(n);
            bytes_ += static_cast<uint64_t>(n);
        }
        return true;
    }
    json finish() override {
        // The bytes are on disk before the 202: a crash after it cannot lose an accepted upload.
        if (::fsync(fd_) != 0) throw std::runtime_error("cannot fsync " + path_ + ": " + std::strerror(errno));
        ::close(fd_);
        fd_ = -1;
        if (bytes_ == 0)
            throw ApiError(400, "empty-body", "Empty body", "the request body is empty: send the file with curl --data-binary @FILE",
                           "body");
        if (probe_) probe_(path_, options_.format);
        service_.check_upload_points(path_, options_.format);
        json r = service_.accept_upload(path_, options_, bytes_);
        accepted_ = true;
        return r;
    }

private:
    Service& service_;
    api::BuildOptions options_;
    std::string path_;
    TerrainOps::ProbeFn probe_;
    int fd_ = -1;
    uint64_t bytes_ = 0;
    bool accepted_ = false;
};
}  // namespace

// ---------------------------------------------------------------- service
Service::Service(const std::string& data_dir, Pipeline pipeline, ServiceOptions options)
    : storage_(data_dir), pipeline_(std::move(pipeline)), options_(options), cache_(std::make_unique<TileCache>(options.tile_cache_bytes)) {
    recovery_ = storage_.recover(options_.max_attempts);
    for (const std::string& id : storage_.terrain_ids())
        if (auto rec = storage_.read_json(storage_.terrain_record_path(id))) {
            try {
                store_record(id, *rec, false);
            } catch (const std::exception& e) {
                std::fprintf(stderr, "terrain %s: not served: %s\n", id.c_str(), e.what());
            }
        }
    jobs_ = std::make_unique<JobQueue>(storage_, options_.max_jobs, [this](const JobRecord& j, const JobQueue::Report& r,
                                                                          const std::atomic<bool>& c) { run_build(j, r, c); });
    std::vector<JobRecord> jobs;
    for (const json& j : storage_.load_jobs()) jobs.push_back(JobRecord::from_json(j));
    std::sort(jobs.begin(), jobs.end(), [](const JobRecord& a, const JobRecord& b) { return a.queued_at < b.queued_at; });
    for (const JobRecord& j : jobs) jobs_->restore(j);
}

Service::~Service() { shutdown(); }

void Service::shutdown() {
    if (jobs_) jobs_->shutdown();
}

TerrainView Service::view_of(const json& rec) const {
    TerrainView v;
    v.id = rec.value("id", "");
    v.record = rec;
    const std::string dir = storage_.terrain_dir(v.id);
    if (rec.contains("base") && rec["base"].is_string()) v.base_dir = dir + "/base-" + rec["base"].get<std::string>();
    for (const json& l : rec.value("layers", json::array())) v.layer_dirs.push_back(dir + "/layer-" + l.value("layer", ""));
    return v;
}

void Service::store_record(const std::string& id, json record, bool persist) {
    if (persist) record["updated_at"] = iso_time(now_seconds());
    auto t = std::make_shared<Terrain>();
    t->record = record;
    t->view = view_of(record);
    t->base_id = record.value("base", "");
    for (const json& l : record.value("layers", json::array())) t->layer_ids.push_back(l.value("layer", ""));
    t->version = record.value("version", 0);
    t->version_text = "1.0." + std::to_string(t->version);
    if (t->ready()) {
        auto path = t->view.find("layer.json");
        if (!path) throw std::runtime_error("layer.json is missing from the built terrain");
        t->layer = json::parse(read_file(*path));
        t->layer["version"] = t->version_text;
        t->layer["tiles"] = json::array({"{z}/{x}/{y}.terrain?v={version}"});
        if (!t->layer.contains("name")) t->layer["name"] = record.value("name", id);
    }
    if (persist) storage_.write_json(storage_.terrain_record_path(id), record);
    std::unique_lock<std::shared_mutex> lock(map_mutex_);
    terrains_[id] = std::move(t);
}

void Service::forget(const std::string& id) {
    std::unique_lock<std::shared_mutex> lock(map_mutex_);
    terrains_.erase(id);
}

std::shared_ptr<const Service::Terrain> Service::find(const std::string& id) const {
    std::shared_lock<std::shared_mutex> lock(map_mutex_);
    auto it = terrains_.find(id);
    if (it == terrains_.end()) throw api::not_found("no terrain " + id);
    return it->second;
}

std::shared_ptr<const Service::Terrain> Service::find_ready(const std::string& id) const {
    auto t = find(id);
    if (!t->ready())
        throw ApiError(409, "terrain-not-ready", "Terrain not ready",
                       "terrain " + id + " is " + t->record.value("state", "") + ", not ready: poll its job " +
                           "/v1/jobs/" + t->record.value("job", ""));
    return t;
}

std::unique_ptr<api::Upload> Service::begin_upload(const api::BuildOptions& options) {
    if (jobs_->shutting_down()) throw ApiError(503, "shutting-down", "Service unavailable", "the server is shutting down");
    if (jobs_->pending() >= options_.max_pending_jobs)
        throw ApiError(503, "queue-full", "Service unavailable",
                       std::to_string(jobs_->pending()) + " builds are already queued; retry later");
    // Checked before a byte of the body is stored.
    if (!options.crs.empty() && pipeline_.ops.validate_crs) pipeline_.ops.validate_crs(options.crs);
    return std::make_unique<FileUpload>(*this, options, storage_.tmp_path("upload"), pipeline_.ops.probe_upload);
}

void Service::check_upload_points(const std::string& path, const std::string& format) const {
    if (!options_.max_points && !options_.max_job_memory) return;
    const uint64_t points = api::probe_point_count(path, format);  // 0 = unknown: the build checks
    const std::string why = build_limit_error(points, options_.max_points, options_.max_job_memory);
    if (why.empty()) return;
    const bool count = options_.max_points && points > options_.max_points;
    throw ApiError(413, count ? "too-many-points" : "job-memory-limit", count ? "Too many points" : "Build too large",
                   "the upload declares " + why, "body");
}

json Service::accept_upload(const std::string& tmp_path, const api::BuildOptions& options, uint64_t bytes) {
    const std::string tid = new_id();
    JobRecord job;
    job.id = new_id();
    job.terrain_id = tid;
    job.queued_at = now_seconds();
    // Order matters for recovery: upload, then job, then terrain record. A crash before the
    // terrain record leaves an upload and a job that recovery removes/fails; the client got no 202.
    rename_durable(tmp_path, storage_.upload_path(tid));
    storage_.write_json(storage_.job_path(job.id), job.to_json());
    const double now = now_seconds();
    json rec = {{"id", tid},
                {"name", options.name},
                {"state", "queued"},
                {"job", job.id},
                {"options", options_json(options)},
                {"upload_bytes", bytes},
                {"created_at", iso_time(now)},
                {"version", 0},
                {"layers", json::array()}};
    {
        std::lock_guard<std::mutex> lock(write_mutex_);
        fs::create_directories(storage_.terrain_dir(tid));
        fsync_dir(storage_.root() + "/terrains");
        store_record(tid, rec);
    }
    jobs_->submit(job);
    return {{"id", tid}, {"job", "/v1/jobs/" + job.id}, {"terrain", "/v1/terrains/" + tid}};
}

void Service::run_build(const JobRecord& job, const JobQueue::Report& report, const std::atomic<bool>& cancelled) {
    const std::string tid = job.terrain_id;
    json rec;
    {
        std::lock_guard<std::mutex> lock(write_mutex_);
        try {
            rec = find(tid)->record;
        } catch (const ApiError&) {
            throw std::runtime_error("terrain " + tid + " was deleted");
        }
        rec["state"] = "building";
        rec.erase("error");
        store_record(tid, rec);
    }
    std::string out;
    try {
        if (!pipeline_.build)
            throw std::runtime_error("the build pipeline is not wired into this terrain-lod binary (service/pipeline.cpp); "
                                     "the upload is stored");
        out = storage_.make_tmp_dir("build-" + job.id);
        BuildContext ctx{storage_.upload_path(tid), options_from(rec), out, report, cancelled,
                         options_.max_points, options_.max_job_memory};
        const BuildSummary s = pipeline_.build(ctx);
        if (cancelled) throw JobCancelled();
        if (!fs::is_regular_file(out + "/layer.json")) throw std::runtime_error("the build wrote no layer.json");
        std::lock_guard<std::mutex> lock(write_mutex_);
        try {
            rec = find(tid)->record;
        } catch (const ApiError&) {
            throw JobCancelled();  // deleted while building
        }
        // A build that runs again after a restart may have published before it (killed after its
        // record, before its job was marked done): the dirs that record named are superseded.
        std::vector<std::string> superseded;
        if (rec.contains("base") && rec["base"].is_string()) superseded.push_back("base-" + rec["base"].get<std::string>());
        for (const json& l : rec.value("layers", json::array()))
            if (l.contains("layer") && l["layer"].is_string()) superseded.push_back("layer-" + l["layer"].get<std::string>());
        const std::string base = new_id();
        rename_durable(out, storage_.terrain_dir(tid) + "/base-" + base);
        out.clear();
        rec["state"] = "ready";
        rec["base"] = base;
        rec["version"] = 1;
        rec["layers"] = json::array();
        rec["built_at"] = iso_time(now_seconds());
        rec["summary"] = {{"bounds", s.bounds},
                          {"crs", s.crs},
                          {"input_points", s.input_points},
                          {"vertices", s.vertices},
                          {"triangles", s.triangles},
                          {"min_zoom", s.min_zoom},
                          {"max_zoom", s.max_zoom},
                          {"measured_error", s.measured_error},
                          {"extra", s.extra}};
        store_record(tid, rec);  // the complete marker: from here on the terrain is served
        for (const std::string& d : superseded) storage_.remove_tree_atomic(storage_.terrain_dir(tid) + "/" + d);
    } catch (const std::exception& e) {
        std::error_code ec;
        if (!out.empty()) fs::remove_all(out, ec);
        const bool is_cancel = dynamic_cast<const JobCancelled*>(&e) != nullptr;
        std::lock_guard<std::mutex> lock(write_mutex_);
        try {
            json cur = find(tid)->record;
            if (jobs_->shutting_down() && cancelled) {
                cur["state"] = "queued";  // re-run at the next start
            } else {
                cur["state"] = is_cancel ? "cancelled" : "failed";
                cur["error"] = is_cancel ? "the build was cancelled" : e.what();
            }
            store_record(tid, cur);
        } catch (const ApiError&) {
            // deleted meanwhile: nothing to mark
        }
        throw;
    }
}

json Service::job(const std::string& job_id) {
    auto j = jobs_->get(job_id);
    if (!j) throw api::not_found("no job " + job_id);
    json out = j->to_json();
    out.erase("t");
    return out;
}

json Service::cancel_job(const std::string& job_id) {
    auto j = jobs_->cancel(job_id);
    if (!j) throw api::not_found("no job " + job_id);
    if (j->finished() && j->state != "cancelled")
        throw ApiError(409, "job-finished", "Job already finished", "job " + job_id + " is already " + j->state);
    json out = j->to_json();
    out.erase("t");
    if (j->state == "running") out["cancel_requested"] = true;
    return out;
}

static json public_terrain(const json& rec) {
    const std::string id = rec.value("id", "");
    json j = {{"id", id},
              {"name", rec.value("name", "")},
              {"state", rec.value("state", "")},
              {"created_at", rec.value("created_at", "")},
              {"updated_at", rec.value("updated_at", "")},
              {"version", rec.value("version", 0)},
              {"job", "/v1/jobs/" + rec.value("job", "")},
              {"options", rec.value("options", json::object())},
              {"upload_bytes", rec.value("upload_bytes", 0)}};
    j["format"] = j["options"].value("format", "");
    if (rec.contains("error")) j["error"] = rec["error"];
    if (rec.value("state", "") == "ready" && rec.contains("summary")) {
        const json& s = rec["summary"];
        j["bounds"] = s["bounds"];
        j["crs"] = s["crs"];
        j["counts"] = {{"input_points", s["input_points"]}, {"vertices", s["vertices"]}, {"triangles", s["triangles"]}};
        j["levels"] = {{"min_zoom", s["min_zoom"]}, {"max_zoom", s["max_zoom"]}};
        j["measured_error"] = s["measured_error"];
        j["target_error"] = j["options"].value("target_error", api::kDefaultTargetError);
        j["built_at"] = rec.value("built_at", "");
        j["layer"] = "/v1/terrains/" + id + "/layer.json";
        j["tiles"] = "/v1/terrains/" + id + "/{z}/{x}/{y}.terrain";
        j["refinements"] = rec.value("layers", json::array()).size();
        if (!s["extra"].empty()) j["details"] = s["extra"];
    } else {
        j["crs"] = j["options"].value("crs", "");
    }
    return j;
}

json Service::list_terrains() {
    std::vector<json> all;
    {
        std::shared_lock<std::shared_mutex> lock(map_mutex_);
        for (const auto& [id, t] : terrains_) all.push_back(public_terrain(t->record));
    }
    std::sort(all.begin(), all.end(), [](const json& a, const json& b) {
        return a.value("created_at", "") < b.value("created_at", "") ||
               (a.value("created_at", "") == b.value("created_at", "") && a.value("id", "") < b.value("id", ""));
    });
    return {{"terrains", all}};
}

json Service::terrain(const std::string& id) { return public_terrain(find(id)->record); }

void Service::delete_terrain(const std::string& id) {
    std::lock_guard<std::mutex> lock(write_mutex_);
    auto t = find(id);
    const std::string job = t->record.value("job", "");
    if (api::is_valid_id(job)) jobs_->cancel(job);  // a running build stops and discards its output
    forget(id);
    storage_.remove_tree_atomic(storage_.terrain_dir(id));
    std::error_code ec;
    fs::remove(storage_.upload_path(id), ec);
    fsync_dir(storage_.root() + "/uploads");
}

json Service::layer_json(const std::string& id, std::string& etag) {
    auto t = find_ready(id);
    etag = "\"layer-" + t->base_id + "-" + std::to_string(t->version) + "\"";
    return t->layer;
}

api::TileResponse Service::tile(const std::string& id, const api::TileId& tile, const std::set<std::string>& extensions,
                                const std::string& version) {
    auto t = find_ready(id);
    const std::string rel = std::to_string(tile.z) + "/" + std::to_string(tile.x) + "/" + std::to_string(tile.y) + ".terrain";
    const bool filter = static_cast<bool>(pipeline_.ops.select_extensions);
    const std::string ext_key = filter ? api::extensions_key(extensions) : "";
    const std::string key = id + "/" + std::to_string(t->version) + "/" + rel + "/" + ext_key;
    api::TileResponse r;
    if (!cache_->get(key, r)) {
        // Newest layer first, then the base build (TerrainView::find, but we need which layer).
        std::string path, layer;
        std::error_code ec;
        for (size_t i = t->view.layer_dirs.size(); i-- > 0 && path.empty();)
            if (fs::is_regular_file(t->view.layer_dirs[i] + "/" + rel, ec)) {
                path = t->view.layer_dirs[i] + "/" + rel;
                layer = t->layer_ids[i];
            }
        if (path.empty() && fs::is_regular_file(t->view.base_dir + "/" + rel, ec)) {
            path = t->view.base_dir + "/" + rel;
            layer = t->base_id;
        }
        if (path.empty())
            throw ApiError(404, "tile-not-available", "Tile not available",
                           "terrain " + id + " has no tile " + rel.substr(0, rel.size() - 8) +
                               " (see layer.json 'available' for the tiles it has)");
        r.body = read_file(path);
        if (filter) r.body = pipeline_.ops.select_extensions(r.body, extensions);
        r.gzip = api::is_gzip(r.body);
        // Strong ETag: layer directories are immutable once published, so layer id + tile path
        // (+ the extension set when tiles are cut per request) names the bytes exactly.
        r.etag = "\"" + layer + "-" + std::to_string(tile.z) + "-" + std::to_string(tile.x) + "-" + std::to_string(tile.y) +
                 (ext_key.empty() ? "" : "-" + ext_key) + "\"";
        cache_->put(key, r);
    }
    r.current_version = version == t->version_text;
    return r;
}

void Service::check_box(const Terrain& t, const api::Bbox& box) const {
    const json& b = t.record["summary"]["bounds"];
    const api::Bbox bounds = bbox_from(b);
    if (!box.intersects(bounds)) {
        std::ostringstream os;
        os << "bbox [" << box.w << "," << box.s << "," << box.e << "," << box.n << "] does not meet terrain "
           << t.view.id << ", whose bounds are [" << bounds.w << "," << bounds.s << "," << bounds.e << "," << bounds.n << "]";
        throw ApiError(400, "bbox-outside-terrain", "Bounding box outside the terrain", os.str(), "bbox");
    }
}

static ApiError not_wired(const std::string& what) {
    return ApiError(503, "pipeline-not-wired", "Pipeline not available",
                    what + " needs the terrain pipeline, which is not wired into this terrain-lod binary");
}

api::MeshResponse Service::mesh(const std::string& id, const api::MeshQuery& query) {
    auto t = find_ready(id);
    check_box(*t, query.bbox);
    if (!pipeline_.ops.mesh) throw not_wired("GET /mesh");
    return pipeline_.ops.mesh(t->view, query);
}

static std::vector<Refinement> refinements_of(const json& rec) {
    std::vector<Refinement> out;
    for (const json& l : rec.value("layers", json::array()))
        out.push_back(Refinement{l.value("id", ""), bbox_from(l["bbox"]), l.value("max_error", 0.0)});
    return out;
}

std::string Service::compute_overlay(const TerrainView& view, const std::vector<Refinement>& refinements) {
    const std::string out = storage_.make_tmp_dir("refine");
    try {
        pipeline_.ops.refine(RefineContext{view, refinements, out});
    } catch (...) {
        std::error_code ec;
        fs::remove_all(out, ec);
        throw;
    }
    return out;
}

json Service::add_refinement(const std::string& id, const api::RefineQuery& query) {
    auto t = find_ready(id);
    check_box(*t, query.bbox);
    const double target = t->record["options"].value("target_error", api::kDefaultTargetError);
    if (query.max_error >= target) {
        std::ostringstream os;
        os << "max_error " << query.max_error << " m is not below the build's target_error " << target
           << " m: the served tiles already have that error";
        throw api::bad_parameter("max_error", os.str());
    }
    if (!pipeline_.ops.refine) throw not_wired("a refinement");
    const auto t0 = std::chrono::steady_clock::now();
    std::lock_guard<std::mutex> lock(write_mutex_);
    json rec = find_ready(id)->record;  // again under the lock: another writer may have gone first
    const TerrainView view = view_of(rec);
    std::vector<Refinement> refs = refinements_of(rec);
    const Refinement added{new_id(), query.bbox, query.max_error};
    refs.push_back(added);
    const std::string tmp = compute_overlay(view, refs);
    const std::string layer = new_id();
    rename_durable(tmp, storage_.terrain_dir(id) + "/layer-" + layer);
    const json entry = {{"id", added.id}, {"layer", layer}, {"bbox", bbox_json(added.bbox)}, {"max_error", added.max_error},
                        {"created_at", iso_time(now_seconds())}};
    rec["layers"].push_back(entry);
    rec["version"] = rec.value("version", 1) + 1;
    store_record(id, rec);
    json out = entry;
    out.erase("layer");
    out["version"] = rec["version"];
    out["seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return out;
}

json Service::list_refinements(const std::string& id) {
    auto t = find(id);
    json list = json::array();
    for (json l : t->record.value("layers", json::array())) {
        l.erase("layer");
        list.push_back(l);
    }
    return {{"refinements", list}, {"version", t->version}};
}

json Service::delete_refinement(const std::string& id, const std::string& refinement_id) {
    std::lock_guard<std::mutex> lock(write_mutex_);
    json rec = find_ready(id)->record;
    json layers = rec.value("layers", json::array());
    size_t index = layers.size();
    for (size_t i = 0; i < layers.size(); ++i)
        if (layers[i].value("id", "") == refinement_id) index = i;
    if (index == layers.size()) throw api::not_found("terrain " + id + " has no refinement " + refinement_id);
    if (index + 1 < layers.size() && !pipeline_.ops.refine) throw not_wired("removing a refinement under later ones");
    // The overlays above the removed one were cut with it applied: cut them again without it.
    json kept = json::array();
    for (size_t i = 0; i < index; ++i) kept.push_back(layers[i]);
    std::vector<std::string> fresh_dirs, old_layers{layers[index].value("layer", "")};
    try {
        for (size_t j = index + 1; j < layers.size(); ++j) {
            json partial = rec;
            partial["layers"] = kept;
            const TerrainView view = view_of(partial);
            std::vector<Refinement> refs = refinements_of(partial);
            refs.push_back(Refinement{layers[j].value("id", ""), bbox_from(layers[j]["bbox"]), layers[j].value("max_error", 0.0)});
            const std::string tmp = compute_overlay(view, refs);
            const std::string layer = new_id();
            rename_durable(tmp, storage_.terrain_dir(id) + "/layer-" + layer);
            fresh_dirs.push_back(storage_.terrain_dir(id) + "/layer-" + layer);
            old_layers.push_back(layers[j].value("layer", ""));
            json entry = layers[j];
            entry["layer"] = layer;
            kept.push_back(entry);
        }
    } catch (...) {
        std::error_code ec;
        for (const auto& d : fresh_dirs) fs::remove_all(d, ec);
        throw;
    }
    rec["layers"] = kept;
    rec["version"] = rec.value("version", 1) + 1;
    store_record(id, rec);
    for (const auto& l : old_layers) storage_.remove_tree_atomic(storage_.terrain_dir(id) + "/layer-" + l);
    return {{"id", refinement_id}, {"deleted", true}, {"version", rec["version"]}};
}

json Service::readiness() {
    json j = {{"pipeline", pipeline_.wired()}, {"data_dir", storage_.root()}};
    if (jobs_->shutting_down()) {
        j["ready"] = false;
        j["reason"] = "shutting down";
    } else if (::access(storage_.tmp_dir().c_str(), W_OK) != 0) {
        j["ready"] = false;
        j["reason"] = "data dir not writable";
    } else {
        j["ready"] = true;
    }
    return j;
}

std::string Service::metrics_text() {
    std::ostringstream os;
    os << "# HELP terrain_jobs Build jobs by state.\n# TYPE terrain_jobs gauge\n";
    for (const auto& [state, n] : jobs_->count_by_state()) os << "terrain_jobs{state=\"" << state << "\"} " << n << "\n";
    std::map<std::string, int> by_state;
    {
        std::shared_lock<std::shared_mutex> lock(map_mutex_);
        for (const auto& [id, t] : terrains_) ++by_state[t->record.value("state", "")];
    }
    os << "# HELP terrain_terrains Terrains by state.\n# TYPE terrain_terrains gauge\n";
    for (const auto& [state, n] : by_state) os << "terrain_terrains{state=\"" << state << "\"} " << n << "\n";
    return os.str() + cache_->metrics();
}

}  // namespace terrain::service
