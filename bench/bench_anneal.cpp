// Simulated annealing over collapse trees against the greedy baselines (the paper's figures 7-9):
// true two-sided Hausdorff (Metro-style measurer, % of the bbox diagonal) at a fixed face count for
// QEM, shortest edge, SA from random collapses, SA from QEM (tuned and the paper's uniform proposal),
// plus an ablation of the annealing energy. A bench CLI printing markdown tables:
//   bench_anneal [--meshes cow,bunny,terrain] [--ratios 10,5,2,1] [--moves M] [--ablation 0|1] [--acceptance A]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include "terrain/error/hausdorff.h"
#include "terrain/mesh/mesh_io.h"
#include "terrain/simplify/anneal.h"
#include "terrain/simplify/qem.h"
#include "tests/error/test_meshes.h"

using namespace terrain;

namespace {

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

Input load(const std::string& name) {
    if (name == "cow") return {name, read_mesh(TERRAIN_TEST_DATA "/cgal_cow.off"), SurfaceKind::general};
    if (name == "bunny") return {name, read_mesh(TERRAIN_TEST_DATA "/bunny.off"), SurfaceKind::general};
    if (name == "terrain")  // Blanca Peak DEM, a 150 x 150 post window as a TIN
        return {name, terrain::testing::ascii_grid_tin(TERRAIN_TEST_DATA "/../../samples/blanca.asc", 150, 150),
                SurfaceKind::terrain};
    std::fprintf(stderr, "unknown mesh %s\n", name.c_str());
    std::exit(2);
}

double pct(const Mesh& ref, const ProgressiveMesh& pm) { return hausdorff(ref, pm.current_mesh()).hausdorff_pct; }

struct SaRun {
    double pct = 0, init_pct = 0, mps = 0, acc = 0, seconds = 0;
};

SaRun run_sa(const Input& in, size_t target, const std::string& init, AnnealOptions o) {
    ProgressiveMesh pm(in.mesh, in.kind);
    if (init == "qem") simplify_qem(pm, target);
    else if (init == "shortest") simplify_shortest_edge(pm, target);
    else simplify_random(pm, target, o.seed);
    const AnnealResult r = anneal(pm, o);
    SaRun s;
    s.init_pct = 100 * r.initial_hausdorff / r.diagonal;
    s.pct = pct(in.mesh, pm);
    s.mps = r.moves_per_second;
    s.acc = r.acceptance_rate;
    s.seconds = r.seconds;
    return s;
}

}  // namespace

int main(int argc, char** argv) {
    std::string meshes = "cow,bunny,terrain", ratios = "10,5,2,1";
    size_t moves = 2000;
    bool ablation = true;
    double acceptance = AnnealOptions{}.initial_acceptance;
    for (int i = 1; i + 1 < argc; i += 2) {
        const std::string k = argv[i], v = argv[i + 1];
        if (k == "--meshes") meshes = v;
        else if (k == "--ratios") ratios = v;
        else if (k == "--moves") moves = std::strtoull(v.c_str(), nullptr, 10);
        else if (k == "--ablation") ablation = v != "0";
        else if (k == "--acceptance") acceptance = std::strtod(v.c_str(), nullptr);
        else {
            std::fprintf(stderr, "usage: bench_anneal [--meshes cow,bunny,terrain] [--ratios 10,5,2,1] [--moves M] [--ablation 0|1] [--acceptance A]\n");
            return 2;
        }
    }
    AnnealOptions base;
    base.max_moves = moves;
    base.initial_acceptance = acceptance;
    std::printf("moves per run: %zu (tuned proposal unless noted), seed 1, initial acceptance %g\n\n", moves, acceptance);
    std::printf("| mesh | faces | %% | QEM | shortest | SA random init | SA QEM init (tuned) | SA QEM init (uniform) | SA-QEM / QEM | moves/s (tuned) | acceptance |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
    std::vector<Input> inputs;
    for (const std::string& m : split(meshes)) inputs.push_back(load(m));
    for (const Input& in : inputs) {
        for (const std::string& rs : split(ratios)) {
            const double ratio = std::strtod(rs.c_str(), nullptr);
            const size_t target = std::max<size_t>(4, size_t(double(in.mesh.face_count()) * ratio / 100 + 0.5) & ~size_t(1));
            ProgressiveMesh q(in.mesh, in.kind), s(in.mesh, in.kind);
            simplify_qem(q, target);
            simplify_shortest_edge(s, target);
            const double qem = pct(in.mesh, q), se = pct(in.mesh, s);
            const SaRun rnd = run_sa(in, target, "random", base);
            const SaRun tuned = run_sa(in, target, "qem", base);
            AnnealOptions u = base;
            u.proposal = AnnealProposal::uniform;
            const SaRun uni = run_sa(in, target, "qem", u);
            std::printf("| %s | %zu | %g | %.3f | %.3f | %.3f (from %.3f) | %.3f | %.3f | %.2f | %.0f | %.2f |\n", in.name.c_str(),
                        q.face_count(), ratio, qem, se, rnd.pct, rnd.init_pct, tuned.pct, uni.pct, tuned.pct / qem, tuned.mps,
                        tuned.acc);
            std::fflush(stdout);
        }
    }
    if (ablation && !inputs.empty()) {
        const Input& in = inputs.front();
        const size_t target = std::max<size_t>(4, size_t(double(in.mesh.face_count()) * 0.02 + 0.5) & ~size_t(1));
        std::printf("\nEnergy ablation on %s at 2 %% (%zu faces), QEM init, tuned proposal; true Hausdorff %% of diagonal\n\n",
                    in.name.c_str(), target);
        std::printf("| energy | SA result | start |\n|---|---|---|\n");
        struct E {
            const char* name;
            AnnealEnergy e;
            double p;
        };
        for (const E& e : {E{"plain max (field)", AnnealEnergy::max, 0}, E{"power mean p=2", AnnealEnergy::power_mean, 2},
                           E{"power mean p=6", AnnealEnergy::power_mean, 6}, E{"power mean p=12", AnnealEnergy::power_mean, 12},
                           E{"power mean p=24", AnnealEnergy::power_mean, 24}}) {
            AnnealOptions o = base;
            o.energy = e.e;
            if (e.p > 0) o.power = e.p;
            o.keep_best = true;
            const SaRun r = run_sa(in, target, "qem", o);
            std::printf("| %s | %.3f | %.3f |\n", e.name, r.pct, r.init_pct);
            std::fflush(stdout);
        }
    }
    return 0;
}
