// Synchronous upload checks on real files (tests/data, samples) and on damaged copies of them.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "api/problem.h"
#include "api/upload_probe.h"

using namespace terrain::api;
namespace fs = std::filesystem;

static std::string slurp(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream os;
    os << in.rdbuf();
    return os.str();
}

class Probe : public ::testing::Test {
protected:
    fs::path dir = fs::temp_directory_path() / ("probe-" + std::to_string(::getpid()));
    void SetUp() override { fs::create_directories(dir); }
    void TearDown() override { fs::remove_all(dir); }
    std::string write(const std::string& name, const std::string& bytes) {
        const std::string p = (dir / name).string();
        std::ofstream(p, std::ios::binary) << bytes;
        return p;
    }
    // status of the rejection, 0 when accepted; `detail` gets its message
    int status(const std::string& path, const std::string& format, std::string* detail = nullptr) {
        try {
            probe_upload(path, format);
            return 0;
        } catch (const ApiError& e) {
            if (detail) *detail = e.what();
            return e.status;
        }
    }
};

TEST_F(Probe, RealLasFilesPass) {
    EXPECT_EQ(status(TERRAIN_TEST_DATA "/cgal_urban.las", "las"), 0);
    EXPECT_EQ(status(TERRAIN_SAMPLES "/Haystack_Rock.las", "las"), 0);
}

TEST_F(Probe, TruncatedLasIsRejectedWithTheByteCounts) {
    const std::string las = slurp(TERRAIN_SAMPLES "/Haystack_Rock.las");
    ASSERT_GT(las.size(), 10000u);
    std::string detail;
    EXPECT_EQ(status(write("cut.las", las.substr(0, las.size() - 1)), "las", &detail), 400);
    EXPECT_NE(detail.find("truncated LAS"), std::string::npos) << detail;
    EXPECT_NE(detail.find(std::to_string(las.size() - 1)), std::string::npos) << detail;
    EXPECT_EQ(status(write("head.las", las.substr(0, 100)), "las", &detail), 400);
    EXPECT_NE(detail.find("227"), std::string::npos) << detail;
}

TEST_F(Probe, GarbageAfterTheSignatureIsRejected) {
    // The contract's case: "LASF" followed by 300 random bytes.
    std::mt19937 rng(7);
    for (int trial = 0; trial < 50; ++trial) {
        std::string g = "LASF";
        for (int i = 0; i < 300; ++i) g += static_cast<char>(rng() & 0xff);
        const int s = status(write("g.las", g), "las");
        EXPECT_TRUE(s == 400 || s == 415) << "trial " << trial << " status " << s;
    }
}

TEST_F(Probe, LazIsUnsupportedMediaType) {
    std::string las = slurp(TERRAIN_TEST_DATA "/cgal_urban.las");
    las[104] = static_cast<char>(las[104] | 0x80);  // LASzip marks compressed point formats with bit 7
    std::string detail;
    EXPECT_EQ(status(write("c.laz", las), "las", &detail), 415);
    EXPECT_NE(detail.find("LAZ"), std::string::npos);
}

TEST_F(Probe, WrongSignatureForTheDeclaredFormat) {
    const std::string ply = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n";
    EXPECT_EQ(status(write("a.ply", ply), "ply"), 0);
    EXPECT_EQ(status(write("a.ply", ply), "las"), 400);
    EXPECT_EQ(status(write("b.ply", "not a ply"), "ply"), 400);
    EXPECT_EQ(status(write("a.pcd", "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3\n"), "pcd"), 0);
    EXPECT_EQ(status(write("b.pcd", "hello"), "pcd"), 400);
    EXPECT_EQ(status(TERRAIN_SAMPLES "/Haystack_Rock.las", "raster"), 400);
    EXPECT_EQ(status(TERRAIN_SAMPLES "/blanca.asc", "raster"), 0);
}

TEST_F(Probe, XyzNeedsThreeNumbersPerLine) {
    EXPECT_EQ(status(write("a.xyz", "1 2 3\n4 5 6\n7 8 10\n"), "xyz"), 0);
    EXPECT_EQ(status(write("b.xyz", "x,y,z\n1.5,2,3\n"), "xyz"), 0);
    EXPECT_EQ(status(write("c.xyz", "# comment\n1\t2\t3\n"), "xyz"), 0);
    EXPECT_EQ(status(write("d.xyz", "hello world\nfoo bar\n"), "xyz"), 400);
    EXPECT_EQ(status(write("e.xyz", std::string("1 2 3\n\0\0\0", 9)), "xyz"), 400);
}

TEST_F(Probe, EmptyFileIs400) { EXPECT_EQ(status(write("empty", ""), "raster"), 400); }
