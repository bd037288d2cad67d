// Greedy-insertion heightfield triangulation, the baseline the tiles are compared against:
// M. Garland and P. S. Heckbert, "Fast Polygonal Approximation of Terrains and Height Fields",
// CMU-CS-95-181, 1995 (algorithm III, "greedy insertion" into a Delaunay triangulation; the method
// the Delatin library implements). Start from the grid's four corners as two triangles and insert,
// one at a time, the grid post with the largest vertical error against the current surface, until a
// triangle count is reached. Every vertex is a grid post, so the surface interpolates the data.
//
// Unlike the simplifiers beside it this does not work on a progressive mesh: it refines from the
// coarsest mesh upwards, straight from the grid.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "terrain/mesh/mesh.h"

namespace terrain {

// A regular grid of height posts: post (i, j), i < width, j < height, sits at
// (x0 + i dx, y0 + j dy) with height heights[j * width + i]. dx and dy are the post spacing in
// metres (or any units in which a Delaunay triangulation is wanted: the triangulation is Delaunay
// in (x, y), so an anisotropic grid should be given its true spacings).
struct HeightGrid {
    int width = 0, height = 0;
    std::vector<double> heights;
    double x0 = 0, y0 = 0, dx = 1, dy = 1;
};

struct GreedyInsertionResult {
    Mesh mesh;                          // vertices at posts (x, y, height), triangles CCW in xy
    std::vector<uint32_t> vertex_posts; // grid index j * width + i of each vertex, insertion order
    double max_error = 0;               // largest |height - surface| over all posts at the end
    size_t target_triangles = 0;
    bool exact = false;                 // mesh.face_count() == target_triangles
};

// Inserts posts until the mesh has `target_triangles` triangles (at least the initial 2; at most
// 2 (width-1)(height-1), every post a vertex). Posts of zero error are still inserted when the
// target asks for more triangles than the error needs. An interior post adds two triangles, a post
// on the grid border one; when one triangle is left to add and the worst post is interior, the
// worst border post is inserted instead, and if none is left the run ends one short
// (exact = false). Ties in error go to the lower grid index, so the result is deterministic.
// With stop_error >= 0 the run also ends as soon as no post is farther than stop_error from the
// surface (the paper's error threshold; exact is then false unless the count happened to match).
// Throws std::invalid_argument for a grid under 2 x 2 posts, a heights array of the wrong size, a
// non-finite height, or non-positive or non-finite spacings.
GreedyInsertionResult greedy_insertion(const HeightGrid& grid, size_t target_triangles, double stop_error = -1);

}  // namespace terrain
