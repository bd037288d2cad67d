// GDAL rasters: the real DEMs in tests/data and samples/ (facts from the PROVENANCE files and
// from the raw bytes), plus small rasters written here through GDAL to pin nodata, scale/offset,
// masks and units.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gdal_priv.h>
#include <ogr_spatialref.h>

#include "tests/io/test_util.h"

using terrain::read_points;
using terrain::SourcePoints;

namespace {

void zrange(const SourcePoints& sp, double& lo, double& hi) {
    lo = INFINITY, hi = -INFINITY;
    for (const auto& p : sp.points) lo = std::min(lo, p.z), hi = std::max(hi, p.z);
}

// Writes a w x h raster of `values` (row-major, top row first) with origin (x0, y0) and cell 1 x 1.
void write_raster(const std::string& path, const char* driver_name, int w, int h, const std::vector<float>& values,
                  const std::function<void(GDALDataset&, GDALRasterBand&)>& setup = {}) {
    GDALAllRegister();
    GDALDriver* drv = GetGDALDriverManager()->GetDriverByName(driver_name);
    ASSERT_NE(drv, nullptr) << driver_name;
    GDALDataset* ds = drv->Create(path.c_str(), w, h, 1, GDT_Float32, nullptr);
    ASSERT_NE(ds, nullptr);
    double gt[6] = {1000, 10, 0, 2000, 0, -10};
    ds->SetGeoTransform(gt);
    OGRSpatialReference srs;
    srs.importFromEPSG(32613);
    ds->SetSpatialRef(&srs);
    GDALRasterBand* band = ds->GetRasterBand(1);
    if (setup) setup(*ds, *band);
    ASSERT_EQ(band->RasterIO(GF_Write, 0, 0, w, h, const_cast<float*>(values.data()), w, h, GDT_Float32, 0, 0, nullptr),
              CE_None);
    GDALClose(ds);
}

}  // namespace

TEST(RasterReal, TrinidadNetcdf) {
    SourcePoints sp = read_points(TERRAIN_TEST_DATA "/trinidad.nc");
    EXPECT_EQ(sp.format, "raster");
    EXPECT_EQ(sp.driver, "netCDF");
    EXPECT_EQ(sp.raster_width, 2401);
    EXPECT_EQ(sp.raster_height, 1201);
    EXPECT_EQ(sp.points.size(), 2883601u);
    EXPECT_EQ(sp.nodata_cells, 0u);
    EXPECT_NEAR(sp.cell_size_x, 3.0 / 3600, 1e-9);  // 3 arc-second grid
    EXPECT_NEAR(sp.cell_size_y, 3.0 / 3600, 1e-9);
    double lo, hi;
    zrange(sp, lo, hi);
    EXPECT_NEAR(lo, 4457.5, 0.05);  // file units (feet)
    EXPECT_NEAR(hi, 14176.2, 0.05);
    // Cell centres span 106-104 W, 37-38 N.
    EXPECT_NEAR(sp.points.front().x, -106.0, 1e-6);
    EXPECT_NEAR(sp.points.front().y, 38.0, 1e-6);
    EXPECT_NEAR(sp.points.back().x, -104.0, 1e-6);
    EXPECT_NEAR(sp.points.back().y, 37.0, 1e-6);
    // The file carries no CRS and no units attribute (its data variable has only _FillValue;
    // lat/lon have degrees_*): the reader must not invent either. The caller supplies them.
    EXPECT_EQ(sp.crs_wkt, "");
    EXPECT_FALSE(sp.z_units_known);
    EXPECT_DOUBLE_EQ(sp.z_to_metres, 1.0);
}

TEST(RasterReal, SrtmHgt) {
    const std::string path = TERRAIN_TEST_DATA "/N57E011.hgt";
    SourcePoints sp = read_points(path);
    EXPECT_EQ(sp.driver, "SRTMHGT");
    EXPECT_EQ(sp.raster_width, 1201);
    EXPECT_EQ(sp.raster_height, 1201);
    EXPECT_EQ(sp.points.size() + sp.nodata_cells, 1442401u);
    EXPECT_EQ(sp.points.size(), 1442401u);
    EXPECT_EQ(sp.crs_name, "EPSG:4326");
    EXPECT_TRUE(sp.z_units_known);  // SRTM heights are metres by definition of the format
    EXPECT_DOUBLE_EQ(sp.z_to_metres, 1.0);
    // Posts sit on whole 3" steps: first at 58 N 11 E, last at 57 N 12 E.
    EXPECT_NEAR(sp.points.front().x, 11.0, 1e-9);
    EXPECT_NEAR(sp.points.front().y, 58.0, 1e-9);
    EXPECT_NEAR(sp.points.back().x, 12.0, 1e-9);
    EXPECT_NEAR(sp.points.back().y, 57.0, 1e-9);

    // Nearest post to 57.7 N 11.9 E.
    size_t best = 0;
    double bd = INFINITY;
    for (size_t i = 0; i < sp.points.size(); ++i) {
        double d = std::hypot(sp.points[i].x - 11.9, sp.points[i].y - 57.7);
        if (d < bd) bd = d, best = i;
    }
    EXPECT_EQ(sp.points[best].z, 13.0);
    // The same post straight from the file: row (58 - 57.7) * 1200, column 0.9 * 1200, int16 big-endian.
    std::ifstream f(path, std::ios::binary);
    f.seekg((360 * 1201 + 1080) * 2);
    unsigned char b[2];
    f.read(reinterpret_cast<char*>(b), 2);
    EXPECT_EQ(static_cast<int16_t>(b[0] << 8 | b[1]), 13);
    EXPECT_EQ(best, 360u * 1201 + 1080);
}

TEST(RasterReal, LuxembourgGeotiffSkipsNodata) {
    SourcePoints sp = read_points(TERRAIN_SAMPLES "/terra_elev_luxembourg.tif");
    EXPECT_EQ(sp.driver, "GTiff");
    EXPECT_EQ(sp.crs_name, "EPSG:4326");
    ASSERT_EQ(sp.raster_width, 95);
    ASSERT_EQ(sp.raster_height, 90);
    EXPECT_GT(sp.nodata_cells, 0u);
    EXPECT_EQ(sp.points.size(), 95u * 90 - sp.nodata_cells);
    for (const auto& p : sp.points) ASSERT_NE(p.z, -32768.0);
    double lo, hi;
    zrange(sp, lo, hi);
    EXPECT_EQ(lo, 141.0);
    EXPECT_EQ(hi, 547.0);

    // Independent nodata count: the -32768 tokens of the ASCII-grid copy of the same cells.
    std::ifstream f(TERRAIN_TEST_DATA "/luxembourg.asc");
    std::string tok;
    size_t tokens = 0, nodata = 0;
    for (int i = 0; i < 12 && f >> tok; ++i) {}  // six "key value" header lines
    while (f >> tok) ++tokens, nodata += tok == "-32768";
    EXPECT_EQ(tokens, 95u * 90);
    EXPECT_EQ(sp.nodata_cells, nodata);
}

TEST(RasterReal, LuxembourgAsciiGridMatchesGeotiff) {
    SourcePoints tif = read_points(TERRAIN_SAMPLES "/terra_elev_luxembourg.tif");
    SourcePoints asc = read_points(TERRAIN_TEST_DATA "/luxembourg.asc");
    EXPECT_EQ(asc.driver, "AAIGrid");
    EXPECT_EQ(asc.crs_name, "EPSG:4326");  // from the ESRI .prj
    EXPECT_EQ(asc.nodata_cells, tif.nodata_cells);
    ASSERT_EQ(asc.points.size(), tif.points.size());
    for (size_t i = 0; i < tif.points.size(); ++i) {
        ASSERT_EQ(asc.points[i].z, tif.points[i].z) << i;
        ASSERT_NEAR(asc.points[i].x, tif.points[i].x, 1e-9) << i;
        ASSERT_NEAR(asc.points[i].y, tif.points[i].y, 1e-9) << i;
    }
}

TEST(RasterSynth, NodataNanScaleOffsetUnit) {
    const std::string path = io_test::temp_path("s.tif");
    // 3 x 2: one nodata cell, one NaN cell.
    write_raster(path, "GTiff", 3, 2, {1, 2, -9999, 4, NAN, 6}, [](GDALDataset&, GDALRasterBand& b) {
        b.SetNoDataValue(-9999);
        b.SetScale(0.5);
        b.SetOffset(100);
        b.SetUnitType("ft");
    });
    SourcePoints sp = read_points(path);
    EXPECT_EQ(sp.nodata_cells, 2u);
    EXPECT_EQ(sp.crs_name, "EPSG:32613");
    EXPECT_TRUE(sp.z_units_known);
    EXPECT_DOUBLE_EQ(sp.z_to_metres, 0.3048);
    EXPECT_DOUBLE_EQ(sp.cell_size_x, 10);
    EXPECT_DOUBLE_EQ(sp.cell_size_y, 10);
    // Cell centres: x = 1000 + 10 (col + 0.5), y = 2000 - 10 (row + 0.5); z = 0.5 v + 100.
    const std::vector<terrain::Vec3> want = {{1005, 1995, 100.5}, {1015, 1995, 101}, {1005, 1985, 102}, {1025, 1985, 103}};
    ASSERT_EQ(sp.points.size(), want.size());
    for (size_t i = 0; i < want.size(); ++i) {
        EXPECT_EQ(sp.points[i].x, want[i].x) << i;
        EXPECT_EQ(sp.points[i].y, want[i].y) << i;
        EXPECT_EQ(sp.points[i].z, want[i].z) << i;
    }
}

TEST(RasterSynth, Float32NodataAtFloatPrecision) {
    // -3.4e38 as a double is not a float; the cells hold the float nearest to it.
    const std::string path = io_test::temp_path("f.tif");
    write_raster(path, "GTiff", 2, 1, {-3.4e38f, 7}, [](GDALDataset&, GDALRasterBand& b) { b.SetNoDataValue(-3.4e38); });
    SourcePoints sp = read_points(path);
    EXPECT_EQ(sp.nodata_cells, 1u);
    ASSERT_EQ(sp.points.size(), 1u);
    EXPECT_EQ(sp.points[0].z, 7.0);
}

TEST(RasterSynth, MaskBand) {
    const std::string path = io_test::temp_path("m.tif");
    write_raster(path, "GTiff", 2, 2, {1, 2, 3, 4}, [](GDALDataset& ds, GDALRasterBand&) {
        ASSERT_EQ(ds.CreateMaskBand(GMF_PER_DATASET), CE_None);
        unsigned char m[4] = {255, 0, 255, 255};
        ASSERT_EQ(ds.GetRasterBand(1)->GetMaskBand()->RasterIO(GF_Write, 0, 0, 2, 2, m, 2, 2, GDT_Byte, 0, 0, nullptr), CE_None);
    });
    SourcePoints sp = read_points(path);
    EXPECT_EQ(sp.nodata_cells, 1u);
    ASSERT_EQ(sp.points.size(), 3u);
    EXPECT_EQ(sp.points[0].z, 1);
    EXPECT_EQ(sp.points[1].z, 3);
    EXPECT_EQ(sp.points[2].z, 4);
}

TEST(RasterSynth, NetcdfUnitsAttributeFeet) {
    const std::string path = io_test::temp_path("u.nc");
    write_raster(path, "netCDF", 2, 2, {1, 2, 3, -999}, [](GDALDataset&, GDALRasterBand& b) {
        b.SetNoDataValue(-999);
        b.SetUnitType("feet");  // the netCDF driver writes it as the variable's units attribute
    });
    SourcePoints sp = read_points(path);
    EXPECT_EQ(sp.driver, "netCDF");
    EXPECT_EQ(sp.nodata_cells, 1u);
    EXPECT_EQ(sp.points.size(), 3u);
    EXPECT_TRUE(sp.z_units_known);
    EXPECT_DOUBLE_EQ(sp.z_to_metres, 0.3048);
}

TEST(RasterSynth, CompoundCrsGivesVerticalDatum) {
    const std::string path = io_test::temp_path("c.tif");
    write_raster(path, "GTiff", 1, 1, {5}, [](GDALDataset& ds, GDALRasterBand&) {
        OGRSpatialReference h, v, c;
        h.importFromEPSG(32613);
        v.importFromEPSG(5703);  // NAVD88 height (m)
        c.SetCompoundCS("UTM 13N + NAVD88", &h, &v);
        ds.SetSpatialRef(&c);
    });
    SourcePoints sp = read_points(path);
    EXPECT_EQ(sp.crs_name, "EPSG:32613");
    EXPECT_EQ(sp.vertical_crs, "EPSG:5703");
    EXPECT_TRUE(sp.z_units_known);
    EXPECT_DOUBLE_EQ(sp.z_to_metres, 1.0);
}

TEST(RasterSynth, UsSurveyFeetUnit) {
    const std::string path = io_test::temp_path("us.tif");
    write_raster(path, "GTiff", 1, 1, {5}, [](GDALDataset&, GDALRasterBand& b) { b.SetUnitType("US survey foot"); });
    SourcePoints sp = read_points(path);
    EXPECT_TRUE(sp.z_units_known);
    EXPECT_NEAR(sp.z_to_metres, 0.3048006096, 1e-10);
}

TEST(RasterSynth, AllNodataIsAnError) {
    const std::string path = io_test::temp_path("n.tif");
    write_raster(path, "GTiff", 2, 1, {-1, -1}, [](GDALDataset&, GDALRasterBand& b) { b.SetNoDataValue(-1); });
    EXPECT_READ_ERROR(path, "all 2 are nodata");
}

TEST(RasterBad, RandomBytesWithTifExtension) {
    std::string junk(4096, '\0');
    uint32_t s = 12345;
    for (char& c : junk) c = static_cast<char>((s = s * 1664525 + 1013904223) >> 24);
    EXPECT_READ_ERROR(io_test::write_text("junk.tif", junk), "unrecognised file format");
}

TEST(RasterBad, TruncatedGeotiff) {
    std::ifstream in(TERRAIN_SAMPLES "/terra_elev_luxembourg.tif", std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    std::string bytes = ss.str();
    bytes.resize(bytes.size() / 2);
    const std::string msg = io_test::read_error(io_test::write_text("half.tif", bytes));
    EXPECT_NE(msg.find("half.tif"), std::string::npos) << msg;
}

TEST(RasterBad, FormatOverrideForUploadWithoutExtension) {
    const std::string path = io_test::temp_path("upload");
    std::filesystem::copy_file(TERRAIN_SAMPLES "/terra_elev_luxembourg.tif", path);
    SourcePoints sp = read_points(path, "raster");
    EXPECT_EQ(sp.driver, "GTiff");
    EXPECT_EQ(sp.points.size(), 95u * 90 - sp.nodata_cells);
    EXPECT_EQ(read_points(path).points.size(), sp.points.size());  // detection without a hint too
}

TEST(RasterBad, HugeSparseRasterIsRefused) {
    // 20000 x 20000 cells in a few hundred bytes (no blocks written).
    const std::string path = io_test::temp_path("sparse.tif");
    GDALAllRegister();
    const char* options[] = {"SPARSE_OK=TRUE", "TILED=YES", nullptr};
    GDALDataset* ds = GetGDALDriverManager()->GetDriverByName("GTiff")->Create(path.c_str(), 20000, 20000, 1, GDT_Int16,
                                                                              const_cast<char**>(options));
    ASSERT_NE(ds, nullptr);
    GDALClose(ds);
    ASSERT_LT(std::filesystem::file_size(path), 100000u);
    EXPECT_READ_ERROR(path, "larger than the 134217728-cell limit");
}

TEST(RasterBad, VrtIsNotFollowed) {
    // A VRT can point at any file on the server (or a URL); uploads must not reach them.
    const std::string vrt = "<VRTDataset rasterXSize=\"95\" rasterYSize=\"90\"><VRTRasterBand dataType=\"Int16\" band=\"1\">"
                            "<SimpleSource><SourceFilename relativeToVRT=\"0\">" TERRAIN_SAMPLES "/terra_elev_luxembourg.tif"
                            "</SourceFilename><SourceBand>1</SourceBand></SimpleSource></VRTRasterBand></VRTDataset>\n";
    const std::string path = io_test::write_text("ref.vrt", vrt);
    EXPECT_READ_ERROR(path, "unrecognised file format");
    EXPECT_NE(io_test::read_error(path, "raster").find("unrecognised file format"), std::string::npos);
}

TEST(RasterBad, NetcdfWithCorruptDimensionCount) {
    // libnetcdf crashes on this (the dimension count's high byte set); we refuse it first.
    std::ifstream in(TERRAIN_TEST_DATA "/trinidad.nc", std::ios::binary);
    std::string head(4096, '\0');
    in.read(head.data(), static_cast<std::streamsize>(head.size()));
    head[12] = static_cast<char>(0x9c);  // big-endian u32 at byte 12: number of dimensions
    EXPECT_READ_ERROR(io_test::write_text("bad.nc", head), "corrupt netCDF header (element count larger than the file)");
}

TEST(RasterSynth, NetcdfHeaderCheckAcceptsValidFiles) {
    // The classic-header walk must pass both real layouts: CDF-1 (trinidad) and GDAL's own output.
    const std::string path = io_test::temp_path("v.nc");
    write_raster(path, "netCDF", 3, 2, {1, 2, 3, 4, 5, 6});
    EXPECT_EQ(read_points(path).points.size(), 6u);
}
