// `terrain-lod hausdorff A B [--samples N]`: Metro-style two-sided Hausdorff distance of two meshes.
#include <nlohmann/json.hpp>
#include <iostream>

#include "service/args.h"
#include "service/commands/commands.h"
#include "terrain/error/hausdorff.h"
#include "terrain/mesh/mesh_io.h"

namespace terrain::cli {

static nlohmann::json distance_stats_json(const DistanceStats& s) {
    return {{"max", s.max}, {"mean", s.mean}, {"rms", s.rms}, {"samples", s.samples}};
}

static int run_hausdorff(const std::vector<std::string>& argv) {
    Args args(argv, {"samples", "threads"}, {});
    const Mesh a = read_mesh(args.positional(0, "mesh A"));
    const Mesh b = read_mesh(args.positional(1, "mesh B"));
    if (args.positional().size() > 2) throw UsageError("hausdorff takes two meshes");
    SamplingOptions options;
    const long long samples = args.get_int("samples", 0);
    if (samples < 0) throw UsageError("--samples must be >= 0");
    options.samples_target = static_cast<size_t>(samples);
    const long long threads = args.get_int("threads", 0);
    if (threads < 0 || threads > 64) throw UsageError("--threads must be in 0..64");
    const HausdorffResult r = hausdorff(a, b, options, static_cast<unsigned>(threads));
    const nlohmann::json out = {
        {"hausdorff", r.hausdorff},
        {"hausdorff_pct", r.hausdorff_pct},
        {"diagonal", r.diagonal},
        {"forward", distance_stats_json(r.forward)},
        {"backward", distance_stats_json(r.backward)},
    };
    std::cout << out.dump(2) << std::endl;
    return 0;
}

extern const Command hausdorff_command = {
    "hausdorff", "two-sided Hausdorff distance of two meshes (Metro-style surface sampling)",
    "usage: terrain-lod hausdorff A B [--samples N] [--threads T]\n\n"
    "Samples A (every vertex, points along every edge, a similar-triangles grid on every face by\n"
    "area) and measures each sample's distance to B's surface, then the same from B to A.\n"
    "  --samples N   samples per direction (default 10 x the larger face count, as Metro)\n"
    "  --threads T   worker threads (default 0 = up to 2; results do not depend on it)\n"
    "Prints JSON: hausdorff, hausdorff_pct (of A's bbox diagonal), diagonal,\n"
    "forward {max, mean, rms, samples} (A to B) and backward (B to A).",
    run_hausdorff};

}  // namespace terrain::cli
