// XYZ / CSV text reader.
#include <gtest/gtest.h>

#include "tests/io/test_util.h"

using terrain::read_points;
using terrain::SourcePoints;

TEST(Xyz, SpaceSeparated) {
    SourcePoints sp = read_points(io_test::write_text("a.xyz", "1 2 3\n4.5\t-5.25  6e2\n"));
    EXPECT_EQ(sp.format, "xyz");
    EXPECT_EQ(sp.declared_points, 2u);
    io_test::expect_xyz(sp, {{1, 2, 3}, {4.5, -5.25, 600}});
}

TEST(Xyz, CommaWithHeaderAndCrlf) {
    SourcePoints sp = read_points(io_test::write_text("a.csv", "x,y,z,intensity\r\n548875.201,4176972.964,171.336,12\r\n+1,2,3,4\r\n"));
    io_test::expect_xyz(sp, {{548875.201, 4176972.964, 171.336}, {1, 2, 3}});
}

TEST(Xyz, Semicolon) {
    SourcePoints sp = read_points(io_test::write_text("a.txt", "lon;lat;elev\n-105.5;37.5;4000\n-105.4;37.6;4100.5\n"));
    io_test::expect_xyz(sp, {{-105.5, 37.5, 4000}, {-105.4, 37.6, 4100.5}});
}

TEST(Xyz, CommentsAndBlankLinesAndExtraColumns) {
    SourcePoints sp = read_points(io_test::write_text("a.xyz",
        "# exported by a scanner\n\n  \n1 2 3 255 0 0\n# mid comment\n4 5 6 # trailing comment\n\n"));
    io_test::expect_xyz(sp, {{1, 2, 3}, {4, 5, 6}});
}

TEST(Xyz, PtsCountLine) {
    SourcePoints sp = read_points(io_test::write_text("a.pts", "2\n1 2 3 -100 1 2 3\n4 5 6 -100 1 2 3\n"));
    io_test::expect_xyz(sp, {{1, 2, 3}, {4, 5, 6}});
}

TEST(Xyz, NonNumericLineNamesLineNumber) {
    std::string path = io_test::write_text("a.xyz", "x y z\n1 2 3\n# c\n4 five 6\n");
    EXPECT_READ_ERROR(path, "line 4");
    EXPECT_READ_ERROR(path, "\"five\" is not a number");
}

TEST(Xyz, SecondHeaderIsAnError) {
    EXPECT_READ_ERROR(io_test::write_text("a.xyz", "x y z\nX Y Z\n1 2 3\n"), "line 2");
}

TEST(Xyz, FewerColumns) {
    EXPECT_READ_ERROR(io_test::write_text("a.xyz", "1 2 3\n4 5\n"), "line 2: 2 columns, expected at least 3");
}

TEST(Xyz, SignsAsStrtodReadsThem) {
    // One leading '+' is a sign; "+-6" is not a number (nor to strtod, which the upload probe uses).
    io_test::expect_xyz(read_points(io_test::write_text("a.xyz", "+1 -2 +3e1\n")), {{1, -2, 30}});
    EXPECT_READ_ERROR(io_test::write_text("b.xyz", "1 2 3\n+7 +-6 1\n"), "\"+-6\" is not a number");
    EXPECT_READ_ERROR(io_test::write_text("c.xyz", "1 2 3\n++7 6 1\n"), "\"++7\" is not a number");
}

TEST(Xyz, NaNAndInf) {
    EXPECT_READ_ERROR(io_test::write_text("a.xyz", "1 2 3\n1 nan 3\n"), "line 2: NaN or infinite");
    EXPECT_READ_ERROR(io_test::write_text("b.xyz", "1 2 inf\n"), "line 1: NaN or infinite");
}

TEST(Xyz, NoPoints) {
    EXPECT_READ_ERROR(io_test::write_text("a.xyz", "# nothing\nx y z\n"), "no points");
}

TEST(Xyz, BinaryIsRejected) {
    EXPECT_READ_ERROR(io_test::write_text("a.xyz", std::string("1 2 3\n\0\0\x01", 9)), "not a text file");
}

TEST(Xyz, LinesAcrossReadBlocks) {
    // Well over one 1 MiB read block, with line lengths that drift so boundaries fall mid-line.
    std::string text = "easting northing height\n";
    const int n = 120000;
    for (int i = 0; i < n; ++i)
        text += std::to_string(i) + "," + std::to_string(i * 0.5) + "," + std::to_string(i % 977) + "\n";
    ASSERT_GT(text.size(), 2u << 20);
    terrain::SourcePoints sp = read_points(io_test::write_text("big.csv", text));
    ASSERT_EQ(sp.points.size(), static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) {
        ASSERT_EQ(sp.points[i].x, i);
        ASSERT_EQ(sp.points[i].y, i * 0.5);
        ASSERT_EQ(sp.points[i].z, i % 977);
    }
}

TEST(Xyz, LastLineWithoutNewline) {
    io_test::expect_xyz(read_points(io_test::write_text("a.xyz", "1 2 3\n4 5 6")), {{1, 2, 3}, {4, 5, 6}});
}
