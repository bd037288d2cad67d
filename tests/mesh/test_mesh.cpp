#include <gtest/gtest.h>

#include "terrain/mesh/mesh.h"
#include "terrain/mesh/mesh_io.h"

using namespace terrain;

TEST(Mesh, ValidateDetectsDuplicateAndFlippedFaces) {
    Mesh m;
    m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}};
    m.triangles = {{0, 1, 2}, {1, 3, 2}};
    EXPECT_EQ(validate_manifold(m), "");
    EXPECT_EQ(euler_characteristic(m), 1);
    EXPECT_EQ(count_non_ccw_xy(m), 0u);

    Mesh dup = m;
    dup.triangles.push_back({2, 0, 1});
    EXPECT_NE(validate_manifold(dup).find("duplicate"), std::string::npos);

    Mesh flipped = m;
    flipped.triangles[1] = {1, 2, 3};  // same edge 1->2 used twice, and clockwise in xy
    EXPECT_NE(validate_manifold(flipped), "");
    EXPECT_EQ(count_non_ccw_xy(flipped), 1u);
}

TEST(Mesh, CowIsClosedManifoldOfGenusZero) {
    const Mesh cow = read_mesh(TERRAIN_TEST_DATA "/cgal_cow.off");
    EXPECT_EQ(cow.vertex_count(), 2904u);
    EXPECT_EQ(cow.face_count(), 5804u);
    EXPECT_EQ(validate_manifold(cow), "");
    EXPECT_EQ(euler_characteristic(cow), 2);
}

TEST(Mesh, CompactDropsUnusedVertices) {
    Mesh m;
    m.positions = {{9, 9, 9}, {0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    m.triangles = {{1, 2, 3}};
    const Mesh c = compact(m);
    ASSERT_EQ(c.vertex_count(), 3u);
    EXPECT_EQ(c.triangles[0], (Triangle{0, 1, 2}));
    EXPECT_EQ(c.positions[0].x, 0.0);
}
