// Format detection: magic bytes beat extensions, unknown content is refused clearly, and the
// upload API's format argument overrides both.
#include <gtest/gtest.h>

#include <filesystem>

#include "tests/io/las_writer.h"
#include "tests/io/test_util.h"

using terrain::read_points;

namespace {

std::string small_las(const std::string& name) {
    las_test::Spec s;
    s.points = {{100, 200, 300}, {-100, 50, 7}};
    std::string path = io_test::temp_path(name);
    las_test::write(path, las_test::build(s));
    return path;
}

}  // namespace

TEST(Detect, LasfMagicWinsOverExtension) {
    for (const char* name : {"cloud.xyz", "cloud.bin", "noext"}) {
        auto sp = read_points(small_las(name));
        EXPECT_EQ(sp.format, "las") << name;
        ASSERT_EQ(sp.points.size(), 2u);
        EXPECT_DOUBLE_EQ(sp.points[0].z, 3.0);
    }
}

TEST(Detect, PlyMagicWithoutExtension) {
    auto sp = read_points(io_test::write_text("upload.dat",
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n"));
    EXPECT_EQ(sp.format, "ply");
}

TEST(Detect, TextWithoutExtension) {
    auto sp = read_points(io_test::write_text("upload", "10 20 30\n11 21 31\n"));
    EXPECT_EQ(sp.format, "xyz");
    EXPECT_EQ(sp.points.size(), 2u);
}

TEST(Detect, FormatArgumentOverrides) {
    std::string path = io_test::write_text("upload", "10,20,30\n");
    EXPECT_EQ(read_points(path, "xyz").format, "xyz");
    EXPECT_NE(io_test::read_error(path, "las").find("signature"), std::string::npos);
    EXPECT_NE(io_test::read_error(path, "raster").find("unrecognised file format"), std::string::npos);
    EXPECT_NE(io_test::read_error(path, "obj").find("unknown format \"obj\""), std::string::npos);
}

TEST(Detect, UnrecognisedBinary) {
    EXPECT_READ_ERROR(io_test::write_text("blob.bin", std::string("\x01\x02\x03\x00\xff", 5)), "unrecognised file format");
}

TEST(Detect, MissingFileAndDirectory) {
    EXPECT_READ_ERROR("/nonexistent/terrain.las", "no such file");
    EXPECT_READ_ERROR(std::filesystem::path(io_test::temp_path("x")).parent_path().string(), "is a directory");
}
