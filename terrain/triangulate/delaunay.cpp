// Delaunay triangulation of terrain points (see delaunay.h). The only CGAL Delaunay translation unit:
// CGAL::Delaunay_triangulation_2 over Projection_traits_xy_3<Epick> (exact predicates, so the result
// is the true Delaunay triangulation of the xy projection), points inserted in spatial-sort order
// (Hilbert curve) with the previous vertex as hint, each vertex carrying its input index.
//
// Memory: the triangulation costs about 136 bytes per point (a vertex of 40 B plus two faces of
// 48 B); next to it live a 4-byte index per point for the sort (freed before extraction) and the
// output triangles (24 B per point, reserved at their exact count); the output positions are
// copied after the triangulation is freed. Measured peak on trinidad.nc: about 173 B per point.
#include "terrain/triangulate/delaunay.h"
#include "terrain/triangulate/grid.h"

#include <CGAL/Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Projection_traits_xy_3.h>
#include <CGAL/Spatial_sort_traits_adapter_2.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>
#include <CGAL/spatial_sort.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <string>

namespace terrain {

namespace {

using Epick = CGAL::Exact_predicates_inexact_constructions_kernel;
using Gt = CGAL::Projection_traits_xy_3<Epick>;
using Vb = CGAL::Triangulation_vertex_base_with_info_2<uint32_t, Gt>;
using Fb = CGAL::Triangulation_face_base_2<Gt>;
using Tds = CGAL::Triangulation_data_structure_2<Vb, Fb>;
using Dt = CGAL::Delaunay_triangulation_2<Gt, Tds>;
using Point = Gt::Point_2;  // = Epick::Point_3

// Index -> Point_3 on the fly, so sorting needs no copy of the points.
struct IndexToPoint {
    using key_type = uint32_t;
    using value_type = Point;
    using reference = Point;
    using category = boost::readable_property_map_tag;
    const Vec3* base;
    friend Point get(const IndexToPoint& m, uint32_t i) {
        const Vec3& v = m.base[i];
        return Point(v.x, v.y, v.z);
    }
};

double dist2_xy(const Vec3& a, const Vec3& b) {
    const double dx = a.x - b.x, dy = a.y - b.y;
    return dx * dx + dy * dy;
}

bool nearly_collinear(const std::vector<Vec3>& p) {
    double mx = 0, my = 0;
    for (const Vec3& v : p) mx += v.x, my += v.y;
    mx /= static_cast<double>(p.size());
    my /= static_cast<double>(p.size());
    double sxx = 0, syy = 0, sxy = 0;
    for (const Vec3& v : p) {
        const double dx = v.x - mx, dy = v.y - my;
        sxx += dx * dx, syy += dy * dy, sxy += dx * dy;
    }
    // Principal axis direction of the xy scatter.
    const double angle = 0.5 * std::atan2(2 * sxy, sxx - syy);
    const double ux = std::cos(angle), uy = std::sin(angle);
    double lo = INFINITY, hi = -INFINITY, width = 0;
    for (const Vec3& v : p) {
        const double dx = v.x - mx, dy = v.y - my;
        const double along = dx * ux + dy * uy;
        lo = std::min(lo, along), hi = std::max(hi, along);
        width = std::max(width, std::abs(-dx * uy + dy * ux));
    }
    return width <= 1e-6 * (hi - lo);
}

}  // namespace

Mesh triangulate(const std::vector<Vec3>& enu, const TriangulateOptions& opt, TriangulateStats* stats_out) {
    const size_t n = enu.size();
    if (n < 3) throw TriangulationError(std::to_string(n) + " points: at least 3 are needed to triangulate");
    if (n >= std::numeric_limits<uint32_t>::max())
        throw TriangulationError("too many points for 32-bit vertex indices: " + std::to_string(n));
    for (size_t i = 0; i < n; ++i)
        if (!std::isfinite(enu[i].x) || !std::isfinite(enu[i].y) || !std::isfinite(enu[i].z))
            throw TriangulationError("point " + std::to_string(i) + " has a non-finite coordinate");
    if (opt.post_spacing < 0 || !std::isfinite(opt.post_spacing) || !std::isfinite(opt.max_edge_factor))
        throw TriangulationError("post spacing and max edge factor must be finite, spacing >= 0");

    // Exactly collinear input is caught by CGAL (dimension 1), but a line of points that went through
    // a map projection and the ENU frame is only collinear up to rounding: treat a point set whose
    // width across its principal axis is below 1e-6 of its length (1 mm per km) as collinear too.
    if (nearly_collinear(enu)) throw TriangulationError("all points are collinear: cannot triangulate");

    TriangulateStats stats;
    stats.points = n;
    std::vector<Triangle> triangles;
    // Raster posts: cut the grid when it is a valid Delaunay TIN as laid out (the local hole rule
    // needs the general triangulation's edge lengths, so it stays on the general path).
    if (opt.grid_cells && (opt.post_spacing > 0 || opt.max_edge_factor <= 0)) {
        TriangulateStats grid_stats = stats;
        if (auto t = triangulate_detail::triangulate_grid(enu, opt.grid_width, *opt.grid_cells, opt, grid_stats)) {
            triangles = std::move(*t);
            stats = grid_stats;
            stats.method = "grid";
        }
    }
    if (stats.method.empty()) {
        stats.method = "delaunay";
        Dt dt;
        {
            std::vector<uint32_t> order(n);
            std::iota(order.begin(), order.end(), 0u);
            const IndexToPoint map{enu.data()};
            CGAL::spatial_sort(order.begin(), order.end(), CGAL::Spatial_sort_traits_adapter_2<Gt, IndexToPoint>(map));
            Dt::Vertex_handle hint;
            for (uint32_t i : order) {
                const size_t before = dt.number_of_vertices();
                Dt::Vertex_handle v = dt.insert(get(map, i), hint == Dt::Vertex_handle() ? Dt::Face_handle() : hint->face());
                if (dt.number_of_vertices() == before)
                    throw TriangulationError("points " + std::to_string(v->info()) + " and " + std::to_string(i) +
                                             " have the same x, y: merge duplicates before triangulating");
                v->info() = i;
                hint = v;
            }
        }
        if (dt.dimension() < 2) throw TriangulationError("all points are collinear: cannot triangulate");

        // Per-vertex spacing for the local hole rule: median xy length of the vertex's finite edges.
        std::vector<float> spacing;
        const bool hole_rule = opt.max_edge_factor > 0;
        const bool local = hole_rule && opt.post_spacing == 0;
        if (local) {
            spacing.assign(n, 0.f);
            std::vector<double> len;
            for (auto v = dt.finite_vertices_begin(); v != dt.finite_vertices_end(); ++v) {
                len.clear();
                const Vec3& p = enu[v->info()];
                auto c = dt.incident_vertices(v), done = c;
                do {
                    if (!dt.is_infinite(c)) len.push_back(dist2_xy(p, enu[c->info()]));
                } while (++c != done);
                std::nth_element(len.begin(), len.begin() + len.size() / 2, len.end());
                spacing[v->info()] = static_cast<float>(std::sqrt(len[len.size() / 2]));
            }
            std::vector<float> sorted(spacing);
            std::nth_element(sorted.begin(), sorted.begin() + n / 2, sorted.end());
            stats.median_local_spacing = sorted[n / 2];
        }
        const double fixed_max = opt.max_edge_factor * opt.post_spacing;
        if (hole_rule && !local) stats.fixed_max_edge = fixed_max;
        auto too_long = [&](uint32_t a, uint32_t b) {  // squared lengths: no sqrt per edge
            const double d2 = dist2_xy(enu[a], enu[b]);
            if (!local) return d2 > fixed_max * fixed_max;
            const double m = opt.max_edge_factor * std::max<double>(spacing[a], spacing[b]);
            return d2 > m * m;
        };

        triangles.reserve(dt.number_of_faces());
        for (auto f = dt.finite_faces_begin(); f != dt.finite_faces_end(); ++f) {
            const Triangle t{f->vertex(0)->info(), f->vertex(1)->info(), f->vertex(2)->info()};
            ++stats.delaunay_triangles;
            if (hole_rule && (too_long(t[0], t[1]) || too_long(t[1], t[2]) || too_long(t[2], t[0]))) {
                ++stats.dropped_long_triangles;
                continue;
            }
            triangles.push_back(t);  // CGAL's faces are counter-clockwise in the projection plane
        }
    }

    Mesh mesh;
    mesh.triangles = std::move(triangles);
    mesh.positions = enu;
    std::vector<char> used(n, 0);
    for (const Triangle& t : mesh.triangles) used[t[0]] = used[t[1]] = used[t[2]] = 1;
    stats.unused_vertices = static_cast<size_t>(std::count(used.begin(), used.end(), 0));
    if (stats_out) *stats_out = stats;
    return mesh;
}

}  // namespace terrain
