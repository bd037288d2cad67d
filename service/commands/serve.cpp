// `terrain-lod serve --data DIR --port P`: the REST API on a data dir (service/service.h).
#include <pthread.h>
#include <signal.h>

#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <nlohmann/json.hpp>

#include "service/args.h"
#include "service/commands/commands.h"
#include "service/config.h"
#include "service/http_server.h"
#include "service/service.h"
#include "service/storage.h"

namespace terrain::cli {

static int run_serve(const std::vector<std::string>& argv) {
    const service::ServeConfig c = service::parse_serve_config(argv, [](const char* n) { return std::getenv(n); });

    // Block SIGINT/SIGTERM before any thread starts, so only sigwait() below receives them.
    sigset_t stop_signals;
    sigemptyset(&stop_signals);
    sigaddset(&stop_signals, SIGINT);
    sigaddset(&stop_signals, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
    signal(SIGPIPE, SIG_IGN);  // a client that hangs up must not kill the server

    service::ServiceOptions so;
    so.max_jobs = c.max_jobs;
    so.tile_cache_bytes = c.tile_cache;
    so.max_points = c.max_points;
    so.max_job_memory = c.max_job_memory;
    const service::DataDirLock lock(c.data_dir);  // before recovery touches anything
    service::Service svc(c.data_dir, service::default_pipeline(), so);
    const auto& rec = svc.recovery();
    std::fprintf(stderr, "%s\n",
                 nlohmann::json({{"event", "recovered"},
                                 {"data_dir", c.data_dir},
                                 {"ready_terrains", rec.ready_terrains.size()},
                                 {"requeued_jobs", rec.requeued_jobs},
                                 {"failed_jobs", rec.failed_jobs},
                                 {"removed", rec.removed}})
                     .dump()
                     .c_str());

    service::HttpOptions ho;
    ho.bind = c.bind;
    ho.port = c.port;
    ho.threads = c.threads;
    ho.max_queue = c.max_queue;
    ho.read_timeout = c.read_timeout;
    ho.write_timeout = c.write_timeout;
    ho.idle_timeout = c.idle_timeout;
    ho.routes.token = c.token;
    ho.routes.cors_origins = c.cors_origins;
    ho.routes.max_upload_bytes = c.max_upload;
    ho.routes.log = c.log_requests ? stderr : nullptr;
    ho.routes.viewer_dir = c.viewer_dir;
    service::HttpServer http(svc, ho);
    const int port = http.start();
    std::cout << nlohmann::json({{"listening", "http://" + c.bind + ":" + std::to_string(port)},
                                 {"port", port},
                                 {"data_dir", c.data_dir},
                                 {"viewer", c.viewer_dir.empty() ? nlohmann::json() : nlohmann::json(c.viewer_dir)},
                                 {"pipeline", svc.readiness()["pipeline"]}})
              << std::endl;

    int sig = 0;
    sigwait(&stop_signals, &sig);
    std::fprintf(stderr, "{\"event\":\"stopping\",\"signal\":%d}\n", sig);
    http.stop();
    svc.shutdown();
    return 0;
}

extern const Command serve_command = {"serve", "the REST API: uploads, build jobs, quantized-mesh tiles, /mesh, refinements",
                                      service::kServeUsage, run_serve};

}  // namespace terrain::cli
