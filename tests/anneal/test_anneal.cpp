// Simulated annealing over collapse trees (terrain/simplify/anneal.h): the incremental energy equals
// a from-scratch one, T = 0 never raises it, seeds reproduce, the size and the manifold are kept,
// terrain never flips, and the annealed mesh is never worse than its QEM start (true Hausdorff).
#include <gtest/gtest.h>

#include <chrono>
#include <thread>
#include <tuple>

#include <fstream>
#include <iterator>

#include "terrain/error/hausdorff.h"
#include "terrain/simplify/sa_energy.h"
#include "terrain/mesh/mesh_io.h"
#include "terrain/simplify/anneal.h"
#include "terrain/simplify/qem.h"
#include "tests/error/test_meshes.h"

using namespace terrain;

namespace {

// The sanitizer build is ~5-10x slower: fewer moves there (the properties hold for any count).
size_t moves(size_t n) {
#ifdef TERRAIN_SANITIZED_BUILD
    return std::max<size_t>(20, n / 4);
#else
    return n;
#endif
}

const Mesh& cow() {
    static const Mesh m = read_mesh(TERRAIN_TEST_DATA "/cgal_cow.off");
    return m;
}
const Mesh& blanca() {
    static const Mesh m = terrain::testing::ascii_grid_tin(TERRAIN_SAMPLES "/blanca.asc", 60, 60);
    return m;
}

// Options for tests that look at the annealer alone: no best-state restore, no measurer guard.
AnnealOptions raw(size_t moves, uint64_t seed) {
    AnnealOptions o;
    o.max_moves = moves;
    o.seed = seed;
    o.keep_best = false;
    o.guard_true_hausdorff = false;
    o.calibration_moves = 10;
    return o;
}

bool same_mesh(const Mesh& a, const Mesh& b) {
    if (a.positions.size() != b.positions.size() || a.triangles != b.triangles) return false;
    for (size_t i = 0; i < a.positions.size(); ++i)
        if (a.positions[i].x != b.positions[i].x || a.positions[i].y != b.positions[i].y ||
            a.positions[i].z != b.positions[i].z)
            return false;
    return true;
}

TEST(Anneal, IncrementalEnergyEqualsFromScratch) {
    for (AnnealProposal prop : {AnnealProposal::uniform, AnnealProposal::tuned}) {
        ProgressiveMesh pm(cow(), SurfaceKind::general);
        simplify_qem(pm, 116);
        const size_t faces = pm.face_count();
        SaEnergy energy(pm);
        AnnealOptions o = raw(moves(3000), 7);
        o.proposal = prop;
        const AnnealResult r = anneal(pm, energy, o);
        ASSERT_GT(r.accepted, 10u);
        ASSERT_LT(r.accepted, r.moves);  // both accepted and rejected (rolled back) moves happened
        EXPECT_EQ(pm.face_count(), faces);
        const SaEnergy fresh(pm);
        EXPECT_NEAR(energy.energy(), fresh.energy(), 1e-9 * fresh.energy());
        EXPECT_NEAR(energy.max_error(), fresh.max_error(), 1e-9 * fresh.max_error());
        EXPECT_NEAR(r.final_energy, fresh.energy(), 1e-9 * fresh.energy());
        for (uint32_t t = 0; t < cow().face_count(); ++t) ASSERT_EQ(energy.triangle_max(t), fresh.triangle_max(t)) << t;
        for (uint32_t l = 0; l < cow().vertex_count(); ++l)
            ASSERT_NEAR(energy.leaf_distance(l), fresh.leaf_distance(l), 1e-9 * (1 + fresh.leaf_distance(l))) << l;
        EXPECT_EQ(validate_manifold(pm.current_mesh()), "");
    }
}

TEST(Anneal, ZeroTemperatureNeverRaisesTheEnergy) {
    ProgressiveMesh pm(cow(), SurfaceKind::general);
    simplify_qem(pm, 58);
    SaEnergy energy(pm);
    AnnealOptions o = raw(moves(300), 0);
    o.fixed_temperature = 0;
    double e = energy.energy();
    size_t accepted = 0;
    for (uint64_t seed = 1; seed <= 8; ++seed) {
        o.seed = seed;
        const AnnealResult r = anneal(pm, energy, o);
        accepted += r.accepted;
        EXPECT_NEAR(r.initial_energy, e, 1e-9 * e);
        EXPECT_LE(r.final_energy, r.initial_energy);
        e = SaEnergy(pm).energy();  // from scratch: the next chunk starts here
        EXPECT_LE(e, r.initial_energy * (1 + 1e-9));
    }
    EXPECT_GT(accepted, 0u);  // the run did move
    EXPECT_EQ(pm.face_count(), 58u);
}

TEST(Anneal, SameSeedSameMeshDifferentSeedDifferentMesh) {
    auto run = [](uint64_t seed) {
        ProgressiveMesh pm(cow(), SurfaceKind::general);
        simplify_qem(pm, 116);
        AnnealOptions o = raw(moves(2000), seed);
        anneal(pm, o);
        EXPECT_EQ(pm.face_count(), 116u);
        return pm.current_mesh();
    };
    const Mesh a = run(42), b = run(42), c = run(43);
    EXPECT_TRUE(same_mesh(a, b));
    EXPECT_FALSE(same_mesh(a, c));
}

// A rejected move's collapse node is forgotten (ProgressiveMesh::discard), so the forest grows with
// the accepted moves, not with every try: before, each rejected move left a dead node (the cow at
// 1 % held 210 MB more after 350,000 more moves). Growth here: at most 2 nodes per accepted move (its
// collapse, and p's collapse made again when p cannot close under its own id; measured: 1.3-1.5,
// the repairs' kept collapses included), where it was one per move.
TEST(Anneal, RejectedMovesDoNotGrowTheForest) {
    for (const SurfaceKind kind : {SurfaceKind::general, SurfaceKind::terrain}) {
        ProgressiveMesh pm(kind == SurfaceKind::general ? cow() : blanca(), kind);
        simplify_qem(pm, kind == SurfaceKind::general ? 58 : 140);
        const size_t nodes = pm.node_count();
        AnnealOptions o = raw(4000, 5);  // the same count under the sanitizers: fewer moves are mostly hot ones
        o.keep_best = true;  // with the returns to the best state, whose undone moves are forgotten too
        const AnnealResult r = anneal(pm, o);
        ASSERT_GT(r.moves - r.accepted, r.accepted) << "a run that rejects most of its moves";
        EXPECT_LE(pm.node_count() - nodes, 2 * r.accepted) << r.moves << " moves, " << r.accepted << " accepted";
    }
}

// With the defaults (best state kept, repair moves, the measurer's guard) a seed gives one result:
// the repairs are scheduled by counted work, not by the clock, so a second run that is slowed down
// (here by a progress callback that sleeps, called about once per second) must still match.
TEST(Anneal, SameSeedSameMeshWithRepairsEvenWhenSlowed) {
    auto run = [](bool slow) {
        ProgressiveMesh pm(cow(), SurfaceKind::general);
        simplify_qem(pm, 116);
        AnnealOptions o;
        o.max_moves = moves(3000);
        o.repair_every = 150;
        o.seed = 9;
        if (slow) o.progress = [](const AnnealProgress&) { std::this_thread::sleep_for(std::chrono::milliseconds(400)); };
        const AnnealResult r = anneal(pm, o);
        return std::make_tuple(pm.current_mesh(), r.repairs, r.repair_collapses_evaluated);
    };
    const auto [a, ra, ea] = run(false);
    const auto [b, rb, eb] = run(true);
    EXPECT_GT(ra, 1u);
    EXPECT_EQ(ra, rb);
    EXPECT_EQ(ea, eb);
    EXPECT_TRUE(same_mesh(a, b));
}

TEST(Anneal, RandomInitKeepsSizeAndManifold) {
    ProgressiveMesh pm(cow(), SurfaceKind::general);
    const SimplifyResult s = simplify_random(pm, 290, 5);
    EXPECT_EQ(pm.face_count(), 290u) << s.note;
    const double before = hausdorff(cow(), pm.current_mesh()).hausdorff;
    AnnealOptions o;
    o.max_moves = moves(5000);
    const AnnealResult r = anneal(pm, o);
    EXPECT_EQ(pm.face_count(), 290u);
    const Mesh out = pm.current_mesh();
    EXPECT_EQ(validate_manifold(out), "");
    EXPECT_EQ(euler_characteristic(out), euler_characteristic(cow()));
    // Measured independently: never worse than the random start, and the energy went down.
    const double after = hausdorff(cow(), out).hausdorff;
    EXPECT_NEAR(r.initial_hausdorff, before, 1e-12);
    EXPECT_LE(after, before);
    EXPECT_LE(r.final_field_hausdorff, r.initial_field_hausdorff);  // the best state by sample max is kept
    EXPECT_GT(r.accepted, 0u);
}

// Far from a greedy start a repair's forced split can cascade into thousands of expansions; they
// used to be collapsed back one measured candidate set at a time (quadratic, a node left behind per
// trial): on this 100 x 100 post TIN at 2 % the first repair made 2.9 M nodes and ran for minutes.
// Such a repair is now dropped, so the forest grows by about a node per move.
TEST(Anneal, RepairsFromARandomTerrainStartStayLocal) {
    const Mesh tin = terrain::testing::ascii_grid_tin(TERRAIN_SAMPLES "/blanca.asc", 100, 100);
    ProgressiveMesh pm(tin, SurfaceKind::terrain);
    const size_t target = tin.triangles.size() / 50;
    simplify_random(pm, target, 1);
    ASSERT_EQ(pm.face_count(), target);
    const size_t n0 = pm.node_count();
    AnnealOptions o = raw(moves(3000), 1);
    o.keep_best = true;  // repairs start from the best state
    o.repair_every = 100;
    const AnnealResult r = anneal(pm, o);
    EXPECT_GT(r.repairs, 0u);
    EXPECT_EQ(pm.face_count(), target);
    EXPECT_EQ(count_non_ccw_xy(pm.current_mesh()), 0u);
    EXPECT_LT(pm.node_count() - n0, 20 * o.max_moves) << r.repairs << " repairs";
}

TEST(Anneal, NeverWorseThanQemStartOnCow) {
    for (size_t target : {58u, 116u}) {  // 1 % and 2 % of 5804 faces
        ProgressiveMesh pm(cow(), SurfaceKind::general);
        simplify_qem(pm, target);
        const double qem = hausdorff(cow(), pm.current_mesh()).hausdorff;
        AnnealOptions o;
        o.max_moves = moves(5000);
        const AnnealResult r = anneal(pm, o);
        const Mesh out = pm.current_mesh();
        EXPECT_EQ(out.face_count(), target);
        EXPECT_EQ(validate_manifold(out), "");
        const double sa = hausdorff(cow(), out).hausdorff;
        EXPECT_LE(sa, qem) << target;
        EXPECT_NEAR(r.final_hausdorff, sa, 1e-12);
        // The forest is kept: every visible node can be refined back to the original.
        for (int round = 0; round < 64; ++round) {
            const std::vector<uint32_t> vis = pm.visible_nodes();
            bool any = false;
            for (uint32_t v : vis)
                if (pm.is_visible(v) && !pm.is_leaf(v)) any |= pm.force_expand(v);
            if (!any) break;
        }
        EXPECT_EQ(pm.face_count(), cow().face_count());
        EXPECT_LT(hausdorff(cow(), pm.current_mesh()).hausdorff, 1e-12);
    }
}

// The guard's last measurement is of the mesh returned, with the caller's sampling: the CLI reports
// it instead of measuring the same pair again.
TEST(Anneal, FinalMeasureIsTheReturnedMeshMeasuredWithTheGuardSampling) {
    auto same = [](const DistanceStats& a, const DistanceStats& b) {
        return a.max == b.max && a.mean == b.mean && a.rms == b.rms && a.samples == b.samples;
    };
    for (size_t budget : {size_t(0), size_t(30000)}) {
        ProgressiveMesh pm(cow(), SurfaceKind::general);
        simplify_qem(pm, 116);
        AnnealOptions o;
        o.max_moves = moves(2000);
        o.guard_sampling.samples_target = budget;
        const AnnealResult r = anneal(pm, o);
        const HausdorffResult h = hausdorff(cow(), compact(pm.current_mesh()), o.guard_sampling);
        EXPECT_EQ(r.final_measure.hausdorff, h.hausdorff) << budget;
        EXPECT_EQ(r.final_hausdorff, h.hausdorff) << budget;
        EXPECT_TRUE(same(r.final_measure.forward, h.forward)) << budget;
        EXPECT_TRUE(same(r.final_measure.backward, h.backward)) << budget;
        if (budget) EXPECT_LE(h.backward.samples, budget + cow().vertex_count()) << "the budget reached the measurer";
        else EXPECT_GT(h.backward.samples, 30000u + cow().vertex_count());
    }
}

TEST(Anneal, TerrainTinHasNoFlipAndKeepsItsArea) {
    ProgressiveMesh pm(blanca(), SurfaceKind::terrain);
    simplify_qem(pm, 70);
    AnnealOptions o = raw(moves(5000), 3);
    o.proposal = AnnealProposal::uniform;
    anneal(pm, o);
    o.proposal = AnnealProposal::tuned;
    const AnnealResult r = anneal(pm, o);
    EXPECT_GT(r.accepted, 0u);
    const Mesh out = pm.current_mesh();
    EXPECT_EQ(out.face_count(), 70u);
    EXPECT_EQ(validate_manifold(out), "");
    EXPECT_EQ(count_non_ccw_xy(out), 0u);
    auto xy_area = [](const Mesh& m) {
        double a = 0;
        for (const Triangle& t : m.triangles) {
            const Vec3 p = m.positions[t[0]], q = m.positions[t[1]], s = m.positions[t[2]];
            a += 0.5 * ((q.x - p.x) * (s.y - p.y) - (s.x - p.x) * (q.y - p.y));
        }
        return a;
    };
    EXPECT_NEAR(xy_area(out), xy_area(blanca()), 1e-6 * xy_area(blanca()));
}

// Undone moves leave dead nodes in the forest (created, expanded again, their children taken by a
// later collapse). save() leaves them out, so the loader's both-ways link check holds; the loaded
// model has the same cut and refines to full detail like the in-memory one.
TEST(Anneal, AnnealedForestSavesLoadsAndStillRefines) {
    for (const SurfaceKind kind : {SurfaceKind::terrain, SurfaceKind::general}) {
        ProgressiveMesh pm(kind == SurfaceKind::terrain ? blanca() : cow(), kind);
        simplify_qem(pm, kind == SurfaceKind::terrain ? 200 : 300);
        const AnnealResult r = anneal(pm, raw(moves(3000), 5));
        ASSERT_GT(r.moves - r.accepted, 0u);  // some moves were undone
        const std::string path = ::testing::TempDir() + "/annealed.tlpm";
        pm.save(path);
        ProgressiveMesh back = ProgressiveMesh::load(path);
        EXPECT_LT(back.node_count(), pm.node_count());  // the dead nodes stayed out
        ProgressiveMesh compacted = pm;  // the file holds compact()'s order
        compacted.compact();
        EXPECT_TRUE(same_mesh(back.current_mesh(), compacted.current_mesh()));
        EXPECT_EQ(compacted.node_count(), back.node_count());
        // Saving the loaded model again writes the same bytes (nothing left to drop, same order).
        const std::string again = ::testing::TempDir() + "/annealed-again.tlpm";
        back.save(again);
        std::ifstream fa(path, std::ios::binary), fb(again, std::ios::binary);
        const std::string a((std::istreambuf_iterator<char>(fa)), {}), b((std::istreambuf_iterator<char>(fb)), {});
        EXPECT_EQ(a, b);
        // Everything expands back to the original triangles, in both copies.
        for (ProgressiveMesh* m : {&pm, &back}) {
            const Box3 b = m->original().bounds();
            m->refine({b.min.x - 1, b.min.y - 1, b.max.x + 1, b.max.y + 1}, 0);
            Mesh full = m->current_mesh();
            EXPECT_EQ(full.face_count(), m->original().face_count());
            EXPECT_EQ(validate_manifold(full), "");
        }
    }
}

// Repair moves (split down to the worst sample, collapse back greedily) on both kinds of surface:
// each kept one improved the best state, the incremental energy still equals a fresh one, the mesh
// keeps its size and stays manifold (terrain: no flip), and a journal the caller set records them
// too, so undoing it restores the start exactly.
TEST(Anneal, RepairsAreExactAndUndoableThroughTheCallersJournal) {
    for (const SurfaceKind kind : {SurfaceKind::general, SurfaceKind::terrain}) {
        const bool terrain = kind == SurfaceKind::terrain;
        ProgressiveMesh pm(terrain ? blanca() : cow(), kind);
        simplify_qem(pm, terrain ? 140 : 116);
        const size_t faces = pm.face_count();
        const Mesh start = pm.current_mesh();
        std::vector<ProgressiveMesh::Change> journal;
        pm.set_journal(&journal);
        SaEnergy energy(pm);
        AnnealOptions o = raw(moves(2000), 9);
        o.keep_best = true;  // repairs start from the best state
        o.repair_every = moves(2000) / 8;
        const AnnealResult r = anneal(pm, energy, o);
        pm.set_journal(nullptr);
        EXPECT_GE(r.repairs, 4u);
        EXPECT_GT(r.repairs_kept, 0u) << (terrain ? "terrain" : "cow");
        EXPECT_GT(r.repair_collapses_evaluated, r.repairs);
        EXPECT_LT(r.final_field_hausdorff, r.initial_field_hausdorff);
        EXPECT_EQ(pm.face_count(), faces);
        const Mesh out = pm.current_mesh();
        EXPECT_EQ(validate_manifold(out), "");
        if (terrain) {
            EXPECT_EQ(count_non_ccw_xy(out), 0u);
        }
        const SaEnergy fresh(pm);
        EXPECT_NEAR(energy.energy(), fresh.energy(), 1e-9 * fresh.energy());
        EXPECT_NEAR(energy.max_error(), fresh.max_error(), 1e-9 * fresh.max_error());
        pm.undo(journal, 0);
        EXPECT_TRUE(same_mesh(pm.current_mesh(), start));
    }
}

// The paper's uniform proposal stays the paper's: no repair moves.
TEST(Anneal, UniformProposalMakesNoRepairs) {
    ProgressiveMesh pm(cow(), SurfaceKind::general);
    simplify_qem(pm, 116);
    AnnealOptions o = raw(moves(1000), 4);
    o.keep_best = true;
    o.repair_every = 10;
    o.proposal = AnnealProposal::uniform;
    EXPECT_EQ(anneal(pm, o).repairs, 0u);
}

// The target on the paper's cow, measured by the independent measurer: SA from QEM at 1 %
// and 2 % of the faces has at most 0.7x QEM's two-sided Hausdorff (default options, fixed seed;
// the move budgets are the ones docs/benchmarks.md reports). Release only: under the sanitizers
// 70,000 moves take minutes.
TEST(Anneal, BeatsQemByThirtyPercentOnCow) {
#ifdef TERRAIN_SANITIZED_BUILD
    GTEST_SKIP() << "quality target: Release build only";
#endif
    for (const auto& [target, budget] : {std::pair<size_t, size_t>{58, 50000}, {116, 20000}}) {
        ProgressiveMesh pm(cow(), SurfaceKind::general);
        simplify_qem(pm, target);
        const double qem = hausdorff(cow(), pm.current_mesh()).hausdorff;
        AnnealOptions o;
        o.max_moves = budget;
        anneal(pm, o);
        const double sa = hausdorff(cow(), pm.current_mesh()).hausdorff;
        EXPECT_LE(sa, 0.7 * qem) << target << " faces: " << sa / qem << " x QEM";
    }
}

TEST(Anneal, RejectsAnUnboundedRun) {
    ProgressiveMesh pm(cow(), SurfaceKind::general);
    simplify_qem(pm, 116);
    AnnealOptions o;
    o.max_moves = 0;
    EXPECT_THROW(anneal(pm, o), std::invalid_argument);
}

}  // namespace
