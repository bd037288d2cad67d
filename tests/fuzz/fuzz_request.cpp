// Harness of the REST request parsing (api/validate.h). The first byte picks the parser, the rest
// is the text as the route hands it over (httplib has already split and percent-decoded it).
// An accepted value must satisfy the rule the parser documents, since handlers use it unchecked.
#include <cmath>
#include <string>

#include "api/problem.h"
#include "api/validate.h"
#include "tests/fuzz/fuzz_targets.h"

namespace terrain::fuzz {

namespace {

void require(bool ok, const std::string& what) {
    if (!ok) throw Violation(what);
}

void check_bbox(const api::Bbox& b) {
    require(std::isfinite(b.w) && std::isfinite(b.s) && std::isfinite(b.e) && std::isfinite(b.n), "bbox: non-finite");
    require(b.w < b.e && b.s < b.n, "bbox: empty or inverted box accepted");
    require(std::abs(b.w) <= 180 && std::abs(b.e) <= 180 && std::abs(b.s) <= 90 && std::abs(b.n) <= 90,
            "bbox: beyond the WGS84 range");
}

// "a=1&b=2" -> {a:1, b:2}; a key without '=' gets an empty value (as httplib does).
api::Params split_query(const std::string& q) {
    api::Params p;
    size_t start = 0;
    while (start <= q.size()) {
        size_t amp = q.find('&', start);
        if (amp == std::string::npos) amp = q.size();
        const std::string kv = q.substr(start, amp - start);
        const size_t eq = kv.find('=');
        if (!kv.empty()) p.emplace(kv.substr(0, eq), eq == std::string::npos ? "" : kv.substr(eq + 1));
        start = amp + 1;
    }
    return p;
}

std::vector<std::string> split(const std::string& s, char sep, size_t parts) {
    std::vector<std::string> out;
    size_t start = 0;
    while (out.size() + 1 < parts) {
        const size_t at = s.find(sep, start);
        if (at == std::string::npos) break;
        out.push_back(s.substr(start, at - start));
        start = at + 1;
    }
    out.push_back(s.substr(start));
    out.resize(parts);
    return out;
}

}  // namespace

int request(const uint8_t* data, size_t size) {
    if (size == 0) return 0;
    const std::string text(reinterpret_cast<const char*>(data) + 1, size - 1);
    try {
        switch (data[0] % 8) {
            case 0: check_bbox(api::parse_bbox("bbox", text)); break;
            case 1: {
                const auto zxy = split(text, '/', 3);
                const api::TileId t = api::parse_tile(zxy[0], zxy[1], zxy[2]);
                require(t.z >= 0 && t.z <= api::kMaxZoomLimit, "tile: level outside 0..24 accepted");
                require(t.x < (2ull << t.z) && t.y < (1ull << t.z), "tile: x/y outside the level accepted");
                break;
            }
            case 2: {
                const api::RefineQuery q = api::parse_refine_body(text);
                check_bbox(q.bbox);
                require(std::isfinite(q.max_error) && q.max_error >= 0, "refine: bad max_error accepted");
                break;
            }
            case 3: {
                const api::BuildOptions o = api::parse_build_options(split_query(text));
                require(o.name.size() <= 200, "upload: name over 200 characters accepted");
                require(std::isfinite(o.target_error) && o.target_error > 0, "upload: bad target_error accepted");
                require(o.max_zoom >= -1 && o.max_zoom <= api::kMaxZoomLimit, "upload: bad max_zoom accepted");
                require(o.anneal_seconds >= 0 && o.anneal_seconds <= api::kMaxAnnealSeconds, "upload: bad anneal_seconds");
                if (!o.crs.empty()) api::parse_crs_syntax(o.crs);
                break;
            }
            case 4: {
                const api::MeshQuery q = api::parse_mesh_query(split_query(text));
                check_bbox(q.bbox);
                require(std::isfinite(q.max_error) && q.max_error >= 0, "mesh: bad max_error accepted");
                require(q.format == "json" || q.format == "ply", "mesh: unknown format accepted");
                break;
            }
            case 5: {
                const auto ext = api::select_extensions(text);
                for (const auto& e : ext)
                    require(e == "octvertexnormals" || e == "watermask" || e == "metadata", "Accept: unknown extension kept");
                const std::string key = api::extensions_key(ext);
                require(api::extensions_key(api::select_extensions("application/vnd.quantized-mesh;extensions=" + key)) == key,
                        "Accept: extension key does not round-trip");
                break;
            }
            case 6: {
                const auto codes = api::parse_crs_syntax(text);
                require(codes.size() == 1 || codes.size() == 2, "crs: wrong number of codes");
                for (int c : codes) require(c > 0, "crs: non-positive code");
                break;
            }
            case 7: {
                if (api::is_valid_id(text)) {
                    require(text.size() == 32, "id: wrong length accepted");
                    for (char c : text) require((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'), "id: non-hex accepted");
                }
                const long long v = api::parse_integer("n", text, -1000, 1000);
                require(v >= -1000 && v <= 1000, "integer outside its range accepted");
                break;
            }
        }
    } catch (const api::ApiError&) {
        return 0;
    }
    return 1;
}

}  // namespace terrain::fuzz
