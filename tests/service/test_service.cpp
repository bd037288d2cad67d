// The service end to end in one process: HttpServer + Service on a temp data dir, driven by an
// HTTP client, with a scripted pipeline. The test BuildFn writes a real-looking layout (a
// layer.json and gzip "tiles" whose bytes are made up: these fake tiles exist only in these
// service unit tests); the real pipeline is covered by its own modules' tests.
#include <gtest/gtest.h>
#include <httplib.h>

#include <thread>

#include "api/routes.h"
#include "api/problem.h"
#include "api/upload_probe.h"
#include "api/validate.h"
#include "service/http_server.h"
#include "service/service.h"
#include "test_util.h"

using namespace terrain::service;
using namespace test_util;
using nlohmann::json;

namespace {

// The geographic pyramid: level z tiles are 180/2^z degrees square.
terrain::api::Bbox tile_box(int z, int x, int y) {
    const double size = 180.0 / (1 << z);
    return {-180 + x * size, -90 + y * size, -180 + (x + 1) * size, -90 + (y + 1) * size};
}

std::string fake_tile(const std::string& what) { return gzip("fake tile: " + what); }

void write_layout(const std::string& dir, int levels) {
    json available = json::array();
    for (int z = 0; z < levels; ++z) {
        available.push_back(json::array({{{"startX", 0}, {"endX", (2 << z) - 1}, {"startY", 0}, {"endY", (1 << z) - 1}}}));
        for (int x = 0; x < (2 << z); ++x)
            for (int y = 0; y < (1 << z); ++y)
                write(dir + "/" + std::to_string(z) + "/" + std::to_string(x) + "/" + std::to_string(y) + ".terrain",
                      fake_tile("base " + std::to_string(z) + "/" + std::to_string(x) + "/" + std::to_string(y)));
    }
    write(dir + "/layer.json", json({{"tilejson", "2.1.0"}, {"format", "quantized-mesh-1.0"}, {"scheme", "tms"},
                                     {"projection", "EPSG:4326"}, {"available", available}, {"extensions", json::array()}})
                                   .dump());
}

struct Fixture {
    std::atomic<bool> block{false};    // the build waits while true (for cancel / restart tests)
    std::atomic<int> builds{0};
    std::atomic<bool> in_build{false};

    Pipeline pipeline() {
        Pipeline p;
        p.build = [this](BuildContext& ctx) {
            ++builds;
            in_build = true;
            ctx.report("ingest", 0.1);
            while (block && !ctx.cancelled) std::this_thread::sleep_for(std::chrono::milliseconds(1));
            in_build = false;
            if (ctx.cancelled) throw JobCancelled();
            ctx.report("triangulate", 0.3);
            ctx.report("tile", 0.8);
            write_layout(ctx.out_dir, 2);
            BuildSummary s;
            s.bounds = {-170, -80, 170, 80};
            s.crs = ctx.options.crs;
            s.input_points = 3;
            s.vertices = 3;
            s.triangles = 1;
            s.max_zoom = 1;
            s.measured_error = 0.5;
            return s;
        };
        p.ops.validate_crs = validate_crs_with_proj;
        p.ops.probe_upload = terrain::api::probe_upload;
        p.ops.mesh = [](const TerrainView& v, const terrain::api::MeshQuery& q) {
            return terrain::api::MeshResponse{"application/json",
                                              json({{"terrain", v.id}, {"max_error", q.max_error}, {"vertices", json::array()}}).dump()};
        };
        // Writes every level-1 tile touching the newest box, labelled with all active refinements,
        // and a layer.json with one more level.
        p.ops.refine = [](const RefineContext& ctx) {
            std::string label = "refined";
            for (const Refinement& r : ctx.refinements) label.append(" ").append(r.id, 0, 6);
            const terrain::api::Bbox box = ctx.refinements.back().bbox;
            for (int x = 0; x < 4; ++x)
                for (int y = 0; y < 2; ++y) {
                    if (!tile_box(1, x, y).intersects(box)) continue;
                    write(ctx.out_dir + "/1/" + std::to_string(x) + "/" + std::to_string(y) + ".terrain",
                          fake_tile(label + " 1/" + std::to_string(x) + "/" + std::to_string(y)));
                }
            json layer = json::parse(read(*ctx.terrain.find("layer.json")));
            layer["available"].push_back(json::array({{{"startX", 0}, {"endX", 0}, {"startY", 0}, {"endY", 0}}}));
            write(ctx.out_dir + "/layer.json", layer.dump());
        };
        return p;
    }
};

class ServiceTest : public ::testing::Test {
protected:
    TempDir dir{"svc"};
    Fixture fx;
    std::unique_ptr<Service> service;
    std::unique_ptr<HttpServer> http;
    int port = 0;

    void start(Pipeline p, const std::string& token = "") {
        service = std::make_unique<Service>(dir.str(), std::move(p));
        HttpOptions o;
        o.idle_timeout = 1;
        o.threads = 4;
        o.routes.log = nullptr;
        o.routes.token = token;
        o.routes.max_upload_bytes = 64 * 1024;
        http = std::make_unique<HttpServer>(*service, o);
        port = http->start();
    }
    void stop() {
        http.reset();
        service.reset();
    }
    void TearDown() override { stop(); }

    httplib::Client client() {
        httplib::Client c("127.0.0.1", port);
        c.set_decompress(false);
        return c;
    }
    json get_json(const std::string& path, int want = 200) {
        auto r = client().Get(path);
        EXPECT_TRUE(r);
        if (!r) return {};
        EXPECT_EQ(r->status, want) << path << ": " << r->body;
        return json::parse(r->body);
    }
    json upload(const std::string& query, const std::string& body, int want = 202) {
        auto r = client().Post("/v1/terrains?" + query, body, "application/octet-stream");
        EXPECT_TRUE(r);
        if (!r) return {};
        EXPECT_EQ(r->status, want) << r->body;
        return json::parse(r->body);
    }
    json wait_job(const std::string& job_url) {
        json j;
        for (int i = 0; i < 2000; ++i) {
            j = get_json(job_url);
            const std::string s = j.value("state", "");
            if (s != "queued" && s != "running") break;
            std::this_thread::sleep_for(std::chrono::milliseconds(5));
        }
        return j;
    }
    httplib::Result tile(const std::string& tid, int z, int x, int y, const std::string& extra = "") {
        return client().Get("/v1/terrains/" + tid + "/" + std::to_string(z) + "/" + std::to_string(x) + "/" + std::to_string(y) +
                                ".terrain" + extra,
                            {{"Accept-Encoding", "gzip"}});
    }
};

const std::string kXyz = "1 2 3\n4 5 6\n7 8 10\n";

TEST_F(ServiceTest, UploadBuildServeRefineDelete) {
    start(fx.pipeline());
    const json accepted = upload("format=xyz&crs=EPSG:4326&name=tiny&target_error=2", kXyz);
    const std::string tid = accepted["id"];
    const json job = wait_job(accepted["job"]);
    ASSERT_EQ(job["state"], "done") << job.dump();
    EXPECT_EQ(job["progress"], 1.0);
    EXPECT_EQ(job["stage_seconds"].size(), 3u);

    const json t = get_json("/v1/terrains/" + tid);
    EXPECT_EQ(t["state"], "ready");
    EXPECT_EQ(t["bounds"], json::array({-170, -80, 170, 80}));
    EXPECT_EQ(t["name"], "tiny");
    EXPECT_EQ(t["version"], 1);
    EXPECT_EQ(get_json("/v1/terrains")["terrains"][0]["id"], tid);

    const json layer = get_json("/v1/terrains/" + tid + "/layer.json");
    EXPECT_EQ(layer["version"], "1.0.1");
    EXPECT_EQ(layer["tiles"][0], "{z}/{x}/{y}.terrain?v={version}");
    EXPECT_EQ(layer["available"].size(), 2u);

    // Tiles: stored gzip bytes, a strong ETag, 304 on revalidation, long caching for the versioned URL.
    auto t0 = tile(tid, 1, 0, 0, "?v=1.0.1");
    ASSERT_TRUE(t0);
    EXPECT_EQ(t0->status, 200);
    EXPECT_EQ(t0->body, fake_tile("base 1/0/0"));
    EXPECT_EQ(t0->get_header_value("Content-Encoding"), "gzip");
    EXPECT_NE(t0->get_header_value("Cache-Control").find("immutable"), std::string::npos);
    const std::string etag = t0->get_header_value("ETag");
    ASSERT_FALSE(etag.empty());
    auto again = client().Get("/v1/terrains/" + tid + "/1/0/0.terrain", {{"If-None-Match", etag}});
    EXPECT_EQ(again->status, 304);
    auto far_before = tile(tid, 1, 3, 1);
    EXPECT_EQ(tile(tid, 2, 0, 0)->status, 404);  // inside the pyramid, not built
    EXPECT_EQ(tile(tid, 1, 4, 0)->status, 404);  // outside level 1

    // /mesh dispatches to the pipeline after validation.
    const json m = get_json("/v1/terrains/" + tid + "/mesh?bbox=-10,-10,10,10&max_error=0");
    EXPECT_EQ(m["terrain"], tid);
    get_json("/v1/terrains/" + tid + "/mesh?bbox=175,85,179,89&max_error=0", 400);  // outside the terrain

    // A refinement inside tile 1/0/0: only that tile changes; the version grows.
    auto posted = client().Post("/v1/terrains/" + tid + "/refinements", R"({"bbox":[-170,-80,-100,-10],"max_error":0})",
                                "application/json");
    ASSERT_EQ(posted->status, 201) << posted->body;
    const std::string rid = json::parse(posted->body)["id"];
    client().Post("/v1/terrains/" + tid + "/refinements", R"({"bbox":[-170,-80,-100,-10],"max_error":5})", "application/json");
    EXPECT_EQ(get_json("/v1/terrains/" + tid + "/layer.json")["version"], "1.0.2");
    EXPECT_EQ(get_json("/v1/terrains/" + tid + "/layer.json")["available"].size(), 3u);
    auto t1 = tile(tid, 1, 0, 0);
    EXPECT_EQ(t1->body, fake_tile("refined " + rid.substr(0, 6) + " 1/0/0"));
    EXPECT_NE(t1->get_header_value("ETag"), etag);
    auto far_after = tile(tid, 1, 3, 1);
    EXPECT_EQ(far_after->body, far_before->body);
    EXPECT_EQ(far_after->get_header_value("ETag"), far_before->get_header_value("ETag"));
    EXPECT_EQ(get_json("/v1/terrains/" + tid + "/refinements")["refinements"].size(), 1u);

    // A second, overlapping refinement, then removing the first: the second is cut again without it.
    auto second = client().Post("/v1/terrains/" + tid + "/refinements", R"({"bbox":[-120,-50,-60,-20],"max_error":0.5})",
                                "application/json");
    ASSERT_EQ(second->status, 201);
    const std::string rid2 = json::parse(second->body)["id"];
    EXPECT_EQ(tile(tid, 1, 0, 0)->body, fake_tile("refined " + rid.substr(0, 6) + " " + rid2.substr(0, 6) + " 1/0/0"));
    auto removed = client().Delete("/v1/terrains/" + tid + "/refinements/" + rid);
    ASSERT_EQ(removed->status, 200) << removed->body;
    EXPECT_EQ(get_json("/v1/terrains/" + tid + "/layer.json")["version"], "1.0.4");
    EXPECT_EQ(tile(tid, 1, 0, 0)->body, fake_tile("refined " + rid2.substr(0, 6) + " 1/0/0"));
    EXPECT_EQ(tile(tid, 1, 1, 0)->body, fake_tile("refined " + rid2.substr(0, 6) + " 1/1/0"));
    client().Delete("/v1/terrains/" + tid + "/refinements/" + rid2);
    EXPECT_EQ(tile(tid, 1, 0, 0)->body, fake_tile("base 1/0/0"));
    EXPECT_EQ(client().Delete("/v1/terrains/" + tid + "/refinements/" + rid2)->status, 404);
    // Only the current overlays are on disk.
    int layers = 0;
    for (const auto& p : listing(dir.path / "terrains" / tid))
        if (p.find("layer-") == 0 && p.find('/') == std::string::npos) ++layers;
    EXPECT_EQ(layers, 0);

    // Delete: gone from the API and from the disk.
    EXPECT_EQ(client().Delete("/v1/terrains/" + tid)->status, 204);
    get_json("/v1/terrains/" + tid, 404);
    EXPECT_EQ(tile(tid, 1, 0, 0)->status, 404);
    EXPECT_FALSE(fs::exists(dir.path / "terrains" / tid));
    EXPECT_FALSE(fs::exists(dir.path / "uploads" / (tid + ".upload")));
    EXPECT_TRUE(get_json("/v1/terrains")["terrains"].empty());
}

TEST_F(ServiceTest, BadInputsStoreNothing) {
    start(fx.pipeline(), "tok");
    const httplib::Headers auth = {{"Authorization", "Bearer tok"}};
    const std::set<std::string> before = listing(dir.path);
    struct Case {
        const char* name;
        std::string query, body;
        httplib::Headers headers;
        int status;
    } cases[] = {
        {"empty body", "format=las", "", auth, 400},
        {"wrong format", "format=docx", "abc", auth, 400},
        {"garbage LAS", "format=las", "LASF" + std::string(300, '\x7f'), auth, 400},
        {"LAS signature mismatch", "format=las", "PK\x03\x04zip", auth, 400},
        {"unknown CRS", "format=xyz&crs=EPSG:999999", kXyz, auth, 400},
        {"garbled CRS", "format=xyz&crs=EPSG:43x6", kXyz, auth, 400},
        {"vertical CRS first", "format=xyz&crs=EPSG:5703", kXyz, auth, 400},
        {"negative target_error", "format=xyz&crs=EPSG:4326&target_error=-1", kXyz, auth, 400},
        {"NaN target_error", "format=xyz&crs=EPSG:4326&target_error=nan", kXyz, auth, 400},
        {"over the limit", "format=xyz&crs=EPSG:4326", std::string(70 * 1024, '1'), auth, 413},
        {"no token", "format=xyz&crs=EPSG:4326", kXyz, {}, 401},
        {"wrong token", "format=xyz&crs=EPSG:4326", kXyz, {{"Authorization", "Bearer nope"}}, 403},
    };
    for (const Case& c : cases) {
        auto r = client().Post("/v1/terrains?" + c.query, c.headers, c.body, "application/octet-stream");
        ASSERT_TRUE(r) << c.name;
        EXPECT_EQ(r->status, c.status) << c.name << ": " << r->body;
        EXPECT_EQ(r->get_header_value("Content-Type"), "application/problem+json") << c.name;
        EXPECT_EQ(listing(dir.path), before) << c.name;
    }
    EXPECT_EQ(fx.builds, 0);
}

TEST_F(ServiceTest, NotReadyTerrainsServeNothing) {
    fx.block = true;
    start(fx.pipeline());
    const json accepted = upload("format=xyz&crs=EPSG:4326", kXyz);
    const std::string tid = accepted["id"];
    while (!fx.in_build) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    EXPECT_EQ(get_json("/v1/terrains/" + tid)["state"], "building");
    get_json("/v1/terrains/" + tid + "/layer.json", 409);
    EXPECT_EQ(tile(tid, 0, 0, 0)->status, 409);
    get_json("/v1/terrains/" + tid + "/mesh?bbox=0,0,1,1&max_error=1", 409);
    // Cancel: the build stops, the terrain is marked cancelled, no output is published.
    auto c = client().Delete(accepted["job"].get<std::string>());
    ASSERT_EQ(c->status, 200) << c->body;
    EXPECT_EQ(wait_job(accepted["job"])["state"], "cancelled");
    EXPECT_EQ(get_json("/v1/terrains/" + tid)["state"], "cancelled");
    for (const auto& p : listing(dir.path)) EXPECT_EQ(p.find("base-"), std::string::npos) << p;
    EXPECT_TRUE(listing(dir.path / "tmp").empty());
}

TEST_F(ServiceTest, WithoutThePipelineJobsFailClearlyAndOpsAnswer503) {
    Pipeline p;  // nothing wired, as default_pipeline() is until the pipeline lands
    p.ops.validate_crs = validate_crs_with_proj;
    start(p);
    EXPECT_EQ(get_json("/readyz")["pipeline"], false);
    const json accepted = upload("format=xyz&crs=EPSG:4326", kXyz);
    const json job = wait_job(accepted["job"]);
    EXPECT_EQ(job["state"], "failed");
    EXPECT_NE(job["error"].get<std::string>().find("not wired"), std::string::npos);
    EXPECT_EQ(get_json("/v1/terrains/" + accepted["id"].get<std::string>())["state"], "failed");
}

TEST_F(ServiceTest, RestartServesBuiltTerrainsAndRerunsInterruptedBuilds) {
    start(fx.pipeline());
    const json built = upload("format=xyz&crs=EPSG:4326", kXyz);
    ASSERT_EQ(wait_job(built["job"])["state"], "done");
    const std::string tile_before = tile(built["id"], 1, 2, 1)->body;
    fx.block = true;
    const json interrupted = upload("format=xyz&crs=EPSG:4326", kXyz);
    while (!fx.in_build) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    stop();  // the running build is interrupted

    fx.block = false;
    start(fx.pipeline());
    EXPECT_EQ(tile(built["id"], 1, 2, 1)->body, tile_before);
    const json rerun = wait_job(interrupted["job"]);
    EXPECT_EQ(rerun["state"], "done") << rerun.dump();
    EXPECT_EQ(get_json("/v1/terrains/" + interrupted["id"].get<std::string>())["state"], "ready");
    EXPECT_EQ(get_json("/v1/terrains")["terrains"].size(), 2u);
}

TEST_F(ServiceTest, MetricsCountJobsAndTiles) {
    start(fx.pipeline());
    const json accepted = upload("format=xyz&crs=EPSG:4326", kXyz);
    wait_job(accepted["job"]);
    // One keep-alive connection: requests are counted after their response is sent.
    auto c = client();
    c.set_keep_alive(true);
    const std::string path = "/v1/terrains/" + accepted["id"].get<std::string>() + "/0/0/0.terrain";
    c.Get(path);
    c.Get(path);
    auto m = c.Get("/metrics");
    EXPECT_NE(m->body.find("terrain_jobs{state=\"done\"} 1"), std::string::npos) << m->body;
    EXPECT_NE(m->body.find("terrain_tiles_served_total 2"), std::string::npos);
    EXPECT_NE(m->body.find("terrain_tile_cache_requests_total{result=\"hit\"} 1"), std::string::npos);
    EXPECT_NE(m->body.find("terrain_terrains{state=\"ready\"} 1"), std::string::npos);
}

}  // namespace

namespace {

TEST(Crs, CodesAreLookedUpInTheProjDatabase) {
    EXPECT_NO_THROW(validate_crs_with_proj("EPSG:4326"));
    EXPECT_NO_THROW(validate_crs_with_proj("EPSG:3645"));       // NAD83(NSRS2007) / Oregon North (ft), Haystack_Rock.las
    EXPECT_NO_THROW(validate_crs_with_proj("EPSG:3645+5703"));  // + NAVD88 height
    for (const char* bad : {"EPSG:999999", "EPSG:5703", "EPSG:4326+4326", "EPSG:12x"}) {
        try {
            validate_crs_with_proj(bad);
            ADD_FAILURE() << bad << " accepted";
        } catch (const terrain::api::ApiError& e) {
            EXPECT_EQ(e.status, 400) << bad;
            EXPECT_EQ(e.parameter, "crs") << bad;
        }
    }
}

TEST_F(ServiceTest, ExtensionHookCutsTilesPerAcceptHeader) {
    Pipeline p = fx.pipeline();
    p.ops.select_extensions = [](const std::string& stored, const std::set<std::string>& ext) {
        return gzip(terrain::api::gunzip(stored) + " +" + terrain::api::extensions_key(ext));
    };
    start(p);
    const json accepted = upload("format=xyz&crs=EPSG:4326", kXyz);
    ASSERT_EQ(wait_job(accepted["job"])["state"], "done");
    const std::string path = "/v1/terrains/" + accepted["id"].get<std::string>() + "/0/1/0.terrain";
    auto with = client().Get(path, {{"Accept", "application/vnd.quantized-mesh;extensions=octvertexnormals-metadata"},
                                    {"Accept-Encoding", "gzip"}});
    auto without = client().Get(path, {{"Accept", "*/*"}, {"Accept-Encoding", "gzip"}});
    EXPECT_EQ(terrain::api::gunzip(with->body), "fake tile: base 0/1/0 +metadata-octvertexnormals");
    EXPECT_EQ(terrain::api::gunzip(without->body), "fake tile: base 0/1/0 +");
    EXPECT_NE(with->get_header_value("ETag"), without->get_header_value("ETag"));
}

}  // namespace
