// Static serving of the viewer (api/static_files.h): Content-Type by extension, paths confined to
// their root (dot segments, hidden files, backslashes, NUL, symlinks out of the root), and the
// routes through a real cpp-httplib server: GET / redirects, /viewer/ and /cesium/ serve files,
// and a server without the viewer still serves the API and says why /viewer/ is missing.
#include <gtest/gtest.h>
#include <httplib.h>

#include <filesystem>
#include <fstream>
#include <thread>

#include "api/problem.h"
#include "api/routes.h"
#include "api/static_files.h"

using namespace terrain::api;
namespace fs = std::filesystem;
using nlohmann::json;

TEST(ContentType, ByExtension) {
    EXPECT_EQ(content_type_for("index.html"), "text/html; charset=utf-8");
    EXPECT_EQ(content_type_for("Cesium.js"), "text/javascript; charset=utf-8");
    EXPECT_EQ(content_type_for("Widgets/widgets.css"), "text/css; charset=utf-8");
    EXPECT_EQ(content_type_for("Assets/IAU2006_XYS/IAU2006_XYS_18.json"), "application/json");
    EXPECT_EQ(content_type_for("Assets/Images/ion-credit.png"), "image/png");
    EXPECT_EQ(content_type_for("ThirdParty/draco_decoder.wasm"), "application/wasm");
    EXPECT_EQ(content_type_for("Images/ICON.PNG"), "image/png");  // case-insensitive
    EXPECT_EQ(content_type_for("Assets/Textures/moonSmall.jpg"), "image/jpeg");
    EXPECT_EQ(content_type_for("Widgets/Images/x.svg"), "image/svg+xml");
    EXPECT_EQ(content_type_for("LICENSE"), "application/octet-stream");
    EXPECT_EQ(content_type_for("v1.2/README"), "application/octet-stream");  // the dot is in a folder name
    EXPECT_EQ(content_type_for("archive.tar.zst"), "application/octet-stream");
}

class StaticRoot : public ::testing::Test {
protected:
    fs::path root, outside;
    void SetUp() override {
        const fs::path base = fs::temp_directory_path() / ("terrain-static-" + std::to_string(::getpid()));
        fs::remove_all(base);
        root = base / "viewer";
        outside = base / "secret.txt";
        fs::create_directories(root / "sub");
        fs::create_directories(root / ".git");
        write(root / "index.html", "<!doctype html>");
        write(root / "viewer.js", "'use strict';");
        write(root / "sub" / "b.css", "body{}");
        write(root / ".git" / "config", "[core]");
        write(root / ".env", "TOKEN=x");
        write(outside, "not for you");
        fs::create_symlink(outside, root / "leak.txt");
        fs::create_symlink(root / "viewer.js", root / "alias.js");
    }
    void TearDown() override { fs::remove_all(root.parent_path()); }
    static void write(const fs::path& p, const std::string& s) { std::ofstream(p, std::ios::binary) << s; }
};

TEST_F(StaticRoot, ServesRegularFilesInsideTheRoot) {
    EXPECT_EQ(resolve_static(root, "index.html"), fs::canonical(root / "index.html").string());
    EXPECT_EQ(resolve_static(root, "sub/b.css"), fs::canonical(root / "sub/b.css").string());
    EXPECT_EQ(resolve_static(root, "alias.js"), fs::canonical(root / "viewer.js").string());  // a symlink within the root
}

TEST_F(StaticRoot, RefusesEverythingElse) {
    const std::vector<std::string> refused = {"", "/", "..", "../secret.txt", "sub/../index.html", "./index.html",
                                              "sub//b.css", "sub/", "sub", ".env", ".git/config", "sub\\..\\index.html",
                                              "nope.js", std::string("index.html\0.png", 15), "leak.txt", "/etc/passwd"};
    for (const std::string& rel : refused)
        EXPECT_EQ(resolve_static(root, rel), "") << "'" << rel << "'";
    EXPECT_EQ(resolve_static("", "index.html"), "");
    EXPECT_EQ(resolve_static((root / "missing").string(), "index.html"), "");
}

TEST_F(StaticRoot, ViewerAndCesiumFiles) {
    const StaticFile f = viewer_file(root, "");
    EXPECT_EQ(f.body, "<!doctype html>");
    EXPECT_EQ(f.content_type, "text/html; charset=utf-8");
    EXPECT_EQ(viewer_file(root, "viewer.js").body, "'use strict';");
    try {
        viewer_file(root, "../secret.txt");
        FAIL() << "served a file outside the viewer";
    } catch (const ApiError& e) {
        EXPECT_EQ(e.status, 404);
        EXPECT_EQ(e.type, "not-found");
    }
    try {
        cesium_file(root, "Cesium.js");
        FAIL() << "served CesiumJS that is not installed";
    } catch (const ApiError& e) {
        EXPECT_EQ(e.status, 404);
        EXPECT_EQ(e.type, "cesium-not-installed");
    }
    fs::create_directories(fs::path(cesium_dir(root)));
    write(fs::path(cesium_dir(root)) / "Cesium.js", "var Cesium;");
    EXPECT_EQ(cesium_file(root, "Cesium.js").body, "var Cesium;");
    // node_modules is reachable only through /cesium/, and only Build/Cesium of it.
    EXPECT_THROW(viewer_file(root, "node_modules/cesium/Build/Cesium/Cesium.js"), ApiError);
    EXPECT_THROW(cesium_file(root, "../../package.json"), ApiError);
}

// Nothing the static routes need: every call is a test failure.
struct NoBackend : Backend {
    [[noreturn]] static void no() { throw std::logic_error("the static routes must not call the backend"); }
    std::unique_ptr<Upload> begin_upload(const BuildOptions&) override { no(); }
    json job(const std::string&) override { no(); }
    json cancel_job(const std::string&) override { no(); }
    json list_terrains() override { return {{"terrains", json::array()}}; }
    json terrain(const std::string&) override { no(); }
    void delete_terrain(const std::string&) override { no(); }
    json layer_json(const std::string&, std::string&) override { no(); }
    TileResponse tile(const std::string&, const TileId&, const std::set<std::string>&, const std::string&) override { no(); }
    MeshResponse mesh(const std::string&, const MeshQuery&) override { no(); }
    json add_refinement(const std::string&, const RefineQuery&) override { no(); }
    json list_refinements(const std::string&) override { no(); }
    json delete_refinement(const std::string&, const std::string&) override { no(); }
    json readiness() override { return {{"ready", true}}; }
    std::string metrics_text() override { return ""; }
};

class StaticRoutes : public StaticRoot {
protected:
    NoBackend backend;
    Metrics metrics;
    httplib::Server server;
    std::thread thread;
    int port = 0;
    void start(const std::string& viewer_dir) {
        RouteConfig cfg;
        cfg.log = nullptr;
        cfg.viewer_dir = viewer_dir;
        install_routes(server, backend, metrics, cfg);
        port = server.bind_to_any_port("127.0.0.1");
        thread = std::thread([this] { server.listen_after_bind(); });
        while (!server.is_running()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    void TearDown() override {
        server.stop();
        if (thread.joinable()) thread.join();
        StaticRoot::TearDown();
    }
    httplib::Client client() {
        httplib::Client c("127.0.0.1", port);
        c.set_url_encode(false);  // send the path bytes as written (dot segments, %2e)
        return c;
    }
};

TEST_F(StaticRoutes, RootRedirectsAndFilesCarryTheirType) {
    start(root);
    auto c = client();
    auto r = c.Get("/");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 302);
    EXPECT_EQ(r->get_header_value("Location"), "/viewer/");
    r = c.Get("/viewer");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 301);
    EXPECT_EQ(r->get_header_value("Location"), "/viewer/");
    r = c.Get("/viewer/");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 200);
    EXPECT_EQ(r->body, "<!doctype html>");
    EXPECT_EQ(r->get_header_value("Content-Type"), "text/html; charset=utf-8");
    EXPECT_EQ(r->get_header_value("Cache-Control"), "no-cache");
    r = c.Get("/viewer/sub/b.css");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 200);
    EXPECT_EQ(r->get_header_value("Content-Type"), "text/css; charset=utf-8");
    EXPECT_EQ(r->get_header_value("Access-Control-Allow-Origin"), "*");
}

TEST_F(StaticRoutes, TraversalIsNotFound) {
    start(root);
    auto c = client();
    for (const char* p : {"/viewer/../secret.txt", "/viewer/%2e%2e/secret.txt", "/viewer/sub/%2E%2E/%2E%2E/secret.txt",
                          "/viewer/..%2fsecret.txt", "/viewer/.env", "/viewer/.git/config", "/viewer/leak.txt",
                          "/viewer/index.html%00.png", "/cesium/../../../../secret.txt"}) {
        auto r = c.Get(p);
        ASSERT_TRUE(r) << p;
        EXPECT_EQ(r->status, 404) << p << " -> " << r->body;
        EXPECT_EQ(r->body.find("not for you"), std::string::npos) << p;
        EXPECT_EQ(r->get_header_value("Content-Type"), kProblemContentType) << p;
    }
}

TEST_F(StaticRoutes, WithoutTheViewerTheApiStillRuns) {
    start((root / "missing").string());
    auto c = client();
    auto r = c.Get("/viewer/");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 404);
    EXPECT_EQ(r->get_header_value("Content-Type"), kProblemContentType);
    const json j = json::parse(r->body);
    EXPECT_EQ(j["type"], "urn:terrain-lod:problem:viewer-not-installed");
    EXPECT_NE(j["detail"].get<std::string>().find("--viewer"), std::string::npos) << r->body;
    r = c.Get("/cesium/Cesium.js");
    ASSERT_TRUE(r);
    EXPECT_EQ(json::parse(r->body)["type"], "urn:terrain-lod:problem:cesium-not-installed");
    r = c.Get("/v1/terrains");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 200);
}
