// read_points: format detection (magic bytes first, then extension, then GDAL) and dispatch.
#include "terrain/io/point_source.h"

#include <algorithm>
#include <cctype>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "terrain/io/readers.h"

namespace terrain {

namespace {

std::string lower_extension(const std::string& path) {
    std::string ext = std::filesystem::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return ext;
}

// "" when the first bytes name no point-cloud format.
std::string format_from_magic(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    char b[16] = {};
    f.read(b, sizeof b);
    const std::streamsize n = f.gcount();
    auto starts = [&](const char* s) {
        const size_t len = std::strlen(s);
        return static_cast<size_t>(n) >= len && std::memcmp(b, s, len) == 0;
    };
    if (starts("LASF")) return "las";
    if (starts("ply\n") || starts("ply\r")) return "ply";
    if (starts("# .PCD") || starts("VERSION")) return "pcd";
    return "";
}

std::string format_from_extension(const std::string& ext) {
    if (ext == ".las" || ext == ".laz") return "las";
    if (ext == ".pcd") return "pcd";
    if (ext == ".ply") return "ply";
    if (ext == ".xyz" || ext == ".csv" || ext == ".txt" || ext == ".pts") return "xyz";
    return "";
}

SourcePoints read_raster_or_fail(const std::string& path, bool try_text) {
    SourcePoints out;
    std::string why;
    if (io_detail::read_raster(path, out, why)) return out;
    if (try_text) {
        // Headerless uploads of text point lists: GDAL refuses them, the XYZ reader may not.
        try {
            SourcePoints text = io_detail::read_xyz(path);
            if (!text.points.empty()) return text;
        } catch (const ReadError&) {
        }
    }
    throw ReadError(path + ": unrecognised file format" + (why.empty() ? "" : " (GDAL: " + why + ")"));
}

}  // namespace

SourcePoints read_points(const std::string& path, const std::string& format) {
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) throw ReadError(path + ": no such file");
    if (std::filesystem::is_directory(path, ec)) throw ReadError(path + ": is a directory");
    const std::string ext = lower_extension(path);

    std::string fmt = format;
    if (fmt.empty()) {
        if (std::filesystem::file_size(path, ec) == 0 && !ec) throw ReadError(path + ": empty file");
        fmt = format_from_magic(path);
        if (fmt.empty()) fmt = format_from_extension(ext);
        if (fmt.empty()) fmt = "auto";
    }
    // LAZ keeps the LASF signature; say what it is before the header checks do.
    if (fmt == "las" && ext == ".laz")
        throw ReadError(path + ": compressed LAS (LAZ) is not supported; decompress it first (e.g. laszip)");

    SourcePoints out;
    if (fmt == "las") out = io_detail::read_las(path);
    else if (fmt == "xyz") out = io_detail::read_xyz(path);
    else if (fmt == "pcd") out = io_detail::read_pcd(path);
    else if (fmt == "ply") out = io_detail::read_ply(path);
    else if (fmt == "raster") out = read_raster_or_fail(path, false);
    else if (fmt == "auto") out = read_raster_or_fail(path, true);
    else throw ReadError(path + ": unknown format \"" + format + "\" (expected las, pcd, ply, xyz or raster)");

    if (out.points.empty()) {
        if (out.format == "raster")
            throw ReadError(path + ": raster has no valid cells (all " + std::to_string(out.nodata_cells) + " are nodata)");
        throw ReadError(path + ": file contains no points");
    }
    return out;
}

}  // namespace terrain
