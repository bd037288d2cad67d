// PCD and PLY point clouds through PCL, written here in the formats' documented layouts
// (PCD v0.7 as in PCL's file-format docs, PLY 1.0) and read back value for value.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>

#include "tests/io/test_util.h"

using terrain::read_points;
using terrain::SourcePoints;

namespace {

// Values exactly representable as float, so float fields read back bit for bit.
const std::vector<terrain::Vec3> kPoints = {{1.5, -2.25, 100.125}, {1024.5, 0.0, -7.75}, {-3.0, 8.5, 0.0625}};


std::string pcd_header(const std::string& fields, const std::string& size, const std::string& type,
                       const std::string& count, size_t n, const std::string& data) {
    return "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS " + fields + "\nSIZE " + size +
           "\nTYPE " + type + "\nCOUNT " + count + "\nWIDTH " + std::to_string(n) + "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " +
           std::to_string(n) + "\nDATA " + data + "\n";
}

}  // namespace

TEST(Pcd, Ascii) {
    std::string text = pcd_header("x y z", "4 4 4", "F F F", "1 1 1", 3, "ascii");
    for (auto p : kPoints) text += std::to_string(p.x) + " " + std::to_string(p.y) + " " + std::to_string(p.z) + "\n";
    SourcePoints sp = read_points(io_test::write_text("a.pcd", text));
    EXPECT_EQ(sp.format, "pcd");
    EXPECT_EQ(sp.declared_points, 3u);
    io_test::expect_xyz(sp, kPoints);
}

TEST(Pcd, AsciiDoubleKeepsProjectedPrecision) {
    std::string text = pcd_header("x y z intensity", "8 8 8 2", "F F F U", "1 1 1 1", 2, "ascii") +
                       "548875.201 4176972.964 171.336 7\n548967.253 4177043.311 204.237 9\n";
    io_test::expect_xyz(read_points(io_test::write_text("a.pcd", text)),
               {{548875.201, 4176972.964, 171.336}, {548967.253, 4177043.311, 204.237}});
}

TEST(Pcd, BinaryWithNaNHole) {
    std::string text = pcd_header("x y z rgb", "4 4 4 4", "F F F F", "1 1 1 1", 4, "binary");
    std::vector<float> v;
    for (auto p : kPoints) v.insert(v.end(), {float(p.x), float(p.y), float(p.z), 0.f});
    v.insert(v.begin() + 4, {NAN, NAN, NAN, 0.f});  // an invalid point of an organised cloud
    text.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(float));
    SourcePoints sp = read_points(io_test::write_text("b.pcd", text));
    EXPECT_EQ(sp.declared_points, 4u);
    io_test::expect_xyz(sp, kPoints);
}

TEST(Pcd, NoExtensionDetectedByMagic) {
    std::string text = pcd_header("x y z", "4 4 4", "F F F", "1 1 1", 1, "ascii") + "1.5 2.5 3.5\n";
    io_test::expect_xyz(read_points(io_test::write_text("upload", text)), {{1.5, 2.5, 3.5}});
}

TEST(Pcd, MissingZField) {
    std::string text = pcd_header("x y", "4 4", "F F", "1 1", 1, "ascii") + "1 2\n";
    EXPECT_READ_ERROR(io_test::write_text("a.pcd", text), "no 'z' field");
}

TEST(Pcd, TruncatedBinary) {
    std::string text = pcd_header("x y z", "4 4 4", "F F F", "1 1 1", 100, "binary") + std::string(40, '\1');
    EXPECT_READ_ERROR(io_test::write_text("a.pcd", text), "not a readable PCD file");
}

TEST(Pcd, Garbage) {
    EXPECT_READ_ERROR(io_test::write_text("a.pcd", "VERSION 0.7\nthis is not a header\n"), "not a readable PCD file");
}

TEST(Ply, AsciiVerticesOnly) {
    std::string text = "ply\nformat ascii 1.0\ncomment test\nelement vertex 3\nproperty float x\nproperty float y\n"
                       "property float z\nproperty uchar red\nend_header\n";
    for (auto p : kPoints) text += std::to_string(p.x) + " " + std::to_string(p.y) + " " + std::to_string(p.z) + " 9\n";
    SourcePoints sp = read_points(io_test::write_text("a.ply", text));
    EXPECT_EQ(sp.format, "ply");
    io_test::expect_xyz(sp, kPoints);
}

TEST(Ply, AsciiWithFacesUsesVertices) {
    std::string text = "ply\nformat ascii 1.0\nelement vertex 3\nproperty double x\nproperty double y\n"
                       "property double z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
                       "548875.201 4176972.964 171.336\n1.5 -2.25 100.125\n-3 8.5 0.0625\n3 0 1 2\n";
    io_test::expect_xyz(read_points(io_test::write_text("a.ply", text)),
               {{548875.201, 4176972.964, 171.336}, {1.5, -2.25, 100.125}, {-3, 8.5, 0.0625}});
}

TEST(Ply, BinaryLittleEndian) {
    std::string text = "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty double x\nproperty double y\n"
                       "property double z\nend_header\n";
    for (auto p : kPoints) text.append(reinterpret_cast<const char*>(&p), sizeof p);
    io_test::expect_xyz(read_points(io_test::write_text("b.ply", text)), kPoints);
}

TEST(Ply, Garbage) {
    EXPECT_READ_ERROR(io_test::write_text("a.ply", "ply\nnonsense\n"), "not a readable PLY file");
}

TEST(Ply, Truncated) {
    std::string text = "ply\nformat binary_little_endian 1.0\nelement vertex 1000\nproperty float x\nproperty float y\n"
                       "property float z\nend_header\n" + std::string(30, '\2');
    EXPECT_READ_ERROR(io_test::write_text("a.ply", text), "not a readable PLY file");
}

TEST(Ply, ColouredPointCloud) {
    std::string text = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\n"
                       "property uchar red\nproperty uchar green\nproperty uchar blue\nproperty uchar alpha\nend_header\n"
                       "1.5 2.5 3.5 255 0 0 255\n-1 -2 -3 0 255 0 128\n";
    io_test::expect_xyz(read_points(io_test::write_text("c.ply", text)), {{1.5, 2.5, 3.5}, {-1, -2, -3}});
}

// Header shapes PCL's reader would abort the process on (assertions) are refused up front.
TEST(Ply, ShapesPclCannotLayOutAreRefused) {
    const std::string head = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\n";
    EXPECT_READ_ERROR(io_test::write_text("l.ply", head + "property list uchar int extra\nend_header\n1 2 3 1 5\n4 5 6 2 5 6\n"),
                      "list property in the vertex element");
    EXPECT_READ_ERROR(io_test::write_text("b.ply", head + "property uchar blue\nend_header\n1 2 3 4\n5 6 7 8\n"),
                      "blue without red");
    EXPECT_READ_ERROR(io_test::write_text("c.ply", head + "element camera 1\nproperty int viewportx\nend_header\n1 2 3\n4 5 6\n9\n"),
                      "\"camera\" is not supported");
    EXPECT_READ_ERROR(io_test::write_text("n.ply", "ply\nformat ascii 1.0\nelement face 0\nend_header\n"), "no vertex element");
}

// PCL allocates the declared points before reading; a short file must not claim billions.
TEST(Ply, DeclaredCountLargerThanFile) {
    EXPECT_READ_ERROR(io_test::write_text("big.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 2000000000\n"
                                                     "property float x\nproperty float y\nproperty float z\nend_header\n" +
                                                         std::string(120, '\0')),
                      "data shorter than the 2000000000 vertices");
}

TEST(Pcd, DeclaredCountLargerThanFile) {
    std::string text = pcd_header("x y z", "4 4 4", "F F F", "1 1 1", 2000000000, "ascii") + "1 2 3\n";
    EXPECT_READ_ERROR(io_test::write_text("big.pcd", text), "ascii data shorter");
}
