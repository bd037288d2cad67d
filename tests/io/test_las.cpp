// LAS reader: the two real files (expectations from tests/data/PROVENANCE.md and
// samples/PROVENANCE.md) and files synthesised per the LAS 1.4 spec, good and bad.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include <cpl_conv.h>
#include <ogr_spatialref.h>

#include "tests/io/las_writer.h"
#include "tests/io/test_util.h"

using terrain::read_points;
using terrain::SourcePoints;

namespace {

std::string epsg_wkt(int code) {
    OGRSpatialReference s;
    EXPECT_EQ(s.importFromEPSG(code), OGRERR_NONE);
    char* w = nullptr;
    s.exportToWkt(&w);
    std::string r = w;
    CPLFree(w);
    return r;
}

std::string compound_wkt(int horizontal, int vertical) {
    OGRSpatialReference h, v, c;
    EXPECT_EQ(h.importFromEPSG(horizontal), OGRERR_NONE);
    EXPECT_EQ(v.importFromEPSG(vertical), OGRERR_NONE);
    EXPECT_EQ(c.SetCompoundCS("test compound", &h, &v), OGRERR_NONE);
    char* w = nullptr;
    c.exportToWkt(&w);
    std::string r = w;
    CPLFree(w);
    return r;
}

las_test::Spec grid_spec(int minor, int format, int n) {
    las_test::Spec s;
    s.minor = minor;
    s.format = format;
    s.scale[0] = 0.01, s.scale[1] = 0.02, s.scale[2] = 0.001;
    s.offset[0] = 500000, s.offset[1] = 4100000, s.offset[2] = -10;
    for (int i = 0; i < n; ++i) s.points.push_back({i * 7 - 300, -i * 3, i * 1000 + 17});
    return s;
}

// The spec's coordinate formula, X * scale + offset, evaluated independently of the reader.
void expect_points(const SourcePoints& sp, const las_test::Spec& s) {
    ASSERT_EQ(sp.points.size(), s.points.size());
    for (size_t i = 0; i < s.points.size(); ++i) {
        EXPECT_DOUBLE_EQ(sp.points[i].x, s.points[i][0] * s.scale[0] + s.offset[0]) << i;
        EXPECT_DOUBLE_EQ(sp.points[i].y, s.points[i][1] * s.scale[1] + s.offset[1]) << i;
        EXPECT_DOUBLE_EQ(sp.points[i].z, s.points[i][2] * s.scale[2] + s.offset[2]) << i;
    }
}

std::string write_spec(const las_test::Spec& s, const std::string& name = "t.las") {
    std::string path = io_test::temp_path(name);
    las_test::write(path, las_test::build(s));
    return path;
}

}  // namespace

TEST(LasReal, HaystackRock) {
    SourcePoints sp = read_points(TERRAIN_SAMPLES "/Haystack_Rock.las");
    EXPECT_EQ(sp.format, "las");
    EXPECT_EQ(sp.points.size(), 21932u);
    EXPECT_EQ(sp.declared_points, 21932u);
    EXPECT_EQ(sp.crs_name, "EPSG:3645");
    EXPECT_EQ(sp.vertical_crs, "EPSG:5703");
    EXPECT_TRUE(sp.z_units_known);  // VerticalUnitsGeoKey 9001
    EXPECT_DOUBLE_EQ(sp.z_to_metres, 1.0);
    EXPECT_EQ(sp.raster_width, 0);
    ASSERT_FALSE(sp.crs_wkt.empty());

    double zmin = INFINITY, zmax = -INFINITY, sx = 0, sy = 0;
    for (const auto& p : sp.points) {
        zmin = std::min(zmin, p.z), zmax = std::max(zmax, p.z);
        sx += p.x, sy += p.y;
        // Oregon North (Lambert, false easting 2,500,000 m): the north coast lies ~270 km west
        // of the central meridian and ~250 km north of the 43 40' N origin.
        ASSERT_GT(p.x, 2.1e6);
        ASSERT_LT(p.x, 2.4e6);
        ASSERT_GT(p.y, 1.5e5);
        ASSERT_LT(p.y, 3.5e5);
    }
    EXPECT_NEAR(zmin, -1.3, 0.05);
    EXPECT_NEAR(zmax, 80.8, 0.05);

    // The WKT we built must put the cloud at Haystack Rock, Cannon Beach (45.884 N, 123.969 W).
    OGRSpatialReference src, dst;
    ASSERT_EQ(src.importFromWkt(sp.crs_wkt.c_str()), OGRERR_NONE);
    dst.importFromEPSG(4326);
    src.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    dst.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    OGRCoordinateTransformation* ct = OGRCreateCoordinateTransformation(&src, &dst);
    ASSERT_NE(ct, nullptr);
    double x = sx / sp.points.size(), y = sy / sp.points.size();
    ASSERT_TRUE(ct->Transform(1, &x, &y));
    OGRCoordinateTransformation::DestroyCT(ct);
    EXPECT_NEAR(x, -123.969, 0.01);
    EXPECT_NEAR(y, 45.884, 0.01);
}

TEST(LasReal, CgalUrbanFormat3NoCrs) {
    SourcePoints sp = read_points(TERRAIN_TEST_DATA "/cgal_urban.las");
    EXPECT_EQ(sp.points.size(), 13511u);
    EXPECT_EQ(sp.crs_wkt, "");
    EXPECT_EQ(sp.crs_name, "");
    EXPECT_EQ(sp.vertical_crs, "");
    EXPECT_FALSE(sp.z_units_known);
    for (const auto& p : sp.points) {
        ASSERT_GE(p.z, 171.0);
        ASSERT_LE(p.z, 204.5);
    }
}

class LasFormat : public testing::TestWithParam<int> {};

// Every point format at its minimum record size, in the oldest version that defines it.
TEST_P(LasFormat, MinimumRecord) {
    const int format = GetParam();
    const int minor = format >= 6 ? 4 : format >= 4 ? 3 : 2;
    las_test::Spec s = grid_spec(minor, format, 50);
    SourcePoints sp = read_points(write_spec(s));
    EXPECT_EQ(sp.declared_points, 50u);
    expect_points(sp, s);
}

// Extra bytes after the standard fields (LAS 1.4 "extra bytes"): the record length rules.
TEST_P(LasFormat, ExtraBytes) {
    las_test::Spec s = grid_spec(4, GetParam(), 33);
    s.record_length = las_test::min_record(GetParam()) + 13;
    expect_points(read_points(write_spec(s)), s);
}

INSTANTIATE_TEST_SUITE_P(AllFormats, LasFormat, testing::Range(0, 11));

TEST(LasSynth, RecordSizesMatchSpec) {
    // Table sizes from LAS 1.4 R15 (formats 0-10), independent of the reader's table.
    const int expected[11] = {20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67};
    for (int f = 0; f <= 10; ++f) {
        las_test::Spec s = grid_spec(4, f, 3);
        s.record_length = expected[f];
        const std::string id = std::to_string(f);
        EXPECT_NO_THROW(read_points(write_spec(s, id + "ok.las"))) << f;
        s.record_length = expected[f] - 1;
        EXPECT_READ_ERROR(write_spec(s, id + "short.las"), "too small for point format");
    }
}

TEST(LasSynth, Las14Uses64BitCount) {
    // Format 6 leaves the legacy 32-bit count at 0; only the 64-bit field has the count.
    las_test::Spec s = grid_spec(4, 6, 1000);
    std::vector<uint8_t> bytes = las_test::build(s);
    uint32_t legacy;
    std::memcpy(&legacy, bytes.data() + 107, 4);
    ASSERT_EQ(legacy, 0u);
    std::string path = io_test::temp_path("c.las");
    las_test::write(path, bytes);
    SourcePoints sp = read_points(path);
    EXPECT_EQ(sp.declared_points, 1000u);
    expect_points(sp, s);
}

TEST(LasSynth, Las13Header) {
    las_test::Spec s = grid_spec(3, 1, 10);
    expect_points(read_points(write_spec(s)), s);
}

TEST(LasSynth, WktVlr) {
    las_test::Spec s = grid_spec(4, 6, 5);
    s.global_encoding = 0x10;  // WKT bit
    s.vlrs.push_back(las_test::wkt_record(epsg_wkt(32610)));
    SourcePoints sp = read_points(write_spec(s));
    EXPECT_EQ(sp.crs_name, "EPSG:32610");
    EXPECT_FALSE(sp.crs_wkt.empty());
    EXPECT_EQ(sp.vertical_crs, "");
    EXPECT_FALSE(sp.z_units_known);  // a projected CRS alone does not state the z unit
    EXPECT_DOUBLE_EQ(sp.z_to_metres, 1.0);
    expect_points(sp, s);
}

TEST(LasSynth, CompoundWktInEvlrInFeet) {
    // NAD83 / California zone 3 (ftUS) + NAVD88 height (ftUS), as a 1.4 extended VLR.
    las_test::Spec s = grid_spec(4, 7, 5);
    s.global_encoding = 0x10;
    s.evlrs.push_back(las_test::wkt_record(compound_wkt(2227, 6360)));
    SourcePoints sp = read_points(write_spec(s));
    EXPECT_EQ(sp.crs_name, "EPSG:2227");
    EXPECT_EQ(sp.vertical_crs, "EPSG:6360");
    EXPECT_TRUE(sp.z_units_known);
    EXPECT_NEAR(sp.z_to_metres, 1200.0 / 3937.0, 1e-12);
    expect_points(sp, s);
}

TEST(LasSynth, GeoKeysUsFeet) {
    las_test::Spec s = grid_spec(2, 1, 5);
    s.vlrs.push_back(las_test::geokeys({{1024, 1}, {3072, 2227}, {3076, 9003}, {4096, 6360}, {4099, 9003}}));
    SourcePoints sp = read_points(write_spec(s));
    EXPECT_EQ(sp.crs_name, "EPSG:2227");
    EXPECT_EQ(sp.vertical_crs, "EPSG:6360");
    EXPECT_TRUE(sp.z_units_known);
    EXPECT_NEAR(sp.z_to_metres, 0.3048006096, 1e-10);
    OGRSpatialReference srs;
    ASSERT_EQ(srs.importFromWkt(sp.crs_wkt.c_str()), OGRERR_NONE);
    EXPECT_NEAR(srs.GetLinearUnits(), 0.3048006096, 1e-10);
}

TEST(LasSynth, GeoKeysProjectedOnlyGivesUnconfirmedZUnit) {
    las_test::Spec s = grid_spec(2, 0, 5);
    s.vlrs.push_back(las_test::geokeys({{3072, 2227}, {3076, 9003}}));
    SourcePoints sp = read_points(write_spec(s));
    EXPECT_EQ(sp.vertical_crs, "");
    EXPECT_FALSE(sp.z_units_known);
    EXPECT_NEAR(sp.z_to_metres, 0.3048006096, 1e-10);  // best guess: same as horizontal
}

TEST(LasSynth, GeographicGeoKey) {
    las_test::Spec s = grid_spec(2, 0, 5);
    s.vlrs.push_back(las_test::geokeys({{1024, 2}, {2048, 4326}}));
    SourcePoints sp = read_points(write_spec(s));
    EXPECT_EQ(sp.crs_name, "EPSG:4326");
    EXPECT_FALSE(sp.crs_wkt.empty());
}

TEST(LasSynth, NonProjectionVlrIgnored) {
    las_test::Spec s = grid_spec(2, 3, 5);
    las_test::Record other;
    other.user_id = "LASF_Spec";
    other.record_id = 4;  // extra bytes description
    other.data.assign(192, 7);
    s.vlrs.push_back(other);
    SourcePoints sp = read_points(write_spec(s));
    EXPECT_EQ(sp.crs_wkt, "");
    expect_points(sp, s);
}

// ---- bad input: each a specific message ----

TEST(LasBad, EmptyFile) {
    EXPECT_READ_ERROR(io_test::write_text("e.las", ""), "empty file");
    EXPECT_NE(io_test::read_error(io_test::write_text("e2.las", ""), "las").find("empty file"), std::string::npos);
}

TEST(LasBad, TruncatedHeader) {
    std::vector<uint8_t> b = las_test::build(grid_spec(2, 0, 3));
    b.resize(120);
    std::string path = io_test::temp_path("t.las");
    las_test::write(path, b);
    EXPECT_READ_ERROR(path, "truncated LAS header");
}

TEST(LasBad, Truncated14Header) {
    std::vector<uint8_t> b = las_test::build(grid_spec(4, 6, 0));
    b.resize(300);
    std::string path = io_test::temp_path("t.las");
    las_test::write(path, b);
    EXPECT_READ_ERROR(path, "truncated LAS header");
}

TEST(LasBad, WrongSignature) {
    las_test::Spec s = grid_spec(2, 0, 3);
    std::memcpy(s.signature, "LASX", 4);
    EXPECT_READ_ERROR(write_spec(s), "signature is not \"LASF\"");
}

TEST(LasBad, LazFlag) {
    for (int bit : {0x80, 0x40}) {
        las_test::Spec s = grid_spec(2, 3, 3);
        s.format_byte = 3 | bit;
        EXPECT_READ_ERROR(write_spec(s, "z" + std::to_string(bit) + ".las"), "compressed LAS (LAZ) is not supported");
    }
}

TEST(LasBad, LazExtension) {
    EXPECT_READ_ERROR(write_spec(grid_spec(2, 0, 3), "a.laz"), "decompress it first (e.g. laszip)");
}

TEST(LasBad, PointCountLargerThanFile) {
    las_test::Spec s = grid_spec(2, 0, 10);
    s.declared = 11;
    EXPECT_READ_ERROR(write_spec(s), "header declares 11 points");
}

TEST(LasBad, Huge64BitCountDoesNotOverflow) {
    las_test::Spec s = grid_spec(4, 6, 10);
    s.declared = int64_t{1} << 62;
    EXPECT_READ_ERROR(write_spec(s), "but the file holds only 10");
}

TEST(LasBad, NaNScale) {
    las_test::Spec s = grid_spec(2, 0, 3);
    s.scale[1] = std::numeric_limits<double>::quiet_NaN();
    EXPECT_READ_ERROR(write_spec(s), "non-finite y scale or offset");
}

TEST(LasBad, InfiniteOffset) {
    las_test::Spec s = grid_spec(2, 0, 3);
    s.offset[2] = INFINITY;
    EXPECT_READ_ERROR(write_spec(s), "non-finite z scale or offset");
}

TEST(LasBad, OverflowingScale) {
    las_test::Spec s = grid_spec(2, 0, 3);
    s.scale[0] = 1e308;
    EXPECT_READ_ERROR(write_spec(s), "non-finite coordinate");
}

TEST(LasBad, ZeroScale) {
    las_test::Spec s = grid_spec(2, 0, 3);
    s.scale[0] = 0;
    EXPECT_READ_ERROR(write_spec(s), "zero x scale");
}

TEST(LasBad, RecordLengthTooSmall) {
    las_test::Spec s = grid_spec(2, 3, 3);
    s.record_length = 30;
    EXPECT_READ_ERROR(write_spec(s), "point record length 30 too small for point format 3 (needs 34)");
}

TEST(LasBad, UnknownPointFormat) {
    las_test::Spec s = grid_spec(4, 0, 3);
    s.format_byte = 11;
    EXPECT_READ_ERROR(write_spec(s), "unsupported LAS point data format 11");
}

TEST(LasBad, OffsetBeyondEof) {
    std::vector<uint8_t> b = las_test::build(grid_spec(2, 0, 3));
    las_test::put<uint32_t>(b, 96, 1000000);
    std::string path = io_test::temp_path("o.las");
    las_test::write(path, b);
    EXPECT_READ_ERROR(path, "beyond the end of the file");
}

TEST(LasBad, VlrRunsIntoPoints) {
    las_test::Spec s = grid_spec(2, 0, 3);
    std::vector<uint8_t> b = las_test::build(s);
    las_test::put<uint32_t>(b, 100, 2);  // claims two VLRs, there is no room for any
    std::string path = io_test::temp_path("v.las");
    las_test::write(path, b);
    EXPECT_READ_ERROR(path, "runs past the start of the point data");
}

TEST(LasBad, EvlrBeyondEof) {
    las_test::Spec s = grid_spec(4, 6, 3);
    s.evlrs.push_back(las_test::wkt_record(epsg_wkt(32610)));
    std::vector<uint8_t> b = las_test::build(s);
    b.resize(b.size() - 20);  // cut the WKT short
    std::string path = io_test::temp_path("e.las");
    las_test::write(path, b);
    EXPECT_READ_ERROR(path, "runs past the end of the file");
}

TEST(LasBad, UnsupportedVersion) {
    std::vector<uint8_t> b = las_test::build(grid_spec(2, 0, 3));
    b[25] = 7;
    std::string path = io_test::temp_path("v.las");
    las_test::write(path, b);
    EXPECT_READ_ERROR(path, "unsupported LAS version 1.7");
}
