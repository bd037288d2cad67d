// Prometheus text exposition (version 0.0.4) of the HTTP side: requests by route, method and
// status, one latency histogram per route, tiles and bytes served. Thread-safe; one instance per
// server. The service appends its own lines (jobs by state) through Backend::metrics_text().
#pragma once

#include <array>
#include <atomic>
#include <map>
#include <mutex>
#include <string>
#include <tuple>

namespace terrain::api {

class Metrics {
public:
    static constexpr std::array<double, 12> kBuckets = {0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025,
                                                        0.05,   0.1,   0.25,   0.5,   1.0,  5.0};
    void observe(const std::string& route, const std::string& method, int status, double seconds, size_t bytes);
    void tile_served(size_t bytes) {
        tiles_.fetch_add(1, std::memory_order_relaxed);
        tile_bytes_.fetch_add(bytes, std::memory_order_relaxed);
    }
    std::string text() const;

private:
    struct Histogram {
        std::array<uint64_t, kBuckets.size()> counts{};  // non-cumulative; text() accumulates
        uint64_t count = 0;
        double sum = 0;
    };
    mutable std::mutex mutex_;
    std::map<std::tuple<std::string, std::string, int>, uint64_t> requests_;
    std::map<std::string, Histogram> latency_;
    uint64_t response_bytes_ = 0;
    std::atomic<uint64_t> tiles_{0}, tile_bytes_{0};
};

}  // namespace terrain::api
