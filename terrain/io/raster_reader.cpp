// Raster DEMs through GDAL (GeoTIFF, netCDF, SRTM HGT, ESRI ASCII grid, anything GDAL opens):
// band 1, one point per valid cell at the cell centre (geotransform applied at col+0.5, row+0.5).
// Nodata cells (nodata value, mask band, NaN) are skipped and counted: they become holes.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <cpl_conv.h>
#include <cpl_error.h>
#include <cpl_string.h>
#include <gdal_priv.h>
#include <ogr_spatialref.h>

#include "terrain/io/readers.h"

namespace terrain::io_detail {

namespace {

void register_gdal() {
    static std::once_flag once;
    std::call_once(once, [] { GDALAllRegister(); });
}

// GDAL reports errors to stderr by default; collect them instead (per thread, scoped).
struct QuietGdal {
    QuietGdal() {
        CPLPushErrorHandler(CPLQuietErrorHandler);
        CPLErrorReset();
    }
    ~QuietGdal() { CPLPopErrorHandler(); }
    static std::string last() {
        const char* m = CPLGetLastErrorMsg();
        return m && *m ? m : "";
    }
};

struct DatasetCloser {
    void operator()(GDALDataset* d) const { GDALClose(d); }
};
using DatasetPtr = std::unique_ptr<GDALDataset, DatasetCloser>;

// Drivers that follow references out of the file (other local files, URLs): an uploaded XML
// or VRT must not make the service read its own disk or fetch from the network.
bool indirect_driver(const std::string& name) {
    static const char* denied[] = {"VRT", "WMS", "WMTS", "WCS", "HTTP", "DAAS", "EEDAI", "OGCAPI", "STACIT", "STACTA",
                                   "PLMOSAIC", "GTI", "DERIVED", "ESRIC", "Rasterlite", "MBTiles", "NGW", "TileDB"};
    for (const char* d : denied)
        if (EQUAL(name.c_str(), d)) return true;
    return false;
}

const std::vector<std::string>& allowed_drivers() {
    static const std::vector<std::string> names = [] {
        std::vector<std::string> v;
        GDALDriverManager* m = GetGDALDriverManager();
        for (int i = 0; i < m->GetDriverCount(); ++i) {
            std::string n = m->GetDriver(i)->GetDescription();
            if (!indirect_driver(n)) v.push_back(n);
        }
        return v;
    }();
    return names;
}

DatasetPtr open(const std::string& path) {
    std::vector<const char*> allowed;
    for (const std::string& n : allowed_drivers()) allowed.push_back(n.c_str());
    allowed.push_back(nullptr);
    return DatasetPtr(GDALDataset::Open(path.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY | GDAL_OF_VERBOSE_ERROR,
                                        allowed.data()));
}

// libnetcdf trusts the element counts of a classic header (a corrupt count crashes it inside
// nc_open), so CDF-1/2/5 headers are walked here first, per the netCDF classic format spec
// (magic, numrecs, dim_list, gatt_list, var_list): every count must fit in the bytes left.
void check_netcdf_classic(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    char magic[4] = {};
    if (!f.read(magic, 4) || std::memcmp(magic, "CDF", 3) != 0) return;
    const int version = magic[3];
    if (version != 1 && version != 2 && version != 5) return;  // let GDAL say what it is
    f.seekg(0, std::ios::end);
    const size_t size = std::min<size_t>(static_cast<size_t>(f.tellg()), size_t{32} << 20);
    std::vector<unsigned char> b(size);
    f.seekg(0);
    f.read(reinterpret_cast<char*>(b.data()), static_cast<std::streamsize>(size));
    auto bad = [&](const char* why) { throw ReadError(path + ": corrupt netCDF header (" + why + ")"); };
    size_t pos = 4;
    auto uint = [&](int bytes) {
        if (b.size() - pos < static_cast<size_t>(bytes)) bad("truncated");
        uint64_t v = 0;
        for (int i = 0; i < bytes; ++i) v = v << 8 | b[pos++];  // big-endian
        return v;
    };
    const int count_bytes = version == 5 ? 8 : 4;
    auto count = [&](size_t min_item) {
        uint64_t n = uint(count_bytes);
        if (n > (b.size() - pos) / min_item) bad("element count larger than the file");
        return static_cast<size_t>(n);
    };
    auto name = [&] {
        size_t n = count(1);
        pos += (n + 3) / 4 * 4;
        if (pos > b.size()) bad("truncated name");
    };
    auto type_size = [&](uint64_t t) -> size_t {
        static const size_t sizes[12] = {0, 1, 1, 2, 4, 4, 8, 1, 2, 4, 8, 8};
        if (t < 1 || t > (version == 5 ? 11u : 6u)) bad("unknown type");
        return sizes[t];
    };
    auto attributes = [&] {
        uint64_t tag = uint(4);
        size_t n = count(12);
        if (tag != 0x0C && !(tag == 0 && n == 0)) bad("bad attribute list tag");
        for (size_t i = 0; i < n; ++i) {
            name();
            const size_t ts = type_size(uint(4));
            const size_t values = count(ts);
            pos += (values * ts + 3) / 4 * 4;
            if (pos > b.size()) bad("truncated attribute");
        }
    };
    uint(count_bytes);  // numrecs
    uint64_t tag = uint(4);
    const size_t dims = count(8);
    if (tag != 0x0A && !(tag == 0 && dims == 0)) bad("bad dimension list tag");
    for (size_t i = 0; i < dims; ++i) {
        name();
        uint(count_bytes);
    }
    attributes();
    tag = uint(4);
    const size_t vars = count(16);
    if (tag != 0x0B && !(tag == 0 && vars == 0)) bad("bad variable list tag");
    for (size_t i = 0; i < vars; ++i) {
        name();
        const size_t rank = count(count_bytes);
        for (size_t d = 0; d < rank; ++d)
            if (uint(count_bytes) >= dims) bad("variable uses an undefined dimension");
        attributes();
        type_size(uint(4));
        uint(version == 5 ? 8 : 4);  // vsize
        uint(version == 1 ? 4 : 8);  // begin
    }
}

// Containers (netCDF with several variables, HDF) show no bands but list subdatasets; take the
// one whose variable name looks like an elevation, else the first.
DatasetPtr open_subdataset(GDALDataset& ds, std::string& chosen) {
    char** md = ds.GetMetadata("SUBDATASETS");
    std::vector<std::string> names;
    for (char** p = md; p && *p; ++p) {
        std::string item = *p;
        size_t eq = item.find('=');
        if (eq == std::string::npos) continue;
        std::string key = item.substr(0, eq);
        if (key.size() > 5 && key.compare(key.size() - 5, 5, "_NAME") == 0) names.push_back(item.substr(eq + 1));
    }
    if (names.empty()) return nullptr;
    static const char* preferred[] = {"elevation", "elev", "height", "altitude", "topo", "dem", "z", "hgt", "data", "band1"};
    auto var_of = [](const std::string& s) {
        std::string v = s.substr(s.rfind(':') + 1);
        std::transform(v.begin(), v.end(), v.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
        return v;
    };
    std::string pick = names.front();
    for (const char* want : preferred) {
        auto it = std::find_if(names.begin(), names.end(), [&](const std::string& n) { return var_of(n) == want; });
        if (it != names.end()) {
            pick = *it;
            break;
        }
    }
    chosen = pick;
    return open(pick);
}

// The z unit: the band's unit type, else a CF "units" attribute as the netCDF driver exposes it
// (band metadata "units", dataset metadata "<var>#units").
double z_unit_from_metadata(GDALDataset& ds, GDALRasterBand& band, bool& known) {
    known = false;
    std::vector<std::string> candidates;
    if (const char* u = band.GetUnitType(); u && *u) candidates.push_back(u);
    if (const char* u = band.GetMetadataItem("units"); u && *u) candidates.push_back(u);
    if (const char* var = band.GetMetadataItem("NETCDF_VARNAME"); var && *var) {
        std::string key = std::string(var) + "#units";
        if (const char* u = ds.GetMetadataItem(key.c_str()); u && *u) candidates.push_back(u);
    }
    for (const std::string& c : candidates) {
        double f = unit_name_to_metres(c);
        if (f > 0) {
            known = true;
            return f;
        }
    }
    return 0;
}

}  // namespace

bool read_raster(const std::string& path, SourcePoints& out, std::string& why) {
    register_gdal();
    check_netcdf_classic(path);
    QuietGdal quiet;
    DatasetPtr ds = open(path);
    if (!ds) {
        why = QuietGdal::last();
        return false;
    }
    std::string sub;
    if (ds->GetRasterCount() == 0) {
        DatasetPtr inner = open_subdataset(*ds, sub);
        if (!inner) throw ReadError(path + ": GDAL opened it but it has no raster band");
        ds = std::move(inner);
        if (ds->GetRasterCount() == 0) throw ReadError(path + ": subdataset " + sub + " has no raster band");
    }
    GDALRasterBand* band = ds->GetRasterBand(1);
    const int w = ds->GetRasterXSize(), h = ds->GetRasterYSize();
    if (!band || w <= 0 || h <= 0) throw ReadError(path + ": raster has no cells");

    // A few bytes of sparse GeoTIFF can declare any size; past this the points alone would need
    // more than 3 GB, more than a terrain service should take from one upload.
    constexpr long long kMaxCells = 1LL << 27;
    if (static_cast<long long>(w) * h > kMaxCells)
        throw ReadError(path + ": raster of " + std::to_string(w) + " x " + std::to_string(h) +
                        " cells is larger than the " + std::to_string(kMaxCells) + "-cell limit; crop or resample it first");

    SourcePoints r;
    r.format = "raster";
    if (GDALDriver* d = ds->GetDriver()) r.driver = d->GetDescription();
    r.raster_width = w;
    r.raster_height = h;

    double gt[6];
    const bool georeferenced = ds->GetGeoTransform(gt) == CE_None;
    if (!georeferenced) {
        // No georeferencing (a plain image heightmap): unit cells, north up, origin at the
        // lower-left corner, so the grid is not mirrored.
        gt[0] = 0, gt[1] = 1, gt[2] = 0, gt[3] = h, gt[4] = 0, gt[5] = -1;
    }
    r.cell_size_x = std::hypot(gt[1], gt[4]);
    r.cell_size_y = std::hypot(gt[2], gt[5]);

    if (const OGRSpatialReference* srs = ds->GetSpatialRef()) set_crs_from_srs(*srs, r);
    else if (const char* wkt = ds->GetProjectionRef(); wkt && *wkt) set_crs_from_wkt(wkt, r);
    bool known = false;
    if (double f = z_unit_from_metadata(*ds, *band, known); known) {
        r.z_to_metres = f;
        r.z_units_known = true;
    } else if (r.driver == "SRTMHGT") {
        r.z_to_metres = 1.0;  // the SRTM HGT format is defined in metres
        r.z_units_known = true;
    }

    int has_nodata = 0;
    const double nodata = band->GetNoDataValue(&has_nodata);
    // Float32 cells read as double must meet the nodata value at float precision (a nodata of
    // -3.4e38 written as decimal is not exactly the float in the cells).
    const bool float32 = band->GetRasterDataType() == GDT_Float32 && has_nodata &&
                         std::fabs(nodata) <= std::numeric_limits<float>::max();
    const float nodata_f = float32 ? static_cast<float>(nodata) : 0.0f;
    int has_scale = 0, has_offset = 0;
    double scale = band->GetScale(&has_scale), offset = band->GetOffset(&has_offset);
    if (!has_scale || !std::isfinite(scale)) scale = 1.0;
    if (!has_offset || !std::isfinite(offset)) offset = 0.0;
    // A mask beyond the nodata value (alpha band, internal mask): read it alongside.
    const int mask_flags = band->GetMaskFlags();
    GDALRasterBand* mask = (mask_flags & (GMF_ALL_VALID | GMF_NODATA)) ? nullptr : band->GetMaskBand();

    // Rows in chunks of whole blocks, about 1M cells each: one RasterIO per chunk.
    int block_x = 0, block_y = 0;
    band->GetBlockSize(&block_x, &block_y);
    block_y = std::max(1, block_y);
    int rows = std::max(1, (1 << 20) / w);
    rows = std::max(block_y, rows / block_y * block_y);
    rows = std::min(rows, h);
    std::vector<double> buf(static_cast<size_t>(rows) * w);
    std::vector<unsigned char> mbuf(mask ? buf.size() : 0);
    r.points.reserve(std::min<size_t>(static_cast<size_t>(w) * h, size_t{1} << 26));
    r.raster_cells.reserve(r.points.capacity());

    for (int y0 = 0; y0 < h; y0 += rows) {
        const int n = std::min(rows, h - y0);
        if (band->RasterIO(GF_Read, 0, y0, w, n, buf.data(), w, n, GDT_Float64, 0, 0, nullptr) != CE_None)
            throw ReadError(path + ": reading rows " + std::to_string(y0) + "-" + std::to_string(y0 + n - 1) +
                            " failed: " + QuietGdal::last());
        if (mask && mask->RasterIO(GF_Read, 0, y0, w, n, mbuf.data(), w, n, GDT_Byte, 0, 0, nullptr) != CE_None)
            throw ReadError(path + ": reading the mask band failed: " + QuietGdal::last());
        for (int j = 0; j < n; ++j) {
            const double* row = buf.data() + static_cast<size_t>(j) * w;
            const unsigned char* mrow = mask ? mbuf.data() + static_cast<size_t>(j) * w : nullptr;
            const double py = y0 + j + 0.5;
            for (int i = 0; i < w; ++i) {
                const double v = row[i];
                bool skip = std::isnan(v) || (mrow && mrow[i] == 0);
                if (!skip && has_nodata)
                    skip = float32 ? static_cast<float>(v) == nodata_f : v == nodata;
                if (skip) {
                    ++r.nodata_cells;
                    continue;
                }
                const double px = i + 0.5;
                const double z = v * scale + offset;
                if (!std::isfinite(z)) {
                    ++r.nodata_cells;
                    continue;
                }
                r.points.push_back({gt[0] + px * gt[1] + py * gt[2], gt[3] + px * gt[4] + py * gt[5], z});
                r.raster_cells.push_back(static_cast<uint32_t>(static_cast<size_t>(y0 + j) * w + i));
            }
        }
    }
    r.declared_points = r.points.size();
    out = std::move(r);
    return true;
}

}  // namespace terrain::io_detail
