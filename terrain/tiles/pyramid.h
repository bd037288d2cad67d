// The level-of-detail pyramid: for each TMS level, the progressive mesh is cut so that no original
// post is farther (vertically) than the level's target error from the surface, and that ONE global
// mesh is clipped exactly to every tile rectangle of the level (clip.h), so neighbouring tiles
// share their border vertices and heights: crack-free by construction.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "terrain/geo/geo_plane.h"
#include "terrain/pm/progressive_mesh.h"
#include "terrain/tiles/level_cut.h"
#include "terrain/tiles/tms.h"

namespace terrain {

struct PyramidOptions {
    int max_zoom = -1;           // -1: the level matching the data's post spacing (max_zoom_for_spacing)
    double post_spacing_m = 0;   // needed when max_zoom is -1
    // A level's target vertical error is quality x CesiumJS's geometric error for that level
    // (level_geometric_error): 1 serves exactly what Cesium assumes; smaller is finer.
    double quality = 1.0;
    double min_error = 0;        // no level is cut finer than this (metres)
    // Simulated annealing of each level's mesh at its greedy size (terrain/simplify/anneal.h),
    // seconds in all (energy set-up included), coarse to fine, each level an equal share of what is
    // left (a level with fewer than kMinAnnealFaces triangles passes its share on); 0 keeps the
    // greedy cuts. A level keeps its annealed mesh only when that lowers its max vertical error
    // at the posts; the next level is cut (expanded) from it, so levels need not nest.
    double anneal_seconds = 0;
    uint64_t anneal_seed = 1;
    std::function<void(double fraction, const char* what)> progress;  // what: "tile" or "anneal"; may be empty
};

struct LevelReport {
    int z = 0;
    double target_error = 0;     // metres
    double measured_error = 0;   // max vertical error over all posts of the level's global mesh
    double greedy_error = 0;     // the same for the greedy cut, before annealing (== measured_error when not annealed)
    bool annealed = false;       // the annealed mesh was kept (it lowered the error at the same size)
    size_t anneal_moves = 0, anneal_accepted = 0;
    double anneal_seconds = 0;   // annealing loop and energy set-up
    size_t posts_over = 0;       // posts above target (0 unless an expansion was refused)
    size_t mesh_triangles = 0;   // the level's global mesh
    size_t tiles = 0, tile_triangles = 0, bytes = 0;  // what was written (gzip bytes)
    size_t fill_triangles = 0;   // of tile_triangles (before merging), the fill where the data is not (fill.h)
};

struct PyramidResult {
    int max_zoom = 0;
    GeoRect bounds;                                  // of the data, degrees
    std::vector<std::vector<TileRange>> available;   // per level 0..max_zoom
    std::vector<LevelReport> levels;
};

// Receives every tile: gzip-compressed quantized-mesh bytes with all extensions (octvertexnormals,
// watermask, metadata); a server strips what the client did not ask for.
using TileSink = std::function<void(const TileId&, const std::vector<uint8_t>&)>;

constexpr double kFillHeight = 0;  // metres above the ellipsoid, where a tile has no data (fill.h)
constexpr size_t kMinAnnealFaces = 32;  // below this a level has too few edges to move

// Cuts `pm` (a terrain progressive mesh in `plane`'s coordinates, in its coarsest state) level by
// level, finest last, and hands every tile to `sink`. On return `pm` holds the max-zoom cut.
// (Why the geographic plane and not ENU: see geo_plane.h.)
PyramidResult build_pyramid(ProgressiveMesh& pm, const GeoPlane& plane, const PyramidOptions& options,
                            const TileSink& sink);

// Cuts the tiles of level z intersecting `region` (degrees) from pm's current mesh; used for the
// pyramid and for re-cutting after a bbox refinement. `available` (all levels) feeds each tile's
// metadata extension. Returns the tiles written and their stats in `report`.
std::vector<TileId> cut_level_tiles(const ProgressiveMesh& pm, const GeoPlane& plane, int z, const GeoRect& region,
                                    const std::vector<std::vector<TileRange>>& available, const TileSink& sink,
                                    LevelReport& report);

// Rows of consecutive tiles as availability ranges (sorted by y then x).
std::vector<TileRange> ranges_of(int z, std::vector<TileId> tiles);

}  // namespace terrain
