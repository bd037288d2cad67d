// layer.json builder and Accept-header parsing for quantized-mesh-1.0 (see layer_json.h).
#include "terrain/tiles/layer_json.h"

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <stdexcept>

namespace terrain {

nlohmann::json make_layer_json(const LayerSpec& s) {
    if (s.minzoom < 0 || s.maxzoom > kMaxTileLevel || s.minzoom > s.maxzoom)
        throw std::invalid_argument("layer.json: need 0 <= minzoom <= maxzoom <= " + std::to_string(kMaxTileLevel));
    const GeoRect& b = s.bounds;
    if (!(b.west >= -180 && b.east <= 180 && b.south >= -90 && b.north <= 90 && b.west <= b.east && b.south <= b.north))
        throw std::invalid_argument("layer.json: bounds must be west <= east, south <= north inside [-180,180] x [-90,90]");
    if (s.available.size() > size_t(s.maxzoom) + 1)
        throw std::invalid_argument("layer.json: availability lists more levels than maxzoom + 1");
    if (s.version.empty()) throw std::invalid_argument("layer.json: empty version");

    nlohmann::json available = nlohmann::json::array();
    for (size_t z = 0; z < s.available.size(); ++z) {
        nlohmann::json level = nlohmann::json::array();
        for (const TileRange& r : s.available[z]) {
            if (r.z != int(z) || r.start_x > r.end_x || r.start_y > r.end_y || r.end_x >= tiles_x(r.z) ||
                r.end_y >= tiles_y(r.z))
                throw std::invalid_argument("layer.json: available range at level " + std::to_string(z) +
                                            " is empty, mislabelled or outside the level");
            level.push_back({{"startX", r.start_x}, {"startY", r.start_y}, {"endX", r.end_x}, {"endY", r.end_y}});
        }
        available.push_back(std::move(level));
    }
    nlohmann::json extensions = nlohmann::json::array();
    if (s.extensions.octvertexnormals) extensions.push_back("octvertexnormals");
    if (s.extensions.watermask) extensions.push_back("watermask");
    if (s.extensions.metadata) extensions.push_back("metadata");

    std::string description = s.description;
    if (!description.empty()) description += " ";
    description += "Heights are metres above the WGS84 ellipsoid (not above the geoid or mean sea level).";

    nlohmann::json j = {
        {"tilejson", "2.1.0"},
        {"name", s.name},
        {"description", description},
        {"version", s.version},
        {"format", "quantized-mesh-1.0"},
        {"attribution", s.attribution},
        {"scheme", "tms"},
        {"projection", "EPSG:4326"},
        {"tiles", nlohmann::json::array({kTileUrlTemplate})},
        {"minzoom", s.minzoom},
        {"maxzoom", s.maxzoom},
        {"bounds", {b.west, b.south, b.east, b.north}},
        {"extensions", extensions},
        {"available", available},
    };
    if (s.extensions.metadata) {
        if (s.metadata_availability < 1) throw std::invalid_argument("layer.json: metadataAvailability must be >= 1");
        j["metadataAvailability"] = s.metadata_availability;
    }
    return j;
}

std::vector<std::vector<TileRange>> covering_availability(const GeoRect& bounds, int maxzoom) {
    if (maxzoom < 0 || maxzoom > kMaxTileLevel) throw std::invalid_argument("covering_availability: bad maxzoom");
    std::vector<std::vector<TileRange>> out;
    for (int z = 0; z <= maxzoom; ++z) out.push_back({tiles_covering(bounds, z)});
    return out;
}

std::string bump_patch_version(const std::string& version) {
    const size_t dot = version.find_last_of('.');
    const std::string head = dot == std::string::npos ? "" : version.substr(0, dot + 1);
    const std::string tail = dot == std::string::npos ? version : version.substr(dot + 1);
    if (tail.empty() || tail.size() > 18 || !std::all_of(tail.begin(), tail.end(), [](char c) { return c >= '0' && c <= '9'; }))
        throw std::invalid_argument("bump_patch_version: \"" + version + "\" does not end in a number");
    return head + std::to_string(std::stoull(tail) + 1);
}

namespace {

std::string_view trim(std::string_view s) {
    while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
    while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
    return s;
}

std::string lower(std::string_view s) {
    std::string out(s);
    for (char& c : out) c = char(std::tolower(static_cast<unsigned char>(c)));
    return out;
}

// Splits on `sep` (no quoting: Accept values CesiumJS sends contain no quoted commas).
std::vector<std::string_view> split(std::string_view s, char sep) {
    std::vector<std::string_view> out;
    size_t start = 0;
    while (true) {
        const size_t at = s.find(sep, start);
        out.push_back(s.substr(start, at == std::string_view::npos ? std::string_view::npos : at - start));
        if (at == std::string_view::npos) break;
        start = at + 1;
    }
    return out;
}

}  // namespace

ExtensionSet parse_requested_extensions(std::string_view accept_header) {
    ExtensionSet out;
    for (std::string_view range : split(accept_header, ',')) {
        const std::vector<std::string_view> parts = split(range, ';');
        if (lower(trim(parts[0])) != "application/vnd.quantized-mesh") continue;
        std::string_view ext_value;
        bool refused = false;
        for (size_t i = 1; i < parts.size(); ++i) {
            const std::string_view param = trim(parts[i]);
            const size_t eq = param.find('=');
            if (eq == std::string_view::npos) continue;
            const std::string key = lower(trim(param.substr(0, eq)));
            std::string_view value = trim(param.substr(eq + 1));
            if (value.size() >= 2 && value.front() == '"' && value.back() == '"') value = value.substr(1, value.size() - 2);
            if (key == "extensions") ext_value = value;
            if (key == "q") {
                // q=0 means "not acceptable"; any other q (or an unparsable one) keeps the range.
                const std::string q(value);
                char* end = nullptr;
                const double qv = std::strtod(q.c_str(), &end);
                if (end != q.c_str() && qv <= 0) refused = true;
            }
        }
        if (refused) continue;
        for (std::string_view name : split(ext_value, '-')) {
            const std::string n = lower(trim(name));
            if (n == "octvertexnormals") out.octvertexnormals = true;
            if (n == "watermask") out.watermask = true;
            if (n == "metadata") out.metadata = true;
        }
    }
    return out;
}

}  // namespace terrain
