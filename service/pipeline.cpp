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

std::string build_limit_error(uint64_t points, uint64_t max_points, uint64_t max_job_memory) {
    auto mib = [](uint64_t bytes) { return std::to_string((bytes + (1ull << 20) - 1) >> 20) + " MiB"; };
    if (max_points && points > max_points)
        return std::to_string(points) + " points is more than this server's limit of " + std::to_string(max_points) +
               " points per terrain (--max-points)";
    if (max_job_memory && estimate_build_bytes(points) > max_job_memory)
        return "a build of " + std::to_string(points) + " points needs about " + mib(estimate_build_bytes(points)) +
               " (64 MiB + 1 KiB per point), more than this server's limit of " + mib(max_job_memory) +
               " per job (--max-job-memory)";
    return "";
}

}  // namespace terrain::service
