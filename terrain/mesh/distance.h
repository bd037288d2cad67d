// Point-to-triangle distance, shared by the error measurer and the progressive mesh's ET.
#pragma once

#include "terrain/mesh/mesh.h"

namespace terrain {

// Exact distance from p to triangle abc (closest point by Voronoi regions; works for degenerate
// triangles too).
double point_triangle_distance(Vec3 p, Vec3 a, Vec3 b, Vec3 c);

}  // namespace terrain
