// Greedy simplifiers on the progressive mesh: input triangles per second (PM construction excluded).
#include <benchmark/benchmark.h>

#include "terrain/mesh/mesh_io.h"
#include "terrain/simplify/greedy.h"
#include "terrain/simplify/anneal.h"
#include "terrain/simplify/qem.h"
#include "tests/error/test_meshes.h"

using namespace terrain;

namespace {

const Mesh& bunny() {
    static const Mesh m = read_mesh(TERRAIN_TEST_DATA "/bunny.off");
    return m;
}
const Mesh& blanca() {
    static const Mesh m = terrain::testing::ascii_grid_tin(TERRAIN_TEST_DATA "/../../samples/blanca.asc", 300, 300);
    return m;
}

template <class Run>
void run_simplifier(benchmark::State& state, const Mesh& mesh, SurfaceKind kind, size_t target, Run run) {
    size_t faces = 0;
    for (auto _ : state) {
        state.PauseTiming();
        ProgressiveMesh pm(mesh, kind);
        state.ResumeTiming();
        faces = run(pm, target).output_faces;
        benchmark::DoNotOptimize(faces);
    }
    state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(mesh.face_count()));
    state.counters["output_faces"] = double(faces);
}

void BM_QemBunny(benchmark::State& state) {
    run_simplifier(state, bunny(), SurfaceKind::general, size_t(state.range(0)),
                   [](ProgressiveMesh& pm, size_t t) { return simplify_qem(pm, t); });
}
void BM_ShortestEdgeBunny(benchmark::State& state) {
    run_simplifier(state, bunny(), SurfaceKind::general, size_t(state.range(0)), simplify_shortest_edge);
}
void BM_QemTerrain(benchmark::State& state) {
    run_simplifier(state, blanca(), SurfaceKind::terrain, size_t(state.range(0)),
                   [](ProgressiveMesh& pm, size_t t) { return simplify_qem(pm, t); });
}

// The leaf quadrics QEM starts from (part of BM_QemBunny's time).
void BM_VertexQuadricsBunny(benchmark::State& state) {
    const Mesh& mesh = bunny();
    for (auto _ : state) benchmark::DoNotOptimize(vertex_quadrics(mesh, SurfaceKind::general).data());
    state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(mesh.face_count()));
}

// Random collapses (the annealer's random start): the heap holds many live entries for refused
// collapses queued again, which once made its compaction run on every pop (quadratic).
void BM_RandomTerrain(benchmark::State& state) {
    run_simplifier(state, blanca(), SurfaceKind::terrain, size_t(state.range(0)),
                   [](ProgressiveMesh& pm, size_t t) { return simplify_random(pm, t, 1); });
}

}  // namespace

BENCHMARK(BM_QemBunny)->Arg(1000)->Arg(10000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_VertexQuadricsBunny)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ShortestEdgeBunny)->Arg(1000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_QemTerrain)->Arg(1786)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RandomTerrain)->Arg(1786)->Unit(benchmark::kMillisecond);

