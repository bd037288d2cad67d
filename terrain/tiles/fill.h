// Closing a tile over the part of its rectangle the data does not cover.
//
// CesiumJS draws a tile's triangles and nothing else: a tile that covers only the data leaves the
// rest of its rectangle open (the globe shows through as a hole), and a root tile that is not
// available is never drawn at all, so half the globe disappears. Every tile therefore covers its
// whole rectangle: the data where it has data, and elsewhere a fill surface at a fixed ellipsoidal
// height (0 m: the ellipsoid, which is what CesiumJS draws without terrain).
//
// Crack-free like the data: the fill's only vertices on a tile side are the data's own crossing
// points (bit-identical in both neighbours, clip.h) and fixed fractions k / subdivisions of the
// side that the data does not cover there, which both neighbours compute alike. Inside, a fixed
// grid at the same fractions keeps long fill triangles close to the ellipsoid (a root tile spans
// 180 degrees). Holes inside the data (nodata inside the outline) touch no tile side and stay
// open: filling them would dig pits to the ellipsoid in the middle of the terrain.
#pragma once

#include <cstddef>
#include <vector>

#include "terrain/mesh/mesh.h"
#include "terrain/tiles/tms.h"

namespace terrain {

constexpr int kFillSubdivisions = 16;  // level 0: 11.25 degree steps, chords within 31 km of the
                                       // ellipsoid (its geometric error is 77 km)

// `vertices` (lon, lat, height) and `triangles` (CCW in lon/lat) are a tile's data clipped to
// `rect`. Appends the fill's new vertices (at `height`) and its triangles (CCW, using the data's
// border vertices where they meet it). Returns the number of triangles added (0 when the data
// covers the rectangle).
size_t fill_tile(const GeoRect& rect, std::vector<Vec3>& vertices, std::vector<Triangle>& triangles,
                 double height = 0, int subdivisions = kFillSubdivisions);

}  // namespace terrain
