// From ingested points to the progressive mesh the tiles are cut from: the points in their
// geographic plane (geo_plane.h: tiles are linear in lon/lat), a Delaunay TIN, and a collapse
// forest built by QEM down to the coarsest mesh that legal collapses reach. Level cuts and bbox
// refinements then only expand it.
#pragma once

#include "terrain/geo/geo_plane.h"
#include "terrain/ingest/ingest.h"
#include "terrain/pm/progressive_mesh.h"

namespace terrain {

struct TerrainModel {
    GeoPlane plane;
    ProgressiveMesh pm;
    size_t tin_triangles = 0;
    size_t coarsest_faces = 0;
};

TerrainModel build_terrain_model(const IngestResult& data, double max_edge_factor = 3.0);

}  // namespace terrain
