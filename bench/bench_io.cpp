// Reader throughput: the netCDF DEM (2.9 M cells through GDAL) and the LAS sample (our reader),
// in points per second. Run: build/<dir>/bench/bench_io
#include <benchmark/benchmark.h>

#include <string>

#include "terrain/io/point_source.h"

namespace {

void read_file(benchmark::State& state, const std::string& path) {
    size_t points = 0;
    for (auto _ : state) {
        terrain::SourcePoints sp = terrain::read_points(path);
        points += sp.points.size();
        benchmark::DoNotOptimize(sp.points.data());
    }
    state.counters["points/s"] = benchmark::Counter(static_cast<double>(points), benchmark::Counter::kIsRate);
}

void BM_ReadTrinidadNetcdf(benchmark::State& state) { read_file(state, TERRAIN_TEST_DATA "/trinidad.nc"); }
void BM_ReadSrtmHgt(benchmark::State& state) { read_file(state, TERRAIN_TEST_DATA "/N57E011.hgt"); }
void BM_ReadHaystackLas(benchmark::State& state) { read_file(state, TERRAIN_SHARED_DATA "/pointcloud/Haystack_Rock.las"); }
void BM_ReadUrbanLas(benchmark::State& state) { read_file(state, TERRAIN_TEST_DATA "/cgal_urban.las"); }

}  // namespace

BENCHMARK(BM_ReadTrinidadNetcdf)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ReadSrtmHgt)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ReadHaystackLas)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ReadUrbanLas)->Unit(benchmark::kMillisecond);

