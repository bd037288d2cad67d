#include <gtest/gtest.h>

#include <random>

#include "terrain/error/local_error.h"
#include "terrain/mesh/mesh_io.h"
#include "tests/error/test_meshes.h"

using namespace terrain;

namespace {

// One random legal operation: a collapse (half-edge, random visible node onto a random neighbour)
// or an expansion of a random visible collapse node. Returns the nodes to update around, or {}.
std::vector<uint32_t> random_operation(ProgressiveMesh& pm, std::mt19937& rng, bool prefer_expand) {
    const std::vector<uint32_t> visible = pm.visible_nodes();
    std::vector<uint32_t> ring;
    const uint32_t n_leaves = uint32_t(pm.original().positions.size());
    for (int attempt = 0; attempt < 200; ++attempt) {
        const uint32_t v = visible[std::uniform_int_distribution<size_t>(0, visible.size() - 1)(rng)];
        if (prefer_expand) {
            if (v < n_leaves || !pm.why_not_expand(v).empty()) continue;
            const auto child = pm.node(v).child;
            if (!pm.expand(v)) continue;
            return {child[0], child[1]};
        }
        pm.neighbours(v, ring);
        if (ring.empty()) continue;
        const uint32_t to = ring[std::uniform_int_distribution<size_t>(0, ring.size() - 1)(rng)];
        if (!pm.why_not_collapse(v, to).empty()) continue;
        const uint32_t p = pm.collapse(v, to);
        if (p != kNone) return {p};
    }
    return {};
}

void expect_close(double a, double b) {
    EXPECT_NEAR(a, b, 1e-12 * std::max({1.0, std::abs(a), std::abs(b)})) << a << " vs " << b;
}

// Independent recomputation of the forward totals from the field's sample set and the mesh API.
FieldTotals brute_force(const ProgressiveMesh& pm, const LocalErrorField& field) {
    FieldTotals r;
    const Mesh& o = pm.original();
    double sum = 0, sum2 = 0;
    std::vector<uint32_t> star;
    for (uint32_t t = 0; t < o.triangles.size(); ++t) {
        std::vector<uint32_t> near;
        for (uint32_t c : o.triangles[t]) {
            pm.star(pm.representative(c), star);
            near.insert(near.end(), star.begin(), star.end());
        }
        const auto [b, e] = field.sample_range(t);
        for (size_t s = b; s < e; ++s) {
            double best = INFINITY;
            for (uint32_t u : near) {
                const auto c = pm.current_triangle(u);
                best = std::min(best, point_triangle_distance(field.samples()[s].p, pm.position(c[0]), pm.position(c[1]),
                                                              pm.position(c[2])));
            }
            r.forward.max = std::max(r.forward.max, best);
            sum += best;
            sum2 += best * best;
            ++r.forward.samples;
        }
    }
    r.forward.mean = sum / double(r.forward.samples);
    r.forward.rms = std::sqrt(sum2 / double(r.forward.samples));
    const SurfaceDistance to_original(o);
    sum = sum2 = 0;
    std::vector<Vec3> pts;
    for (uint32_t t = 0; t < o.triangles.size(); ++t) {
        if (!pm.is_alive(t)) continue;
        field.backward_points(t, pts);
        for (const Vec3& p : pts) {
            const double d = to_original.distance(p);
            r.backward.max = std::max(r.backward.max, d);
            sum += d;
            sum2 += d * d;
            ++r.backward.samples;
        }
    }
    r.backward.mean = sum / double(r.backward.samples);
    r.backward.rms = std::sqrt(sum2 / double(r.backward.samples));
    return r;
}

void expect_same(const FieldTotals& a, const FieldTotals& b) {
    EXPECT_EQ(a.forward.samples, b.forward.samples);
    EXPECT_EQ(a.backward.samples, b.backward.samples);
    expect_close(a.forward.max, b.forward.max);
    expect_close(a.forward.mean, b.forward.mean);
    expect_close(a.forward.rms, b.forward.rms);
    expect_close(a.backward.max, b.backward.max);
    expect_close(a.backward.mean, b.backward.mean);
    expect_close(a.backward.rms, b.backward.rms);
}

void run_incremental_vs_scratch(ProgressiveMesh& pm, uint32_t seed, size_t budget) {
    std::mt19937 rng(seed);
    // Coarsen to about 15 % of the faces first.
    while (pm.face_count() > pm.original().triangles.size() * 15 / 100)
        if (random_operation(pm, rng, false).empty()) break;
    LocalErrorField field(pm, budget);
    const FieldTotals start = field.totals();
    EXPECT_GT(start.hausdorff, 0);
    size_t recomputed = 0, ops = 0;
    for (int round = 0; round < 3; ++round) {
        for (int i = 0; i < 20; ++i) {
            const auto nodes = random_operation(pm, rng, i % 2 == 0);
            if (nodes.empty()) continue;
            recomputed += field.update_around(nodes);
            ++ops;
        }
        const FieldTotals incremental = field.totals();
        const LocalErrorField scratch(pm, budget);
        expect_same(incremental, scratch.totals());
        expect_same(incremental, brute_force(pm, field));
        // The local forward distance bounds the true distance to the current surface from above.
        const SurfaceDistance current(pm.current_mesh());
        double true_max = 0;
        for (size_t s = 0; s < field.samples().size(); s += 7)
            true_max = std::max(true_max, current.distance(field.samples()[s].p));
        EXPECT_LE(true_max, incremental.forward.max + 1e-12);
    }
    EXPECT_GT(ops, 30u);
    // Locality: far fewer triangles recomputed than a full pass per operation.
    EXPECT_LT(recomputed, ops * pm.original().triangles.size() / 10);
}

}  // namespace

TEST(LocalErrorField, IncrementalEqualsScratchOnTerrain) {
    ProgressiveMesh pm(terrain::testing::ascii_grid_tin(TERRAIN_SAMPLES "/blanca.asc", 40, 40), SurfaceKind::terrain);
    run_incremental_vs_scratch(pm, 11, 4 * pm.original().triangles.size());
}

TEST(LocalErrorField, IncrementalEqualsScratchOnCow) {
    ProgressiveMesh pm(read_mesh(TERRAIN_TEST_DATA "/cgal_cow.off"), SurfaceKind::general);
    run_incremental_vs_scratch(pm, 5, 2 * pm.original().triangles.size());
}

TEST(LocalErrorField, OriginalMeshHasZeroError) {
    ProgressiveMesh pm(terrain::testing::ascii_grid_tin(TERRAIN_SAMPLES "/blanca.asc", 20, 20), SurfaceKind::terrain);
    const LocalErrorField field(pm, 5000);
    const FieldTotals t = field.totals();
    EXPECT_LT(t.forward.max, 1e-9);
    EXPECT_LT(t.backward.max, 1e-9);
    EXPECT_GE(t.forward.samples, 4900u);
    EXPECT_LE(t.forward.samples, 5100u);
}
