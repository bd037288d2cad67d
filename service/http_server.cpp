#include "service/http_server.h"

#include <httplib.h>

#include <chrono>
#include <condition_variable>
#include <deque>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

namespace terrain::service {

namespace {
// True on the shedding thread: its connections get 503 overloaded (api/routes.h RouteConfig::overloaded).
thread_local bool t_overloaded = false;

// cpp-httplib's ThreadPool queues accepted connections without bound. This one holds at most
// `max_queue` connections waiting for a worker. Beyond that, a connection goes to one shedding
// thread that answers its request with 503 and Retry-After and closes it (cheap: no handler
// runs), so a client learns at once that the server is overloaded instead of waiting in the
// queue. When even the shedding queue (also max_queue) is full, the accept loop waits and
// connections wait in the kernel backlog: memory stays bounded whatever arrives.
class BoundedPool : public httplib::TaskQueue {
public:
    BoundedPool(size_t threads, size_t max_queue) : max_queue_(max_queue) {
        for (size_t i = 0; i < threads; ++i) threads_.emplace_back([this] { work(jobs_, not_empty_, false); });
        threads_.emplace_back([this] { work(shed_, shed_ready_, true); });
    }
    void enqueue(std::function<void()> fn) override {
        std::unique_lock<std::mutex> lock(mutex_);
        if (jobs_.size() >= max_queue_ && shed_.size() < max_queue_) {
            shed_.push_back(std::move(fn));
            shed_ready_.notify_one();
            return;
        }
        not_full_.wait(lock, [&] { return jobs_.size() < max_queue_ || stop_; });
        jobs_.push_back(std::move(fn));
        not_empty_.notify_one();
    }
    void shutdown() override {
        {
            std::lock_guard<std::mutex> lock(mutex_);
            stop_ = true;
        }
        not_empty_.notify_all();
        shed_ready_.notify_all();
        not_full_.notify_all();
        for (auto& t : threads_) t.join();
    }

private:
    void work(std::deque<std::function<void()>>& queue, std::condition_variable& ready, bool shedding) {
        t_overloaded = shedding;
        for (;;) {
            std::function<void()> fn;
            {
                std::unique_lock<std::mutex> lock(mutex_);
                ready.wait(lock, [&] { return stop_ || !queue.empty(); });
                if (queue.empty()) return;  // stopping and drained
                fn = std::move(queue.front());
                queue.pop_front();
                if (!shedding) not_full_.notify_one();
            }
            fn();
        }
    }
    size_t max_queue_;
    std::mutex mutex_;
    std::condition_variable not_empty_, not_full_, shed_ready_;
    std::deque<std::function<void()>> jobs_, shed_;
    std::vector<std::thread> threads_;
    bool stop_ = false;
};
}  // namespace

HttpServer::HttpServer(api::Backend& backend, HttpOptions options) : backend_(backend), options_(std::move(options)) {}

HttpServer::~HttpServer() { stop(); }

int HttpServer::start() {
    server_ = std::make_unique<httplib::Server>();
    httplib::Server& s = *server_;
    s.set_tcp_nodelay(true);  // else every keep-alive request waits ~40 ms for delayed ACKs
    s.set_read_timeout(options_.read_timeout, 0);
    s.set_write_timeout(options_.write_timeout, 0);
    s.set_keep_alive_timeout(options_.idle_timeout);
    // A connection is never closed for its request count (the idle timeout ends it): this build of
    // cpp-httplib listens with a backlog of 5, so clients reconnecting every N requests overflow it
    // under load and each dropped SYN waits a 1 s retransmit (a 0.5 s p99 under wrk with N = 1000).
    s.set_keep_alive_max_count(std::numeric_limits<size_t>::max());
    const size_t threads = static_cast<size_t>(options_.threads), queue = static_cast<size_t>(options_.max_queue);
    s.new_task_queue = [threads, queue] { return new BoundedPool(threads, queue); };
    api::RouteConfig routes = options_.routes;
    routes.overloaded = [] { return t_overloaded; };
    api::install_routes(s, backend_, metrics_, routes);
    int port = options_.port;
    if (port == 0) {
        port = s.bind_to_any_port(options_.bind);
        if (port < 0) throw std::runtime_error("cannot bind " + options_.bind + " on any port");
    } else if (!s.bind_to_port(options_.bind, port)) {
        throw std::runtime_error("cannot bind " + options_.bind + ":" + std::to_string(port) + " (in use, or not an address of this host)");
    }
    thread_ = std::thread([&s] { s.listen_after_bind(); });
    // cpp-httplib has no "ready" callback: poll is_running().
    for (int i = 0; i < 2000 && !s.is_running(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    return port;
}

void HttpServer::stop() {
    if (!server_) return;
    server_->stop();
    if (thread_.joinable()) thread_.join();
    server_.reset();
}

}  // namespace terrain::service
