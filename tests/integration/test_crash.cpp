// Crash consistency of `terrain-lod serve`: SIGKILL at random points (fixed seed) of 20
// upload-and-build cycles on tests/data/luxembourg.asc, restarting after each kill. After every
// restart: each terrain ever seen ready is still listed, ready and intact (layer.json parses, its
// level-0 and deepest tiles decode with `terrain-lod tile-info`); nothing that is not ready serves
// anything; each terrain dir holds only its record and the build its record names. At the end every
// accepted upload is listed, and after the queue drains each one is ready (intact) or failed with
// a message: interrupted builds either finish after a restart or are reported failed.
// Also: --max-job-memory on a raster (points known only after ingest) fails the job clearly.
// TERRAIN_CRASH_CYCLES overrides the cycle count (the sanitizer build uses fewer: see CMakeLists).
#include <chrono>
#include <cstdlib>
#include <map>
#include <random>
#include <thread>

#include "tests/integration/server_harness.h"

using namespace harness;
using nlohmann::json;

namespace {

const std::string kQuery = "/v1/terrains?format=raster&crs=EPSG:4326&anneal_seconds=0";

// tile-info's JSON for the tile bytes, or null when it refuses them.
json tile_info(const Server& s, const std::string& bytes) {
    const fs::path f = s.write("tile.terrain", bytes);
    FILE* p = ::popen((shell_quote(TERRAIN_CLI) + " tile-info " + shell_quote(f.string()) + " 2>/dev/null").c_str(), "r");
    if (!p) return nullptr;
    std::string out;
    char buf[4096];
    for (size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;) out.append(buf, n);
    const int rc = ::pclose(p);
    if (rc != 0) return nullptr;
    return json::parse(out, nullptr, false);
}

// A ready terrain serves a valid layer.json and decodable tiles at its first and last levels.
void expect_intact(const Server& s, const std::string& id) {
    SCOPED_TRACE("terrain " + id);
    const Response layer = s.get("/v1/terrains/" + id + "/layer.json");
    ASSERT_EQ(layer.status, 200) << layer.body;
    const json l = layer.json();
    ASSERT_FALSE(l.is_discarded()) << "layer.json is not JSON: " << layer.body.substr(0, 200);
    EXPECT_EQ(l.value("format", ""), "quantized-mesh-1.0");
    ASSERT_TRUE(l.contains("available") && l["available"].is_array() && !l["available"].empty()) << layer.body;
    const json& avail = l["available"];
    for (size_t z : {size_t(0), avail.size() - 1}) {
        ASSERT_FALSE(avail[z].empty()) << "level " << z << " lists no tiles";
        const json& r = avail[z][0];
        const std::string path = "/v1/terrains/" + id + "/" + std::to_string(z) + "/" + std::to_string(r["startX"].get<int>()) +
                                 "/" + std::to_string(r["startY"].get<int>()) + ".terrain";
        const Response t = s.get(path);
        ASSERT_EQ(t.status, 200) << path;
        const json info = tile_info(s, t.body);
        ASSERT_TRUE(info.is_object()) << path << " does not decode (" << t.body.size() << " bytes)";
        EXPECT_GT(info.value("triangles", 0), 0) << path;
    }
}

// On disk: a terrain dir holds terrain.json and at most the base/layers its record names.
void expect_only_referenced_dirs(const Server& s) {
    std::error_code ec;
    auto allowed_by = [](const fs::path& dir, bool& parsed) {
        const json rec = json::parse(slurp(dir / "terrain.json"), nullptr, false);
        parsed = !rec.is_discarded();
        std::set<std::string> allowed = {"terrain.json"};
        if (!parsed) return allowed;
        if (rec.contains("base") && rec["base"].is_string()) allowed.insert("base-" + rec["base"].get<std::string>());
        for (const json& layer : rec.value("layers", json::array())) allowed.insert("layer-" + layer.value("layer", ""));
        return allowed;
    };
    for (const auto& d : fs::directory_iterator(s.data / "terrains", ec)) {
        bool parsed = false;
        std::set<std::string> allowed = allowed_by(d.path(), parsed);
        ASSERT_TRUE(parsed) << d.path() << ": terrain.json missing or not JSON";
        for (const auto& e : fs::directory_iterator(d.path())) {
            const std::string name = e.path().filename().string();
            // A build re-run after the restart writes a .tmp- dir, renames it to base-<id>, then
            // writes the record. Such an entry is work in progress, not an orphan, if it is gone or
            // referenced once that build ends; recovery has already swept what the crash left, so an
            // entry still unreferenced after 30 s is one it missed.
            const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
            while (!allowed.count(name) && fs::exists(e.path(), ec) && std::chrono::steady_clock::now() < deadline) {
                std::this_thread::sleep_for(std::chrono::milliseconds(20));
                allowed = allowed_by(d.path(), parsed);
            }
            EXPECT_TRUE(allowed.count(name) || !fs::exists(e.path(), ec)) << e.path() << " is not referenced by its record";
        }
    }
}

// Checks after a restart; `ready` collects every terrain seen ready (it must stay so).
void check_consistent(const Server& s, std::set<std::string>& ready) {
    const json list = s.get("/v1/terrains").json();
    ASSERT_TRUE(list.contains("terrains")) << list.dump();
    std::map<std::string, std::string> state;
    for (const json& t : list["terrains"]) state[t["id"]] = t["state"];
    for (const std::string& id : ready) EXPECT_EQ(state[id], "ready") << "terrain " << id << " was ready before the kill";
    for (const auto& [id, st] : state) {
        EXPECT_TRUE(st == "queued" || st == "building" || st == "ready" || st == "failed") << id << ": " << st;
        if (st == "ready" && !ready.count(id)) {
            expect_intact(s, id);  // tiles decoded once; a published build is immutable on disk
            ready.insert(id);
        } else if (st == "ready") {
            // Seen intact before; listed ready again (the final check decodes everything once more).
        } else {
            const Response layer = s.get("/v1/terrains/" + id + "/layer.json");
            if (layer.status == 200)  // finished between the listing and this request
                EXPECT_EQ(s.get("/v1/terrains/" + id).json().value("state", ""), "ready") << id;
            else
                EXPECT_EQ(layer.status, 409) << id << " is " << st << " but serves layer.json";
        }
    }
    expect_only_referenced_dirs(s);
}

int cycles() {
    const char* e = std::getenv("TERRAIN_CRASH_CYCLES");
    return e && *e ? std::atoi(e) : 20;
}

}  // namespace

TEST(CrashConsistency, KillNineAtRandomPointsOfUploadAndBuildCycles) {
    Server s({"--quiet"});
    ASSERT_TRUE(s.start());
    if (!s.pipeline_wired()) GTEST_SKIP() << "pipeline not wired";

    // Calibration: one uninterrupted build gives the span the kill points are drawn from.
    const auto t0 = std::chrono::steady_clock::now();
    const Response first = s.post_file(kQuery + "&name=calibration", TERRAIN_TEST_DATA "/luxembourg.asc");
    ASSERT_EQ(first.status, 202) << first.body;
    ASSERT_EQ(wait_job(s, first.json()["job"], 120).value("state", ""), "done");
    const double build_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::set<std::string> accepted = {first.json()["id"]}, ready;

    std::mt19937 rng(20261213);
    std::uniform_real_distribution<double> when(0.0, 1.3 * build_seconds);  // some kills land after the build
    const int n = cycles();
    int killed_before_202 = 0;
    for (int i = 0; i < n; ++i) {
        SCOPED_TRACE("cycle " + std::to_string(i));
        const double delay = when(rng);
        Response r;
        std::thread upload([&] { r = s.post_file(kQuery + "&name=cycle" + std::to_string(i), TERRAIN_TEST_DATA "/luxembourg.asc"); });
        std::this_thread::sleep_for(std::chrono::duration<double>(delay));
        s.kill9();
        upload.join();
        // A kill can also land between the 202's header and its body: the client then has no id.
        const json body = r.status == 202 ? r.json() : json();
        if (body.is_object() && body.contains("id") && body["id"].is_string()) accepted.insert(body["id"].get<std::string>());
        else ++killed_before_202;
        ASSERT_TRUE(s.start());
        check_consistent(s, ready);
        if (HasFatalFailure()) return;
    }
    std::printf("%d cycles, build %.2f s, %zu accepted, %d killed before the 202, %zu ready before the drain\n", n, build_seconds,
                accepted.size(), killed_before_202, ready.size());

    // Every accepted upload is still there; the queue drains to ready or failed, nothing else.
    const json list = s.get("/v1/terrains").json();
    std::map<std::string, std::string> job_of;
    for (const json& t : list["terrains"]) job_of[t["id"]] = t["job"].get<std::string>();
    for (const std::string& id : accepted) EXPECT_TRUE(job_of.count(id)) << "accepted terrain " << id << " was lost";
    int failed = 0;
    for (const auto& [id, job] : job_of) {
        const json j = wait_job(s, job, 30 + 3 * build_seconds);
        const std::string st = j.value("state", "");
        EXPECT_TRUE(st == "done" || st == "failed") << id << ": " << j.dump();
        if (st == "failed") {
            ++failed;
            EXPECT_TRUE(j["error"].is_string() && !j["error"].get<std::string>().empty()) << "failed without a message: " << j.dump();
        }
    }
    ready.clear();  // the final check decodes every ready terrain's tiles again
    check_consistent(s, ready);
    std::printf("after the drain: %zu ready, %d failed (interrupted too often)\n", ready.size(), failed);
    EXPECT_GE(ready.size(), 1u + (job_of.size() - 1) / 2) << "most builds should finish after a restart";
}

TEST(CrashConsistency, JobMemoryLimitFailsARasterBuildWithItsReason) {
    // luxembourg.asc has 4,608 posts with data (of 95 x 90): the estimate is 64 MiB + 4,608 KiB, above 66M.
    Server s({"--quiet", "--max-job-memory", "66M"});
    ASSERT_TRUE(s.start());
    if (!s.pipeline_wired()) GTEST_SKIP() << "pipeline not wired";
    const Response r = s.post_file(kQuery, TERRAIN_TEST_DATA "/luxembourg.asc");
    ASSERT_EQ(r.status, 202) << r.body;  // rasters are counted by GDAL in the build
    const json j = wait_job(s, r.json()["job"], 60);
    EXPECT_EQ(j.value("state", ""), "failed") << j.dump();
    const std::string error = j["error"].is_string() ? j["error"].get<std::string>() : "";
    EXPECT_NE(error.find("4608 points needs about 69 MiB"), std::string::npos) << error;
    EXPECT_NE(error.find("66 MiB per job (--max-job-memory)"), std::string::npos) << error;
}
