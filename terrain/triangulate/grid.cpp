// A TIN cut from raster posts cell by cell (see grid.h).
//
// Why: the Delaunay triangulation of posts on a (near-)rectangular grid is the grid itself with
// each cell split along one diagonal, the one whose opposite corner lies outside the circle through
// the other three. Building it directly is O(n) with no search and no point location, and needs only
// the output triangles plus 5 bytes per cell, where the general algorithm spends ~136 bytes and
// ~1.4 us per point. The result is checked, not assumed: every edge shared by two cells must be
// locally Delaunay and every cell convex with the orientation of the others; a grid that fails (a
// strongly sheared geotransform) goes back to the general algorithm. Predicates are CGAL's exact
// ones on the xy projection, so each cell gets the diagonal the general algorithm would pick for the
// same four points (exactly cocircular cells excepted: both diagonals are Delaunay, we take a-c).
//
// Where the general algorithm and this one differ: at the outline. A row of constant latitude bows
// in a tangent plane, so the convex hull of the posts has slivers outside the grid; those are not
// triangles of the grid, and the hole rule would drop most of them anyway.
#include "terrain/triangulate/grid.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Projection_traits_xy_3.h>

namespace terrain::triangulate_detail {

namespace {

using Gt = CGAL::Projection_traits_xy_3<CGAL::Exact_predicates_inexact_constructions_kernel>;
using P = Gt::Point_2;

constexpr uint32_t kNone = UINT32_MAX;

// A cell's corners in cycle order: a = (r, c), b = (r, c+1), c = (r+1, c+1), d = (r+1, c).
// Its triangles are named by the corner they omit; a cell holds at most two (bit k: omits corner k).
// The cell's sides as corner pairs: top a-b, right b-c, bottom d-c, left a-d.
constexpr int kSide[4][2] = {{0, 1}, {1, 2}, {3, 2}, {0, 3}};

struct Cell {
    uint32_t v[4];
};

P point(const Vec3& v) { return P(v.x, v.y, v.z); }

// The corner opposite side s in the cell's triangle on that side, or kNone when no triangle has it.
uint32_t opposite(const Cell& cell, uint8_t tris, int s) {
    const int i = kSide[s][0], j = kSide[s][1];
    for (int k = 0; k < 4; ++k) {
        if (k == i || k == j) continue;
        const int l = 6 - i - j - k;  // the remaining corner
        if (tris & (1 << k)) return cell.v[l];
    }
    return kNone;
}

}  // namespace

std::optional<std::vector<Triangle>> triangulate_grid(const std::vector<Vec3>& pts, int width,
                                                      const std::vector<uint32_t>& cells,
                                                      const TriangulateOptions& opt, TriangulateStats& stats) {
    const size_t n = pts.size();
    if (width < 2 || cells.size() != n) return std::nullopt;
    uint32_t max_cell = 0;
    for (uint32_t c : cells) max_cell = std::max(max_cell, c);
    const size_t w = static_cast<size_t>(width);
    const size_t h = static_cast<size_t>(max_cell) / w + 1;
    if (h < 2) return std::nullopt;

    // Post index by grid position (kNone = nodata).
    std::vector<uint32_t> at(w * h, kNone);
    for (size_t i = 0; i < n; ++i) {
        if (at[cells[i]] != kNone) return std::nullopt;  // two points in one cell: not a raster's posts
        at[cells[i]] = static_cast<uint32_t>(i);
    }

    const Gt gt;
    const auto orient = gt.orientation_2_object();
    const auto in_circle = gt.side_of_oriented_circle_2_object();
    auto orientation = [&](uint32_t a, uint32_t b, uint32_t c) { return orient(point(pts[a]), point(pts[b]), point(pts[c])); };

    auto cell_at = [&](size_t r, size_t c) {
        return Cell{{at[r * w + c], at[r * w + c + 1], at[(r + 1) * w + c + 1], at[(r + 1) * w + c]}};
    };

    // Pass 1: choose each cell's triangles. All cells must turn the same way (the raster's row order
    // may run north or south, so the sign is learnt from the first cell with three posts).
    const size_t cw = w - 1, ch = h - 1;
    std::vector<uint8_t> tris(cw * ch, 0);
    CGAL::Orientation turn = CGAL::COLLINEAR;
    size_t count = 0;
    for (size_t r = 0; r < ch; ++r)
        for (size_t c = 0; c < cw; ++c) {
            const Cell cell = cell_at(r, c);
            int missing = -1, valid = 0;
            for (int k = 0; k < 4; ++k) {
                if (cell.v[k] != kNone) ++valid;
                else missing = k;
            }
            if (valid < 3) continue;
            uint8_t t = 0;
            if (valid == 3) {
                t = static_cast<uint8_t>(1 << missing);
            } else {
                // Diagonal a-c keeps the triangles omitting b and d; it is Delaunay unless d lies
                // inside the circle through a, b, c (taken counter-clockwise).
                const CGAL::Orientation o = orientation(cell.v[0], cell.v[1], cell.v[2]);
                if (o == CGAL::COLLINEAR) return std::nullopt;
                const P pa = point(pts[cell.v[0]]), pb = point(pts[cell.v[1]]), pc = point(pts[cell.v[2]]);
                const CGAL::Oriented_side s = o == CGAL::COUNTERCLOCKWISE ? in_circle(pa, pb, pc, point(pts[cell.v[3]]))
                                                                          : in_circle(pa, pc, pb, point(pts[cell.v[3]]));
                t = s == CGAL::ON_POSITIVE_SIDE ? (1 << 0 | 1 << 2) : (1 << 1 | 1 << 3);
            }
            // Each triangle, its corners in cell cycle order, must turn the common way (so the cell
            // is convex where split and no cell folds over another).
            for (int k = 0; k < 4; ++k) {
                if (!(t & (1 << k))) continue;
                uint32_t tv[3];
                for (int j = 0, m = 0; j < 4; ++j)
                    if (j != k) tv[m++] = cell.v[j];
                const CGAL::Orientation o = orientation(tv[0], tv[1], tv[2]);
                if (o == CGAL::COLLINEAR) return std::nullopt;
                if (turn == CGAL::COLLINEAR) turn = o;
                if (o != turn) return std::nullopt;
                ++count;
            }
            tris[r * cw + c] = t;
        }
    if (count == 0) return std::nullopt;

    // Pass 2: every edge between two cells must be locally Delaunay: the far corner of the
    // neighbour's triangle outside the circle of ours. Together with the in-cell diagonals this
    // makes the whole grid TIN locally, hence (within the grid's outline) globally, Delaunay.
    auto delaunay_edge = [&](uint32_t p, uint32_t q, uint32_t x, uint32_t y) {
        if (x == kNone || y == kNone) return true;
        P pp = point(pts[p]), pq = point(pts[q]), px = point(pts[x]);
        if (orient(pp, pq, px) == CGAL::CLOCKWISE) std::swap(pp, pq);
        return in_circle(pp, pq, px, point(pts[y])) != CGAL::ON_POSITIVE_SIDE;
    };
    for (size_t r = 0; r < ch; ++r)
        for (size_t c = 0; c < cw; ++c) {
            const uint8_t t = tris[r * cw + c];
            if (!t) continue;
            const Cell cell = cell_at(r, c);
            if (c + 1 < cw && tris[r * cw + c + 1]) {  // right side against the neighbour's left
                const Cell nb = cell_at(r, c + 1);
                if (!delaunay_edge(cell.v[1], cell.v[2], opposite(cell, t, 1), opposite(nb, tris[r * cw + c + 1], 3)))
                    return std::nullopt;
            }
            if (r + 1 < ch && tris[(r + 1) * cw + c]) {  // bottom side against the neighbour's top
                const Cell nb = cell_at(r + 1, c);
                if (!delaunay_edge(cell.v[3], cell.v[2], opposite(cell, t, 2), opposite(nb, tris[(r + 1) * cw + c], 0)))
                    return std::nullopt;
            }
        }
    // Pass 3: emit, counter-clockwise, through the fixed hole rule.
    const bool hole_rule = opt.max_edge_factor > 0;
    const double max2 = (opt.max_edge_factor * opt.post_spacing) * (opt.max_edge_factor * opt.post_spacing);
    auto too_long = [&](uint32_t a, uint32_t b) {
        const double dx = pts[a].x - pts[b].x, dy = pts[a].y - pts[b].y;
        return dx * dx + dy * dy > max2;
    };
    std::vector<Triangle> out;
    out.reserve(count);
    for (size_t r = 0; r < ch; ++r)
        for (size_t c = 0; c < cw; ++c) {
            const uint8_t t = tris[r * cw + c];
            if (!t) continue;
            const Cell cell = cell_at(r, c);
            for (int k = 0; k < 4; ++k) {
                if (!(t & (1 << k))) continue;
                uint32_t tv[3];
                for (int j = 0, m = 0; j < 4; ++j)
                    if (j != k) tv[m++] = cell.v[j];
                ++stats.delaunay_triangles;
                if (hole_rule && (too_long(tv[0], tv[1]) || too_long(tv[1], tv[2]) || too_long(tv[2], tv[0]))) {
                    ++stats.dropped_long_triangles;
                    continue;
                }
                out.push_back(turn == CGAL::COUNTERCLOCKWISE ? Triangle{tv[0], tv[1], tv[2]} : Triangle{tv[0], tv[2], tv[1]});
            }
        }
    if (hole_rule) stats.fixed_max_edge = opt.max_edge_factor * opt.post_spacing;
    return out;
}

}  // namespace terrain::triangulate_detail
