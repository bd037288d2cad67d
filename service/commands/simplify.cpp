// `terrain-lod simplify MESH --faces N --method NAME --out OUT.ply`: simplify on a progressive mesh
// and measure the result against the input (Metro-style Hausdorff; vertical error for terrain).
#include <nlohmann/json.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <iostream>

#include "service/args.h"
#include "service/commands/commands.h"
#include "terrain/error/hausdorff.h"
#include "terrain/error/vertical_error.h"
#include "terrain/mesh/mesh_io.h"
#include "terrain/simplify/anneal.h"
#include "terrain/simplify/methods.h"
#include "terrain/simplify/qem.h"

namespace terrain::cli {

static bool ends_with_ply(std::string path) {
    std::transform(path.begin(), path.end(), path.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    return path.size() >= 4 && path.compare(path.size() - 4, 4, ".ply") == 0;
}

static int run_simplify(const std::vector<std::string>& argv) {
    Args args(argv, {"faces", "method", "out", "kind", "samples", "init", "seed", "moves", "time-limit", "proposal", "power", "acceptance", "final-ratio", "backward-level", "forward-weight", "repair-every"}, {});
    const std::string path = args.positional(0, "MESH file");
    if (args.positional().size() > 1) throw UsageError("simplify takes one mesh");
    const long long faces = args.get_int("faces", -1);
    if (faces < 1) throw UsageError("--faces N (N >= 1) is required");
    const std::string method_name = args.get("method", "qem");
    const SimplifyMethod* method = find_simplify_method(method_name);
    if (!method) throw UsageError("unknown --method '" + method_name + "' (one of " + simplify_method_names() + ")");
    const auto out_path = args.get("out");
    if (!out_path) throw UsageError("--out OUT.ply is required");
    const long long samples = args.get_int("samples", 0);
    if (samples < 0) throw UsageError("--samples must be >= 0");

    const Mesh input = read_mesh(path);
    std::vector<std::string> comments;
    if (ends_with_ply(path)) comments = read_ply_comments(path);
    const bool has_frame = std::any_of(comments.begin(), comments.end(),
                                       [](const std::string& c) { return c.rfind("frame_origin", 0) == 0; });
    const std::string kind_name = args.get("kind", has_frame ? "terrain" : "general");
    if (kind_name != "terrain" && kind_name != "general") throw UsageError("--kind must be terrain or general");
    const SurfaceKind kind = kind_name == "terrain" ? SurfaceKind::terrain : SurfaceKind::general;
    if (input.triangles.empty()) throw std::runtime_error(path + ": the mesh has no triangle");
    if (const std::string problem = validate_manifold(input); !problem.empty())
        throw std::runtime_error(path + ": not an oriented 2-manifold: " + problem);
    if (kind == SurfaceKind::terrain && count_non_ccw_xy(input) > 0)
        throw std::runtime_error(path + ": --kind terrain needs every triangle counter-clockwise in xy");

    // sa: its own options (the method table's row runs the defaults).
    const bool sa = method_name == "sa";
    AnnealOptions ao;
    std::string init = "qem";
    if (sa) {
        init = args.get("init", "qem");
        if (init != "qem" && init != "shortest" && init != "random")
            throw UsageError("--init must be qem, shortest or random");
        const long long seed = args.get_int("seed", 1);
        if (seed < 0) throw UsageError("--seed must be >= 0");
        ao.seed = static_cast<uint64_t>(seed);
        const long long moves = args.get_int("moves", -1);
        const std::string limit = args.get("time-limit", "");
        if (moves >= 0 && !limit.empty()) throw UsageError("give --moves or --time-limit, not both");
        if (!limit.empty()) {
            char* end = nullptr;
            ao.time_limit = std::strtod(limit.c_str(), &end);
            if (end == limit.c_str() || *end != 0 || !(ao.time_limit > 0)) throw UsageError("--time-limit SEC must be > 0");
            ao.max_moves = 0;
        } else if (moves >= 0) {
            if (moves < 1) throw UsageError("--moves must be >= 1");
            ao.max_moves = static_cast<size_t>(moves);
        }
        auto real = [&](const char* name, double def) {
            const std::string v = args.get(name, "");
            if (v.empty()) return def;
            char* end = nullptr;
            const double x = std::strtod(v.c_str(), &end);
            if (end == v.c_str() || *end != 0 || !std::isfinite(x)) throw UsageError(std::string("--") + name + " needs a number");
            return x;
        };
        ao.power = real("power", ao.power);
        if (!(ao.power >= 1)) throw UsageError("--power must be >= 1");
        ao.initial_acceptance = real("acceptance", ao.initial_acceptance);
        if (!(ao.initial_acceptance > 0 && ao.initial_acceptance < 1)) throw UsageError("--acceptance must be in (0, 1)");
        ao.final_ratio = real("final-ratio", ao.final_ratio);
        if (!(ao.final_ratio > 0 && ao.final_ratio <= 1)) throw UsageError("--final-ratio must be in (0, 1]");
        ao.forward_weight = real("forward-weight", ao.forward_weight);
        if (!(ao.forward_weight > 0)) throw UsageError("--forward-weight must be > 0");
        if (args.get("backward-level")) {  // else SaEnergy picks by surface kind
            const long long level = args.get_int("backward-level", 0);
            if (level < 1 || level > 32) throw UsageError("--backward-level must be in 1..32");
            ao.backward_level = int(level);
        }
        const long long repair_every = args.get_int("repair-every", (long long)ao.repair_every);
        if (repair_every < 0) throw UsageError("--repair-every must be >= 0");
        ao.repair_every = size_t(repair_every);
        const std::string proposal = args.get("proposal", "tuned");
        if (proposal != "tuned" && proposal != "uniform") throw UsageError("--proposal must be tuned or uniform");
        ao.proposal = proposal == "tuned" ? AnnealProposal::tuned : AnnealProposal::uniform;
        ao.progress = [](const AnnealProgress& p) {
            std::cerr << "sa: " << p.moves << " moves, " << p.accepted << " accepted, T " << p.temperature
                      << ", energy " << p.energy << ", field max " << p.field_hausdorff << ", " << p.seconds << " s"
                      << std::endl;
        };
    }

    SamplingOptions sampling;
    sampling.samples_target = static_cast<size_t>(samples);
    ao.guard_sampling = sampling;  // so that its last measurement is the one reported
    const auto t0 = std::chrono::steady_clock::now();
    ProgressiveMesh pm(input, kind);
    SimplifyResult r;
    AnnealResult ar;
    if (sa) {
        const size_t target = static_cast<size_t>(faces);
        r = init == "qem" ? simplify_qem(pm, target)
            : init == "shortest" ? simplify_shortest_edge(pm, target)
                                 : simplify_random(pm, target, ao.seed);
        ar = anneal(pm, ao);
    } else {
        r = method->run(pm, static_cast<size_t>(faces));
    }
    const Mesh output = compact(pm.current_mesh());
    const double time_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();

    comments.push_back("simplified by terrain-lod simplify --method " + method_name + " to " +
                       std::to_string(output.face_count()) + " faces");
    write_ply(*out_path, output, comments);

    // The annealer's guard has just measured this mesh against the input with the same sampling
    // (compact() changes nothing here: current_mesh() holds only referenced vertices, in order).
    const HausdorffResult h = sa && ao.guard_true_hausdorff ? ar.final_measure : hausdorff(input, output, sampling);
    nlohmann::json out = {
        {"method", method_name},
        {"kind", kind_name},
        {"input", {{"vertices", input.vertex_count()}, {"faces", input.face_count()}}},
        {"output", {{"vertices", output.vertex_count()}, {"faces", output.face_count()}, {"path", *out_path}}},
        {"target_faces", r.target_faces},
        {"exact", r.exact},
        {"time_ms", time_ms},
        {"hausdorff", h.hausdorff},
        {"hausdorff_pct", h.hausdorff_pct},
        {"forward", {{"max", h.forward.max}, {"mean", h.forward.mean}, {"rms", h.forward.rms}, {"samples", h.forward.samples}}},
        {"backward", {{"max", h.backward.max}, {"mean", h.backward.mean}, {"rms", h.backward.rms}, {"samples", h.backward.samples}}},
    };
    if (!r.note.empty()) out["note"] = r.note;
    if (sa) {
        const double d = ar.diagonal > 0 ? 100.0 / ar.diagonal : 0;
        out["anneal"] = {{"init", init},
                         {"seed", ao.seed},
                         {"proposal", ao.proposal == AnnealProposal::tuned ? "tuned" : "uniform"},
                         {"initial_hausdorff", ar.initial_hausdorff},
                         {"initial_hausdorff_pct", ar.initial_hausdorff * d},
                         {"final_hausdorff", ar.final_hausdorff},
                         {"final_hausdorff_pct", ar.final_hausdorff * d},
                         {"moves", ar.moves},
                         {"accepted", ar.accepted},
                         {"acceptance_rate", ar.acceptance_rate},
                         {"failed_proposals", ar.failed_proposals},
                         {"rolled_back", ar.rolled_back},
                         {"forced", ar.forced},
                         {"repairs", ar.repairs},
                         {"repairs_kept", ar.repairs_kept},
                         {"best_seconds", ar.best_seconds},
                         {"reverted", ar.reverted},
                         {"initial_temperature", ar.initial_temperature},
                         {"initial_energy", ar.initial_energy},
                         {"final_energy", ar.final_energy},
                         {"anneal_seconds", ar.seconds},
                         {"setup_seconds", ar.setup_seconds},
                         {"moves_per_second", ar.moves_per_second},
                         {"distances_per_move", ar.distances_per_move}};
    }
    if (kind == SurfaceKind::terrain) {
        const VerticalError v = vertical_error(input, output);
        out["vertical"] = {{"max", v.max},
                           {"rms", v.rms},
                           {"max_at_posts", v.max_at_posts},
                           {"rms_at_posts", v.rms_at_posts},
                           {"posts", v.posts},
                           {"crossings", v.crossings},
                           {"posts_outside", v.posts_outside},
                           {"flipped_triangles", v.flipped_triangles}};
    }
    std::cout << out.dump(2) << std::endl;
    return 0;
}

extern const Command simplify_command = {
    "simplify", "simplify a mesh to N faces on a progressive mesh and measure the error",
    "usage: terrain-lod simplify MESH --faces N --out OUT.ply [--method qem|shortest|sa] [--kind terrain|general]\n"
    "                            [--samples S] [--init qem|shortest|random] [--seed S]\n"
    "                            [--moves M | --time-limit SEC] [--proposal tuned|uniform] [--power P]\n"
    "                            [--acceptance A] [--final-ratio R] [--backward-level N]\n"
    "                            [--forward-weight W] [--repair-every M]\n\n"
    "Reads MESH (.off, .ply or .obj), simplifies it by half-edge collapses (kept vertices are input\n"
    "vertices) to exactly N faces where reachable (a mesh without border loses faces in pairs: an odd\n"
    "difference stops one face above, with a note), writes binary PLY (input PLY comments such as\n"
    "frame_origin are kept) and prints JSON: input/output counts, time_ms (simplification only),\n"
    "hausdorff and hausdorff_pct (two-sided, Metro-style, % of the input's bbox diagonal), forward and\n"
    "backward {max, mean, rms, samples}; for terrain also vertical {max, rms (posts and edge crossings),\n"
    "max_at_posts, rms_at_posts, posts_outside, flipped_triangles}.\n"
    "  --method    qem (default), shortest or sa (simulated annealing over the collapse trees from an\n"
    "              --init solution; JSON gains anneal {initial/final true Hausdorff, moves, accepted,\n"
    "              acceptance_rate, time}); an unknown name lists the available methods\n"
    "  --init      sa start: qem (default), shortest or random collapses\n"
    "  --seed      sa random seed (default 1; the same seed and --moves give the same mesh)\n"
    "  --moves     sa move budget (default 200000); --time-limit SEC stops on time instead\n"
    "  --proposal  sa moves: tuned (default; expand where the error is high, collapse where cheap) or\n"
    "              uniform (the paper's)\n"
    "  --power     sa surrogate: power mean order p of the sample distances (default 12)\n"
    "  --acceptance  sa: initial acceptance of a median uphill move, sets T0 (default 0.2)\n"
    "  --final-ratio sa: final temperature / T0, geometric cooling over the budget (default 0.001)\n"
    "  --backward-level  sa: backward samples per current triangle, barycentric grid level (default 8\n"
    "              on terrain, 4 on general meshes)\n"
    "  --forward-weight  sa: forward distances (original -> simplified; on terrain the vertical error\n"
    "              at the posts) count W times the backward ones in the surrogate (default 1)\n"
    "  --repair-every  sa, tuned: every M moves go back to the best state and try a repair move (split\n"
    "              the trees down to the worst sample, collapse back greedily; kept when better);\n"
    "              0 turns it off (default 1000)\n"
    "  --kind      terrain (2.5D: no xy flip, border kept) or general; default terrain when the\n"
    "              PLY has a frame_origin comment (written by triangulate), else general\n"
    "  --samples   measurer samples per direction (default 10 x the larger face count)",
    run_simplify};

}  // namespace terrain::cli
