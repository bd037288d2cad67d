#include <gtest/gtest.h>

#include <random>

#include "terrain/error/hausdorff.h"
#include "terrain/mesh/mesh_io.h"
#include "tests/error/test_meshes.h"

using namespace terrain;
using terrain::testing::box_mesh;
using terrain::testing::unit_square;

TEST(Hausdorff, ParallelUnitSquaresAtDistanceD) {
    const double d = 0.37;
    const HausdorffResult r = hausdorff(unit_square(0), unit_square(d));
    for (const DistanceStats* s : {&r.forward, &r.backward}) {
        EXPECT_NEAR(s->max, d, 1e-12);
        EXPECT_NEAR(s->mean, d, 1e-12);
        EXPECT_NEAR(s->rms, d, 1e-12);
        // Budget 10 x 2 faces: 4 vertices + edge and face samples.
        EXPECT_GE(s->samples, 20u);
    }
    EXPECT_NEAR(r.hausdorff, d, 1e-12);
    EXPECT_NEAR(r.diagonal, std::sqrt(2.0), 1e-15);
    EXPECT_NEAR(r.hausdorff_pct, 100 * d / std::sqrt(2.0), 1e-10);
}

TEST(Hausdorff, BoxAgainstShiftedBoxIsTheShift) {
    // A = [0,1]^3, B = A + (s,0,0). A point of A's face x=0 is s from B's face x=s, and no point of
    // either surface is farther than s from the other (points inside the other box are at most
    // min(s, distance to its faces) away), so both one-sided distances are exactly s.
    const double s = 0.3;
    const Mesh a = box_mesh({0, 0, 0}, {1, 1, 1});
    const Mesh b = box_mesh({s, 0, 0}, {1 + s, 1, 1});
    ASSERT_EQ(validate_manifold(a), "");
    ASSERT_EQ(euler_characteristic(a), 2);
    const HausdorffResult r = hausdorff(a, b);
    EXPECT_NEAR(r.forward.max, s, 1e-12);
    EXPECT_NEAR(r.backward.max, s, 1e-12);
    EXPECT_NEAR(r.hausdorff, s, 1e-12);
    // The faces x=0 of A (area 1 of 6) are all at distance s: mean is between s/6 and s.
    EXPECT_GT(r.forward.mean, s / 6);
    EXPECT_LT(r.forward.mean, s);
}

TEST(Hausdorff, MeshAgainstItselfIsZero) {
    const Mesh cow = read_mesh(TERRAIN_TEST_DATA "/cgal_cow.off");
    SamplingOptions budget;
    budget.samples_target = 20000;
    const HausdorffResult r = hausdorff(cow, cow, budget);
    EXPECT_LT(r.hausdorff, 1e-12 * r.diagonal);
    EXPECT_LT(r.forward.rms, 1e-12 * r.diagonal);
    EXPECT_EQ(r.forward.samples, r.backward.samples);
}

TEST(Hausdorff, SymmetricWithDirectionsSwappedAndThreadIndependent) {
    const Mesh cow = read_mesh(TERRAIN_TEST_DATA "/cgal_cow.off");
    Mesh bumped = cow;
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-1, 1);
    const double amp = 0.002 * cow.bounds().diagonal();
    for (Vec3& p : bumped.positions) p = p + Vec3{u(rng), u(rng), u(rng)} * amp;
    bumped.triangles.resize(bumped.triangles.size() - 100);  // and different face counts
    SamplingOptions budget;
    budget.samples_target = 20000;
    const HausdorffResult ab = hausdorff(cow, bumped, budget, 2);
    const HausdorffResult ba = hausdorff(bumped, cow, budget, 1);
    EXPECT_EQ(ab.hausdorff, ba.hausdorff);
    EXPECT_EQ(ab.forward.max, ba.backward.max);
    EXPECT_EQ(ab.forward.mean, ba.backward.mean);
    EXPECT_EQ(ab.forward.rms, ba.backward.rms);
    EXPECT_EQ(ab.backward.max, ba.forward.max);
    EXPECT_EQ(ab.backward.samples, ba.forward.samples);
    EXPECT_GT(ab.hausdorff, 0.1 * amp);
    // Points of the jittered surface moved at most sqrt(3) * amp; the cow's points over the removed
    // faces are farther from the other surface.
    EXPECT_LE(ab.backward.max, std::sqrt(3.0) * amp);
    EXPECT_GT(ab.forward.max, 2 * amp);
}

TEST(Hausdorff, SampleBudgetFollowsMetro) {
    const Mesh bunny = read_mesh(TERRAIN_TEST_DATA "/bunny.off");
    const size_t target = 10 * bunny.face_count();
    const auto samples = sample_surface(bunny, target);
    // Vertices, edges and faces together track the budget (fractions carry from face to face).
    EXPECT_NEAR(double(samples.size()), double(target), 0.01 * double(target));
    SamplingOptions only_vertices;
    only_vertices.edges = only_vertices.faces = false;
    EXPECT_EQ(sample_surface(bunny, target, only_vertices).size(), bunny.vertex_count());
    // Every sample lies on the triangle it names.
    for (size_t i = 0; i < samples.size(); i += 997) {
        const Triangle& t = bunny.triangles[samples[i].triangle];
        EXPECT_LT(point_triangle_distance(samples[i].p, bunny.positions[t[0]], bunny.positions[t[1]],
                                          bunny.positions[t[2]]),
                  1e-12);
    }
}

TEST(Hausdorff, PointTriangleDistanceMatchesTheTreeAndHandCases) {
    const Vec3 a{0, 0, 0}, b{2, 0, 0}, c{0, 2, 0};
    EXPECT_DOUBLE_EQ(point_triangle_distance({0.5, 0.5, 3}, a, b, c), 3);         // over the face
    EXPECT_DOUBLE_EQ(point_triangle_distance({-3, -4, 0}, a, b, c), 5);           // beyond vertex a
    EXPECT_DOUBLE_EQ(point_triangle_distance({1, -1, 0}, a, b, c), 1);            // beyond edge ab
    EXPECT_DOUBLE_EQ(point_triangle_distance({2, 2, 0}, a, b, c), std::sqrt(2.0));  // beyond edge bc
    EXPECT_DOUBLE_EQ(point_triangle_distance({5, 1, 0}, a, {1, 0, 0}, b), 3.1622776601683795);  // degenerate

    const Mesh cow = read_mesh(TERRAIN_TEST_DATA "/cgal_cow.off");
    const SurfaceDistance tree(cow);
    const Box3 box = cow.bounds();
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(-0.2, 1.2);
    for (int i = 0; i < 200; ++i) {
        const Vec3 p{box.min.x + u(rng) * (box.max.x - box.min.x), box.min.y + u(rng) * (box.max.y - box.min.y),
                     box.min.z + u(rng) * (box.max.z - box.min.z)};
        double brute = INFINITY;
        for (const Triangle& t : cow.triangles)
            brute = std::min(brute, point_triangle_distance(p, cow.positions[t[0]], cow.positions[t[1]], cow.positions[t[2]]));
        EXPECT_NEAR(tree.distance(p), brute, 1e-12 * box.diagonal());
    }
}

TEST(Hausdorff, RejectsEmptyAndBrokenMeshes) {
    Mesh empty;
    EXPECT_THROW(hausdorff(empty, unit_square(0)), std::invalid_argument);
    Mesh broken = unit_square(0);
    broken.triangles[0][1] = 99;
    EXPECT_THROW(hausdorff(broken, unit_square(0)), std::invalid_argument);
    Mesh flat;
    flat.positions = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
    flat.triangles = {{0, 1, 2}};
    EXPECT_THROW(SurfaceDistance{flat}, std::invalid_argument);
}
