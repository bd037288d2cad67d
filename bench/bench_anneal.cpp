// Simulated annealing over collapse trees against the greedy baselines: the paper's figures 7-9
// ("A Simulated Annealing Algorithm for Progressive Mesh Optimization", section V) rebuilt. True
// two-sided Hausdorff (our Metro-style measurer, 10 x max face count samples per direction, % of the
// bbox diagonal) at 10, 5, 2 and 1 % of the faces for QEM, shortest edge, SA from random collapses,
// SA from QEM with the tuned proposal (with and without repair moves) and with the paper's uniform
// one; moves per second; the time SA from random collapses needs to get its sample max down to
// QEM's, and the time SA from QEM needs to reach the state it keeps, both as multiples of QEM's
// own time. Terrain rows add the vertical error at the posts, flipped triangles and posts outside
// (the anchors.md columns).
//   bench_anneal [--meshes cow,bunny,terrain] [--terrain MESH.ply] [--ratios 10,5,2,1] [--moves M]
//                [--seed S] [--csv OUT.csv]
// bench/anneal_figures.sh builds the terrain crop, runs this and draws docs/anneal-hausdorff.svg.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "terrain/error/hausdorff.h"
#include "terrain/error/vertical_error.h"
#include "terrain/mesh/mesh_io.h"
#include "terrain/simplify/anneal.h"
#include "terrain/simplify/qem.h"
#include "terrain/simplify/sa_energy.h"
#include "terrain/mesh/huge_pages.h"

using namespace terrain;

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

struct Input {
    std::string name;
    Mesh mesh;
    SurfaceKind kind;
};

std::vector<std::string> split(const std::string& s) {
    std::vector<std::string> out;
    std::stringstream ss(s);
    for (std::string x; std::getline(ss, x, ',');)
        if (!x.empty()) out.push_back(x);
    return out;
}

struct Measured {
    double pct = 0, seconds = 0;
    double vmax = 0, vrms = 0, vmax_posts = 0;
    size_t flipped = 0, outside = 0;
};

// `known`: the same pair already measured with the default sampling (the annealer's guard).
Measured measure(const Input& in, const Mesh& out, double seconds, const HausdorffResult* known = nullptr) {
    Measured m;
    m.pct = known ? known->hausdorff_pct : hausdorff(in.mesh, out).hausdorff_pct;
    m.seconds = seconds;
    if (in.kind == SurfaceKind::terrain) {
        const VerticalError v = vertical_error(in.mesh, out);
        m.vmax = v.max, m.vrms = v.rms_at_posts, m.vmax_posts = v.max_at_posts;
        m.flipped = v.flipped_triangles, m.outside = v.posts_outside;
    }
    return m;
}

struct SaRun {
    Measured m;
    double init_pct = 0, mps = 0, acc = 0, seconds = 0, init_seconds = 0, best_seconds = 0, watch_seconds = -1;
    size_t moves = 0;
};

SaRun run_sa(const Input& in, size_t target, const std::string& init, AnnealOptions o) {
    ProgressiveMesh pm(in.mesh, in.kind);
    const auto t0 = Clock::now();
    if (init == "qem") simplify_qem(pm, target);
    else simplify_random(pm, target, o.seed);
    SaRun s;
    s.init_seconds = since(t0);
    const AnnealResult r = anneal(pm, o);
    s.init_pct = 100 * r.initial_hausdorff / r.diagonal;
    s.m = measure(in, pm.current_mesh(), 0, o.guard_true_hausdorff ? &r.final_measure : nullptr);
    s.mps = r.moves_per_second;
    s.acc = r.acceptance_rate;
    s.seconds = r.seconds + r.setup_seconds;
    s.best_seconds = r.best_seconds + r.setup_seconds;
    s.watch_seconds = r.watch_seconds < 0 ? -1 : r.watch_seconds + r.setup_seconds;
    s.moves = r.moves;
    return s;
}

}  // namespace

int main(int argc, char** argv) {
    terrain::use_huge_pages(argv);
    std::string meshes = "cow,bunny,terrain", ratios = "10,5,2,1", terrain_path = "/tmp/sa-bench/blanca513.ply", csv;
    size_t moves = 50000;
    uint64_t seed = 1;
    for (int i = 1; i + 1 < argc; i += 2) {
        const std::string k = argv[i], v = argv[i + 1];
        if (k == "--meshes") meshes = v;
        else if (k == "--ratios") ratios = v;
        else if (k == "--moves") moves = std::strtoull(v.c_str(), nullptr, 10);
        else if (k == "--terrain") terrain_path = v;
        else if (k == "--seed") seed = std::strtoull(v.c_str(), nullptr, 10);
        else if (k == "--csv") csv = v;
        else {
            std::fprintf(stderr, "usage: bench_anneal [--meshes cow,bunny,terrain] [--terrain MESH.ply] [--ratios 10,5,2,1] [--moves M] [--seed S] [--csv OUT.csv]\n");
            return 2;
        }
    }
    FILE* out_csv = csv.empty() ? nullptr : std::fopen(csv.c_str(), "w");
    if (out_csv)
        std::fprintf(out_csv, "mesh,faces,ratio,qem,shortest,sa_random,random_start,sa_qem,sa_qem_uniform,moves_per_s,qem_s,sa_s,sa_qem_no_repair\n");
    AnnealOptions base;
    base.max_moves = moves;
    base.seed = seed;
    std::printf("%zu moves per SA run, seed %llu, default options otherwise\n\n", moves, (unsigned long long)seed);
    std::printf("| mesh | faces | %% | QEM | shortest | SA random init (start) | SA QEM init, tuned | SA QEM init, tuned, no repairs | SA QEM init, uniform | tuned / QEM | moves/s | QEM s | SA s | random init reaches QEM's sample max (x QEM time) | SA QEM init reaches its final state (x QEM time) |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    std::vector<std::string> terrain_rows;
    for (const std::string& name : split(meshes)) {
        Input in;
        in.name = name;
        if (name == "cow") in.mesh = read_mesh(TERRAIN_TEST_DATA "/cgal_cow.off"), in.kind = SurfaceKind::general;
        else if (name == "bunny") in.mesh = read_mesh(TERRAIN_TEST_DATA "/bunny.off"), in.kind = SurfaceKind::general;
        else if (name == "terrain") in.mesh = read_mesh(terrain_path), in.kind = SurfaceKind::terrain;
        else {
            std::fprintf(stderr, "unknown mesh %s\n", name.c_str());
            return 2;
        }
        for (const std::string& rs : split(ratios)) {
            const double ratio = std::strtod(rs.c_str(), nullptr);
            size_t target = size_t(double(in.mesh.face_count()) * ratio / 100 + 0.5);
            if (in.kind == SurfaceKind::general) target &= ~size_t(1);  // closed: faces go in pairs
            ProgressiveMesh q(in.mesh, in.kind), s(in.mesh, in.kind);
            auto t0 = Clock::now();
            simplify_qem(q, target);
            const double qem_s = since(t0);
            t0 = Clock::now();
            simplify_shortest_edge(s, target);
            const double se_s = since(t0);
            const Measured qm = measure(in, q.current_mesh(), qem_s), sm = measure(in, s.current_mesh(), se_s);
            AnnealOptions rnd_o = base;
            rnd_o.watch_error = SaEnergy(q).max_error();  // QEM's sample max, in the annealer's own measure
            const SaRun rnd = run_sa(in, target, "random", rnd_o);
            const SaRun tuned = run_sa(in, target, "qem", base);
            AnnealOptions u = base;
            u.proposal = AnnealProposal::uniform;
            const SaRun uni = run_sa(in, target, "qem", u);
            AnnealOptions nr = base;
            nr.repair_every = 0;  // the ablation: the tuned proposal without repair moves
            const SaRun norep = run_sa(in, target, "qem", nr);
            char watch[64];
            if (rnd.watch_seconds < 0) std::snprintf(watch, sizeof watch, "not in %zu moves", rnd.moves);
            else std::snprintf(watch, sizeof watch, "%.1f", (rnd.init_seconds + rnd.watch_seconds) / qem_s);
            std::printf("| %s | %zu | %g | %.3f | %.3f | %.3f (%.3f) | %.3f | %.3f | %.3f | %.2f | %.0f | %.2f | %.1f | %s | %.1f |\n",
                        in.name.c_str(), q.face_count(), ratio, qm.pct, sm.pct, rnd.m.pct, rnd.init_pct, tuned.m.pct,
                        norep.m.pct, uni.m.pct, tuned.m.pct / qm.pct, tuned.mps, qem_s, tuned.seconds + tuned.init_seconds, watch,
                        (tuned.init_seconds + tuned.best_seconds) / qem_s);
            std::fflush(stdout);
            if (out_csv) {
                std::fprintf(out_csv, "%s,%zu,%g,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.0f,%.3f,%.3f,%.5f\n", in.name.c_str(), q.face_count(),
                             ratio, qm.pct, sm.pct, rnd.m.pct, rnd.init_pct, tuned.m.pct, uni.m.pct, tuned.mps, qem_s,
                             tuned.seconds + tuned.init_seconds, norep.m.pct);
                std::fflush(out_csv);
            }
            if (in.kind == SurfaceKind::terrain) {
                const double diag = in.mesh.bounds().diagonal() / 100;
                char row[512];
                for (const auto& [label, m] : {std::pair<const char*, const Measured*>{"QEM", &qm}, {"shortest edge", &sm},
                                               {"SA QEM init, tuned", &tuned.m}, {"SA QEM init, tuned, no repairs", &norep.m},
                                               {"SA QEM init, uniform", &uni.m}}) {
                    std::snprintf(row, sizeof row, "| %s | %zu (%g %%) | %.2f | %.2f | %.2f | %.2f | %zu | %zu |", label,
                                  q.face_count(), ratio, m->pct * diag, m->vmax_posts, m->vmax, m->vrms, m->flipped,
                                  m->outside);
                    terrain_rows.push_back(row);
                }
            }
        }
    }
    if (!terrain_rows.empty()) {
        std::printf("\nTerrain (metres): 3D Hausdorff, vertical max at the posts, vertical max with edge crossings, vertical RMS at the posts\n\n");
        std::printf("| method | triangles | 3D Hausdorff m | vertical max (posts) m | vertical max (crossings) m | vertical RMS m | flipped | posts outside |\n");
        std::printf("|---|---|---|---|---|---|---|---|\n");
        for (const std::string& r : terrain_rows) std::printf("%s\n", r.c_str());
    }
    if (out_csv) std::fclose(out_csv);
    return 0;
}
