#include "api/routes.h"

#include <httplib.h>
#include <zlib.h>

#include <charconv>
#include <cmath>
#include <chrono>
#include <cstring>
#include <ctime>
#include <memory>

#include "api/problem.h"
#include "api/static_files.h"
#include "api/validate.h"

namespace terrain::api {

using httplib::Request;
using httplib::Response;
using HandlerResponse = httplib::Server::HandlerResponse;

bool is_gzip(const std::string& data) {
    return data.size() >= 2 && static_cast<unsigned char>(data[0]) == 0x1f && static_cast<unsigned char>(data[1]) == 0x8b;
}

std::string gunzip(const std::string& data) {
    z_stream zs{};
    if (inflateInit2(&zs, 15 + 32) != Z_OK) throw std::runtime_error("zlib inflateInit2 failed");
    zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
    zs.avail_in = static_cast<uInt>(data.size());
    std::string out;
    char buf[16384];
    int rc = Z_OK;
    while (rc == Z_OK) {
        zs.next_out = reinterpret_cast<Bytef*>(buf);
        zs.avail_out = sizeof buf;
        rc = inflate(&zs, Z_NO_FLUSH);
        out.append(buf, sizeof buf - zs.avail_out);
        if (rc == Z_BUF_ERROR && zs.avail_in == 0) break;
    }
    inflateEnd(&zs);
    if (rc != Z_STREAM_END) throw std::runtime_error("stored tile is not valid gzip");
    return out;
}

namespace {

// Per-request bookkeeping between the pre-routing handler, the route and the logger. cpp-httplib
// runs all three for one request on the same worker thread.
struct RequestState {
    std::chrono::steady_clock::time_point start;
    bool started = false;
    const char* route = "unmatched";
};
thread_local RequestState t_request;

std::string json_text(const nlohmann::json& j) { return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace); }

// Comparison in time independent of where the strings differ, so the token cannot be guessed
// byte by byte from response times.
bool same_secret(const std::string& given, const std::string& secret) {
    if (secret.empty() || given.size() != secret.size()) return false;
    unsigned char diff = 0;
    for (size_t i = 0; i < secret.size(); ++i) diff |= static_cast<unsigned char>(given[i] ^ secret[i]);
    return diff == 0;
}

struct Api {
    Backend& backend;
    Metrics& metrics;
    RouteConfig config;
    bool any_origin = false;

    Api(Backend& b, Metrics& m, RouteConfig c) : backend(b), metrics(m), config(std::move(c)) {
        for (const auto& o : config.cors_origins)
            if (o == "*") any_origin = true;
    }

    void send_json(Response& res, int status, const nlohmann::json& j) {
        res.status = status;
        res.set_content(json_text(j), "application/json");
    }

    void send_problem(Response& res, const ApiError& e) {
        res.status = e.status;
        if (e.status == 401) res.set_header("WWW-Authenticate", "Bearer realm=\"terrain-lod\"");
        res.set_content(json_text(problem_json(e)), kProblemContentType);
    }

    // Load shedding (RouteConfig::overloaded): 503 at once, before any work, and the connection
    // closes so the client comes back through the accept queue.
    bool shed(const Request& req, Response& res) {
        if (!config.overloaded || !config.overloaded()) return false;
        t_request.route = "overloaded";
        apply_cors(req, res);
        send_problem(res, ApiError(503, "overloaded", "Service unavailable",
                                   "every worker is busy and the connection queue is full (--threads, --max-queue); "
                                   "retry after the number of seconds in Retry-After"));
        res.set_header("Retry-After", "1");
        res.set_header("Connection", "close");
        return true;
    }

    void apply_cors(const Request& req, Response& res) {
        if (res.has_header("Access-Control-Expose-Headers")) return;  // already done for this response
        if (any_origin) {
            res.set_header("Access-Control-Allow-Origin", "*");
        } else {
            const std::string origin = req.get_header_value("Origin");
            for (const auto& o : config.cors_origins)
                if (!origin.empty() && o == origin) res.set_header("Access-Control-Allow-Origin", origin);
        }
        res.set_header("Access-Control-Expose-Headers", "ETag, Location, Content-Encoding");
    }

    void start(const Request& req, Response& res, const char* route) {
        if (!t_request.started) {
            t_request.start = std::chrono::steady_clock::now();
            t_request.started = true;
        }
        t_request.route = route;
        apply_cors(req, res);
    }

    // 401 without a token, 403 with a wrong one; reads never call this.
    void require_write(const Request& req) {
        if (config.token.empty()) return;
        const std::string h = req.get_header_value("Authorization");
        if (h.empty())
            throw ApiError(401, "unauthorized", "Unauthorized", "this request changes data and needs Authorization: Bearer <token>");
        if (h.rfind("Bearer ", 0) != 0 || !same_secret(h.substr(7), config.token))
            throw ApiError(403, "forbidden", "Forbidden", "the bearer token is not the one this server was started with");
    }

    template <class F>
    void run(const char* route, const Request& req, Response& res, F&& body) {
        start(req, res, route);
        try {
            body();
        } catch (const ApiError& e) {
            send_problem(res, e);
        } catch (const std::exception& e) {
            send_problem(res, ApiError(500, "internal", "Internal server error", e.what()));
        }
    }

    static uint64_t content_length(const Request& req) {
        const std::string v = req.get_header_value("Content-Length");
        uint64_t n = 0;
        std::from_chars(v.data(), v.data() + v.size(), n);
        return n;
    }

    ApiError too_large(size_t limit) const {
        return ApiError(413, "payload-too-large", "Payload too large",
                        "the body is larger than this server's limit of " + std::to_string(limit) + " bytes", "body");
    }

    void upload(const Request& req, Response& res, const httplib::ContentReader* reader) {
        run("upload", req, res, [&] {
            bool body_read = false;
            try {
                require_write(req);
                const BuildOptions options = parse_build_options(req.params);
                if (!reader || req.get_header_value("Content-Length") == "0")
                    throw ApiError(400, "empty-body", "Empty body",
                                   "the request body is empty: send the file with curl --data-binary @FILE", "body");
                std::unique_ptr<Upload> up = backend.begin_upload(options);
                size_t total = 0;
                bool over = false, write_failed = false;
                body_read = true;
                const bool ok = (*reader)([&](const char* data, size_t n) {
                    total += n;
                    if (total > config.max_upload_bytes) return !(over = true);
                    if (!up->write(data, n)) return !(write_failed = true);
                    return true;
                });
                if (over || res.status == 413) throw too_large(config.max_upload_bytes);
                if (write_failed) throw ApiError(507, "insufficient-storage", "Insufficient storage", "the upload could not be written to the data dir");
                if (!ok) throw ApiError(400, "incomplete-body", "Incomplete body", "the body ended before its declared length", "body");
                const nlohmann::json accepted = up->finish();
                res.set_header("Location", "/v1/terrains/" + accepted.value("id", std::string()));
                send_json(res, 202, accepted);
            } catch (...) {
                // Read a small unread body so the keep-alive connection stays in sync; a large
                // one is not worth reading: the connection is closed instead.
                if (!body_read && reader) {
                    if (content_length(req) <= (1u << 20)) (*reader)([](const char*, size_t) { return true; });
                    else res.set_header("Connection", "close");
                }
                throw;
            }
        });
    }

    static bool etag_matches(const std::string& if_none_match, const std::string& etag) {
        if (if_none_match.empty()) return false;
        if (if_none_match.find('*') != std::string::npos) return true;
        size_t pos = 0;
        while (pos < if_none_match.size()) {
            size_t comma = if_none_match.find(',', pos);
            std::string tag = if_none_match.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
            const size_t a = tag.find_first_not_of(' ');
            tag = a == std::string::npos ? "" : tag.substr(a, tag.find_last_not_of(' ') - a + 1);
            if (tag.rfind("W/", 0) == 0) tag = tag.substr(2);  // weak comparison (RFC 9110 13.1.2)
            if (tag == etag) return true;
            if (comma == std::string::npos) break;
            pos = comma + 1;
        }
        return false;
    }

    static bool accepts_gzip(const Request& req) {
        const std::string ae = req.get_header_value("Accept-Encoding");
        return ae.find("gzip") != std::string::npos || ae.find('*') != std::string::npos;
    }

    void tile(const Request& req, Response& res) {
        run("tile", req, res, [&] {
            require_id("terrain", req.matches[1]);
            const TileId t = parse_tile(req.matches[2], req.matches[3], req.matches[4]);
            const std::set<std::string> extensions = select_extensions(req.get_header_value("Accept"));
            TileResponse r = backend.tile(req.matches[1], t, extensions, req.get_param_value("v"));
            res.set_header("ETag", r.etag);
            res.set_header("Cache-Control", r.current_version ? "public, max-age=" + std::to_string(config.tile_max_age) + ", immutable"
                                                              : std::string("no-cache"));
            res.set_header("Vary", any_origin ? "Accept, Accept-Encoding" : "Accept, Accept-Encoding, Origin");
            if (etag_matches(req.get_header_value("If-None-Match"), r.etag)) {
                res.status = 304;
                return;
            }
            if (r.gzip && !accepts_gzip(req)) {
                r.body = gunzip(r.body);
                r.gzip = false;
            }
            if (r.gzip) res.set_header("Content-Encoding", "gzip");
            metrics.tile_served(r.body.size());
            res.status = 200;
            res.set_content(std::move(r.body), "application/vnd.quantized-mesh");
        });
    }

    void layer(const Request& req, Response& res) {
        run("layer", req, res, [&] {
            require_id("terrain", req.matches[1]);
            std::string etag;
            const nlohmann::json j = backend.layer_json(req.matches[1], etag);
            res.set_header("ETag", etag);
            res.set_header("Cache-Control", "no-cache");  // small; must be revalidated so refinements show
            if (etag_matches(req.get_header_value("If-None-Match"), etag)) {
                res.status = 304;
                return;
            }
            send_json(res, 200, j);
        });
    }

    // The viewer's own files revalidate on every load (they change with the server); CesiumJS's
    // build is versioned by the lockfile and can be cached for a while.
    void static_file(const char* route, const Request& req, Response& res, bool cesium) {
        run(route, req, res, [&] {
            StaticFile f = cesium ? cesium_file(config.viewer_dir, req.matches[1]) : viewer_file(config.viewer_dir, req.matches[1]);
            res.set_header("Cache-Control", cesium ? "public, max-age=3600" : "no-cache");
            res.status = 200;
            // Through a fixed-length content provider, which cpp-httplib sends as is: set_content()
            // would compress per request, with brotli at its slowest quality when the browser
            // offers br (20 s for the 5.8 MB Cesium.js).
            auto body = std::make_shared<std::string>(std::move(f.body));
            res.set_content_provider(body->size(), f.content_type, [body](size_t offset, size_t length, httplib::DataSink& sink) {
                return sink.write(body->data() + offset, length);
            });
        });
    }

    void install(httplib::Server& svr, std::shared_ptr<Api> self) {
        svr.set_payload_max_length(config.max_upload_bytes);
        svr.set_pre_routing_handler([self](const Request& req, Response& res) {
            self->start(req, res, "unmatched");
            if (self->shed(req, res)) return HandlerResponse::Handled;
            return HandlerResponse::Unhandled;
        });
        svr.set_expect_100_continue_handler([self](const Request& req, Response& res) -> int {
            // Refuse before the client sends a large body it would send for nothing.
            self->start(req, res, "upload");
            if (self->shed(req, res)) return 503;  // before the client sends the body
            try {
                if (req.method == "POST" || req.method == "DELETE") self->require_write(req);
                if (content_length(req) > self->config.max_upload_bytes) throw self->too_large(self->config.max_upload_bytes);
                if (req.method == "POST" && req.path == "/v1/terrains") parse_build_options(req.params);
            } catch (const ApiError& e) {
                self->send_problem(res, e);
                res.set_header("Connection", "close");
                return e.status;
            }
            return 100;
        });
        svr.set_error_handler(httplib::Server::HandlerWithResponse([self](const Request& req, Response& res) {
            if (!res.body.empty()) return HandlerResponse::Unhandled;
            self->apply_cors(req, res);
            std::string detail = status_title(res.status);
            std::string type = "http-" + std::to_string(res.status);
            if (res.status == 404) {
                detail = "no route for " + req.method + " " + req.path;
                type = "not-found";
            } else if (res.status == 413) {
                detail = "the body is larger than this server's limit of " + std::to_string(self->config.max_upload_bytes) + " bytes";
                type = "payload-too-large";
            } else if (res.status == 400) {
                detail = "malformed HTTP request";
            }
            res.set_content(json_text(problem_json(res.status, type, status_title(res.status), detail)), kProblemContentType);
            return HandlerResponse::Handled;
        }));
        svr.set_exception_handler([self](const Request& req, Response& res, std::exception_ptr ep) {
            std::string what = "unknown exception";
            try {
                if (ep) std::rethrow_exception(ep);
            } catch (const std::exception& e) {
                what = e.what();
            } catch (...) {
            }
            self->apply_cors(req, res);
            self->send_problem(res, ApiError(500, "internal", "Internal server error", what));
        });
        svr.set_logger([self](const Request& req, const Response& res) { self->log(req, res); });

        svr.Options(".*", [self](const Request& req, Response& res) {
            self->start(req, res, "preflight");
            res.status = 204;
            res.set_header("Access-Control-Allow-Methods", "GET, HEAD, POST, DELETE, OPTIONS");
            const std::string asked = req.get_header_value("Access-Control-Request-Headers");
            res.set_header("Access-Control-Allow-Headers",
                           asked.empty() ? "Authorization, Content-Type, Accept, If-None-Match" : asked);
            res.set_header("Access-Control-Max-Age", "600");
        });

        svr.Get("/healthz", [self](const Request& req, Response& res) {
            self->run("healthz", req, res, [&] { self->send_json(res, 200, {{"status", "ok"}}); });
        });
        svr.Get("/readyz", [self](const Request& req, Response& res) {
            self->run("readyz", req, res, [&] {
                const nlohmann::json j = self->backend.readiness();
                self->send_json(res, j.value("ready", false) ? 200 : 503, j);
            });
        });
        svr.Get("/metrics", [self](const Request& req, Response& res) {
            self->run("metrics", req, res, [&] {
                res.set_content(self->metrics.text() + self->backend.metrics_text(), "text/plain; version=0.0.4");
            });
        });

        svr.Get("/", [self](const Request& req, Response& res) {
            self->run("viewer", req, res, [&] { res.set_redirect("/viewer/", 302); });
        });
        svr.Get("/viewer", [self](const Request& req, Response& res) {
            self->run("viewer", req, res, [&] { res.set_redirect("/viewer/", 301); });
        });
        svr.Get(R"(/viewer/(.*))", [self](const Request& req, Response& res) { self->static_file("viewer", req, res, false); });
        svr.Get(R"(/cesium/(.*))", [self](const Request& req, Response& res) { self->static_file("cesium", req, res, true); });

        svr.Post("/v1/terrains", [self](const Request& req, Response& res, const httplib::ContentReader& reader) {
            self->upload(req, res, &reader);
        });
        svr.Post("/v1/terrains", [self](const Request& req, Response& res) { self->upload(req, res, nullptr); });
        svr.Get("/v1/terrains", [self](const Request& req, Response& res) {
            self->run("terrains", req, res, [&] { self->send_json(res, 200, self->backend.list_terrains()); });
        });
        svr.Get(R"(/v1/terrains/([^/]+))", [self](const Request& req, Response& res) {
            self->run("terrain", req, res, [&] {
                require_id("terrain", req.matches[1]);
                self->send_json(res, 200, self->backend.terrain(req.matches[1]));
            });
        });
        svr.Delete(R"(/v1/terrains/([^/]+))", [self](const Request& req, Response& res) {
            self->run("terrain", req, res, [&] {
                self->require_write(req);
                require_id("terrain", req.matches[1]);
                self->backend.delete_terrain(req.matches[1]);
                res.status = 204;
            });
        });
        svr.Get(R"(/v1/terrains/([^/]+)/layer\.json)", [self](const Request& req, Response& res) { self->layer(req, res); });
        svr.Get(R"(/v1/terrains/([^/]+)/([^/]+)/([^/]+)/([^/]+)\.terrain)",
                [self](const Request& req, Response& res) { self->tile(req, res); });
        svr.Get(R"(/v1/terrains/([^/]+)/mesh)", [self](const Request& req, Response& res) {
            self->run("mesh", req, res, [&] {
                require_id("terrain", req.matches[1]);
                const MeshQuery q = parse_mesh_query(req.params);
                MeshResponse m = self->backend.mesh(req.matches[1], q);
                res.status = 200;
                res.set_content(std::move(m.body), m.content_type);
            });
        });
        svr.Post(R"(/v1/terrains/([^/]+)/refinements)", [self](const Request& req, Response& res) {
            self->run("refinements", req, res, [&] {
                self->require_write(req);
                require_id("terrain", req.matches[1]);
                if (req.body.size() > self->config.max_json_bytes) throw self->too_large(self->config.max_json_bytes);
                const RefineQuery q = parse_refine_body(req.body);
                const nlohmann::json r = self->backend.add_refinement(req.matches[1], q);
                res.set_header("Location", "/v1/terrains/" + std::string(req.matches[1]) + "/refinements/" + r.value("id", std::string()));
                self->send_json(res, 201, r);
            });
        });
        svr.Get(R"(/v1/terrains/([^/]+)/refinements)", [self](const Request& req, Response& res) {
            self->run("refinements", req, res, [&] {
                require_id("terrain", req.matches[1]);
                self->send_json(res, 200, self->backend.list_refinements(req.matches[1]));
            });
        });
        svr.Delete(R"(/v1/terrains/([^/]+)/refinements/([^/]+))", [self](const Request& req, Response& res) {
            self->run("refinement", req, res, [&] {
                self->require_write(req);
                require_id("terrain", req.matches[1]);
                require_id("refinement", req.matches[2]);
                self->send_json(res, 200, self->backend.delete_refinement(req.matches[1], req.matches[2]));
            });
        });
        svr.Get(R"(/v1/jobs/([^/]+))", [self](const Request& req, Response& res) {
            self->run("job", req, res, [&] {
                require_id("job", req.matches[1]);
                self->send_json(res, 200, self->backend.job(req.matches[1]));
            });
        });
        svr.Delete(R"(/v1/jobs/([^/]+))", [self](const Request& req, Response& res) {
            self->run("job", req, res, [&] {
                self->require_write(req);
                require_id("job", req.matches[1]);
                self->send_json(res, 200, self->backend.cancel_job(req.matches[1]));
            });
        });
    }

    void log(const Request& req, const Response& res) {
        const auto now = std::chrono::steady_clock::now();
        const double seconds = t_request.started ? std::chrono::duration<double>(now - t_request.start).count() : 0.0;
        const size_t bytes = res.body.size();
        metrics.observe(t_request.route, req.method, res.status, seconds, bytes);
        if (config.log) {
            char ts[32];
            const std::time_t t = std::time(nullptr);
            std::tm tm{};
            gmtime_r(&t, &tm);
            std::strftime(ts, sizeof ts, "%Y-%m-%dT%H:%M:%SZ", &tm);
            const nlohmann::json line = {{"ts", ts},          {"method", req.method},
                                         {"path", req.path},  {"route", t_request.route},
                                         {"status", res.status}, {"ms", std::round(seconds * 1e5) / 100},
                                         {"bytes", bytes},    {"remote", req.remote_addr}};
            const std::string text = json_text(line) + "\n";
            std::fwrite(text.data(), 1, text.size(), config.log);  // one write per line: lines do not interleave
        }
        t_request = RequestState{};
    }
};

}  // namespace

void install_routes(httplib::Server& server, Backend& backend, Metrics& metrics, const RouteConfig& config) {
    auto api = std::make_shared<Api>(backend, metrics, config);
    api->install(server, api);
}

}  // namespace terrain::api
