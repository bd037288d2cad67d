#include "api/metrics.h"

#include <sstream>

namespace terrain::api {

void Metrics::observe(const std::string& route, const std::string& method, int status, double seconds, size_t bytes) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++requests_[{route, method, status}];
    Histogram& h = latency_[route];
    size_t b = 0;
    while (b < kBuckets.size() && seconds > kBuckets[b]) ++b;
    if (b < kBuckets.size()) ++h.counts[b];
    ++h.count;
    h.sum += seconds;
    response_bytes_ += bytes;
}

std::string Metrics::text() const {
    std::ostringstream os;
    std::lock_guard<std::mutex> lock(mutex_);
    os << "# HELP terrain_http_requests_total HTTP requests answered, by route, method and status.\n"
          "# TYPE terrain_http_requests_total counter\n";
    for (const auto& [key, n] : requests_)
        os << "terrain_http_requests_total{route=\"" << std::get<0>(key) << "\",method=\"" << std::get<1>(key)
           << "\",status=\"" << std::get<2>(key) << "\"} " << n << "\n";
    os << "# HELP terrain_http_request_duration_seconds Time from routing to the response written, by route.\n"
          "# TYPE terrain_http_request_duration_seconds histogram\n";
    for (const auto& [route, h] : latency_) {
        uint64_t cumulative = 0;
        for (size_t b = 0; b < kBuckets.size(); ++b) {
            cumulative += h.counts[b];
            os << "terrain_http_request_duration_seconds_bucket{route=\"" << route << "\",le=\"" << kBuckets[b] << "\"} "
               << cumulative << "\n";
        }
        os << "terrain_http_request_duration_seconds_bucket{route=\"" << route << "\",le=\"+Inf\"} " << h.count << "\n"
           << "terrain_http_request_duration_seconds_sum{route=\"" << route << "\"} " << h.sum << "\n"
           << "terrain_http_request_duration_seconds_count{route=\"" << route << "\"} " << h.count << "\n";
    }
    os << "# HELP terrain_http_response_bytes_total Response body bytes sent.\n"
          "# TYPE terrain_http_response_bytes_total counter\n"
       << "terrain_http_response_bytes_total " << response_bytes_ << "\n"
       << "# HELP terrain_tiles_served_total Quantized-mesh tiles answered with 200.\n"
          "# TYPE terrain_tiles_served_total counter\n"
       << "terrain_tiles_served_total " << tiles_.load() << "\n"
       << "# HELP terrain_tile_bytes_served_total Tile body bytes sent (as encoded on the wire).\n"
          "# TYPE terrain_tile_bytes_served_total counter\n"
       << "terrain_tile_bytes_served_total " << tile_bytes_.load() << "\n";
    return os.str();
}

}  // namespace terrain::api
