// The part of a progressive mesh's current surface over an xy rectangle, found without visiting
// the rest: what the tile cutter and the bbox endpoints read after a local refinement, at a cost
// that follows the triangles over the region, not the size of the data set.
#pragma once

#include <cstdint>
#include <vector>

#include "terrain/pm/progressive_mesh.h"

namespace terrain {

// Every alive triangle whose xy bounds meet `region`, plus the whole star of each of their corners
// (so per-vertex quantities such as normals come out as on the full mesh). Triangles appear in
// increasing original-triangle order and vertices in increasing node order, as in
// ProgressiveMesh::current_mesh(), so a cut from this mesh equals a cut from the full one.
// `visible_out`, when given, receives the node id of each output vertex.
//
// How: seeds are the stars of the visible representatives of the original vertices inside the
// region (grown until it holds one, for regions smaller than the post spacing); from them a flood
// across shared edges collects the triangles meeting the rectangle that holds the region and
// those representatives. A triangle over the region is reached as long as it is edge-connected to
// a seed within that rectangle (true wherever the surface covers it without a hole cutting it off).
Mesh region_mesh(const ProgressiveMesh& pm, const XYBox& region, std::vector<uint32_t>* visible_out = nullptr);

}  // namespace terrain
