// The production pipeline behind the service (plugged in by default_pipeline(), pipeline.h):
// build = ingest -> TIN in the geographic plane -> QEM collapse forest -> tile pyramid, storing
// the progressive mesh (max-zoom cut) beside the tiles; /mesh and refinements expand that
// progressive mesh's collapse trees only inside the requested box.
#pragma once

#include "service/pipeline.h"

namespace terrain::service {

BuildSummary build_terrain(BuildContext& ctx);
api::MeshResponse mesh_of_box(const TerrainView& terrain, const api::MeshQuery& query);
void refine_terrain(const RefineContext& ctx);

}  // namespace terrain::service
