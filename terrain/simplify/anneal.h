// Simulated annealing over collapse trees, after "A Simulated Annealing Algorithm for Progressive
// Mesh Optimization", section IV (steps 1-7): starting from a mesh at the target size, a move expands
// one visible collapse point and collapses one edge so that the face count is unchanged (an interior
// expansion, +2 faces, is paired with an interior collapse; a border one, +1, with a border collapse);
// dE compares both meshes with the ORIGINAL (the paper's eq. 8, through SaEnergy, updated only
// around the touched trees); dE < 0 is accepted, else with probability exp(-dE / T); L moves per
// temperature, geometric cooling; stop on a move budget, a time budget or a target error. A rejected
// move is undone in the mesh (expand the new node, re-collapse the expanded one) and in the energy
// (its undo log), so it costs no second evaluation.
//
// Energy: the plain max of the samples is flat for almost every move (only the move that touches
// the worst sample changes it), so the search runs on a surrogate: the power mean of order p of
// every sample distance, (sum d^p / n)^(1/p) (p = 12 by default; p -> infinity is the max). The best
// state met (by the sample max, then the surrogate) is restored at the end, and the true two-sided
// Hausdorff of the measurer (hausdorff.h) is measured before and after: when the annealed mesh is
// worse than the initial one, every move is undone.
//
// Tuned proposals: half of the expansions are taken around the current worst sample (the tree or
// the triangle the segment tree's max points at, or one of its neighbours), the rest are the best of
// `candidates` random collapse points by local error; the collapse is, half of the time, the
// cheapest edge (normalised quadric cost) in the two-ring of the split (a local re-meshing, which
// moves detail by one edge), else the cheapest of `candidates` random edges of the right kind.
// The result stays a progressive mesh: every move is an expand/recollapse or a new forest node.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <vector>

#include "terrain/error/hausdorff.h"
#include "terrain/pm/progressive_mesh.h"
#include "terrain/simplify/greedy.h"
#include "terrain/simplify/qem.h"

namespace terrain {

class SaEnergy;

enum class AnnealProposal : uint8_t {
    uniform,  // the paper's: a uniform visible collapse point, a uniform edge (random node, random incident edge)
    tuned,    // best of `candidates` samples: expand where the local error is high, collapse where cheap
};

enum class AnnealEnergy : uint8_t {
    power_mean,  // (mean of x^p)^(1/p) over the per-triangle forward and backward maxima
    max,         // the plain two-sided sample max (flat; kept for the ablation)
};

struct AnnealProgress {
    size_t moves = 0, accepted = 0;
    double temperature = 0, energy = 0, field_hausdorff = 0, seconds = 0;  // field_hausdorff: the energy's sample max
};

struct AnnealOptions {
    uint64_t seed = 1;
    size_t max_moves = 200000;   // proposals evaluated (0: no move budget, needs time_limit)
    double time_limit = 0;       // seconds (0: none)
    double target_error = 0;     // stop once the energy's sample max is <= this (0: never)
    double watch_error = 0;      // record when the sample max first gets <= this (AnnealResult::watch_seconds)
    AnnealProposal proposal = AnnealProposal::tuned;
    size_t candidates = 8;       // samples per choice for the tuned proposal
    AnnealEnergy energy = AnnealEnergy::power_mean;
    double power = 12;           // p of the power mean
    // Temperature: t0 <= 0 means automatic (from sampled |dE| of random moves, so that a median
    // uphill move is accepted with probability `initial_acceptance`). fixed_temperature >= 0 keeps
    // T constant (0: only moves that do not raise the energy are taken).
    double t0 = 0;
    double initial_acceptance = 0.2;
    size_t calibration_moves = 200;
    double final_ratio = 1e-3;   // T at the end of the budget / t0 (geometric cooling)
    size_t moves_per_temperature = 100;  // L
    double fixed_temperature = -1;
    int backward_level = 0;      // SaEnergy backward samples: grid level per current triangle (0: by kind)
    // SaEnergy: forward distances count this many times the backward ones (so do the field max,
    // target_error and the repairs' worst sample; the measurer's figures are never weighted)
    double forward_weight = 1;
    double local_share = 0.5;    // tuned: share of expansions at the worst sample, and of local collapses
    // tuned with keep_best: every this many moves, return to the best state and try a repair (split
    // the trees down to the worst sample, collapse back greedily; see anneal.cpp). 0: never.
    size_t repair_every = 1000;
    bool keep_best = true;       // restore the best state met
    bool guard_true_hausdorff = true;  // measure true Hausdorff before/after; undo all when worse
    SamplingOptions guard_sampling;    // the guard's measurer budget (default: 10 x the larger face count)
    std::function<void(const AnnealProgress&)> progress;  // called about once per second
    // vertex_quadrics(pm.original()) for the collapse proposals, when the caller has them: one that
    // anneals the same mesh several times (a tile pyramid, level after level) computes them once
    // (on 5.8 M triangles they cost seconds). Null: computed here.
    const std::vector<Quadric>* leaf_quadrics = nullptr;
};

struct AnnealResult {
    size_t faces = 0;
    size_t moves = 0;          // proposals evaluated (a legal move found and its dE measured)
    size_t accepted = 0;
    size_t failed_proposals = 0;  // no legal expand/collapse pair found in the tries of one proposal
    double acceptance_rate = 0;
    double initial_temperature = 0, final_temperature = 0;
    double initial_energy = 0, final_energy = 0;                    // surrogate, distance units
    double initial_field_hausdorff = 0, final_field_hausdorff = 0;  // the energy's two-sided sample max
    double initial_hausdorff = 0, final_hausdorff = 0;  // true, by the measurer (guard on; else 0)
    // The guard's whole measurement of the mesh returned (the annealed one, or the start when
    // reverted; guard off: empty). A caller reporting the result with the same sampling reuses it.
    HausdorffResult final_measure;
    double diagonal = 0;
    bool reverted = false;     // the guard undid every move
    size_t rolled_back = 0;    // accepted moves undone to return to the best state
    size_t forced = 0;         // rejected moves kept because their split could not be closed again (rare)
    size_t repairs = 0, repairs_kept = 0;  // repair moves tried / kept (they improved the best state)
    size_t repair_collapses_evaluated = 0; // candidate collapses the repairs measured
    double seconds = 0;        // annealing loop (energy construction and measurer excluded)
    double setup_seconds = 0;  // energy construction and calibration
    double best_seconds = 0;   // into the loop when the best state (the one kept) was met
    double watch_seconds = -1; // into the loop when the sample max first got <= watch_error (-1: never; 0: at the start)
    double moves_per_second = 0;
    // The energy's distance evaluations in the loop (forward leaves and backward samples, repairs
    // included) per move: the work that bounds moves_per_second, the same on every run of a seed.
    double distances_per_move = 0;
};

// pm must be at the target size already (see simplify_random / simplify_qem / simplify_shortest_edge).
AnnealResult anneal(ProgressiveMesh& pm, const AnnealOptions& options = {});

// The same on an energy the caller owns (built on pm, up to date); lets tests compare it with a fresh one.
AnnealResult anneal(ProgressiveMesh& pm, SaEnergy& energy, const AnnealOptions& options);

// The paper's initial solution: random legal collapses (a greedy run with seeded random priorities,
// so the parity rule of greedy_simplify applies) down to target_faces.
SimplifyResult simplify_random(ProgressiveMesh& pm, size_t target_faces, uint64_t seed = 1);

}  // namespace terrain
