// The parts of the pipeline seam (service/pipeline.h) that need no terrain module: overlay
// lookup and the CRS check. The production wiring is service/default_pipeline.cpp.
#include "service/pipeline.h"

#include <proj.h>

#include <filesystem>

#include "api/problem.h"
#include "api/upload_probe.h"
#include "api/validate.h"

namespace terrain::service {

std::optional<std::string> TerrainView::find(const std::string& relative) const {
    std::error_code ec;
    for (auto it = layer_dirs.rbegin(); it != layer_dirs.rend(); ++it) {
        std::string p = *it + "/" + relative;
        if (std::filesystem::is_regular_file(p, ec)) return p;
    }
    std::string p = base_dir + "/" + relative;
    if (std::filesystem::is_regular_file(p, ec)) return p;
    return std::nullopt;
}

void validate_crs_with_proj(const std::string& crs) {
    const std::vector<int> codes = api::parse_crs_syntax(crs);
    PJ_CONTEXT* ctx = proj_context_create();  // one per call: PROJ contexts are not thread-safe
    proj_log_level(ctx, PJ_LOG_NONE);
    std::string problem;
    for (size_t i = 0; i < codes.size() && problem.empty(); ++i) {
        const std::string code = std::to_string(codes[i]);
        PJ* obj = proj_create_from_database(ctx, "EPSG", code.c_str(), PJ_CATEGORY_CRS, 0, nullptr);
        if (!obj) {
            problem = "EPSG:" + code + " is not a CRS in the PROJ database";
        } else {
            const bool vertical = proj_get_type(obj) == PJ_TYPE_VERTICAL_CRS;
            if (i == 0 && vertical) problem = "EPSG:" + code + " is a vertical CRS; name the horizontal one first (EPSG:H+V)";
            if (i == 1 && !vertical) problem = "EPSG:" + code + " after '+' must be a vertical CRS";
            proj_destroy(obj);
        }
    }
    proj_context_destroy(ctx);
    if (!problem.empty()) throw api::ApiError(400, "unknown-crs", "Unknown CRS", "crs '" + crs + "': " + problem, "crs");
}

}  // namespace terrain::service
