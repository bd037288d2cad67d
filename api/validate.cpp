#include "api/validate.h"

#include <charconv>
#include <cmath>
#include <sstream>

namespace terrain::api {

bool is_valid_id(const std::string& id) {
    if (id.size() != 32) return false;
    for (char c : id)
        if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'))) return false;
    return true;
}

void require_id(const std::string& what, const std::string& id) {
    if (!is_valid_id(id)) {
        // Do not echo arbitrary bytes back at length: the id is at most quoted shortened.
        std::string shown = id.size() > 64 ? id.substr(0, 64) + "..." : id;
        throw ApiError(404, "not-found", "Not found",
                       "no " + what + " '" + shown + "': " + what + " ids are 32 lowercase hex digits", what + "_id");
    }
}

static std::string quoted(const std::string& text) {
    return "'" + (text.size() > 80 ? text.substr(0, 80) + "..." : text) + "'";
}

double parse_number(const std::string& parameter, const std::string& text) {
    double v = 0;
    const char* end = text.data() + text.size();
    auto [ptr, ec] = std::from_chars(text.data(), end, v);
    if (text.empty() || ec != std::errc() || ptr != end)
        throw bad_parameter(parameter, parameter + " must be a number, got " + quoted(text));
    if (!std::isfinite(v)) throw bad_parameter(parameter, parameter + " must be a finite number, got " + quoted(text));
    return v;
}

double parse_number(const std::string& parameter, const std::string& text, double lo, double hi) {
    const double v = parse_number(parameter, text);
    if (v < lo || v > hi) {
        std::ostringstream os;
        os << parameter << " must be between " << lo << " and " << hi << ", got " << text;
        throw bad_parameter(parameter, os.str());
    }
    return v;
}

long long parse_integer(const std::string& parameter, const std::string& text, long long lo, long long hi) {
    long long v = 0;
    const char* end = text.data() + text.size();
    auto [ptr, ec] = std::from_chars(text.data(), end, v);
    if (text.empty() || ec != std::errc() || ptr != end)
        throw bad_parameter(parameter, parameter + " must be a whole number, got " + quoted(text));
    if (v < lo || v > hi)
        throw bad_parameter(parameter, parameter + " must be between " + std::to_string(lo) + " and " +
                                           std::to_string(hi) + ", got " + text);
    return v;
}

static Bbox check_bbox(const std::string& parameter, const double v[4]) {
    const Bbox b{v[0], v[1], v[2], v[3]};
    auto fail = [&](const std::string& why) { throw bad_parameter(parameter, parameter + " [w,s,e,n]: " + why); };
    if (std::abs(b.w) > 180 || std::abs(b.e) > 180) fail("longitude beyond +-180");
    if (std::abs(b.s) > 90 || std::abs(b.n) > 90) fail("latitude beyond +-90");
    if (!(b.w < b.e)) fail("west must be less than east");
    if (!(b.s < b.n)) fail("south must be less than north");
    return b;
}

Bbox parse_bbox(const std::string& parameter, const std::string& text) {
    double v[4];
    size_t start = 0;
    for (int i = 0; i < 4; ++i) {
        const size_t comma = text.find(',', start);
        if ((i < 3) != (comma != std::string::npos))
            throw bad_parameter(parameter, parameter + " must be four comma-separated numbers w,s,e,n, got " + quoted(text));
        const std::string part = text.substr(start, i < 3 ? comma - start : std::string::npos);
        static const char* names[4] = {"west", "south", "east", "north"};
        try {
            v[i] = parse_number(parameter, part);
        } catch (const ApiError&) {
            throw bad_parameter(parameter, parameter + " " + names[i] + " must be a finite number, got " + quoted(part));
        }
        start = comma + 1;
    }
    return check_bbox(parameter, v);
}

Bbox parse_bbox_json(const std::string& parameter, const nlohmann::json& value) {
    if (!value.is_array() || value.size() != 4)
        throw bad_parameter(parameter, parameter + " must be an array of four numbers [w,s,e,n]");
    double v[4];
    for (int i = 0; i < 4; ++i) {
        if (!value[i].is_number()) throw bad_parameter(parameter, parameter + " must hold numbers only");
        v[i] = value[i].get<double>();
        if (!std::isfinite(v[i])) throw bad_parameter(parameter, parameter + " must hold finite numbers");
    }
    return check_bbox(parameter, v);
}

TileId parse_tile(const std::string& zs, const std::string& xs, const std::string& ys) {
    // 400 for what is not a tile address at all; 404 for an address outside the pyramid.
    const long long z = parse_integer("z", zs, 0, 1LL << 40);
    const long long x = parse_integer("x", xs, 0, 1LL << 62);
    const long long y = parse_integer("y", ys, 0, 1LL << 62);
    if (z > kMaxZoomLimit || x >= (2LL << z) || y >= (1LL << z)) {
        std::ostringstream os;
        os << "tile " << z << "/" << x << "/" << y << " is outside the pyramid";
        if (z <= kMaxZoomLimit) os << " (level " << z << " has x < " << (2LL << z) << ", y < " << (1LL << z) << ")";
        else os << " (levels go to " << kMaxZoomLimit << ")";
        throw ApiError(404, "tile-outside-pyramid", "Tile outside the pyramid", os.str());
    }
    return TileId{static_cast<int>(z), static_cast<uint32_t>(x), static_cast<uint32_t>(y)};
}

std::string parse_format(const std::string& text) {
    static const std::set<std::string> formats = {"las", "pcd", "ply", "xyz", "raster"};
    if (!formats.count(text))
        throw bad_parameter("format", "format must be one of las, pcd, ply, xyz, raster; got " + quoted(text));
    return text;
}

std::vector<int> parse_crs_syntax(const std::string& text) {
    auto fail = [&] {
        throw ApiError(400, "invalid-crs", "Invalid CRS",
                       "crs must be EPSG:N or EPSG:N+M (horizontal + vertical), got " + quoted(text), "crs");
    };
    if (text.size() < 6 || text.compare(0, 5, "EPSG:") != 0) fail();
    std::vector<int> codes;
    size_t start = 5;
    while (true) {
        size_t plus = text.find('+', start);
        const std::string part = text.substr(start, plus == std::string::npos ? std::string::npos : plus - start);
        int code = 0;
        auto [ptr, ec] = std::from_chars(part.data(), part.data() + part.size(), code);
        if (part.empty() || ec != std::errc() || ptr != part.data() + part.size() || code <= 0) fail();
        codes.push_back(code);
        if (plus == std::string::npos) break;
        start = plus + 1;
    }
    if (codes.size() > 2) fail();
    return codes;
}

// The single value of a query parameter, or nullptr; a repeated parameter is an error.
static const std::string* single(const Params& params, const std::string& name) {
    auto range = params.equal_range(name);
    if (range.first == range.second) return nullptr;
    if (std::next(range.first) != range.second) throw bad_parameter(name, name + " is given more than once");
    return &range.first->second;
}

static void reject_unknown(const Params& params, const std::set<std::string>& known) {
    for (const auto& [k, v] : params) {
        if (known.count(k)) continue;
        std::string list;
        for (const auto& n : known) list += (list.empty() ? "" : ", ") + n;
        throw bad_parameter(k, "unknown query parameter '" + k + "' (known: " + list + ")");
    }
}

BuildOptions parse_build_options(const Params& params) {
    reject_unknown(params, {"name", "format", "crs", "target_error", "max_zoom", "anneal_seconds"});
    BuildOptions o;
    const std::string* format = single(params, "format");
    if (!format) throw bad_parameter("format", "format is required: las, pcd, ply, xyz or raster");
    o.format = parse_format(*format);
    if (const std::string* name = single(params, "name")) {
        if (name->size() > 200) throw bad_parameter("name", "name is longer than 200 characters");
        for (unsigned char c : *name)
            if (c < 0x20 || c == 0x7f) throw bad_parameter("name", "name holds a control character");
        o.name = *name;
    }
    if (const std::string* crs = single(params, "crs")) {
        parse_crs_syntax(*crs);
        o.crs = *crs;
    } else if (o.format == "xyz") {
        throw ApiError(400, "invalid-crs", "Invalid CRS", "crs is required for format=xyz: the file cannot name its CRS",
                       "crs");
    }
    if (const std::string* t = single(params, "target_error")) {
        o.target_error = parse_number("target_error", *t, 0, 1e6);
        if (o.target_error <= 0) throw bad_parameter("target_error", "target_error must be positive metres, got " + *t);
    }
    if (const std::string* z = single(params, "max_zoom"))
        o.max_zoom = static_cast<int>(parse_integer("max_zoom", *z, 0, kMaxZoomLimit));
    if (const std::string* a = single(params, "anneal_seconds"))
        o.anneal_seconds = parse_number("anneal_seconds", *a, 0, kMaxAnnealSeconds);
    return o;
}

static double parse_max_error(const std::string& text) {
    const double v = parse_number("max_error", text);
    if (v < 0) throw bad_parameter("max_error", "max_error must be >= 0 metres, got " + text);
    return v;
}

MeshQuery parse_mesh_query(const Params& params) {
    reject_unknown(params, {"bbox", "max_error", "format"});
    MeshQuery q;
    const std::string* bbox = single(params, "bbox");
    if (!bbox) throw bad_parameter("bbox", "bbox=w,s,e,n is required");
    q.bbox = parse_bbox("bbox", *bbox);
    const std::string* me = single(params, "max_error");
    if (!me) throw bad_parameter("max_error", "max_error (metres) is required");
    q.max_error = parse_max_error(*me);
    if (const std::string* f = single(params, "format")) {
        if (*f != "json" && *f != "ply") throw bad_parameter("format", "format must be json or ply, got " + quoted(*f));
        q.format = *f;
    }
    return q;
}

RefineQuery parse_refine_body(const std::string& body) {
    nlohmann::json j;
    try {
        j = nlohmann::json::parse(body);
    } catch (const nlohmann::json::exception& e) {
        throw ApiError(400, "invalid-body", "Invalid request body",
                       std::string("the body must be JSON {\"bbox\":[w,s,e,n],\"max_error\":M}: ") + e.what());
    }
    if (!j.is_object()) throw ApiError(400, "invalid-body", "Invalid request body", "the body must be a JSON object");
    for (auto it = j.begin(); it != j.end(); ++it)
        if (it.key() != "bbox" && it.key() != "max_error")
            throw bad_parameter(it.key(), "unknown field '" + it.key() + "' (known: bbox, max_error)");
    if (!j.contains("bbox")) throw bad_parameter("bbox", "bbox [w,s,e,n] is required");
    if (!j.contains("max_error")) throw bad_parameter("max_error", "max_error (metres) is required");
    RefineQuery q;
    q.bbox = parse_bbox_json("bbox", j["bbox"]);
    const auto& me = j["max_error"];
    if (!me.is_number() || !std::isfinite(me.get<double>()))
        throw bad_parameter("max_error", "max_error must be a finite number");
    q.max_error = me.get<double>();
    if (q.max_error < 0) throw bad_parameter("max_error", "max_error must be >= 0 metres");
    return q;
}

static std::string trim(const std::string& s) {
    size_t a = s.find_first_not_of(" \t"), b = s.find_last_not_of(" \t");
    return a == std::string::npos ? "" : s.substr(a, b - a + 1);
}

std::set<std::string> select_extensions(const std::string& accept) {
    static const std::set<std::string> known = {"octvertexnormals", "watermask", "metadata"};
    std::set<std::string> out;
    std::stringstream ranges(accept);
    std::string range;
    while (std::getline(ranges, range, ',')) {
        std::stringstream parts(range);
        std::string media, param;
        std::getline(parts, media, ';');
        if (trim(media) != "application/vnd.quantized-mesh") continue;
        std::set<std::string> wanted;
        bool refused = false;
        while (std::getline(parts, param, ';')) {
            param = trim(param);
            if (param.rfind("extensions=", 0) == 0) {
                std::stringstream names(param.substr(11));
                std::string n;
                while (std::getline(names, n, '-'))
                    if (known.count(n)) wanted.insert(n);
            } else if (param.rfind("q=", 0) == 0) {
                const std::string q = param.substr(2);
                if (q == "0" || q == "0.0" || q == "0.00" || q == "0.000") refused = true;
            }
        }
        if (!refused) out.insert(wanted.begin(), wanted.end());
    }
    return out;
}

std::string extensions_key(const std::set<std::string>& extensions) {
    std::string key;
    for (const auto& e : extensions) key += (key.empty() ? "" : "-") + e;
    return key;
}

}  // namespace terrain::api
