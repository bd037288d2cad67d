// Quantized-mesh codec throughput: decode/encode of a real Cesium tile, make_tile + encode of a
// large synthetic grid tile, and gzip of the result.
#include <benchmark/benchmark.h>

#include <cmath>
#include <fstream>
#include <iterator>

#include "terrain/tiles/gzip.h"
#include "terrain/tiles/quantized_mesh.h"

using namespace terrain;

static std::vector<uint8_t> real_tile() {
    std::ifstream in(std::string(TERRAIN_TEST_DATA) + "/qmesh/tile-with-extensions.terrain", std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// k x k cells ((k+1)^2 posts: k = 254 gives 65,025, under the 65,535 limit) over a level-12 tile, two CCW triangles per cell.
static void grid(int k, std::vector<LonLatH>& v, std::vector<Triangle>& t) {
    const TileId id{12, 1693, 2903};
    const GeoRect r = tile_rect(id);
    for (int j = 0; j <= k; ++j)
        for (int i = 0; i <= k; ++i)
            v.push_back({r.west + (r.east - r.west) * i / k, r.south + (r.north - r.south) * j / k,
                         3000 + 500 * std::sin(i * 0.1) * std::cos(j * 0.07)});
    for (int j = 0; j < k; ++j)
        for (int i = 0; i < k; ++i) {
            const uint32_t a = j * (k + 1) + i, b = a + 1, c = a + k + 2, d = a + k + 1;
            t.push_back({a, b, c});
            t.push_back({a, c, d});
        }
}

static void BM_DecodeRealTile(benchmark::State& state) {
    const std::vector<uint8_t> bytes = real_tile();
    for (auto _ : state) benchmark::DoNotOptimize(decode(bytes));
    state.SetBytesProcessed(int64_t(state.iterations()) * int64_t(bytes.size()));
}
BENCHMARK(BM_DecodeRealTile);

static void BM_DecodeRealTileGzip(benchmark::State& state) {
    const std::vector<uint8_t> gz = gzip_compress(real_tile());
    for (auto _ : state) benchmark::DoNotOptimize(decode(gz));
}
BENCHMARK(BM_DecodeRealTileGzip);

static void BM_EncodeRealTile(benchmark::State& state) {
    const QuantizedMeshTile t = decode(real_tile());
    for (auto _ : state) benchmark::DoNotOptimize(encode(t, ExtensionSet::all()));
}
BENCHMARK(BM_EncodeRealTile);

static void BM_MakeTileGrid(benchmark::State& state) {
    std::vector<LonLatH> v;
    std::vector<Triangle> t;
    grid(int(state.range(0)), v, t);
    for (auto _ : state) benchmark::DoNotOptimize(make_tile({12, 1693, 2903}, v, t));
    state.counters["vertices"] = double(v.size());
    state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(v.size()));
}
BENCHMARK(BM_MakeTileGrid)->Arg(64)->Arg(254);

static void BM_EncodeGzipGrid(benchmark::State& state) {
    std::vector<LonLatH> v;
    std::vector<Triangle> t;
    grid(254, v, t);
    const QuantizedMeshTile tile = make_tile({12, 1693, 2903}, v, t);
    size_t raw = 0, gz = 0;
    for (auto _ : state) {
        const std::vector<uint8_t> b = encode(tile);
        const std::vector<uint8_t> z = gzip_compress(b);
        raw = b.size();
        gz = z.size();
        benchmark::DoNotOptimize(z.data());
    }
    state.counters["raw_bytes"] = double(raw);
    state.counters["gzip_bytes"] = double(gz);
}
BENCHMARK(BM_EncodeGzipGrid);

