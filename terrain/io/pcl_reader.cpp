// PCD (PCL's own format: ascii, binary, binary_compressed) and PLY point clouds through PCL's
// readers. We read into PCLPointCloud2 rather than PointXYZ so double-typed x/y/z (projected
// coordinates need them) keep their precision; PLY faces are ignored (vertices only).
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>
#include <vector>
#include <mutex>
#include <string>

#include <pcl/PCLPointCloud2.h>
#include <pcl/console/print.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>

#include "terrain/io/readers.h"

namespace terrain::io_detail {

namespace {

void quiet_pcl() {
    // PCL reports problems on stderr; our ReadError is the message users should see.
    static std::once_flag once;
    std::call_once(once, [] { pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS); });
}

int field_size(uint8_t type) {
    switch (type) {
        case pcl::PCLPointField::INT8: case pcl::PCLPointField::UINT8: return 1;
        case pcl::PCLPointField::INT16: case pcl::PCLPointField::UINT16: return 2;
        case pcl::PCLPointField::INT32: case pcl::PCLPointField::UINT32: case pcl::PCLPointField::FLOAT32: return 4;
        case pcl::PCLPointField::FLOAT64: return 8;
        default: return 0;
    }
}

template <class T>
double load(const uint8_t* p) {
    T v;
    std::memcpy(&v, p, sizeof v);
    return static_cast<double>(v);
}

double read_value(const uint8_t* p, uint8_t type) {
    switch (type) {
        case pcl::PCLPointField::INT8: return load<int8_t>(p);
        case pcl::PCLPointField::UINT8: return load<uint8_t>(p);
        case pcl::PCLPointField::INT16: return load<int16_t>(p);
        case pcl::PCLPointField::UINT16: return load<uint16_t>(p);
        case pcl::PCLPointField::INT32: return load<int32_t>(p);
        case pcl::PCLPointField::UINT32: return load<uint32_t>(p);
        case pcl::PCLPointField::FLOAT32: return load<float>(p);
        default: return load<double>(p);
    }
}

SourcePoints convert(const pcl::PCLPointCloud2& cloud, const std::string& path, const char* format) {
    const pcl::PCLPointField* axes[3] = {nullptr, nullptr, nullptr};
    for (const auto& f : cloud.fields) {
        for (int a = 0; a < 3; ++a)
            if (f.name == std::string(1, "xyz"[a])) axes[a] = &f;
    }
    for (int a = 0; a < 3; ++a) {
        if (!axes[a]) throw ReadError(path + ": point cloud has no '" + std::string(1, "xyz"[a]) + "' field");
        const int s = field_size(axes[a]->datatype);
        if (s == 0 || axes[a]->offset + static_cast<size_t>(s) > cloud.point_step)
            throw ReadError(path + ": field '" + axes[a]->name + "' has an unsupported type or lies outside the point");
    }
    if (cloud.is_bigendian) throw ReadError(path + ": big-endian point data is not supported");
    const size_t width = cloud.width, height = cloud.height;
    if (height > 0 && width > 0 &&
        (cloud.row_step < width * cloud.point_step || cloud.data.size() / cloud.row_step < height))
        throw ReadError(path + ": point data is shorter than the header declares");

    SourcePoints out;
    out.format = format;
    out.declared_points = width * height;
    out.points.reserve(width * height);
    for (size_t r = 0; r < height; ++r) {
        const uint8_t* row = cloud.data.data() + r * cloud.row_step;
        for (size_t c = 0; c < width; ++c) {
            const uint8_t* p = row + c * cloud.point_step;
            Vec3 q{read_value(p + axes[0]->offset, axes[0]->datatype), read_value(p + axes[1]->offset, axes[1]->datatype),
                   read_value(p + axes[2]->offset, axes[2]->datatype)};
            // NaN is how PCL marks invalid points of organised clouds: a hole, not an error.
            if (!std::isfinite(q.x) || !std::isfinite(q.y) || !std::isfinite(q.z)) continue;
            out.points.push_back(q);
        }
    }
    return out;
}

// PCL's PCDReader trusts its header (a header without FIELDS crashes it), so the header is
// checked here first against the PCD v0.7 layout: VERSION, FIELDS, SIZE, TYPE, COUNT, WIDTH,
// HEIGHT, VIEWPOINT, POINTS, DATA, and the binary body must be as long as the header says.
void check_pcd_header(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    if (!f) throw ReadError(path + ": cannot open for reading");
    auto bad = [&](const std::string& why) { throw ReadError(path + ": not a readable PCD file (" + why + ")"); };
    std::vector<std::string> fields, sizes, types, counts;
    long long width = -1, height = 1, points = -1;
    std::string data, line;
    size_t header_bytes = 0;
    while (data.empty() && std::getline(f, line)) {
        header_bytes += line.size() + 1;
        if (header_bytes > (1 << 16)) bad("header longer than 64 KiB");
        if (!line.empty() && line.back() == '\r') line.pop_back();
        std::istringstream ls(line);
        std::string key;
        if (!(ls >> key) || key[0] == '#') continue;
        std::vector<std::string> v;
        for (std::string t; ls >> t;) v.push_back(t);
        auto number = [&](long long& out) {
            if (v.size() != 1) bad(key + " needs one value");
            try {
                size_t used = 0;
                out = std::stoll(v[0], &used);
                if (used != v[0].size() || out < 0 || out > (1LL << 31)) bad("bad " + key + " value \"" + v[0] + "\"");
            } catch (const std::logic_error&) {
                bad("bad " + key + " value \"" + v[0] + "\"");
            }
        };
        if (key == "FIELDS") fields = v;
        else if (key == "SIZE") sizes = v;
        else if (key == "TYPE") types = v;
        else if (key == "COUNT") counts = v;
        else if (key == "WIDTH") number(width);
        else if (key == "HEIGHT") number(height);
        else if (key == "POINTS") number(points);
        else if (key == "DATA") data = v.empty() ? "?" : v[0];
        else if (key != "VERSION" && key != "VIEWPOINT") bad("unknown header line \"" + key + "\"");
    }
    if (data.empty()) bad("no DATA line");
    if (data != "ascii" && data != "binary" && data != "binary_compressed") bad("unknown DATA type \"" + data + "\"");
    if (fields.empty()) bad("no FIELDS");
    if (sizes.size() != fields.size() || types.size() != fields.size() || (!counts.empty() && counts.size() != fields.size()))
        bad("FIELDS, SIZE, TYPE and COUNT disagree in length");
    if (width < 0) bad("no WIDTH");
    if (points >= 0 && width * height != points) bad("WIDTH x HEIGHT differs from POINTS");
    long long point_step = 0, values_per_point = 0;
    for (size_t i = 0; i < fields.size(); ++i) {
        const std::string& t = types[i];
        const std::string& z = sizes[i];
        const bool ok = (t == "F" && (z == "4" || z == "8")) ||
                        ((t == "I" || t == "U") && (z == "1" || z == "2" || z == "4" || z == "8"));
        if (!ok) bad("field " + fields[i] + " has TYPE " + t + " SIZE " + z);
        long long count = 1;
        if (!counts.empty()) {
            try {
                count = std::stoll(counts[i]);
            } catch (const std::logic_error&) {
                count = -1;
            }
            if (count < 1 || count > 1 << 20) bad("bad COUNT for field " + fields[i]);
        }
        point_step += std::stoll(z) * count;
        values_per_point += count;
    }
    // PCL allocates WIDTH x HEIGHT points before reading: a short file must not claim billions.
    f.clear();
    f.seekg(0, std::ios::end);
    const long long body = static_cast<long long>(f.tellg()) - static_cast<long long>(header_bytes);
    const long long n = width * height;
    if (data == "ascii") {
        // Every value takes at least one character and one separator.
        if (n > 0 && (body < 0 || n > (body + 1) / (2 * values_per_point))) bad("ascii data shorter than WIDTH x HEIGHT points");
        return;
    }
    if (data == "binary") {
        if (body < 0 || (point_step > 0 && n > body / point_step)) bad("binary data shorter than WIDTH x HEIGHT points");
        return;
    }
    // binary_compressed: u32 compressed size, u32 uncompressed size, then the LZF stream.
    if (body < 8) bad("compressed data missing");
    f.seekg(static_cast<std::streamoff>(header_bytes));
    uint32_t sz[2] = {0, 0};
    f.read(reinterpret_cast<char*>(sz), sizeof sz);
    if (sz[0] > body - 8) bad("compressed data shorter than its size field");
    if (point_step > 0 && static_cast<long long>(sz[1]) != n * point_step) bad("uncompressed size differs from WIDTH x HEIGHT points");
    // LZF expands at most ~88x (a 3-byte back reference copies up to 264 bytes).
    if (sz[1] > 100LL * sz[0] + 64) bad("uncompressed size implausible for the compressed data");
}

int ply_type_size(const std::string& t) {
    if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
    if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
    if (t == "int" || t == "uint" || t == "float" || t == "int32" || t == "uint32" || t == "float32") return 4;
    if (t == "double" || t == "float64") return 8;
    return 0;
}

// PCL's PLYReader asserts (aborts the process) on several header shapes it cannot lay out, and
// reshapes the cloud from its own camera/range_grid elements and obj_info lines. Uploads are
// untrusted, so the header is checked first (PLY 1.0: "ply", format, element/property lines,
// end_header) and only shapes PCL lays out consistently pass: x, y, z scalar vertex properties,
// no vertex lists, PCL's colour pseudo-fields (red..blue, alpha) in an order it can place.
void check_ply_header(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    if (!f) throw ReadError(path + ": cannot open for reading");
    auto bad = [&](const std::string& why) { throw ReadError(path + ": not a readable PLY file (" + why + ")"); };
    std::string line, element;
    size_t header_bytes = 0, line_no = 0;
    bool have_format = false, have_vertex = false, ended = false;
    int red = 0, blue = 0, xyz = 0;
    bool binary = false;
    long long vertex_count = 0, vertex_bytes = 0, vertex_values = 0;
    while (std::getline(f, line)) {
        header_bytes += line.size() + 1;
        if (header_bytes > (1 << 16)) bad("header longer than 64 KiB");
        if (!line.empty() && line.back() == '\r') line.pop_back();
        std::istringstream ls(line);
        std::string key;
        ls >> key;
        if (++line_no == 1) {
            if (key != "ply") bad("missing \"ply\" signature");
            continue;
        }
        if (key == "end_header") {
            ended = true;
            break;
        }
        if (key == "format") {
            std::string fmt, version;
            ls >> fmt >> version;
            if (fmt != "ascii" && fmt != "binary_little_endian" && fmt != "binary_big_endian") bad("unknown format " + fmt);
            binary = fmt != "ascii";
            have_format = true;
        } else if (key == "element") {
            long long count = -1;
            ls >> element >> count;
            if (count < 0 || count > (1LL << 31)) bad("bad element line \"" + line + "\"");
            if (element == "camera" || element == "range_grid") bad("PCL-specific element \"" + element + "\" is not supported");
            if (element == "vertex") {
                if (have_vertex) bad("two vertex elements");
                have_vertex = true;
                vertex_count = count;
            }
        } else if (key == "property") {
            if (element.empty()) bad("property before any element");
            std::string type, name;
            ls >> type;
            if (element != "vertex") continue;
            if (type == "list") bad("list property in the vertex element");
            ls >> name;
            if (name.empty()) bad("property without a name");
            const int size = ply_type_size(type);
            if (size == 0) bad("unknown property type \"" + type + "\"");
            vertex_bytes += size;
            ++vertex_values;
            const bool byte = type == "uchar" || type == "uint8";
            if (name == "x" || name == "y" || name == "z") ++xyz;
            if (byte && (name == "red" || name == "diffuse_red")) ++red;
            if (byte && (name == "blue" || name == "diffuse_blue") && ++blue > red) bad("vertex blue without red");
            if (byte && name == "alpha" && red == 0) bad("vertex alpha without red");
        } else if (key == "obj_info") {
            std::string what;
            ls >> what;
            if (what == "num_cols" || what == "num_rows") bad("obj_info " + what + " is not supported");
        } else if (key != "comment" && !key.empty()) {
            bad("unknown header line \"" + key + "\"");
        }
    }
    if (!ended) bad("no end_header");
    if (!have_format) bad("no format line");
    if (!have_vertex) bad("no vertex element");
    if (xyz < 3) bad("vertex element lacks x, y or z");
    // PCL allocates every vertex before reading: a short file must not claim billions.
    f.clear();
    f.seekg(0, std::ios::end);
    const long long body = static_cast<long long>(f.tellg()) - static_cast<long long>(header_bytes);
    const long long min_record = binary ? vertex_bytes : 2 * vertex_values;
    if (vertex_count > 0 && (body < 0 || vertex_count > (body + 1) / min_record))
        bad("data shorter than the " + std::to_string(vertex_count) + " vertices the header declares");
}

}  // namespace

// PCL reports failure by return code, sometimes by exception; either becomes our ReadError.
template <class Load>
SourcePoints load_with_pcl(const std::string& path, const char* format, const char* what, Load load) {
    quiet_pcl();
    pcl::PCLPointCloud2 cloud;
    int rc = -1;
    try {
        rc = load(cloud);
    } catch (const std::exception& e) {
        throw ReadError(path + ": not a readable " + what + " file (" + e.what() + ")");
    }
    if (rc < 0) throw ReadError(path + ": not a readable " + what + " file (bad header or truncated data)");
    return convert(cloud, path, format);
}

SourcePoints read_pcd(const std::string& path) {
    check_pcd_header(path);
    return load_with_pcl(path, "pcd", "PCD", [&](pcl::PCLPointCloud2& c) { return pcl::io::loadPCDFile(path, c); });
}

SourcePoints read_ply(const std::string& path) {
    check_ply_header(path);
    return load_with_pcl(path, "ply", "PLY", [&](pcl::PCLPointCloud2& c) { return pcl::io::loadPLYFile(path, c); });
}

}  // namespace terrain::io_detail
