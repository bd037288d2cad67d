// `terrain-lod serve` as users and operators meet it: the real binary on a free port with a temp
// data dir, driven with curl. The bad-input table (each case its own test: its 4xx status, its
// problem+json body, and an unchanged data dir), kill -9 + restart of the storage, a graceful
// stop, and the whole user path on real sample data once the build pipeline is wired in.
#include <gtest/gtest.h>

#include <cstdlib>
#include <functional>

#include "server_harness.h"

using harness::Response;
using harness::Server;
using harness::listing;
using harness::shell_quote;
using harness::wait_job;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

const std::string kToken = "it-token";
const std::string kAuth = "-H 'Authorization: Bearer " + kToken + "' ";
const std::string kSomeId = "0123456789abcdef0123456789abcdef";  // well-formed, names nothing

Server* g_server = nullptr;

struct BadInput {
    const char* name;
    int status;
    const char* parameter;  // the problem's "parameter", "" = not checked
    std::function<Response(Server&)> send;
};

std::string truncated_las() { return harness::slurp(TERRAIN_SAMPLES "/Haystack_Rock.las").substr(0, 4000); }
std::string laz_like() {
    std::string las = harness::slurp(TERRAIN_TEST_DATA "/cgal_urban.las");
    las[104] = static_cast<char>(las[104] | 0x80);
    return las;
}
std::string garbage_las() {
    std::string g = "LASF";
    uint32_t x = 12345;
    for (int i = 0; i < 300; ++i) g += static_cast<char>((x = x * 1103515245 + 12345) >> 24);
    return g;
}

Response upload(Server& s, const std::string& query, const std::string& bytes, const std::string& auth = kAuth) {
    return s.post_file("/v1/terrains?" + query, s.write("body.bin", bytes), auth);
}
Response mesh(Server& s, const std::string& query) { return s.get("/v1/terrains/" + kSomeId + "/mesh?" + query); }

const std::vector<BadInput>& cases() {
    static const std::vector<BadInput> all = {
        {"EmptyBody", 400, "body", [](Server& s) { return upload(s, "format=las&name=x", ""); }},
        {"WrongFormat", 400, "format", [](Server& s) { return upload(s, "format=docx&name=x", "abc"); }},
        {"MissingFormat", 400, "format", [](Server& s) { return upload(s, "name=x", "abc"); }},
        {"GarbageLas", 400, "body", [](Server& s) { return upload(s, "format=las&name=x", garbage_las()); }},
        {"NotLasAtAll", 400, "body", [](Server& s) { return upload(s, "format=las", "PK\x03\x04 a zip, not a LAS"); }},
        {"TruncatedLas", 400, "body", [](Server& s) { return upload(s, "format=las", truncated_las()); }},
        {"LazIsUnsupported", 415, "body", [](Server& s) { return upload(s, "format=las", laz_like().substr(0, 4000)); }},
        {"BinaryXyz", 400, "body", [](Server& s) { return upload(s, "format=xyz&crs=EPSG:4326", std::string("1 2 3\n\0\0", 8)); }},
        {"BodyOverLimit", 413, "", [](Server& s) { return upload(s, "format=xyz&crs=EPSG:4326", std::string(100 * 1024, '7')); }},
        {"UnknownCrs", 400, "crs", [](Server& s) { return upload(s, "format=xyz&crs=EPSG:999999", "1 2 3\n4 5 6\n7 8 10\n"); }},
        {"GarbledCrs", 400, "crs", [](Server& s) { return upload(s, "format=xyz&crs=EPSG:43%2B%2B26", "1 2 3\n"); }},
        {"XyzWithoutCrs", 400, "crs", [](Server& s) { return upload(s, "format=xyz", "1 2 3\n"); }},
        {"NegativeTargetError", 400, "target_error",
         [](Server& s) { return upload(s, "format=xyz&crs=EPSG:4326&target_error=-1", "1 2 3\n"); }},
        {"NanTargetError", 400, "target_error",
         [](Server& s) { return upload(s, "format=xyz&crs=EPSG:4326&target_error=nan", "1 2 3\n"); }},
        {"UnknownQueryParameter", 400, "max_zom",
         [](Server& s) { return upload(s, "format=xyz&crs=EPSG:4326&max_zom=3", "1 2 3\n"); }},
        {"MissingToken", 401, "", [](Server& s) { return upload(s, "format=xyz&crs=EPSG:4326", "1 2 3\n", ""); }},
        {"WrongToken", 403, "",
         [](Server& s) { return upload(s, "format=xyz&crs=EPSG:4326", "1 2 3\n", "-H 'Authorization: Bearer nope' "); }},
        {"DeleteWithoutToken", 401, "", [](Server& s) { return s.curl("-X DELETE " + shell_quote(s.url("/v1/terrains/" + kSomeId))); }},
        {"BboxWestBeyondEast", 400, "bbox", [](Server& s) { return mesh(s, "bbox=2,0,1,1&max_error=1"); }},
        {"BboxSouthBeyondNorth", 400, "bbox", [](Server& s) { return mesh(s, "bbox=0,1,1,0&max_error=1"); }},
        {"LatitudeBeyond90", 400, "bbox", [](Server& s) { return mesh(s, "bbox=0,0,1,95&max_error=1"); }},
        {"LongitudeBeyond180", 400, "bbox", [](Server& s) { return mesh(s, "bbox=170,0,181,1&max_error=1"); }},
        {"BboxNotNumbers", 400, "bbox", [](Server& s) { return mesh(s, "bbox=a,b,c,d&max_error=1"); }},
        {"NegativeMaxError", 400, "max_error", [](Server& s) { return mesh(s, "bbox=0,0,1,1&max_error=-1"); }},
        {"NanMaxError", 400, "max_error", [](Server& s) { return mesh(s, "bbox=0,0,1,1&max_error=nan"); }},
        {"TileOutsideLevel", 404, "", [](Server& s) { return s.get("/v1/terrains/" + kSomeId + "/3/99/99.terrain"); }},
        {"TileLevelTooDeep", 404, "", [](Server& s) { return s.get("/v1/terrains/" + kSomeId + "/40/0/0.terrain"); }},
        {"TileNegativeX", 400, "x", [](Server& s) { return s.get("/v1/terrains/" + kSomeId + "/3/-1/0.terrain"); }},
        {"TileNonNumericZ", 400, "z", [](Server& s) { return s.get("/v1/terrains/" + kSomeId + "/z/0/0.terrain"); }},
        {"NonNumericTerrainId", 404, "terrain_id", [](Server& s) { return s.get("/v1/terrains/doesnotexist123/layer.json"); }},
        {"NonNumericJobId", 404, "job_id", [](Server& s) { return s.get("/v1/jobs/abc"); }},
        {"UnknownButWellFormedId", 404, "", [](Server& s) { return s.get("/v1/terrains/" + kSomeId); }},
        {"PathTraversalDots", 404, "", [](Server& s) { return s.get("/v1/terrains/../../etc/passwd/layer.json"); }},
        {"PathTraversalEncoded", 404, "", [](Server& s) { return s.get("/v1/terrains/%2e%2e%2f%2e%2e%2fetc%2fpasswd/layer.json"); }},
        {"PathTraversalEncodedSlash", 404, "", [](Server& s) { return s.get("/v1/terrains/..%2F..%2Fetc%2Fpasswd/layer.json"); }},
        {"PathTraversalInTile", 404, "", [](Server& s) { return s.get("/v1/terrains/%2e%2e/0/0/0.terrain"); }},
        {"RefinementBodyNotJson", 400, "",
         [](Server& s) {
             return s.curl("-X POST " + kAuth + "-H 'Content-Type: application/json' --data '{bbox' " +
                           shell_quote(s.url("/v1/terrains/" + kSomeId + "/refinements")));
         }},
        {"RefinementNegativeMaxError", 400, "max_error",
         [](Server& s) {
             return s.curl("-X POST " + kAuth + "--data '{\"bbox\":[0,0,1,1],\"max_error\":-1}' " +
                           shell_quote(s.url("/v1/terrains/" + kSomeId + "/refinements")));
         }},
    };
    return all;
}

// One server for the whole binary (started before the first test): the bad-input table runs on it,
// and the tests that need the pipeline ask it whether the pipeline is wired before starting their own.
class SharedServer : public ::testing::Environment {
public:
    void SetUp() override {
        g_server = new Server({"--token", kToken, "--max-upload", "64K", "--quiet"});
        ASSERT_TRUE(g_server->start()) << harness::slurp(g_server->work / "server.log");
    }
    void TearDown() override {
        delete g_server;
        g_server = nullptr;
    }
};
[[maybe_unused]] ::testing::Environment* const g_env = ::testing::AddGlobalTestEnvironment(new SharedServer);

bool pipeline_wired() { return g_server && g_server->pipeline_wired(); }

class BadInputTable : public ::testing::TestWithParam<size_t> {};

TEST_P(BadInputTable, AnsweredWithProblemJsonAndNothingStored) {
    ASSERT_NE(g_server, nullptr);
    const BadInput& c = cases()[GetParam()];
    const std::set<std::string> before = listing(g_server->data);
    const Response r = c.send(*g_server);
    EXPECT_EQ(r.status, c.status) << c.name << ": " << r.body;
    EXPECT_EQ(r.header("content-type"), "application/problem+json") << c.name;
    const json j = r.json();
    ASSERT_TRUE(j.is_object()) << c.name << ": " << r.body;
    EXPECT_EQ(j.value("status", 0), c.status);
    EXPECT_TRUE(j["type"].is_string() && j["title"].is_string() && j["detail"].is_string()) << r.body;
    EXPECT_FALSE(j.value("detail", "").empty());
    if (*c.parameter) {
        EXPECT_EQ(j.value("parameter", ""), c.parameter) << r.body;
    }
    EXPECT_EQ(listing(g_server->data), before) << c.name << " stored something";
}

INSTANTIATE_TEST_SUITE_P(Cases, BadInputTable, ::testing::Range<size_t>(0, cases().size()),
                         [](const ::testing::TestParamInfo<size_t>& info) { return std::string(cases()[info.param].name); });

// Every listed terrain is either ready and serves layer.json, or not ready and serves nothing.
void expect_nothing_half_built(const Server& s) {
    const json list = s.get("/v1/terrains").json();  // a named value: the loop must not iterate a dead temporary
    for (const json& t : list["terrains"]) {
        const Response layer = s.get("/v1/terrains/" + t["id"].get<std::string>() + "/layer.json");
        if (t["state"] == "ready") {
            EXPECT_EQ(layer.status, 200) << t.dump();
        } else if (layer.status == 200) {
            // The build finished between the listing and this request: it must be ready now.
            EXPECT_EQ(s.get("/v1/terrains/" + t["id"].get<std::string>()).json().value("state", ""), "ready") << t.dump();
        } else {
            EXPECT_EQ(layer.status, 409) << t.dump();
        }
    }
}

TEST(ServeRestart, KillNineDuringAnUploadKeepsWhatWasAccepted) {
    Server s({"--quiet"});
    ASSERT_TRUE(s.start());
    const Response ok = upload(s, "format=xyz&crs=EPSG:4326&name=accepted", "1 2 3\n4 5 6\n7 8 10\n", "");
    ASSERT_EQ(ok.status, 202) << ok.body;
    const std::string id = ok.json()["id"];
    wait_job(s, ok.json()["job"], 20);

    // A slow upload in flight (200 KB at 100 KB/s) when the server dies.
    const fs::path big = s.write("big.xyz", std::string(200 * 1024, '1'));
    const std::string cmd = "curl -s -o /dev/null --limit-rate 100K -X POST --data-binary @" + shell_quote(big.string()) + " " +
                            shell_quote(s.url("/v1/terrains?format=xyz&crs=EPSG:4326")) + " &";
    ASSERT_EQ(std::system(cmd.c_str()), 0);
    bool partial_seen = false;
    for (int i = 0; i < 100 && !partial_seen; ++i) {
        for (const auto& p : listing(s.data / "tmp")) partial_seen |= p.rfind("upload-", 0) == 0;
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    EXPECT_TRUE(partial_seen) << "the upload was not in flight";
    s.kill9();

    ASSERT_TRUE(s.start());
    const json list = s.get("/v1/terrains").json()["terrains"];
    ASSERT_EQ(list.size(), 1u) << list.dump();
    EXPECT_EQ(list[0]["id"], id);
    EXPECT_EQ(list[0]["name"], "accepted");
    EXPECT_TRUE(listing(s.data / "tmp").empty());
    EXPECT_EQ(listing(s.data / "uploads"), std::set<std::string>{id + ".upload"});
    expect_nothing_half_built(s);
}

TEST(ServeRestart, KillNineDuringABuildRerunsIt) {
    if (!pipeline_wired()) GTEST_SKIP() << "pipeline not wired: no build runs long enough to be interrupted";
    Server s({"--quiet"});
    ASSERT_TRUE(s.start());
    const Response ok = s.post_file("/v1/terrains?format=raster&crs=EPSG:4326", TERRAIN_TEST_DATA "/luxembourg.asc");
    ASSERT_EQ(ok.status, 202) << ok.body;
    for (int i = 0; i < 400 && s.get(ok.json()["job"]).json().value("state", "") == "queued"; ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    s.kill9();
    ASSERT_TRUE(s.start());
    expect_nothing_half_built(s);
    const json job = wait_job(s, ok.json()["job"], 240);
    EXPECT_EQ(job["state"], "done") << job.dump();
    expect_nothing_half_built(s);
}

TEST(ServeLifecycle, HealthReadinessMetricsAndGracefulStop) {
    Server s;
    ASSERT_TRUE(s.start());
    const Response ready = s.get("/readyz");
    EXPECT_EQ(ready.status, 200);
    EXPECT_TRUE(ready.json()["ready"].get<bool>());
    s.get("/v1/terrains");
    // A request is counted after its response is sent: poll briefly for the count to land.
    const std::string line = "terrain_http_requests_total{route=\"terrains\",method=\"GET\",status=\"200\"} 1";
    Response m;
    for (int i = 0; i < 40; ++i) {
        m = s.get("/metrics");
        if (m.body.find(line) != std::string::npos) break;
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    EXPECT_EQ(m.status, 200);
    EXPECT_NE(m.body.find(line), std::string::npos) << m.body;
    EXPECT_NE(m.body.find("terrain_jobs{state=\"running\"} 0"), std::string::npos);
    // CORS preflight as a browser sends it.
    const Response pre = s.curl("-X OPTIONS -H 'Origin: https://viewer.example' -H 'Access-Control-Request-Method: GET' " +
                                shell_quote(s.url("/v1/terrains/" + kSomeId + "/0/0/0.terrain")));
    EXPECT_EQ(pre.status, 204);
    EXPECT_EQ(pre.header("access-control-allow-origin"), "*");
    const int status = s.terminate();
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
    // One JSON line per request on stderr.
    const std::string log = harness::slurp(s.work / "server.log");
    EXPECT_NE(log.find("\"path\":\"/readyz\""), std::string::npos) << log;
    EXPECT_NE(log.find("\"route\":\"metrics\""), std::string::npos);
}

// The server's GLIBC_TUNABLES once it answers: what it re-executed itself with (same process id).
// glibc may split the value at its colons in place (NULs in /proc/PID/environ): read back as colons.
static std::string tunables_of(pid_t pid) {
    const std::string env = std::string(1, '\0') + harness::slurp("/proc/" + std::to_string(pid) + "/environ");
    const std::string key = std::string(1, '\0') + "GLIBC_TUNABLES=";
    const size_t at = env.find(key);
    if (at == std::string::npos) return "(unset)";
    std::string value;
    for (size_t i = at + key.size(); i < env.size(); ++i) {
        if (env[i] == '\0' && (i + 1 >= env.size() || env.compare(i + 1, 5, "glibc") != 0)) break;
        value += env[i] == '\0' ? ':' : env[i];
    }
    return value;
}

// terrain/mesh/huge_pages.h: started with no glibc tunables, the server runs with huge pages; a
// caller's own setting of them is kept.
TEST(ServeLifecycle, GivesItselfHugePagesUnlessTheCallerChose) {
    const char* saved = std::getenv("GLIBC_TUNABLES");
    const std::string before = saved ? saved : "";
    struct Case {
        const char* set;  // nullptr: unset
        const char* expect;
    };
    for (const Case c : {Case{nullptr, "glibc.malloc.hugetlb=1"},
                         Case{"glibc.malloc.arena_max=2", "glibc.malloc.arena_max=2:glibc.malloc.hugetlb=1"},
                         Case{"glibc.malloc.hugetlb=0", "glibc.malloc.hugetlb=0"}}) {
        if (c.set)
            ::setenv("GLIBC_TUNABLES", c.set, 1);
        else
            ::unsetenv("GLIBC_TUNABLES");
        Server s;
        const bool up = s.start();
        if (saved)
            ::setenv("GLIBC_TUNABLES", before.c_str(), 1);
        else
            ::unsetenv("GLIBC_TUNABLES");
        ASSERT_TRUE(up) << (c.set ? c.set : "unset");
        EXPECT_EQ(tunables_of(s.pid), c.expect) << (c.set ? c.set : "unset");
    }
}

// The user's whole path on real sample data; needs the build pipeline.
TEST(ServeUserPath, UploadBuildTilesMeshRefineDelete) {
    if (!pipeline_wired()) GTEST_SKIP() << "pipeline not wired";
    Server s({"--quiet"});
    ASSERT_TRUE(s.start());
    const Response up = s.post_file("/v1/terrains?format=raster&crs=EPSG:4326&name=lux", TERRAIN_TEST_DATA "/luxembourg.asc");
    ASSERT_EQ(up.status, 202) << up.body;
    const std::string id = up.json()["id"];
    const json job = wait_job(s, up.json()["job"], 240);
    ASSERT_EQ(job["state"], "done") << job.dump();
    const json t = s.get("/v1/terrains/" + id).json();
    ASSERT_EQ(t["bounds"].size(), 4u);
    // tests/data/luxembourg.asc: 95 x 90 cells of 30" from 5.7417 E, 49.4417 N (header), so the
    // grid spans 5.7417..6.5333 E, 49.4417..50.1917 N; its outer cells are nodata (the country's
    // outline), so the data bounds lie inside by a cell or two (0.0083 degrees each).
    const double grid[4] = {5.7417, 49.4417, 6.5333, 50.1917};
    for (int i = 0; i < 4; ++i) {
        const double b = t["bounds"][i].get<double>(), inward = i < 2 ? b - grid[i] : grid[i] - b;
        EXPECT_GE(inward, -1e-6) << "bounds[" << i << "] " << b << " outside the grid";
        EXPECT_LE(inward, 0.02) << "bounds[" << i << "] " << b;
    }
    const Response layer = s.get("/v1/terrains/" + id + "/layer.json");
    ASSERT_EQ(layer.status, 200);
    const json lj = layer.json();
    EXPECT_EQ(lj["format"], "quantized-mesh-1.0");
    // The first available tile of the deepest level: gzip bytes, ETag, 304.
    const json& deepest = lj["available"].back()[0];
    const std::string tile = "/v1/terrains/" + id + "/" + std::to_string(lj["available"].size() - 1) + "/" +
                             std::to_string(deepest["startX"].get<int>()) + "/" + std::to_string(deepest["startY"].get<int>()) +
                             ".terrain";
    const Response tr = s.get(tile, "-H 'Accept-Encoding: gzip' -H 'Accept: application/vnd.quantized-mesh'");
    ASSERT_EQ(tr.status, 200);
    ASSERT_GE(tr.body.size(), 2u);
    EXPECT_EQ(static_cast<unsigned char>(tr.body[0]), 0x1f);
    EXPECT_EQ(static_cast<unsigned char>(tr.body[1]), 0x8b);
    EXPECT_EQ(s.get(tile, "-H " + shell_quote("If-None-Match: " + tr.header("etag"))).status, 304);
    const Response m = s.get("/v1/terrains/" + id + "/mesh?bbox=6.10,49.80,6.16,49.84&max_error=0&format=json");
    ASSERT_EQ(m.status, 200) << m.body;
    EXPECT_FALSE(m.json()["vertices"].empty());
    const Response r = s.curl("-X POST --data '{\"bbox\":[6.10,49.80,6.16,49.84],\"max_error\":0}' " +
                              shell_quote(s.url("/v1/terrains/" + id + "/refinements")));
    ASSERT_EQ(r.status, 201) << r.body;
    EXPECT_NE(s.get("/v1/terrains/" + id + "/layer.json").json()["version"], lj["version"]);
    EXPECT_EQ(s.curl("-X DELETE " + shell_quote(s.url("/v1/terrains/" + id))).status, 204);
    EXPECT_EQ(s.get("/v1/terrains/" + id).status, 404);
}

}  // namespace
