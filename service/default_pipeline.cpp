// Production wiring of the pipeline into the service (see service/pipeline.h for the contract):
// the build (ingest -> triangulate -> simplify -> tile) and the /mesh and refinement operations
// are service/terrain_pipeline.cpp. Kept apart from terrain_service_core so the service tests,
// which plug in their own pipelines, do not link the terrain modules.
#include "api/upload_probe.h"
#include "service/pipeline.h"
#include "service/terrain_pipeline.h"

namespace terrain::service {

Pipeline default_pipeline() {
    Pipeline p;
    p.build = build_terrain;
    p.ops.mesh = mesh_of_box;
    p.ops.refine = refine_terrain;
    p.ops.validate_crs = validate_crs_with_proj;
    p.ops.probe_upload = api::probe_upload;
    return p;
}

}  // namespace terrain::service
