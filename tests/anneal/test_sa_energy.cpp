// The annealer's incremental energy (terrain/simplify/sa_energy.h) against a from-scratch build of
// the same mesh state after random expansions and collapses, with and without rollback; and its
// values against direct brute-force definitions (forward: min over the whole current mesh is a lower
// bound and, at the original mesh, every value is 0).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "terrain/mesh/distance.h"
#include "terrain/mesh/mesh_io.h"
#include "terrain/simplify/qem.h"
#include "terrain/simplify/sa_energy.h"
#include "tests/error/test_meshes.h"

using namespace terrain;

namespace {

const Mesh& cow() {
    static const Mesh m = read_mesh(TERRAIN_TEST_DATA "/cgal_cow.off");
    return m;
}
const Mesh& blanca() {
    static const Mesh m = terrain::testing::ascii_grid_tin(TERRAIN_SAMPLES "/blanca.asc", 60, 60);
    return m;
}

// The same grid with its rows bent into parabolas (y + k (x - xc)^2, k = 1 / (2 x 8,270 km)), as a
// parallel of latitude bends in an ENU frame at 37.6 N: no border post on a row lies on the chord
// of its neighbours, and a simplified border cuts the southern row's posts off by up to the
// border tolerance (progressive_mesh.h).
const Mesh& bent_blanca() {
    static const Mesh m = [] {
        Mesh b = blanca();
        double xc = 0;
        for (const Vec3& p : b.positions) xc += p.x;
        xc /= double(b.positions.size());
        for (Vec3& p : b.positions) p.y += 6e-8 * (p.x - xc) * (p.x - xc);
        return b;
    }();
    return m;
}

size_t steps(size_t n) {
#ifdef TERRAIN_SANITIZED_BUILD
    return std::max<size_t>(40, n / 5);
#else
    return n;
#endif
}

void expect_same(const ProgressiveMesh& pm, const SaEnergy& inc, const SaEnergyOptions& eo, const char* where) {
    const SaEnergy fresh(pm, eo);
    const double tol = 1e-9;
    EXPECT_NEAR(inc.energy(), fresh.energy(), tol * fresh.energy()) << where;
    EXPECT_NEAR(inc.max_error(), fresh.max_error(), tol * (1 + fresh.max_error())) << where;
    for (uint32_t l = 0; l < pm.original().positions.size(); ++l)
        ASSERT_NEAR(inc.leaf_distance(l), fresh.leaf_distance(l), tol * (1 + fresh.leaf_distance(l)))
            << where << " leaf " << l << ", on triangle " << inc.leaf_triangle(l) << " (from scratch: " << fresh.leaf_triangle(l)
            << "), representative " << pm.representative(l) << " at leaf " << pm.node(pm.representative(l)).position_leaf;
    for (uint32_t t = 0; t < pm.original().triangles.size(); ++t)
        ASSERT_EQ(inc.triangle_max(t), fresh.triangle_max(t)) << where << " triangle " << t;
}

// Random legal expand + collapse pairs; every third pair is rolled back (mesh and energy).
void random_moves(ProgressiveMesh& pm, SaEnergy& en, size_t n, uint64_t seed, size_t& rolled) {
    std::mt19937_64 rng(seed);
    std::vector<uint32_t> ring;
    size_t done = 0;
    for (size_t tries = 0; done < n && tries < 50 * n; ++tries) {
        const auto& vis = pm.visible_nodes();
        const uint32_t p = vis[std::uniform_int_distribution<size_t>(0, vis.size() - 1)(rng)];
        if (pm.is_leaf(p)) continue;
        const size_t f0 = pm.face_count();
        if (!pm.expand(p)) continue;
        const bool roll = done % 3 == 2;
        if (roll) en.begin();
        en.after_expand(p);
        uint32_t q = kNone;
        for (int k = 0; k < 64 && q == kNone; ++k) {
            const auto& v2 = pm.visible_nodes();
            const uint32_t from = v2[std::uniform_int_distribution<size_t>(0, v2.size() - 1)(rng)];
            pm.neighbours(from, ring);
            if (ring.empty()) continue;
            const uint32_t to = ring[std::uniform_int_distribution<size_t>(0, ring.size() - 1)(rng)];
            if (pm.is_boundary_edge(from, to) != (pm.face_count() - f0 == 1)) continue;
            q = pm.collapse(from, to);
        }
        if (q == kNone) {  // no partner: close p again (nothing else moved, so recollapse is legal)
            ASSERT_TRUE(pm.recollapse(p)) << pm.why_not_recollapse(p);
            if (roll) en.rollback();
            else en.after_collapse(p);
            continue;
        }
        ASSERT_EQ(pm.face_count(), f0);
        en.after_collapse(q);
        if (roll) {
            if (!pm.expand(q)) {  // the revived triangles would flip (general meshes): keep the move
                en.commit();
            } else {
                // p's children may belong to q now (the collapse moved one of them): the same
                // collapse as a new node then, same cut.
                if (!pm.recollapse(p)) {
                    ASSERT_NE(pm.collapse(pm.node(p).child[0], pm.node(p).child[1]), kNone);
                }
                en.rollback();
                ++rolled;
            }
        }
        ++done;
    }
    EXPECT_EQ(done, n);
}

void check_incremental(const Mesh& mesh, SurfaceKind kind, size_t faces, uint64_t seed, double forward_weight = 1) {
    ProgressiveMesh pm(mesh, kind);
    simplify_qem(pm, faces);
    SaEnergyOptions eo;
    eo.forward_weight = forward_weight;
    SaEnergy en(pm, eo);
    size_t rolled = 0;
    for (int round = 0; round < 3; ++round) {
        random_moves(pm, en, steps(60), seed + round, rolled);
        expect_same(pm, en, eo, "after random moves");
    }
    EXPECT_GT(rolled, 10u);
}

TEST(SaEnergy, IncrementalEqualsFromScratchOnCow) { check_incremental(cow(), SurfaceKind::general, 116, 11); }
TEST(SaEnergy, IncrementalEqualsFromScratchOnTerrain) { check_incremental(blanca(), SurfaceKind::terrain, 140, 21); }
TEST(SaEnergy, IncrementalEqualsFromScratchOnACurvedBorder) {
    for (size_t faces : {100, 140, 220, 400})
        for (uint64_t seed : {51, 52, 53}) {
            SCOPED_TRACE(::testing::Message() << faces << " faces, seed " << seed);
            check_incremental(bent_blanca(), SurfaceKind::terrain, faces, seed);
        }
}

// Posts outside the simplified mesh (by no more than the border tolerance) are measured on the
// plane of the nearest triangle, found here by brute force over the whole current mesh.
TEST(SaEnergy, PostsOutsideACurvedBorderAreMeasuredOnTheNearestTriangle) {
    const Mesh& bent = bent_blanca();
    ProgressiveMesh pm(bent, SurfaceKind::terrain);
    simplify_qem(pm, 140);
    const SaEnergy en(pm);
    const Mesh cur = pm.current_mesh();
    const double tol = border_tolerance_xy(bent);
    auto segment = [](Vec3 p, Vec3 a, Vec3 b) {
        const double dx = b.x - a.x, dy = b.y - a.y;
        const double t = std::clamp(((p.x - a.x) * dx + (p.y - a.y) * dy) / (dx * dx + dy * dy), 0.0, 1.0);
        return std::hypot(p.x - a.x - t * dx, p.y - a.y - t * dy);
    };
    size_t outside = 0;
    for (uint32_t l = 0; l < bent.positions.size(); ++l) {
        const Vec3 p = bent.positions[l];
        double nearest = INFINITY, z = 0;
        for (const Triangle& t : cur.triangles) {
            const Vec3 a = cur.positions[t[0]], b = cur.positions[t[1]], c = cur.positions[t[2]];
            const double area = signed_area2_xy(a, b, c);
            const double w0 = signed_area2_xy(p, b, c) / area, w1 = signed_area2_xy(a, p, c) / area, w2 = 1 - w0 - w1;
            const double d = std::min({w0, w1, w2}) >= 0 ? 0 : std::min({segment(p, a, b), segment(p, b, c), segment(p, c, a)});
            if (d < nearest) nearest = d, z = w0 * a.z + w1 * b.z + w2 * c.z;
        }
        if (nearest == 0) continue;
        ++outside;
        EXPECT_LE(nearest, tol * (1 + 1e-9)) << l;
        EXPECT_NEAR(en.leaf_distance(l), std::abs(z - p.z), 1e-9 * (1 + std::abs(z - p.z))) << l;
    }
    EXPECT_GT(outside, 0u);
}

TEST(SaEnergy, IncrementalEqualsFromScratchWithAForwardWeight) {
    check_incremental(cow(), SurfaceKind::general, 116, 12, 1.7);
    check_incremental(blanca(), SurfaceKind::terrain, 140, 22, 0.6);
}

// A forward weight w scales the forward slots only: the same mesh state reads w times the forward
// max, the same backward max and leaf distances, and the power sum gains w^p on its forward part.
TEST(SaEnergy, ForwardWeightScalesTheForwardSideOnly) {
    for (const SurfaceKind kind : {SurfaceKind::general, SurfaceKind::terrain}) {
        const Mesh& mesh = kind == SurfaceKind::terrain ? blanca() : cow();
        ProgressiveMesh pm(mesh, kind);
        simplify_qem(pm, kind == SurfaceKind::terrain ? 140 : 116);
        SaEnergyOptions plain, weighted, back_only;
        plain.power = weighted.power = back_only.power = 4;
        weighted.forward_weight = 1.5;
        back_only.forward_weight = 1e-30;  // forward terms vanish next to the backward ones
        const SaEnergy e1(pm, plain), ew(pm, weighted), eb(pm, back_only);
        ASSERT_GT(e1.forward_max(), 0.0);
        ASSERT_GT(e1.backward_max(), 0.0);
        EXPECT_NEAR(ew.forward_max(), 1.5 * e1.forward_max(), 1e-12 * e1.forward_max());
        EXPECT_EQ(ew.backward_max(), e1.backward_max());
        EXPECT_NEAR(ew.max_error(), std::max(1.5 * e1.forward_max(), e1.backward_max()), 1e-12 * ew.max_error());
        for (uint32_t l = 0; l < mesh.positions.size(); l += 5) ASSERT_EQ(ew.leaf_distance(l), e1.leaf_distance(l));
        // energy^p = diag^p * sum / n: forward part F, backward part B; e1: F + B, ew: 1.5^4 F + B,
        // eb: B (to double precision)
        const double b = std::pow(eb.energy(), 4), f = std::pow(e1.energy(), 4) - b;
        ASSERT_GT(f, 0.0);
        EXPECT_NEAR(std::pow(ew.energy(), 4), std::pow(1.5, 4) * f + b, 1e-9 * std::pow(ew.energy(), 4));
    }
    SaEnergyOptions bad;
    bad.forward_weight = 0;
    const ProgressiveMesh pm(cow(), SurfaceKind::general);
    EXPECT_THROW(SaEnergy(pm, bad), std::invalid_argument);
}

// A checkpoint keeps every change after it: random moves (committed, rolled back, kept) and then
// the mesh's journal undone to the checkpoint, restore_checkpoint() gives the values a from-scratch
// build of that state has, and recompute_all() in between makes it refuse.
// A QEM cut with its energy, the mesh's operations journaled.
struct Journaled {
    ProgressiveMesh pm;
    SaEnergyOptions eo;
    std::vector<ProgressiveMesh::Change> journal;
    Journaled(const Mesh& mesh, SurfaceKind kind, size_t faces) : pm(mesh, kind) {
        simplify_qem(pm, faces);
        pm.set_journal(&journal);
    }
};

void check_checkpoint(const Mesh& mesh, SurfaceKind kind, size_t faces, uint64_t seed) {
    Journaled j(mesh, kind, faces);
    ProgressiveMesh& pm = j.pm;
    const SaEnergyOptions& eo = j.eo;
    std::vector<ProgressiveMesh::Change>& journal = j.journal;
    SaEnergy en(pm, eo);
    en.checkpoint();
    size_t rolled = 0;
    random_moves(pm, en, steps(60), seed, rolled);
    ASSERT_FALSE(journal.empty());
    pm.undo(journal, 0);
    ASSERT_TRUE(en.restore_checkpoint());
    expect_same(pm, en, eo, "restored checkpoint");
    // and again from the same checkpoint (it stays set)
    random_moves(pm, en, steps(20), seed + 1, rolled);
    pm.undo(journal, 0);
    ASSERT_TRUE(en.restore_checkpoint());
    expect_same(pm, en, eo, "restored checkpoint, twice");
    en.recompute_all();
    EXPECT_FALSE(en.restore_checkpoint());
    en.drop_checkpoint();
}

TEST(SaEnergy, CheckpointRestoresExactlyOnCow) { check_checkpoint(cow(), SurfaceKind::general, 116, 31); }
TEST(SaEnergy, CheckpointRestoresExactlyOnTerrain) { check_checkpoint(blanca(), SurfaceKind::terrain, 140, 41); }

// force_expand's several expansions in one update equal a from-scratch build, and roll back.
void check_forced(const Mesh& mesh, SurfaceKind kind, size_t faces) {
    Journaled j(mesh, kind, faces);
    ProgressiveMesh& pm = j.pm;
    const SaEnergyOptions& eo = j.eo;
    std::vector<ProgressiveMesh::Change>& journal = j.journal;
    SaEnergy en(pm, eo);
    size_t batches = 0, largest = 0;
    for (int round = 0; round < 200 && batches < 6; ++round) {
        const std::vector<uint32_t> vis = pm.visible_nodes();
        uint32_t v = kNone;
        for (size_t i = 0; i < vis.size() && v == kNone; ++i) {
            const uint32_t x = vis[(i * 7919 + size_t(round) * 104729) % vis.size()];
            if (!pm.is_leaf(x) && !pm.why_not_expand(x).empty()) v = x;
        }
        if (v == kNone) break;
        const double before = en.energy();
        const size_t j0 = journal.size();
        en.begin();
        if (!pm.force_expand(v)) {
            en.commit();
            continue;
        }
        std::vector<uint32_t> expanded;
        for (size_t i = j0; i < journal.size(); ++i) {
            ASSERT_TRUE(journal[i].expanded);
            expanded.push_back(journal[i].node);
        }
        en.after_expansions(expanded.data(), expanded.size());
        expect_same(pm, en, eo, "after a forced expansion");
        largest = std::max(largest, expanded.size());
        ++batches;
        if (batches % 2 == 0) {  // undo mesh and energy: back to the values before
            pm.undo(journal, j0);
            en.rollback();
            EXPECT_EQ(en.energy(), before);
            expect_same(pm, en, eo, "forced expansion rolled back");
        } else {
            en.commit();
        }
    }
    EXPECT_GE(batches, 2u);
    EXPECT_GE(largest, 2u) << "no forced expansion opened a neighbour";
}

TEST(SaEnergy, ForcedExpansionsInOneUpdateOnCow) { check_forced(cow(), SurfaceKind::general, 116); }
TEST(SaEnergy, ForcedExpansionsInOneUpdateOnTerrain) { check_forced(blanca(), SurfaceKind::terrain, 140); }

// Backward samples per current triangle: the level-n barycentric grid without its corners; the
// default level is 8 on terrain, 4 on general meshes, and an explicit level wins.
TEST(SaEnergy, BackwardLevelDefaultsBySurfaceKind) {
    const ProgressiveMesh terrain(blanca(), SurfaceKind::terrain), general(cow(), SurfaceKind::general);
    EXPECT_EQ(SaEnergy(terrain).backward_samples_per_triangle(), 9u * 10u / 2u - 3u);
    EXPECT_EQ(SaEnergy(general).backward_samples_per_triangle(), 5u * 6u / 2u - 3u);
    SaEnergyOptions eo;
    eo.backward_level = 4;
    EXPECT_EQ(SaEnergy(terrain, eo).backward_samples_per_triangle(), 12u);
    eo.backward_level = -1;
    EXPECT_THROW(SaEnergy(general, eo), std::invalid_argument);
}

TEST(SaEnergy, RollbackRestoresExactly) {
    ProgressiveMesh pm(cow(), SurfaceKind::general);
    simplify_qem(pm, 200);
    SaEnergy en(pm);
    const double e0 = en.energy(), m0 = en.max_error();
    std::vector<double> d0;
    for (uint32_t l = 0; l < pm.original().positions.size(); ++l) d0.push_back(en.leaf_distance(l));
    // expand a few collapse points and roll back the lot
    en.begin();
    std::vector<uint32_t> opened;
    for (uint32_t v : std::vector<uint32_t>(pm.visible_nodes()))
        if (opened.size() < 5 && !pm.is_leaf(v) && pm.expand(v)) {
            en.after_expand(v);
            opened.push_back(v);
        }
    ASSERT_EQ(opened.size(), 5u);
    EXPECT_NE(en.energy(), e0);
    for (auto it = opened.rbegin(); it != opened.rend(); ++it) ASSERT_TRUE(pm.recollapse(*it));
    en.rollback();
    EXPECT_EQ(en.energy(), e0);
    EXPECT_EQ(en.max_error(), m0);
    for (uint32_t l = 0; l < pm.original().positions.size(); ++l) ASSERT_EQ(en.leaf_distance(l), d0[l]);
}

// A nested undo: rollback_to(mark) restores the values at the mark and keeps recording, so the
// outer rollback() still returns to begin().
TEST(SaEnergy, RollbackToAMarkRestoresThatPointExactly) {
    ProgressiveMesh pm(cow(), SurfaceKind::general);
    simplify_qem(pm, 200);
    SaEnergy en(pm);
    const double e0 = en.energy();
    std::vector<ProgressiveMesh::Change> journal;  // its undo is the exact inverse, always legal
    pm.set_journal(&journal);
    auto open = [&](size_t n) {
        for (uint32_t v : std::vector<uint32_t>(pm.visible_nodes()))
            if (n > 0 && !pm.is_leaf(v) && pm.expand(v)) {
                en.after_expand(v);
                --n;
            }
        return n == 0;
    };
    en.begin();
    ASSERT_TRUE(open(3));
    const double e_mark = en.energy(), m_mark = en.max_error();
    std::vector<double> d_mark;
    for (uint32_t l = 0; l < pm.original().positions.size(); ++l) d_mark.push_back(en.leaf_distance(l));
    const size_t mark = en.mark(), jmark = journal.size();
    ASSERT_TRUE(open(3));
    EXPECT_NE(en.energy(), e_mark);
    pm.undo(journal, jmark);
    en.rollback_to(mark);
    EXPECT_EQ(en.energy(), e_mark);
    EXPECT_EQ(en.max_error(), m_mark);
    for (uint32_t l = 0; l < pm.original().positions.size(); ++l) ASSERT_EQ(en.leaf_distance(l), d_mark[l]);
    EXPECT_NEAR(en.energy(), SaEnergy(pm).energy(), 1e-9 * e_mark);  // and that is the mesh's energy
    pm.undo(journal, 0);
    pm.set_journal(nullptr);
    en.rollback();
    EXPECT_EQ(en.energy(), e0);
}

TEST(SaEnergy, ValuesMatchTheirDefinitions) {
    ProgressiveMesh pm(cow(), SurfaceKind::general);
    {
        const SaEnergy full(pm);  // the original mesh: every sample lies on it
        const double diag = cow().bounds().diagonal();
        EXPECT_LT(full.max_error(), 1e-12 * diag);
        EXPECT_LT(full.energy(), 1e-12 * diag);
    }
    simplify_qem(pm, 116);
    const SaEnergy en(pm);
    const Mesh cur = pm.current_mesh();
    // Forward: the distance to the star of the leaf's root is at least the distance to the whole
    // current mesh, and equals the min over that star computed here independently.
    const Mesh& o = pm.original();
    std::vector<uint32_t> star;
    for (uint32_t l = 0; l < o.positions.size(); l += 7) {
        double all = INFINITY;
        for (const Triangle& t : cur.triangles)
            all = std::min(all, point_triangle_distance(o.positions[l], cur.positions[t[0]], cur.positions[t[1]], cur.positions[t[2]]));
        pm.star(pm.representative(l), star);
        double local = INFINITY;
        for (uint32_t t : star) {
            const auto c = pm.current_triangle(t);
            local = std::min(local, point_triangle_distance(o.positions[l], pm.position(c[0]), pm.position(c[1]), pm.position(c[2])));
        }
        ASSERT_NEAR(en.leaf_distance(l), local, 1e-12 * (1 + local)) << l;
        ASSERT_GE(en.leaf_distance(l), all - 1e-12) << l;
    }
    // Backward: each triangle's value is at least the true distance of its samples to the original
    // (a brute-force min over every original triangle), here checked at the triangle's centroid-like
    // grid points through the max: triangle_max >= max over its samples of the brute-force distance.
    for (uint32_t t = 0; t < o.triangles.size(); ++t) {
        if (!pm.is_alive(t)) continue;
        const auto c = pm.current_triangle(t);
        const Vec3 a = pm.position(c[0]), b = pm.position(c[1]), d = pm.position(c[2]);
        double worst = 0;
        for (const auto& w : {std::array<double, 3>{0.5, 0.25, 0.25}, {0.25, 0.5, 0.25}, {0.25, 0.25, 0.5}}) {
            const Vec3 s = a * w[0] + b * w[1] + d * w[2];
            double best = INFINITY;
            for (const Triangle& u : o.triangles)
                best = std::min(best, point_triangle_distance(s, o.positions[u[0]], o.positions[u[1]], o.positions[u[2]]));
            worst = std::max(worst, best);
        }
        ASSERT_GE(en.triangle_max(t), worst * (1 - 1e-12)) << t;
    }
    EXPECT_GT(en.max_error(), 0.0);
}

}  // namespace
