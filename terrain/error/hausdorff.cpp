// Metro-style sampling and the point-to-surface distance behind it (Cignoni, Rocchini, Scopigno 1998).
// This is the only translation unit of the error module that includes CGAL (its AABB tree).
#include "terrain/error/hausdorff.h"

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

#include <algorithm>
#include <stdexcept>
#include <thread>

namespace terrain {

namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using CgalTriangle = K::Triangle_3;
using CgalPoint = K::Point_3;
using TriangleIt = std::vector<CgalTriangle>::const_iterator;
using Primitive = CGAL::AABB_triangle_primitive<K, TriangleIt>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<K, Primitive>>;

// Queries run in fixed chunks; a chunk's first query uses the tree's own hint and later ones the
// previous closest point. The chunking does not depend on the thread count, so neither do results.
constexpr size_t kChunk = 1024;

double triangle_area(const Mesh& m, const Triangle& t) { return 0.5 * length(face_normal(m, t)); }

unsigned resolve_threads(unsigned threads) {
    if (threads == 0) threads = std::max(1u, std::min(2u, std::thread::hardware_concurrency()));
    return threads;
}

}  // namespace


std::vector<SurfaceSample> sample_surface(const Mesh& mesh, size_t target, const SamplingOptions& options) {
    std::vector<SurfaceSample> out;
    const size_t nv = mesh.positions.size();
    double total_area = 0;
    for (const Triangle& t : mesh.triangles) {
        for (uint32_t v : t)
            if (v >= nv) throw std::invalid_argument("sample_surface: triangle index out of range");
        total_area += triangle_area(mesh, t);
    }

    if (options.vertices) {
        // Only vertices on the surface; each once, tagged with the first triangle holding it.
        std::vector<uint32_t> owner(nv, UINT32_MAX);
        for (uint32_t f = 0; f < mesh.triangles.size(); ++f)
            for (uint32_t v : mesh.triangles[f])
                if (owner[v] == UINT32_MAX) owner[v] = f;
        for (uint32_t v = 0; v < nv; ++v)
            if (owner[v] != UINT32_MAX) out.push_back({mesh.positions[v], owner[v]});
    }
    if (total_area <= 0 || target == 0) return out;

    const double area_density = static_cast<double>(target) / total_area;
    if (options.edges) {
        // Each undirected edge once, in a fixed order (sorted by endpoints).
        struct Edge {
            uint32_t a, b, face;
        };
        std::vector<Edge> edges;
        edges.reserve(mesh.triangles.size() * 3);
        for (uint32_t f = 0; f < mesh.triangles.size(); ++f) {
            const Triangle& t = mesh.triangles[f];
            for (int k = 0; k < 3; ++k) {
                const uint32_t a = t[k], b = t[(k + 1) % 3];
                edges.push_back({std::min(a, b), std::max(a, b), f});
            }
        }
        std::sort(edges.begin(), edges.end(), [](const Edge& x, const Edge& y) {
            return x.a != y.a ? x.a < y.a : x.b != y.b ? x.b < y.b : x.face < y.face;
        });
        auto duplicate = [&](size_t i) { return i > 0 && edges[i].a == edges[i - 1].a && edges[i].b == edges[i - 1].b; };
        double total_length = 0;
        for (size_t i = 0; i < edges.size(); ++i)
            if (!duplicate(i)) total_length += length(mesh.positions[edges[i].b] - mesh.positions[edges[i].a]);
        // Metro's sqrt(area density) per unit length, but never more than half of what the vertices
        // left: on coarse budgets (few samples per face) edges would otherwise take everything.
        const double left = target > out.size() ? static_cast<double>(target - out.size()) : 0.0;
        const double length_density =
            total_length > 0 ? std::min(std::sqrt(area_density), 0.5 * left / total_length) : 0.0;
        double carry = 0;
        for (size_t i = 0; i < edges.size(); ++i) {
            if (duplicate(i)) continue;
            const Vec3 pa = mesh.positions[edges[i].a], pb = mesh.positions[edges[i].b];
            carry += length(pb - pa) * length_density;
            const long k = static_cast<long>(carry);
            carry -= static_cast<double>(k);
            for (long s = 1; s <= k; ++s)
                out.push_back({pa + (pb - pa) * (static_cast<double>(s) / static_cast<double>(k + 1)), edges[i].face});
        }
    }

    if (options.faces && out.size() < target) {
        const double face_density = static_cast<double>(target - out.size()) / total_area;
        double carry = 0;
        for (uint32_t f = 0; f < mesh.triangles.size(); ++f) {
            const Triangle& t = mesh.triangles[f];
            const double area = triangle_area(mesh, t);
            if (area <= 0) continue;
            carry += area * face_density;
            if (carry < 1) continue;
            // Level n has (n-1)(n-2)/2 interior points of the similar-triangles grid.
            const long n = std::max(3L, std::lround(1.5 + std::sqrt(0.25 + 2.0 * carry)));
            const Vec3 a = mesh.positions[t[0]], b = mesh.positions[t[1]], c = mesh.positions[t[2]];
            const double inv = 1.0 / static_cast<double>(n);
            long made = 0;
            for (long i = 1; i <= n - 2; ++i)
                for (long j = 1; i + j <= n - 1; ++j) {
                    out.push_back({a + (b - a) * (static_cast<double>(i) * inv) + (c - a) * (static_cast<double>(j) * inv), f});
                    ++made;
                }
            carry -= static_cast<double>(made);
        }
    }
    return out;
}

struct SurfaceDistance::Impl {
    std::vector<CgalTriangle> triangles;
    Tree tree;
};

SurfaceDistance::SurfaceDistance(const Mesh& mesh) : impl_(std::make_unique<Impl>()) {
    const size_t nv = mesh.positions.size();
    impl_->triangles.reserve(mesh.triangles.size());
    for (const Triangle& t : mesh.triangles) {
        for (uint32_t v : t)
            if (v >= nv) throw std::invalid_argument("SurfaceDistance: triangle index out of range");
        const Vec3 a = mesh.positions[t[0]], b = mesh.positions[t[1]], c = mesh.positions[t[2]];
        CgalTriangle tri(CgalPoint(a.x, a.y, a.z), CgalPoint(b.x, b.y, b.z), CgalPoint(c.x, c.y, c.z));
        if (tri.is_degenerate()) continue;
        impl_->triangles.push_back(tri);
    }
    if (impl_->triangles.empty())
        throw std::invalid_argument("SurfaceDistance: the mesh has no triangle of positive area");
    impl_->tree.insert(impl_->triangles.cbegin(), impl_->triangles.cend());
    impl_->tree.build();
    impl_->tree.accelerate_distance_queries();
    // One query here so that every lazily built search structure exists before threads share the tree.
    impl_->tree.closest_point(impl_->triangles.front().vertex(0));
}

SurfaceDistance::~SurfaceDistance() = default;

double SurfaceDistance::distance(Vec3 p) const {
    const CgalPoint q(p.x, p.y, p.z);
    return std::sqrt(CGAL::to_double(CGAL::squared_distance(q, impl_->tree.closest_point(q))));
}

void SurfaceDistance::distances(const std::vector<Vec3>& points, std::vector<double>& out, unsigned threads) const {
    out.assign(points.size(), 0.0);
    const size_t chunks = (points.size() + kChunk - 1) / kChunk;
    auto run_chunk = [&](size_t c) {
        const size_t begin = c * kChunk, end = std::min(points.size(), begin + kChunk);
        CgalPoint hint;
        for (size_t i = begin; i < end; ++i) {
            const CgalPoint q(points[i].x, points[i].y, points[i].z);
            const CgalPoint cp = i == begin ? impl_->tree.closest_point(q) : impl_->tree.closest_point(q, hint);
            out[i] = std::sqrt(CGAL::to_double(CGAL::squared_distance(q, cp)));
            hint = cp;
        }
    };
    threads = static_cast<unsigned>(std::min<size_t>(resolve_threads(threads), std::max<size_t>(1, chunks)));
    if (threads <= 1) {
        for (size_t c = 0; c < chunks; ++c) run_chunk(c);
        return;
    }
    std::vector<std::thread> pool;
    for (unsigned t = 0; t < threads; ++t)
        pool.emplace_back([&, t] {
            for (size_t c = t; c < chunks; c += threads) run_chunk(c);
        });
    for (std::thread& th : pool) th.join();
}

DistanceStats measure_distances(const std::vector<SurfaceSample>& samples, const SurfaceDistance& target,
                                unsigned threads) {
    std::vector<Vec3> points(samples.size());
    for (size_t i = 0; i < samples.size(); ++i) points[i] = samples[i].p;
    std::vector<double> d;
    target.distances(points, d, threads);
    DistanceStats s;
    s.samples = d.size();
    double sum = 0, sum2 = 0;
    for (size_t i = 0; i < d.size(); ++i) {
        sum += d[i];
        sum2 += d[i] * d[i];
        if (d[i] > s.max || i == 0) {
            s.max = d[i];
            s.max_at = points[i];
        }
    }
    if (!d.empty()) {
        s.mean = sum / static_cast<double>(d.size());
        s.rms = std::sqrt(sum2 / static_cast<double>(d.size()));
    }
    return s;
}

HausdorffResult hausdorff(const Mesh& a, const Mesh& b, const SamplingOptions& options, unsigned threads) {
    if (a.triangles.empty() || b.triangles.empty())
        throw std::invalid_argument("hausdorff: both meshes need at least one triangle");
    const size_t target = options.samples_target != 0 ? options.samples_target
                                                        : 10 * std::max(a.face_count(), b.face_count());
    const SurfaceDistance to_b(b);
    const SurfaceDistance to_a(a);
    HausdorffResult r;
    r.forward = measure_distances(sample_surface(a, target, options), to_b, threads);
    r.backward = measure_distances(sample_surface(b, target, options), to_a, threads);
    r.hausdorff = std::max(r.forward.max, r.backward.max);
    r.diagonal = a.bounds().diagonal();
    r.hausdorff_pct = r.diagonal > 0 ? 100.0 * r.hausdorff / r.diagonal : 0.0;
    return r;
}

}  // namespace terrain
