// The HTTP layer against a scripted Backend: status codes, problem+json bodies, auth, CORS,
// conditional GETs, gzip handling and metrics, through a real cpp-httplib server and client.
#include <gtest/gtest.h>
#include <httplib.h>
#include <zlib.h>

#include <thread>

#include "api/problem.h"
#include "api/routes.h"
#include "api/validate.h"

using namespace terrain::api;
using nlohmann::json;

static std::string gzip(const std::string& s) {
    z_stream zs{};
    deflateInit2(&zs, 6, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY);
    std::string out(deflateBound(&zs, s.size()) + 32, '\0');
    zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(s.data()));
    zs.avail_in = static_cast<uInt>(s.size());
    zs.next_out = reinterpret_cast<Bytef*>(out.data());
    zs.avail_out = static_cast<uInt>(out.size());
    deflate(&zs, Z_FINISH);
    out.resize(zs.total_out);
    deflateEnd(&zs);
    return out;
}

const std::string kId = "0123456789abcdef0123456789abcdef";

// Records what reached it; answers with fixed documents.
struct ScriptedBackend : Backend {
    std::string uploaded;
    int uploads = 0, refinements = 0;
    BuildOptions last_options;
    struct Up : Upload {
        ScriptedBackend& b;
        explicit Up(ScriptedBackend& s) : b(s) {}
        bool write(const char* d, size_t n) override {
            b.uploaded.append(d, n);
            return true;
        }
        json finish() override {
            ++b.uploads;
            return {{"id", kId}, {"job", "/v1/jobs/" + kId}};
        }
    };
    std::unique_ptr<Upload> begin_upload(const BuildOptions& o) override {
        last_options = o;
        return std::make_unique<Up>(*this);
    }
    json job(const std::string& id) override { return {{"id", id}, {"state", "running"}}; }
    json cancel_job(const std::string& id) override { return {{"id", id}, {"state", "cancelled"}}; }
    json list_terrains() override { return {{"terrains", json::array()}}; }
    json terrain(const std::string& id) override {
        if (id != kId) throw not_found("no terrain " + id);
        return {{"id", id}};
    }
    void delete_terrain(const std::string&) override {}
    json layer_json(const std::string&, std::string& etag) override {
        etag = "\"layer-1\"";
        return {{"format", "quantized-mesh-1.0"}};
    }
    TileResponse tile(const std::string&, const TileId& t, const std::set<std::string>& ext, const std::string& v) override {
        TileResponse r;
        r.body = gzip("tile " + std::to_string(t.z) + "/" + std::to_string(t.x) + "/" + std::to_string(t.y) + " ext " +
                      extensions_key(ext));
        r.etag = "\"t-" + std::to_string(t.z) + "\"";
        r.current_version = v == "7";
        return r;
    }
    MeshResponse mesh(const std::string&, const MeshQuery& q) override {
        return {"application/json", json({{"max_error", q.max_error}}).dump()};
    }
    json add_refinement(const std::string&, const RefineQuery& q) override {
        ++refinements;
        return {{"id", kId}, {"max_error", q.max_error}};
    }
    json list_refinements(const std::string&) override { return {{"refinements", json::array()}}; }
    json delete_refinement(const std::string&, const std::string& r) override { return {{"id", r}}; }
    json readiness() override { return {{"ready", true}}; }
    std::string metrics_text() override { return "terrain_jobs{state=\"queued\"} 0\n"; }
};

class Routes : public ::testing::Test {
protected:
    ScriptedBackend backend;
    Metrics metrics;
    httplib::Server server;
    std::thread thread;
    int port = 0;

    void start(RouteConfig cfg) {
        cfg.log = nullptr;
        server.set_tcp_nodelay(true);
        server.set_keep_alive_timeout(1);
        install_routes(server, backend, metrics, cfg);
        port = server.bind_to_any_port("127.0.0.1");
        thread = std::thread([this] { server.listen_after_bind(); });
        while (!server.is_running()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    void TearDown() override {
        server.stop();
        if (thread.joinable()) thread.join();
    }
    httplib::Client client() {
        httplib::Client c("127.0.0.1", port);
        c.set_decompress(false);
        return c;
    }
    static void expect_problem(const httplib::Result& r, int status, const std::string& parameter = "") {
        ASSERT_TRUE(r) << "no response";
        EXPECT_EQ(r->status, status) << r->body;
        EXPECT_EQ(r->get_header_value("Content-Type"), kProblemContentType);
        const json j = json::parse(r->body);
        EXPECT_EQ(j["status"], status);
        EXPECT_TRUE(j["type"].is_string() && j["title"].is_string() && j["detail"].is_string()) << r->body;
        if (!parameter.empty()) {
            EXPECT_EQ(j.value("parameter", ""), parameter) << r->body;
        }
    }
};

TEST_F(Routes, UnknownRoutesAndBadIdsAreProblemJson) {
    start({});
    auto c = client();
    expect_problem(c.Get("/nope"), 404);
    expect_problem(c.Get("/v1/terrains/doesnotexist123/layer.json"), 404, "terrain_id");
    expect_problem(c.Get("/v1/terrains/..%2F..%2Fetc%2Fpasswd/layer.json"), 404);
    expect_problem(c.Get("/v1/terrains/%2e%2e/layer.json"), 404);
    expect_problem(c.Get("/v1/jobs/12345"), 404, "job_id");
    expect_problem(c.Get("/v1/terrains/" + kId + "/3/99/99.terrain"), 404);
    expect_problem(c.Get("/v1/terrains/" + kId + "/a/0/0.terrain"), 400, "z");
    expect_problem(c.Get("/v1/terrains/" + kId + "/1/-1/0.terrain"), 400, "x");
    // The backend's own not-found goes through the same path.
    expect_problem(c.Get("/v1/terrains/ffffffffffffffffffffffffffffffff"), 404);
}

TEST_F(Routes, UploadStreamsTheBodyAndValidatesFirst) {
    start({});
    auto c = client();
    auto r = c.Post("/v1/terrains?format=las&name=rock&target_error=0.5", std::string("LASF1234"), "application/octet-stream");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 202);
    EXPECT_EQ(json::parse(r->body)["job"], "/v1/jobs/" + kId);
    EXPECT_EQ(r->get_header_value("Location"), "/v1/terrains/" + kId);
    EXPECT_EQ(backend.uploaded, "LASF1234");
    EXPECT_DOUBLE_EQ(backend.last_options.target_error, 0.5);

    expect_problem(c.Post("/v1/terrains?format=docx", std::string("abc"), "application/octet-stream"), 400, "format");
    expect_problem(c.Post("/v1/terrains?format=las", std::string(), "application/octet-stream"), 400, "body");
    expect_problem(c.Post("/v1/terrains?format=las&crs=EPSG:abc", std::string("x"), "application/octet-stream"), 400, "crs");
    EXPECT_EQ(backend.uploads, 1);  // none of the bad ones reached the backend's finish()
    // The same keep-alive client still works after rejected bodies were drained.
    auto ok = c.Get("/healthz");
    ASSERT_TRUE(ok);
    EXPECT_EQ(ok->status, 200);
}

TEST_F(Routes, BodyOverTheLimitIs413) {
    RouteConfig cfg;
    cfg.max_upload_bytes = 1000;
    start(cfg);
    auto c = client();
    expect_problem(c.Post("/v1/terrains?format=xyz&crs=EPSG:4326", std::string(5000, '1'), "application/octet-stream"), 413);
    EXPECT_EQ(backend.uploads, 0);
}

TEST_F(Routes, WritesNeedTheTokenReadsDoNot) {
    RouteConfig cfg;
    cfg.token = "s3cret";
    start(cfg);
    auto c = client();
    auto missing = c.Post("/v1/terrains?format=las", std::string("LASF"), "application/octet-stream");
    expect_problem(missing, 401);
    EXPECT_NE(missing->get_header_value("WWW-Authenticate").find("Bearer"), std::string::npos);
    httplib::Headers wrong = {{"Authorization", "Bearer nope"}};
    expect_problem(c.Post("/v1/terrains?format=las", wrong, std::string("LASF"), "application/octet-stream"), 403);
    expect_problem(c.Delete("/v1/terrains/" + kId, wrong), 403);
    expect_problem(c.Delete("/v1/jobs/" + kId), 401);
    expect_problem(c.Post("/v1/terrains/" + kId + "/refinements", std::string(R"({"bbox":[0,0,1,1],"max_error":0})"),
                          "application/json"),
                   401);
    EXPECT_EQ(backend.uploads, 0);
    EXPECT_EQ(backend.refinements, 0);
    httplib::Headers right = {{"Authorization", "Bearer s3cret"}};
    auto ok = c.Post("/v1/terrains?format=las", right, std::string("LASF"), "application/octet-stream");
    ASSERT_TRUE(ok);
    EXPECT_EQ(ok->status, 202);
    auto read = c.Get("/v1/terrains/" + kId);
    ASSERT_TRUE(read);
    EXPECT_EQ(read->status, 200);
}

TEST_F(Routes, TilesCarryEncodingCorsEtagAndAnswer304) {
    start({});
    auto c = client();
    const httplib::Headers h = {{"Accept", "application/vnd.quantized-mesh;extensions=octvertexnormals-metadata"},
                                {"Accept-Encoding", "gzip"},
                                {"Origin", "https://viewer.example"}};
    auto r = c.Get("/v1/terrains/" + kId + "/2/5/3.terrain?v=7", h);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 200);
    EXPECT_EQ(r->get_header_value("Content-Encoding"), "gzip");
    EXPECT_EQ(r->get_header_value("Content-Type"), "application/vnd.quantized-mesh");
    EXPECT_EQ(r->get_header_value("Access-Control-Allow-Origin"), "*");
    EXPECT_EQ(r->get_header_value("ETag"), "\"t-2\"");
    EXPECT_NE(r->get_header_value("Cache-Control").find("max-age"), std::string::npos);
    EXPECT_EQ(gunzip(r->body), "tile 2/5/3 ext metadata-octvertexnormals");

    httplib::Headers cond = h;
    cond.emplace("If-None-Match", "\"other\", \"t-2\"");
    auto not_modified = c.Get("/v1/terrains/" + kId + "/2/5/3.terrain?v=7", cond);
    ASSERT_TRUE(not_modified);
    EXPECT_EQ(not_modified->status, 304);
    EXPECT_TRUE(not_modified->body.empty());

    // A tile URL without the current version must be revalidated.
    auto stale = c.Get("/v1/terrains/" + kId + "/2/5/3.terrain", h);
    EXPECT_EQ(stale->get_header_value("Cache-Control"), "no-cache");
    // A client that does not take gzip gets the plain bytes.
    auto plain = c.Get("/v1/terrains/" + kId + "/0/1/0.terrain", {{"Accept-Encoding", "identity"}});
    ASSERT_TRUE(plain);
    EXPECT_EQ(plain->get_header_value("Content-Encoding"), "");
    EXPECT_EQ(plain->body, "tile 0/1/0 ext ");
}

TEST_F(Routes, PreflightAndOriginList) {
    RouteConfig cfg;
    cfg.cors_origins = {"https://maps.example"};
    start(cfg);
    auto c = client();
    auto pre = c.Options("/v1/terrains/" + kId + "/0/0/0.terrain",
                         {{"Origin", "https://maps.example"}, {"Access-Control-Request-Method", "GET"}});
    ASSERT_TRUE(pre);
    EXPECT_EQ(pre->status, 204);
    EXPECT_EQ(pre->get_header_value("Access-Control-Allow-Origin"), "https://maps.example");
    EXPECT_NE(pre->get_header_value("Access-Control-Allow-Methods").find("GET"), std::string::npos);
    auto other = c.Get("/v1/terrains/" + kId, {{"Origin", "https://evil.example"}});
    EXPECT_EQ(other->get_header_value("Access-Control-Allow-Origin"), "");
}

TEST_F(Routes, MeshAndRefinementValidationBeforeTheBackend) {
    start({});
    auto c = client();
    const std::string base = "/v1/terrains/" + kId;
    expect_problem(c.Get(base + "/mesh?bbox=0,1,1,0&max_error=1"), 400, "bbox");
    expect_problem(c.Get(base + "/mesh?bbox=0,0,1,95&max_error=1"), 400, "bbox");
    expect_problem(c.Get(base + "/mesh?bbox=0,0,1,1&max_error=-1"), 400, "max_error");
    expect_problem(c.Get(base + "/mesh?bbox=0,0,1,1&max_error=nan"), 400, "max_error");
    expect_problem(c.Get(base + "/mesh?bbox=a,b,c,d&max_error=1"), 400, "bbox");
    auto ok = c.Get(base + "/mesh?bbox=0,0,1,1&max_error=0.5");
    ASSERT_TRUE(ok);
    EXPECT_EQ(ok->status, 200);
    EXPECT_DOUBLE_EQ(json::parse(ok->body)["max_error"].get<double>(), 0.5);
    expect_problem(c.Post(base + "/refinements", std::string("{bbox"), "application/json"), 400);
    EXPECT_EQ(backend.refinements, 0);
    auto made = c.Post(base + "/refinements", std::string(R"({"bbox":[0,0,1,1],"max_error":0})"), "application/json");
    ASSERT_TRUE(made);
    EXPECT_EQ(made->status, 201);
    EXPECT_EQ(made->get_header_value("Location"), base + "/refinements/" + kId);
}

TEST_F(Routes, MetricsCountRequestsByRouteAndStatus) {
    start({});
    auto c = client();
    // One keep-alive connection: the server counts a request after sending its response, so only
    // on the same connection is the count sure to be in before the next request is read.
    c.set_keep_alive(true);
    c.Get("/v1/terrains/" + kId + "/0/0/0.terrain");
    c.Get("/v1/terrains/" + kId + "/0/0/0.terrain");
    c.Get("/nope");
    auto m = c.Get("/metrics");
    ASSERT_TRUE(m);
    EXPECT_NE(m->body.find("terrain_http_requests_total{route=\"tile\",method=\"GET\",status=\"200\"} 2"), std::string::npos)
        << m->body;
    EXPECT_NE(m->body.find("terrain_http_requests_total{route=\"unmatched\",method=\"GET\",status=\"404\"} 1"), std::string::npos);
    EXPECT_NE(m->body.find("terrain_tiles_served_total 2"), std::string::npos);
    EXPECT_NE(m->body.find("terrain_http_request_duration_seconds_count{route=\"tile\"} 2"), std::string::npos);
    EXPECT_NE(m->body.find("terrain_jobs{state=\"queued\"} 0"), std::string::npos);
}
