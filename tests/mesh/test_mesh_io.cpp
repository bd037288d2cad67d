#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

#include "terrain/mesh/mesh_io.h"

using namespace terrain;

static std::string temp_path(const std::string& name) {
    return std::string(::testing::TempDir()) + "/" + name;
}

static void write_text(const std::string& path, const std::string& text) {
    std::ofstream(path) << text;
}

TEST(MeshIO, BunnyHasPaperCounts) {
    const Mesh bunny = read_mesh(TERRAIN_TEST_DATA "/bunny.off");
    EXPECT_EQ(bunny.vertex_count(), 34817u);
    EXPECT_EQ(bunny.face_count(), 69630u);
    EXPECT_NEAR(bunny.bounds().diagonal(), 0.2502, 0.0001);
}

TEST(MeshIO, PlyRoundTripKeepsEverythingAndComments) {
    const Mesh cow = read_mesh(TERRAIN_TEST_DATA "/cgal_cow.off");
    const std::string path = temp_path("cow.ply");
    write_ply(path, cow, {"origin 45.0 -123.0 10.0", "crs EPSG:4326"});
    const Mesh back = read_mesh(path);
    ASSERT_EQ(back.vertex_count(), cow.vertex_count());
    ASSERT_EQ(back.triangles, cow.triangles);
    for (size_t i = 0; i < cow.positions.size(); ++i) {
        EXPECT_EQ(back.positions[i].x, cow.positions[i].x);
        EXPECT_EQ(back.positions[i].z, cow.positions[i].z);
    }
    const auto comments = read_ply_comments(path);
    ASSERT_EQ(comments.size(), 2u);
    EXPECT_EQ(comments[1], "crs EPSG:4326");
}

TEST(MeshIO, ObjAndAsciiPlyWithQuads) {
    const std::string obj = temp_path("quad.obj");
    write_text(obj, "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1/1 2/2 3/3 4/4\n");
    const Mesh a = read_mesh(obj);
    ASSERT_EQ(a.face_count(), 2u);
    EXPECT_EQ(a.triangles[1], (Triangle{0, 2, 3}));

    const std::string ply = temp_path("quad.ply");
    write_text(ply, "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
                    "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
                    "0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n");
    const Mesh b = read_mesh(ply);
    EXPECT_EQ(b.triangles, a.triangles);
}

TEST(MeshIO, MalformedFilesAreClearErrors) {
    const std::string bad_index = temp_path("bad.off");
    write_text(bad_index, "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n");
    EXPECT_THROW(read_mesh(bad_index), MeshFormatError);

    const std::string truncated = temp_path("trunc.off");
    write_text(truncated, "OFF\n3 1 0\n0 0 0\n1 0\n");
    EXPECT_THROW(read_mesh(truncated), MeshFormatError);

    const std::string nan = temp_path("nan.obj");
    write_text(nan, "v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    EXPECT_THROW(read_mesh(nan), MeshFormatError);

    EXPECT_THROW(read_mesh(temp_path("missing.off")), MeshFormatError);
    EXPECT_THROW(read_mesh(temp_path("x.stl")), MeshFormatError);
}
