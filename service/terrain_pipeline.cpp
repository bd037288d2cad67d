#include "service/terrain_pipeline.h"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <sstream>

#include "service/jobs.h"
#include "terrain/geo/local_frame.h"
#include "terrain/mesh/mesh_io.h"
#include "terrain/pm/region_mesh.h"
#include "terrain/tiles/layer_json.h"
#include "terrain/tiles/level_cut.h"
#include "terrain/tiles/pyramid.h"
#include "terrain/tiles/terrain_model.h"

namespace terrain::service {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// Files the build leaves beside the tiles for /mesh and refinements.
constexpr const char* kMeshFile = "terrain.pm";      // progressive mesh at the max-zoom cut
constexpr const char* kModelFile = "pipeline.json";  // frames, levels and base availability

void write_bytes(const fs::path& path, const void* data, size_t size) {
    fs::create_directories(path.parent_path());
    std::ofstream out(path, std::ios::binary);
    out.write(static_cast<const char*>(data), std::streamsize(size));
    if (!out) throw std::runtime_error("cannot write " + path.string());
}

json ranges_json(const std::vector<std::vector<TileRange>>& available) {
    json levels = json::array();
    for (const auto& level : available) {
        json l = json::array();
        for (const TileRange& r : level) l.push_back({r.z, r.start_x, r.start_y, r.end_x, r.end_y});
        levels.push_back(l);
    }
    return levels;
}

std::vector<std::vector<TileRange>> ranges_from_json(const json& levels) {
    std::vector<std::vector<TileRange>> out;
    for (const json& l : levels) {
        out.emplace_back();
        for (const json& r : l)
            out.back().push_back({r[0].get<int>(), r[1].get<uint32_t>(), r[2].get<uint32_t>(), r[3].get<uint32_t>(),
                                  r[4].get<uint32_t>()});
    }
    return out;
}

void write_layer(const fs::path& dir, const std::string& name, const GeoRect& bounds,
                 const std::vector<std::vector<TileRange>>& available) {
    LayerSpec spec;
    spec.name = name;
    spec.maxzoom = int(available.size()) - 1;
    spec.bounds = bounds;
    spec.available = available;
    spec.extensions = ExtensionSet::all();
    spec.attribution = "terrain-lod";
    const std::string text = make_layer_json(spec).dump(2);
    write_bytes(dir / "layer.json", text.data(), text.size());
}

// A loaded progressive mesh with what the build knew about it. Loading is the expensive part
// of /mesh, so the last few are kept; each request works on its own copy.
struct Model {
    ProgressiveMesh pm;
    GeoPlane plane;
    LocalFrame frame;
    GeoRect bounds;
    int max_zoom = 0;
    std::vector<std::vector<TileRange>> available;
};

std::shared_ptr<const Model> load_model(const std::string& base_dir) {
    static std::mutex mu;
    static std::map<std::string, std::shared_ptr<const Model>> cache;
    std::lock_guard<std::mutex> lock(mu);
    if (auto it = cache.find(base_dir); it != cache.end()) return it->second;
    std::ifstream in(fs::path(base_dir) / kModelFile);
    if (!in) throw std::runtime_error("terrain has no " + std::string(kModelFile) + " (built by an older version?)");
    const json j = json::parse(in);
    auto model = std::make_shared<Model>(Model{
        ProgressiveMesh::load((fs::path(base_dir) / kMeshFile).string()),
        GeoPlane(j["plane"][0].get<double>(), j["plane"][1].get<double>()),
        LocalFrame(j["enu_origin"][0].get<double>(), j["enu_origin"][1].get<double>(), j["enu_origin"][2].get<double>()),
        {j["bounds"][0].get<double>(), j["bounds"][1].get<double>(), j["bounds"][2].get<double>(),
         j["bounds"][3].get<double>()},
        j["max_zoom"].get<int>(),
        ranges_from_json(j["available"]),
    });
    if (cache.size() >= 4) cache.erase(cache.begin());
    cache[base_dir] = model;
    return model;
}

// A box in the model's plane (linear in lon and lat, so the box stays a box).
XYBox plane_box(const Model& m, const api::Bbox& b) {
    const Vec3 lo = m.plane.forward({b.w, b.s, 0}), hi = m.plane.forward({b.e, b.n, 0});
    return {std::min(lo.x, hi.x), std::min(lo.y, hi.y), std::max(lo.x, hi.x), std::max(lo.y, hi.y)};
}

// Per built terrain, in memory: the progressive mesh at the cut its served tiles show (the
// build's max-zoom cut plus the refinements applied so far, in order), with its post locator.
// Refinements and bbox queries work on it in place under its lock, so each costs what its box
// costs: the mesh is copied once, when the terrain is first refined or queried.
struct LiveTerrain {
    explicit LiveTerrain(std::shared_ptr<const Model> m) : model(std::move(m)), pm(model->pm) { locator.emplace(pm); }
    std::mutex mu;
    std::shared_ptr<const Model> model;
    ProgressiveMesh pm;
    std::optional<PostLocator> locator;  // refers to pm: LiveTerrain never moves (held by shared_ptr)
    std::vector<Refinement> applied;
    std::vector<ProgressiveMesh::Change> journal;
};

std::shared_ptr<LiveTerrain> live_terrain(const std::string& base_dir) {
    static std::mutex mu;
    static std::map<std::string, std::shared_ptr<LiveTerrain>> cache;
    {
        std::lock_guard<std::mutex> lock(mu);
        if (auto it = cache.find(base_dir); it != cache.end()) return it->second;
    }
    auto live = std::make_shared<LiveTerrain>(load_model(base_dir));
    std::lock_guard<std::mutex> lock(mu);
    if (auto it = cache.find(base_dir); it != cache.end()) return it->second;  // built meanwhile
    if (cache.size() >= 4) cache.erase(cache.begin());
    cache[base_dir] = live;
    return live;
}

// Expands the live mesh inside the box until every post there is within max_error (0: every post
// a vertex). Returns the measured maximum vertical error over the box's posts.
double refine_box(LiveTerrain& live, const api::Bbox& box, double max_error) {
    std::vector<uint32_t> posts;
    live.pm.leaves_in(plane_box(*live.model, box), posts);
    return cut_to_vertical_error(live.pm, *live.locator, posts, max_error).max_error;
}

bool same(const Refinement& a, const Refinement& b) {
    return a.id == b.id && a.max_error == b.max_error && a.bbox.w == b.bbox.w && a.bbox.s == b.bbox.s &&
           a.bbox.e == b.bbox.e && a.bbox.n == b.bbox.n;
}

// Back to the build's mesh, with no refinement applied.
void reset_to_build(LiveTerrain& live) {
    live.pm.set_journal(nullptr);
    live.pm = live.model->pm;
    live.locator.emplace(live.pm);
    live.applied.clear();
}

// refine_box with every change recorded in live.journal (cleared first), so the caller can re-cut
// or undo exactly what changed. On failure the changes are undone; when that is impossible (a
// CorruptForest: the stored forest contradicts itself) the mesh starts again from the build, so
// the next request sees a consistent mesh.
double refine_journaled(LiveTerrain& live, const api::Bbox& box, double max_error) {
    live.journal.clear();
    live.pm.set_journal(&live.journal);
    try {
        const double measured = refine_box(live, box, max_error);
        live.pm.set_journal(nullptr);
        return measured;
    } catch (const CorruptForest&) {
        reset_to_build(live);
        throw;
    } catch (...) {
        live.pm.set_journal(nullptr);
        try {
            live.pm.undo(live.journal, 0);
        } catch (const CorruptForest&) {
            reset_to_build(live);
        }
        throw;
    }
}

// Brings live.pm to exactly `wanted` applied in order: extends the applied list when it is a
// prefix of `wanted`, else (a refinement was removed or replaced) starts again from the build.
void bring_to(LiveTerrain& live, const std::vector<Refinement>& wanted) {
    bool prefix = live.applied.size() <= wanted.size();
    for (size_t i = 0; prefix && i < live.applied.size(); ++i) prefix = same(live.applied[i], wanted[i]);
    if (!prefix) reset_to_build(live);
    for (size_t i = live.applied.size(); i < wanted.size(); ++i) {
        try {
            refine_box(live, wanted[i].bbox, wanted[i].max_error);
        } catch (const CorruptForest&) {
            reset_to_build(live);
            throw;
        }
        live.applied.push_back(wanted[i]);
    }
}

}  // namespace

BuildSummary build_terrain(BuildContext& ctx) {
    auto check_cancel = [&] {
        if (ctx.cancelled) throw JobCancelled();
    };
    ctx.report("ingest", 0.0);
    IngestOptions io;
    io.format = ctx.options.format;
    io.crs = ctx.options.crs;
    const IngestResult data = ingest(ctx.input_path, io);
    check_cancel();
    // Before triangulation, the step whose memory grows with the points (service/pipeline.h).
    if (const std::string why = build_limit_error(data.counts.read, ctx.max_points, ctx.max_job_memory); !why.empty())
        throw std::runtime_error(ctx.input_path + ": " + why);
    ctx.report("triangulate", 0.2);
    TerrainModel model = build_terrain_model(data);
    check_cancel();
    ctx.report("tile", 0.5);

    PyramidOptions po;
    po.max_zoom = ctx.options.max_zoom;
    po.post_spacing_m = data.post_spacing_m;
    // target_error floors every level's error: levels never cut finer than it (detail below it is
    // what refinements add).
    po.min_error = ctx.options.target_error;
    po.anneal_seconds = ctx.options.anneal_seconds;
    po.progress = [&](double f, const char* what) {
        check_cancel();
        ctx.report(std::string(what) == "anneal" ? "anneal" : "tile", 0.5 + 0.45 * f);
    };
    const fs::path out = ctx.out_dir;
    const PyramidResult pyramid = build_pyramid(model.pm, model.plane, po, [&](const TileId& id, const std::vector<uint8_t>& b) {
        write_bytes(out / std::to_string(id.z) / std::to_string(id.x) / (std::to_string(id.y) + ".terrain"), b.data(), b.size());
    });
    write_layer(out, ctx.options.name, pyramid.bounds, pyramid.available);
    model.pm.save((out / kMeshFile).string());
    const json meta = {
        {"plane", {model.plane.lon0(), model.plane.lat0()}},
        {"enu_origin", {data.frame.lon0(), data.frame.lat0(), data.frame.h0()}},
        {"bounds", {pyramid.bounds.west, pyramid.bounds.south, pyramid.bounds.east, pyramid.bounds.north}},
        {"max_zoom", pyramid.max_zoom},
        {"available", ranges_json(pyramid.available)},
    };
    const std::string text = meta.dump();
    write_bytes(out / kModelFile, text.data(), text.size());

    BuildSummary s;
    s.bounds = data.bounds;
    s.crs = data.crs_name;
    s.input_points = data.counts.read;
    s.vertices = data.enu.size();
    s.triangles = model.tin_triangles;
    s.min_zoom = 0;
    s.max_zoom = pyramid.max_zoom;
    s.measured_error = pyramid.levels.empty() ? 0 : pyramid.levels.back().measured_error;
    json levels = json::array();
    for (const LevelReport& l : pyramid.levels)
        levels.push_back({{"z", l.z}, {"target_error_m", l.target_error}, {"measured_error_m", l.measured_error},
                          {"greedy_error_m", l.greedy_error}, {"annealed", l.annealed}, {"anneal_seconds", l.anneal_seconds},
                          {"triangles", l.mesh_triangles}, {"tiles", l.tiles}});
    s.extra = {{"levels", levels}, {"coarsest_faces", model.coarsest_faces}, {"post_spacing_m", data.post_spacing_m},
               {"vertical_datum", data.vertical.applied}};
    ctx.report("tile", 1.0);
    return s;
}

api::MeshResponse mesh_of_box(const TerrainView& terrain, const api::MeshQuery& q) {
    const std::shared_ptr<LiveTerrain> live = live_terrain(terrain.base_dir);
    const Model& model = *live->model;
    // The triangles with a corner inside the box, their vertices in first-use order, read from the
    // served cut refined to the query; the refinement is then undone, so a query changes nothing.
    Mesh out_geo;
    double measured = 0;
    {
        std::lock_guard<std::mutex> lock(live->mu);
        measured = refine_journaled(*live, q.bbox, q.max_error);
        const Mesh mesh = region_mesh(live->pm, plane_box(model, q.bbox));
        const std::vector<Vec3> geo = model.plane.reverse(mesh.positions);
        std::vector<uint32_t> index(mesh.positions.size(), UINT32_MAX);
        auto inside = [&](const Vec3& g) { return g.x >= q.bbox.w && g.x <= q.bbox.e && g.y >= q.bbox.s && g.y <= q.bbox.n; };
        for (const Triangle& t : mesh.triangles) {
            if (!inside(geo[t[0]]) && !inside(geo[t[1]]) && !inside(geo[t[2]])) continue;
            Triangle o;
            for (int i = 0; i < 3; ++i) {
                if (index[t[i]] == UINT32_MAX) {
                    index[t[i]] = uint32_t(out_geo.positions.size());
                    out_geo.positions.push_back(geo[t[i]]);
                }
                o[i] = index[t[i]];
            }
            out_geo.triangles.push_back(o);
        }
        live->pm.undo(live->journal, 0);
    }
    api::MeshResponse r;
    if (q.format == "ply") {
        Mesh enu = out_geo;
        enu.positions = model.frame.forward(out_geo.positions);
        const fs::path tmp = fs::temp_directory_path() / ("terrain-lod-mesh-" + std::to_string(std::hash<std::string>{}(terrain.id)) +
                                                           "-" + std::to_string(std::chrono::steady_clock::now().time_since_epoch().count()) + ".ply");
        write_ply(tmp.string(), enu,
                  {"frame_origin " + std::to_string(model.frame.lat0()) + " " + std::to_string(model.frame.lon0()) + " " +
                       std::to_string(model.frame.h0()),
                   "crs ENU (east, north, up metres) of WGS 84"});
        std::ifstream in(tmp, std::ios::binary);
        std::stringstream ss;
        ss << in.rdbuf();
        fs::remove(tmp);
        r.content_type = "application/octet-stream";
        r.body = ss.str();
        return r;
    }
    json verts = json::array(), tris = json::array();
    for (const Vec3& g : out_geo.positions) verts.push_back({g.x, g.y, g.z});
    for (const Triangle& t : out_geo.triangles) tris.push_back({t[0], t[1], t[2]});
    r.content_type = "application/json";
    r.body = json{{"vertices", verts}, {"triangles", tris}, {"max_error", measured},
                  {"bbox", {q.bbox.w, q.bbox.s, q.bbox.e, q.bbox.n}}}
                 .dump();
    return r;
}

void refine_terrain(const RefineContext& ctx) {
    const std::shared_ptr<LiveTerrain> live = live_terrain(ctx.terrain.base_dir);
    const std::shared_ptr<const Model> model = live->model;
    std::lock_guard<std::mutex> lock(live->mu);
    const Refinement& last = ctx.refinements.back();
    bring_to(*live, std::vector<Refinement>(ctx.refinements.begin(), ctx.refinements.end() - 1));

    // Where did the surface change? Every expansion retriangulates one star (the journal holds
    // its bounds); blocked trees may open neighbours just outside the box, so this can reach past
    // it. Re-cut every max-zoom tile those areas touch, and no other.
    refine_journaled(*live, last.bbox, last.max_error);
    live->applied.push_back(last);
    XYBox area{INFINITY, INFINITY, -INFINITY, -INFINITY};
    for (const ProgressiveMesh::Change& c : live->journal)
        area = {std::min(area.min_x, c.area.min_x), std::min(area.min_y, c.area.min_y), std::max(area.max_x, c.area.max_x),
                std::max(area.max_y, c.area.max_y)};
    live->journal.clear();
    const Vec3 lo = model->plane.reverse({area.min_x, area.min_y, 0}), hi = model->plane.reverse({area.max_x, area.max_y, 0});
    const GeoRect changed{lo.x, lo.y, hi.x, hi.y};
    ProgressiveMesh& pm = live->pm;

    // Availability: the build's, plus two deeper levels over every refinement's box.
    std::vector<std::vector<TileRange>> available = model->available;
    const int extra_levels = 2;
    available.resize(model->max_zoom + 1 + extra_levels);
    for (const Refinement& r : ctx.refinements) {
        const GeoRect box{std::max(r.bbox.w, model->bounds.west), std::max(r.bbox.s, model->bounds.south),
                          std::min(r.bbox.e, model->bounds.east), std::min(r.bbox.n, model->bounds.north)};
        if (box.west >= box.east || box.south >= box.north) continue;
        for (int z = model->max_zoom + 1; z <= model->max_zoom + extra_levels; ++z) available[z].push_back(tiles_covering(box, z));
    }
    const fs::path out = ctx.out_dir;
    auto sink = [&](const TileId& id, const std::vector<uint8_t>& b) {
        write_bytes(out / std::to_string(id.z) / std::to_string(id.x) / (std::to_string(id.y) + ".terrain"), b.data(), b.size());
    };
    LevelReport report;
    if (changed.west <= changed.east)
        cut_level_tiles(pm, model->plane, model->max_zoom, changed, available, sink, report);
    const GeoRect box{last.bbox.w, last.bbox.s, last.bbox.e, last.bbox.n};
    for (int z = model->max_zoom + 1; z < int(available.size()); ++z) cut_level_tiles(pm, model->plane, z, box, available, sink, report);
    write_layer(out, ctx.terrain.record.value("name", std::string("terrain")), model->bounds, available);
}

}  // namespace terrain::service
