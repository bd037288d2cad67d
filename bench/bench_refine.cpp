// Bbox refinement as the service runs it (service/terrain_pipeline.cpp): on the served cut of a
// built terrain (the pyramid's max-zoom cut), expand every post of a 1 km^2 box around Blanca Peak
// to max_error, then re-cut the max-zoom tiles over the journaled area from the surface there.
// Two data sets 32x apart in size hold the same box: samples/blanca.asc (90,000 posts, cut from
// trinidad.nc) and tests/data/trinidad.nc (2,883,601 posts). If the cost follows the box, both
// take about the same time. Each iteration starts from the same cut (the journal is undone
// outside the timed region). Target (issue 7): < 100 ms on trinidad.
//
//   build/release/bench/bench_refine [--benchmark_filter=...]
// Building the trinidad model and pyramid first takes a minute or two (not timed).
#include <benchmark/benchmark.h>

#include <cmath>
#include <map>
#include <memory>

#include "terrain/ingest/ingest.h"
#include "terrain/pm/region_mesh.h"
#include "terrain/tiles/level_cut.h"
#include "terrain/tiles/pyramid.h"
#include "terrain/tiles/terrain_model.h"

using namespace terrain;

namespace {

struct Built {
    std::unique_ptr<TerrainModel> model;
    PyramidResult pyramid;
    size_t posts = 0;
};

Built& built(int which) {
    static std::map<int, Built> cache;
    auto it = cache.find(which);
    if (it != cache.end()) return it->second;
    IngestOptions o;
    std::string path = TERRAIN_TEST_DATA "/../../samples/blanca.asc";
    if (which == 1) {
        path = TERRAIN_TEST_DATA "/trinidad.nc";
        o.crs = "EPSG:4326";  // the file names no CRS; heights in feet (PROVENANCE)
        o.z_units = "ft";
    }
    const IngestResult data = ingest(path, o);
    Built b;
    b.posts = data.enu.size();
    b.model = std::make_unique<TerrainModel>(build_terrain_model(data));
    PyramidOptions po;
    po.post_spacing_m = data.post_spacing_m;
    b.pyramid = build_pyramid(b.model->pm, b.model->plane, po, [](const TileId&, const std::vector<uint8_t>&) {});
    // The service saves the mesh here and refines the loaded one, whose forest is in compact()'s order.
    b.model->pm.compact();
    return cache.emplace(which, std::move(b)).first->second;
}

// range(0): 0 blanca, 1 trinidad; range(1): max_error in decimetres (0: every post a vertex).
void BM_RefineOneSquareKilometre(benchmark::State& state) {
    Built& b = built(int(state.range(0)));
    const double max_error = double(state.range(1)) / 10;
    TerrainModel& m = *b.model;
    ProgressiveMesh& pm = m.pm;
    PostLocator locator(pm);
    // 1 km x 1 km centred on Blanca Peak (37.5775 N, 105.4856 W).
    const double lat = 37.5775, lon = -105.4856;
    const double dlat = 0.5 / 111.32, dlon = 0.5 / (111.32 * std::cos(lat * M_PI / 180));
    const Vec3 lo = m.plane.forward({lon - dlon, lat - dlat, 0}), hi = m.plane.forward({lon + dlon, lat + dlat, 0});
    const XYBox box{lo.x, lo.y, hi.x, hi.y};
    std::vector<ProgressiveMesh::Change> journal;
    std::vector<uint32_t> posts;
    size_t expansions = 0, tiles = 0, bytes = 0, box_posts = 0;
    for (auto _ : state) {
        journal.clear();
        pm.set_journal(&journal);
        pm.leaves_in(box, posts);
        box_posts = posts.size();
        const CutStats cut = cut_to_vertical_error(pm, locator, posts, max_error);
        pm.set_journal(nullptr);
        XYBox area{INFINITY, INFINITY, -INFINITY, -INFINITY};
        for (const auto& c : journal)
            area = {std::min(area.min_x, c.area.min_x), std::min(area.min_y, c.area.min_y), std::max(area.max_x, c.area.max_x),
                    std::max(area.max_y, c.area.max_y)};
        const Vec3 a = m.plane.reverse({area.min_x, area.min_y, 0}), c = m.plane.reverse({area.max_x, area.max_y, 0});
        LevelReport report;
        if (!journal.empty())
            cut_level_tiles(pm, m.plane, b.pyramid.max_zoom, GeoRect{a.x, a.y, c.x, c.y}, b.pyramid.available,
                            [&](const TileId&, const std::vector<uint8_t>& t) { bytes += t.size(); }, report);
        expansions = cut.expansions;
        tiles = report.tiles;
        state.PauseTiming();
        pm.undo(journal, 0);
        state.ResumeTiming();
    }
    state.counters["data_posts"] = double(b.posts);
    state.counters["box_posts"] = double(box_posts);
    state.counters["expansions"] = double(expansions);
    state.counters["tiles_recut"] = double(tiles);
}

}  // namespace

BENCHMARK(BM_RefineOneSquareKilometre)
    ->ArgNames({"data", "max_error_dm"})
    ->Args({0, 0})->Args({1, 0})->Args({0, 10})->Args({1, 10})
    ->Unit(benchmark::kMillisecond)->UseRealTime();

