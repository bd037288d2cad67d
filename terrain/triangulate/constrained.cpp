// Constrained Delaunay triangulation (see constrained.h): CGAL's CDT over Epick with exact
// predicates. No_constraint_intersection_tag makes a crossing constraint an error instead of a
// new intersection point, which the callers could not give a height.
#include "terrain/triangulate/constrained.h"

#include <CGAL/Constrained_Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_face_base_2.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>

#include <stdexcept>
#include <string>

namespace terrain {
namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Vb = CGAL::Triangulation_vertex_base_with_info_2<uint32_t, K>;
using Fb = CGAL::Constrained_triangulation_face_base_2<K>;
using Tds = CGAL::Triangulation_data_structure_2<Vb, Fb>;
using Cdt = CGAL::Constrained_Delaunay_triangulation_2<K, Tds, CGAL::No_constraint_intersection_tag>;

}  // namespace

std::vector<Triangle> constrained_delaunay_xy(const std::vector<Vec3>& points,
                                              const std::vector<std::pair<uint32_t, uint32_t>>& constraints) {
    Cdt cdt;
    std::vector<Cdt::Vertex_handle> handle(points.size());
    for (uint32_t i = 0; i < points.size(); ++i) {
        handle[i] = cdt.insert(K::Point_2(points[i].x, points[i].y));
        handle[i]->info() = i;
    }
    if (cdt.number_of_vertices() != points.size())
        throw std::invalid_argument("constrained_delaunay_xy: duplicate points");
    try {
        for (const auto& [a, b] : constraints) {
            if (a >= points.size() || b >= points.size() || a == b)
                throw std::invalid_argument("constrained_delaunay_xy: bad constraint");
            cdt.insert_constraint(handle[a], handle[b]);
        }
    } catch (const CGAL::Failure_exception&) {
        throw std::invalid_argument("constrained_delaunay_xy: constraints cross");
    }
    if (cdt.number_of_vertices() != points.size())  // a constraint ran through another point
        throw std::invalid_argument("constrained_delaunay_xy: a constraint passes through a point");
    std::vector<Triangle> out;
    out.reserve(cdt.number_of_faces());
    for (auto f = cdt.finite_faces_begin(); f != cdt.finite_faces_end(); ++f)
        out.push_back({f->vertex(0)->info(), f->vertex(1)->info(), f->vertex(2)->info()});  // CGAL faces are CCW
    return out;
}

}  // namespace terrain
