// Throughput and peak memory of ingest and Delaunay triangulation on trinidad.nc (2,883,601 posts,
// USGS DEM, tests/data). Counters: points_per_s, and peak_bytes_per_point = the growth of the
// resident-set high-water mark (VmHWM, /proc/self/status; reset through /proc/self/clear_refs)
// over the resident size before the step, divided by the point count.
// Targets: triangulation >= 1 M points/s, <= 150 bytes per point at peak.
// Rasters are triangulated cell by cell (terrain/triangulate/grid.cpp); the general CGAL run on the
// same points is reported beside it.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>

#include "terrain/ingest/ingest.h"
#include "terrain/triangulate/delaunay.h"

using namespace terrain;

namespace {

long status_kb(const char* field) {
    std::ifstream f("/proc/self/status");
    std::string line;
    const size_t n = std::strlen(field);
    while (std::getline(f, line))
        if (line.compare(0, n, field) == 0) return std::stol(line.substr(n + 1));
    return -1;
}

// Resets VmHWM to the current RSS (Linux >= 4.0) and returns the RSS in bytes.
long reset_peak() {
    if (FILE* f = std::fopen("/proc/self/clear_refs", "w")) {
        std::fputs("5", f);
        std::fclose(f);
    }
    return status_kb("VmRSS:") * 1024;
}

long peak_bytes() { return status_kb("VmHWM:") * 1024; }

IngestOptions trinidad_options() {
    IngestOptions o;
    o.crs = "EPSG:4326";  // the file names no CRS
    o.z_units = "ft";
    return o;
}

const std::string kTrinidad = std::string(TERRAIN_TEST_DATA) + "/trinidad.nc";

const IngestResult& trinidad() {
    static const IngestResult r = ingest(kTrinidad, trinidad_options());
    return r;
}

}  // namespace

static void BM_IngestTrinidad(benchmark::State& state) {
    size_t n = 0;
    const long before = reset_peak();
    for (auto _ : state) {
        IngestResult r = ingest(kTrinidad, trinidad_options());
        n = r.enu.size();
        benchmark::DoNotOptimize(r.enu.data());
    }
    const long grown = peak_bytes() - before;
    state.counters["points"] = static_cast<double>(n);
    state.counters["points_per_s"] =
        benchmark::Counter(static_cast<double>(n) * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
    state.counters["peak_bytes_per_point"] = static_cast<double>(grown) / static_cast<double>(n);
}
BENCHMARK(BM_IngestTrinidad)->Unit(benchmark::kMillisecond)->Iterations(2)->UseRealTime();

// Rasters go cell by cell (arg 1: the grid path, as the CLI and the service run it); arg 0 forces
// the general CGAL Delaunay triangulation on the same points, side by side.
static void BM_TriangulateTrinidad(benchmark::State& state) {
    const IngestResult& r = trinidad();
    TriangulateOptions opt;
    opt.post_spacing = r.post_spacing_m;
    if (state.range(0)) opt.grid_width = r.raster_width, opt.grid_cells = &r.raster_cells;
    size_t tris = 0;
    std::string method;
    const long before = reset_peak();
    for (auto _ : state) {
        TriangulateStats st;
        Mesh m = triangulate(r.enu, opt, &st);
        tris = m.triangles.size();
        method = st.method;
        benchmark::DoNotOptimize(m.triangles.data());
    }
    const long grown = peak_bytes() - before;
    const double n = static_cast<double>(r.enu.size());
    state.SetLabel(method);
    state.counters["points"] = n;
    state.counters["triangles"] = static_cast<double>(tris);
    state.counters["points_per_s"] =
        benchmark::Counter(n * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
    // Includes the returned mesh (positions copy and triangles), not the input points.
    state.counters["peak_bytes_per_point"] = static_cast<double>(grown) / n;
}
BENCHMARK(BM_TriangulateTrinidad)->ArgName("grid")->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->Iterations(2)->UseRealTime();

// The local-spacing hole rule (point clouds) on the same points: one more pass over the edges.
static void BM_TriangulateTrinidadLocalRule(benchmark::State& state) {
    const IngestResult& r = trinidad();
    const long before = reset_peak();
    for (auto _ : state) {
        Mesh m = triangulate(r.enu, {});
        benchmark::DoNotOptimize(m.triangles.data());
    }
    const double n = static_cast<double>(r.enu.size());
    state.counters["points_per_s"] =
        benchmark::Counter(n * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
    state.counters["peak_bytes_per_point"] = static_cast<double>(peak_bytes() - before) / n;
}
BENCHMARK(BM_TriangulateTrinidadLocalRule)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();

