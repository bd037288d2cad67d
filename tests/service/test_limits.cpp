// Resource bounds of the service: load shedding (503 + Retry-After once the worker pool and its
// queue are full), read and keep-alive timeouts, points per terrain and estimated memory per build
// (413 at upload), the point-count probe they rely on, and their flags.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <httplib.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <map>
#include <thread>

#include "api/upload_probe.h"
#include "service/args.h"
#include "service/config.h"
#include "service/http_server.h"
#include "service/service.h"
#include "test_util.h"

using namespace terrain::service;
using namespace test_util;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace {

const std::string kFuzzCorpus = std::string(TERRAIN_TEST_DATA) + "/../fuzz/corpus";

// A raw client socket: the tests need to hold connections open and see when the server closes them.
struct Conn {
    int fd = -1;
    explicit Conn(int port) {
        fd = ::socket(AF_INET, SOCK_STREAM, 0);
        sockaddr_in a{};
        a.sin_family = AF_INET;
        a.sin_port = htons(static_cast<uint16_t>(port));
        a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) ADD_FAILURE() << "connect failed";
    }
    ~Conn() { ::close(fd); }
    void send(const std::string& s) { ASSERT_EQ(::send(fd, s.data(), s.size(), MSG_NOSIGNAL), ssize_t(s.size())); }
    // Reads until the server closes or `seconds` pass; `closed` tells which.
    std::string read_all(double seconds, bool& closed) {
        std::string out;
        closed = false;
        const auto end = Clock::now() + std::chrono::duration<double>(seconds);
        while (Clock::now() < end) {
            pollfd p{fd, POLLIN, 0};
            if (::poll(&p, 1, 20) <= 0) continue;
            char buf[4096];
            const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
            if (n <= 0) {
                closed = true;
                break;
            }
            out.append(buf, size_t(n));
        }
        return out;
    }
    // Reads one response whose head is complete (headers + Content-Length body).
    std::string read_response(double seconds) {
        std::string out;
        const auto end = Clock::now() + std::chrono::duration<double>(seconds);
        while (Clock::now() < end) {
            const size_t head = out.find("\r\n\r\n");
            if (head != std::string::npos) {
                const size_t cl = out.find("Content-Length: ");
                const size_t len = cl == std::string::npos ? 0 : std::stoul(out.substr(cl + 16));
                if (out.size() >= head + 4 + len) return out;
            }
            pollfd p{fd, POLLIN, 0};
            if (::poll(&p, 1, 20) <= 0) continue;
            char buf[4096];
            const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
            if (n <= 0) break;
            out.append(buf, size_t(n));
        }
        return out;
    }
};

const std::string kGet = "GET /healthz HTTP/1.1\r\nHost: t\r\n\r\n";

struct Server {
    TempDir dir{"limits"};
    std::unique_ptr<Service> service;
    std::unique_ptr<HttpServer> http;
    int port = 0;
    Server(HttpOptions o, ServiceOptions so = {}) {
        Pipeline p;
        p.ops.probe_upload = terrain::api::probe_upload;
        service = std::make_unique<Service>(dir.str(), p, so);
        o.routes.log = nullptr;
        http = std::make_unique<HttpServer>(*service, o);
        port = http->start();
    }
    httplib::Result upload(const std::string& query, const std::string& body) {
        httplib::Client c("127.0.0.1", port);
        return c.Post("/v1/terrains?" + query, body, "application/octet-stream");
    }
};

}  // namespace

TEST(Limits, FullWorkerPoolAndQueueAnswer503WithRetryAfter) {
    HttpOptions o;
    o.threads = 1;
    o.max_queue = 1;
    o.idle_timeout = 3;
    Server s(o);
    Conn a(s.port);  // holds the only worker: keep-alive, idle
    a.send(kGet);
    ASSERT_NE(a.read_response(5).find("200 OK"), std::string::npos);
    Conn b(s.port);  // waits in the queue (max_queue 1)
    b.send(kGet);
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    Conn c(s.port);  // no room: shed
    c.send(kGet);
    const std::string r = c.read_response(2.0);
    EXPECT_NE(r.find("HTTP/1.1 503"), std::string::npos) << r;
    EXPECT_NE(r.find("Retry-After: 1"), std::string::npos) << r;
    // The client closes it and comes back through the accept queue (cpp-httplib keeps the socket
    // open for a client that ignores this, bounded by the idle timeout).
    EXPECT_NE(r.find("Connection: close"), std::string::npos) << r;
    EXPECT_NE(r.find("urn:terrain-lod:problem:overloaded"), std::string::npos) << r;
    // The queued connection is served once the worker is free, not refused.
    ::shutdown(a.fd, SHUT_RDWR);
    EXPECT_NE(b.read_response(5).find("200 OK"), std::string::npos);
    // The shed request shows in the metrics under its own route.
    httplib::Client m("127.0.0.1", s.port);
    auto text = m.Get("/metrics");
    ASSERT_TRUE(text);
    EXPECT_NE(text->body.find("route=\"overloaded\""), std::string::npos) << text->body.substr(0, 2000);
}

TEST(Limits, StalledAndIdleConnectionsAreClosedAfterTheirTimeouts) {
    HttpOptions o;
    o.read_timeout = 1;
    o.idle_timeout = 1;
    Server s(o);
    {
        Conn slow(s.port);  // headers never finish
        slow.send("GET /healthz HTTP/1.1\r\nHost: t\r\n");
        const auto t0 = Clock::now();
        bool closed = false;
        slow.read_all(6, closed);
        EXPECT_TRUE(closed);
        EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 4.0);
    }
    {
        Conn idle(s.port);  // one request, then silence
        idle.send(kGet);
        ASSERT_NE(idle.read_response(5).find("200 OK"), std::string::npos);
        const auto t0 = Clock::now();
        bool closed = false;
        idle.read_all(6, closed);
        EXPECT_TRUE(closed);
        EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 4.0);
    }
}

TEST(Limits, PointCountProbeReadsHeadersAndCountsLines) {
    TempDir d{"count"};
    EXPECT_EQ(terrain::api::probe_point_count(kFuzzCorpus + "/las/valid-haystack-40.las", "las"), 40u);
    EXPECT_EQ(terrain::api::probe_point_count(kFuzzCorpus + "/las/valid-haystack-14-wkt.las", "las"), 20u);  // 64-bit count
    EXPECT_EQ(terrain::api::probe_point_count(kFuzzCorpus + "/xyz/valid-space.xyz", "xyz"), 30u);
    EXPECT_EQ(terrain::api::probe_point_count(kFuzzCorpus + "/mesh/valid-cow-ascii.ply", "ply"), 60u);
    write(d.path / "a.pcd", "VERSION .7\nFIELDS x y z\nWIDTH 7\nHEIGHT 1\nPOINTS 7\nDATA ascii\n");
    EXPECT_EQ(terrain::api::probe_point_count((d.path / "a.pcd").string(), "pcd"), 7u);
    write(d.path / "b.xyz", "1 2 3\n4 5 6");  // no final newline
    EXPECT_EQ(terrain::api::probe_point_count((d.path / "b.xyz").string(), "xyz"), 2u);
    EXPECT_EQ(terrain::api::probe_point_count(std::string(TERRAIN_TEST_DATA) + "/luxembourg.asc", "raster"), 0u);
}

TEST(Limits, UploadsOverThePointOrMemoryBoundGet413NamingTheLimit) {
    const std::string las = read(kFuzzCorpus + "/las/valid-haystack-40.las");  // 40 points
    {
        ServiceOptions so;
        so.max_points = 39;
        Server s(HttpOptions{}, so);
        auto r = s.upload("format=las", las);
        ASSERT_TRUE(r);
        EXPECT_EQ(r->status, 413);
        const json p = json::parse(r->body);
        EXPECT_EQ(p["type"], "urn:terrain-lod:problem:too-many-points");
        EXPECT_NE(p["detail"].get<std::string>().find("40 points"), std::string::npos) << p;
        EXPECT_NE(p["detail"].get<std::string>().find("39 points per terrain (--max-points)"), std::string::npos) << p;
        EXPECT_TRUE(listing(s.dir.path / "uploads").empty());  // nothing stored
    }
    {
        ServiceOptions so;
        so.max_job_memory = estimate_build_bytes(40) - 1;
        Server s(HttpOptions{}, so);
        auto r = s.upload("format=las", las);
        ASSERT_TRUE(r);
        EXPECT_EQ(r->status, 413);
        const json p = json::parse(r->body);
        EXPECT_EQ(p["type"], "urn:terrain-lod:problem:job-memory-limit");
        EXPECT_NE(p["detail"].get<std::string>().find("--max-job-memory"), std::string::npos) << p;
    }
    {
        ServiceOptions so;  // exactly at both bounds: accepted
        so.max_points = 40;
        so.max_job_memory = estimate_build_bytes(40);
        Server s(HttpOptions{}, so);
        auto r = s.upload("format=las", las);
        ASSERT_TRUE(r);
        EXPECT_EQ(r->status, 202) << r->body;
    }
}

TEST(Limits, BuildLimitMessagesAndTheEstimate) {
    EXPECT_EQ(build_limit_error(1'000'000, 0, 0), "");
    EXPECT_EQ(build_limit_error(10, 10, estimate_build_bytes(10)), "");
    EXPECT_NE(build_limit_error(11, 10, 0).find("limit of 10 points per terrain (--max-points)"), std::string::npos);
    // 1,442,401 points (N57E011.hgt) measured 1.42 GB peak: the estimate must not be below it.
    EXPECT_GE(estimate_build_bytes(1'442'401), 1'417'072ull * 1024);
    EXPECT_NE(build_limit_error(1'442'401, 0, 1ull << 30).find("needs about 1473 MiB"), std::string::npos)
        << build_limit_error(1'442'401, 0, 1ull << 30);
}

TEST(Limits, FlagsAndEnvironment) {
    auto none = [](const char*) -> const char* { return nullptr; };
    const ServeConfig d = parse_serve_config({"--data", "/d"}, none);
    EXPECT_EQ(d.max_points, 10'000'000u);
    EXPECT_EQ(d.max_job_memory, 8ull << 30);
    const ServeConfig f = parse_serve_config({"--data", "/d", "--max-points", "0", "--max-job-memory", "512M"}, none);
    EXPECT_EQ(f.max_points, 0u);
    EXPECT_EQ(f.max_job_memory, 512ull << 20);
    auto env = [](const char* n) -> const char* { return std::string(n) == "TERRAIN_LOD_MAX_POINTS" ? "123" : nullptr; };
    EXPECT_EQ(parse_serve_config({"--data", "/d"}, env).max_points, 123u);
    EXPECT_THROW(parse_serve_config({"--data", "/d", "--max-points", "1e6"}, none), terrain::cli::UsageError);
    EXPECT_THROW(parse_serve_config({"--data", "/d", "--max-job-memory", "lots"}, none), terrain::cli::UsageError);
}
