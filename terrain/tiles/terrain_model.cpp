#include "terrain/tiles/terrain_model.h"

#include "terrain/simplify/qem.h"
#include "terrain/triangulate/delaunay.h"

namespace terrain {

TerrainModel build_terrain_model(const IngestResult& data, double max_edge_factor) {
    const GeoPlane plane(0.5 * (data.bounds[0] + data.bounds[2]), 0.5 * (data.bounds[1] + data.bounds[3]));
    TriangulateOptions to;
    to.max_edge_factor = max_edge_factor;
    if (data.is_raster()) to.post_spacing = data.post_spacing_m;
    if (!data.raster_cells.empty()) to.grid_width = data.raster_width, to.grid_cells = &data.raster_cells;
    Mesh tin = triangulate(plane.forward(data.lonlath), to);
    const size_t tin_triangles = tin.face_count();
    TerrainModel model{plane, ProgressiveMesh(std::move(tin), SurfaceKind::terrain), tin_triangles, 0};
    model.coarsest_faces = simplify_qem(model.pm, 2).output_faces;
    return model;
}

}  // namespace terrain
