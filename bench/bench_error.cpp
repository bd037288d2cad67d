// Error measurement: Metro-style Hausdorff samples per second, exact vertical error, and the cost of
// one local update of the incremental error field.
#include <benchmark/benchmark.h>

#include <random>

#include "terrain/error/hausdorff.h"
#include "terrain/error/local_error.h"
#include "terrain/error/vertical_error.h"
#include "terrain/mesh/mesh_io.h"
#include "terrain/simplify/qem.h"
#include "tests/error/test_meshes.h"

using namespace terrain;

namespace {

const Mesh& bunny() {
    static const Mesh m = read_mesh(TERRAIN_TEST_DATA "/bunny.off");
    return m;
}
Mesh simplified(const Mesh& m, SurfaceKind kind, size_t faces) {
    ProgressiveMesh pm(m, kind);
    simplify_qem(pm, faces);
    return pm.current_mesh();
}
const Mesh& bunny1000() {
    static const Mesh m = simplified(bunny(), SurfaceKind::general, 1000);
    return m;
}
const Mesh& blanca() {
    static const Mesh m = terrain::testing::ascii_grid_tin(TERRAIN_TEST_DATA "/../../samples/blanca.asc", 300, 300);
    return m;
}

// Both directions at Metro's default budget (10 x the larger face count): ~700k samples each.
void BM_HausdorffBunny(benchmark::State& state) {
    const unsigned threads = unsigned(state.range(0));
    size_t samples = 0;
    for (auto _ : state) {
        const HausdorffResult r = hausdorff(bunny(), bunny1000(), {}, threads);
        samples = r.forward.samples + r.backward.samples;
        benchmark::DoNotOptimize(r.hausdorff);
    }
    state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(samples));
}

// Queries alone (tree built once).
void BM_SurfaceDistanceQueries(benchmark::State& state) {
    const SurfaceDistance tree(bunny());
    const auto s = sample_surface(bunny1000(), 200000);
    std::vector<Vec3> pts(s.size());
    for (size_t i = 0; i < s.size(); ++i) pts[i] = s[i].p;
    std::vector<double> d;
    for (auto _ : state) {
        tree.distances(pts, d, unsigned(state.range(0)));
        benchmark::DoNotOptimize(d.data());
    }
    state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(pts.size()));
}

void BM_VerticalErrorTerrain(benchmark::State& state) {
    static const Mesh coarse = simplified(blanca(), SurfaceKind::terrain, 1786);
    for (auto _ : state) {
        const VerticalError v = vertical_error(blanca(), coarse);
        benchmark::DoNotOptimize(v.max);
    }
    state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(blanca().face_count()));
}

// One expand + one collapse back (a move of the annealing) and the two local updates.
void BM_LocalFieldUpdate(benchmark::State& state) {
    ProgressiveMesh pm(bunny(), SurfaceKind::general);
    simplify_qem(pm, 1000);
    LocalErrorField field(pm);
    std::mt19937 rng(1);
    const uint32_t leaves = uint32_t(pm.original().positions.size());
    size_t recomputed = 0;
    for (auto _ : state) {
        const auto& vis = pm.visible_nodes();
        const uint32_t v = vis[rng() % vis.size()];
        if (v < leaves || !pm.why_not_expand(v).empty()) continue;
        const auto child = pm.node(v).child;
        if (!pm.expand(v)) continue;
        recomputed += field.update_around({child[0], child[1]});
        const uint32_t p = pm.collapse(child[0], child[1]);
        if (p != kNone) recomputed += field.update_around({p});
    }
    state.counters["triangles_per_update"] = benchmark::Counter(double(recomputed) / double(2 * state.iterations()));
}

}  // namespace

BENCHMARK(BM_HausdorffBunny)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_SurfaceDistanceQueries)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_VerticalErrorTerrain)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LocalFieldUpdate)->Unit(benchmark::kMillisecond);

