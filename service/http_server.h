// The HTTP server of `terrain-lod serve`: cpp-httplib with the REST routes (api/routes.h), a
// bounded worker pool, TCP_NODELAY, timeouts. Also used in-process by the tests.
#pragma once

#include <memory>
#include <string>
#include <thread>

#include "api/backend.h"
#include "api/metrics.h"
#include "api/routes.h"

namespace httplib {
class Server;
}

namespace terrain::service {

struct HttpOptions {
    std::string bind = "127.0.0.1";
    int port = 0;  // 0 = any free port
    int threads = 16;
    int max_queue = 256;
    int read_timeout = 30, write_timeout = 30, idle_timeout = 5;
    api::RouteConfig routes;
};

class HttpServer {
public:
    HttpServer(api::Backend& backend, HttpOptions options);
    ~HttpServer();  // stop()
    // Binds and starts listening on a thread; returns the port. Throws when the address cannot be bound.
    int start();
    // Stops accepting and waits for open connections (at most about idle_timeout seconds).
    void stop();
    api::Metrics& metrics() { return metrics_; }

private:
    api::Backend& backend_;
    HttpOptions options_;
    api::Metrics metrics_;
    std::unique_ptr<httplib::Server> server_;
    std::thread thread_;
};

}  // namespace terrain::service
