#include "service/http_server.h"

#include <httplib.h>

#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

namespace terrain::service {

namespace {
// cpp-httplib's ThreadPool queues accepted connections without bound. This one holds at most
// `max_queue`: beyond that, the accept loop waits (connections wait in the kernel backlog), so
// a flood of connections cannot grow memory without bound.
class BoundedPool : public httplib::TaskQueue {
public:
    BoundedPool(size_t threads, size_t max_queue) : max_queue_(max_queue) {
        for (size_t i = 0; i < threads; ++i) threads_.emplace_back([this] { work(); });
    }
    void enqueue(std::function<void()> fn) override {
        std::unique_lock<std::mutex> lock(mutex_);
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
        not_full_.notify_all();
        for (auto& t : threads_) t.join();
    }

private:
    void work() {
        for (;;) {
            std::function<void()> fn;
            {
                std::unique_lock<std::mutex> lock(mutex_);
                not_empty_.wait(lock, [&] { return stop_ || !jobs_.empty(); });
                if (jobs_.empty()) return;  // stopping and drained
                fn = std::move(jobs_.front());
                jobs_.pop_front();
                not_full_.notify_one();
            }
            fn();
        }
    }
    size_t max_queue_;
    std::mutex mutex_;
    std::condition_variable not_empty_, not_full_;
    std::deque<std::function<void()>> jobs_;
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
    s.set_keep_alive_max_count(1000);
    const size_t threads = static_cast<size_t>(options_.threads), queue = static_cast<size_t>(options_.max_queue);
    s.new_task_queue = [threads, queue] { return new BoundedPool(threads, queue); };
    api::install_routes(s, backend_, metrics_, options_.routes);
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
