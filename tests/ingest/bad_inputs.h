// Bad input files for the ingest and CLI tests, made from the real samples in a fresh temp folder.
// Each entry names the file and a fragment the error message must contain.
#pragma once

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>
#include <vector>

namespace terrain::test {

inline std::string read_bytes(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    if (!f) throw std::runtime_error("cannot read " + path);
    return std::string(std::istreambuf_iterator<char>(f), {});
}

inline void write_bytes(const std::string& path, const std::string& bytes) {
    std::ofstream f(path, std::ios::binary);
    f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!f) throw std::runtime_error("cannot write " + path);
}

// A temp folder removed with the object.
struct TempDir {
    std::filesystem::path path;
    TempDir() {
        std::string tmpl = (std::filesystem::temp_directory_path() / "terrain-ingest-XXXXXX").string();
        if (!mkdtemp(tmpl.data())) throw std::runtime_error("mkdtemp failed");
        path = tmpl;
    }
    ~TempDir() {
        std::error_code ec;
        std::filesystem::remove_all(path, ec);
    }
    std::string file(const std::string& name) const { return (path / name).string(); }
};

struct BadInput {
    std::string name;      // what the case is
    std::string path;      // the file
    std::string crs;       // --crs to give ("" none)
    std::string expect;    // fragment of the error message
};

// LAS 1.2 header fields (ASPRS LAS 1.2, table 3): offsets into the public header block.
constexpr size_t kLasPointFormat = 104, kLasPointCount = 107;

inline std::vector<BadInput> make_bad_inputs(const TempDir& dir, const std::string& samples, const std::string& data) {
    const std::string las = read_bytes(samples + "/Haystack_Rock.las");
    std::vector<BadInput> cases;

    write_bytes(dir.file("empty.las"), "");
    cases.push_back({"empty file", dir.file("empty.las"), "", "empty"});

    write_bytes(dir.file("truncated.las"), las.substr(0, 100));
    cases.push_back({"truncated LAS header", dir.file("truncated.las"), "", "truncated"});

    std::string wrong = las;
    std::memcpy(wrong.data(), "LASX", 4);
    write_bytes(dir.file("signature.las"), wrong);
    cases.push_back({"wrong LAS signature", dir.file("signature.las"), "", "signature"});

    std::string laz = las;
    laz[kLasPointFormat] = static_cast<char>(static_cast<unsigned char>(laz[kLasPointFormat]) | 0x80);
    write_bytes(dir.file("compressed.laz"), laz);
    cases.push_back({"LAZ", dir.file("compressed.laz"), "", "LAZ"});

    std::string many = las;
    const uint32_t count = 21932u * 10;  // little-endian uint32 legacy point count
    for (int i = 0; i < 4; ++i) many[kLasPointCount + i] = static_cast<char>((count >> (8 * i)) & 0xff);
    write_bytes(dir.file("count.las"), many);
    cases.push_back({"point count larger than the file", dir.file("count.las"), "", "219320"});

    write_bytes(dir.file("nan.xyz"), "0 0 1\n1 0 2\nnan 1 3\n0 1 4\n");
    cases.push_back({"NaN coordinate", dir.file("nan.xyz"), "EPSG:32633", "NaN"});

    write_bytes(dir.file("inf.xyz"), "0 0 1\n1 0 2\n1 1 inf\n0 1 4\n");
    cases.push_back({"inf coordinate", dir.file("inf.xyz"), "EPSG:32633", "inf"});

    write_bytes(dir.file("two.xyz"), "500000 5000000 1\n500010 5000000 2\n");
    cases.push_back({"fewer than 3 points", dir.file("two.xyz"), "EPSG:32633", "at least 3"});

    std::string line;
    for (int i = 0; i < 50; ++i) line += std::to_string(500000 + 3 * i) + " " + std::to_string(5000000 + 2 * i) + " 7\n";
    write_bytes(dir.file("collinear.xyz"), line);
    cases.push_back({"all points collinear", dir.file("collinear.xyz"), "EPSG:32633", "collinear"});

    cases.push_back({"unknown EPSG code", data + "/luxembourg.asc", "EPSG:999999", "unknown CRS 'EPSG:999999'"});

    std::string tif = read_bytes(samples + "/terra_elev_luxembourg.tif");
    write_bytes(dir.file("broken.tif"), tif.substr(0, 200));
    cases.push_back({"unreadable raster", dir.file("broken.tif"), "", "broken.tif"});

    write_bytes(dir.file("garbage.tif"), std::string(500, '\x7f'));
    cases.push_back({"garbage raster", dir.file("garbage.tif"), "", "garbage.tif"});

    cases.push_back({"file without CRS", data + "/cgal_urban.las", "", "no CRS in"});
    return cases;
}

}  // namespace terrain::test
