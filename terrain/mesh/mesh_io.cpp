#include "terrain/mesh/mesh_io.h"

#include <algorithm>
#include <cstring>
#include <fstream>
#include <sstream>

namespace terrain {

static MeshFormatError fail(const std::string& path, const std::string& what) {
    return MeshFormatError(path + ": " + what);
}

static std::string lower_extension(const std::string& path) {
    const size_t dot = path.find_last_of('.');
    std::string ext = dot == std::string::npos ? "" : path.substr(dot + 1);
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    return ext;
}

// Adds polygon `poly` as a triangle fan, checking every index against the vertex count.
static void add_polygon(Mesh& mesh, const std::vector<long long>& poly, const std::string& path) {
    if (poly.size() < 3) throw fail(path, "face with fewer than 3 vertices");
    for (long long v : poly)
        if (v < 0 || v >= (long long)mesh.positions.size()) throw fail(path, "face index out of range");
    for (size_t i = 1; i + 1 < poly.size(); ++i)
        mesh.triangles.push_back({uint32_t(poly[0]), uint32_t(poly[i]), uint32_t(poly[i + 1])});
}

static void check_finite(const Vec3& p, const std::string& path) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
        throw fail(path, "non-finite vertex coordinate");
}

Mesh read_mesh(const std::string& path) {
    const std::string ext = lower_extension(path);
    if (ext == "off") return read_off(path);
    if (ext == "ply") return read_ply(path);
    if (ext == "obj") return read_obj(path);
    throw fail(path, "unknown mesh format '." + ext + "' (expected .off, .ply or .obj)");
}

// OFF: "OFF" then "nv nf ne", vertices, faces "k i0 .. ik-1". Comments start with '#'.
Mesh read_off(const std::string& path) {
    std::ifstream in(path);
    if (!in) throw fail(path, "cannot open");
    std::stringstream text;
    std::string line;
    long long text_bytes = 0;
    while (std::getline(in, line)) {
        const size_t hash = line.find('#');
        if (hash != std::string::npos) line.resize(hash);
        text << line << '\n';
        text_bytes += (long long)line.size() + 1;
    }
    std::string magic;
    text >> magic;
    if (magic != "OFF") throw fail(path, "missing OFF signature");
    long long nv = -1, nf = -1, ne = 0;
    if (!(text >> nv >> nf >> ne) || nv < 0 || nf < 0) throw fail(path, "bad OFF counts");
    if (nv > (1LL << 31) || nf > (1LL << 31)) throw fail(path, "OFF counts too large");
    // Every vertex takes at least 6 characters ("0 0 0\n"), every face 8 ("3 0 1 2\n"): counts the
    // text cannot hold are refused before anything is allocated for them.
    if (nv * 6 + nf * 8 > text_bytes)
        throw fail(path, "OFF header declares " + std::to_string(nv) + " vertices and " + std::to_string(nf) +
                             " faces, more than the file's " + std::to_string(text_bytes) + " bytes can hold");
    Mesh mesh;
    mesh.positions.resize(size_t(nv));
    for (auto& p : mesh.positions) {
        if (!(text >> p.x >> p.y >> p.z)) throw fail(path, "truncated vertex list");
        check_finite(p, path);
    }
    std::vector<long long> poly;
    for (long long f = 0; f < nf; ++f) {
        long long k = 0;
        if (!(text >> k) || k < 3 || k > 1000) throw fail(path, "bad face record");
        poly.resize(size_t(k));
        for (auto& v : poly)
            if (!(text >> v)) throw fail(path, "truncated face list");
        std::getline(text, line);  // optional colour
        add_polygon(mesh, poly, path);
    }
    return mesh;
}

Mesh read_obj(const std::string& path) {
    std::ifstream in(path);
    if (!in) throw fail(path, "cannot open");
    Mesh mesh;
    std::string line;
    std::vector<long long> poly;
    while (std::getline(in, line)) {
        std::istringstream ls(line);
        std::string tag;
        ls >> tag;
        if (tag == "v") {
            Vec3 p;
            if (!(ls >> p.x >> p.y >> p.z)) throw fail(path, "bad vertex line");
            check_finite(p, path);
            mesh.positions.push_back(p);
        } else if (tag == "f") {
            poly.clear();
            std::string corner;
            while (ls >> corner) {
                long long v = 0;
                try {
                    v = std::stoll(corner.substr(0, corner.find('/')));
                } catch (const std::exception&) {
                    throw fail(path, "bad face corner '" + corner + "'");
                }
                poly.push_back(v < 0 ? (long long)mesh.positions.size() + v : v - 1);  // OBJ is 1-based
            }
            add_polygon(mesh, poly, path);
        }
    }
    return mesh;
}

namespace {

enum class PlyType { i8, u8, i16, u16, i32, u32, f32, f64 };

PlyType ply_type(const std::string& s, const std::string& path) {
    if (s == "char" || s == "int8") return PlyType::i8;
    if (s == "uchar" || s == "uint8") return PlyType::u8;
    if (s == "short" || s == "int16") return PlyType::i16;
    if (s == "ushort" || s == "uint16") return PlyType::u16;
    if (s == "int" || s == "int32") return PlyType::i32;
    if (s == "uint" || s == "uint32") return PlyType::u32;
    if (s == "float" || s == "float32") return PlyType::f32;
    if (s == "double" || s == "float64") return PlyType::f64;
    throw fail(path, "unknown PLY property type '" + s + "'");
}

size_t ply_size(PlyType t) {
    switch (t) {
        case PlyType::i8: case PlyType::u8: return 1;
        case PlyType::i16: case PlyType::u16: return 2;
        case PlyType::i32: case PlyType::u32: case PlyType::f32: return 4;
        case PlyType::f64: return 8;
    }
    return 0;
}

struct PlyProperty {
    std::string name;
    PlyType type = PlyType::f32;
    bool is_list = false;
    PlyType count_type = PlyType::u8;
};

struct PlyElement {
    std::string name;
    long long count = 0;
    std::vector<PlyProperty> props;
};

struct PlyHeader {
    std::string format;
    std::vector<PlyElement> elements;
    std::vector<std::string> comments;
};

PlyHeader parse_ply_header(std::istream& in, const std::string& path) {
    std::string line;
    if (!std::getline(in, line) || line.rfind("ply", 0) != 0) throw fail(path, "missing PLY signature");
    PlyHeader h;
    while (std::getline(in, line)) {
        if (!line.empty() && line.back() == '\r') line.pop_back();
        std::istringstream ls(line);
        std::string tag;
        ls >> tag;
        if (tag == "format") {
            ls >> h.format;
        } else if (tag == "comment") {
            h.comments.push_back(line.size() > 8 ? line.substr(8) : "");
        } else if (tag == "element") {
            PlyElement e;
            if (!(ls >> e.name >> e.count) || e.count < 0) throw fail(path, "bad PLY element line");
            h.elements.push_back(e);
        } else if (tag == "property") {
            if (h.elements.empty()) throw fail(path, "PLY property before any element");
            PlyProperty p;
            std::string type;
            ls >> type;
            if (type == "list") {
                std::string ct, it;
                ls >> ct >> it >> p.name;
                p.is_list = true;
                p.count_type = ply_type(ct, path);
                p.type = ply_type(it, path);
            } else {
                p.type = ply_type(type, path);
                ls >> p.name;
            }
            h.elements.back().props.push_back(p);
        } else if (tag == "end_header") {
            return h;
        }
    }
    throw fail(path, "PLY header has no end_header");
}

double read_binary(std::istream& in, PlyType t, const std::string& path) {
    unsigned char buf[8];
    if (!in.read(reinterpret_cast<char*>(buf), std::streamsize(ply_size(t)))) throw fail(path, "truncated PLY body");
    switch (t) {
        case PlyType::i8: { int8_t v; std::memcpy(&v, buf, 1); return v; }
        case PlyType::u8: return buf[0];
        case PlyType::i16: { int16_t v; std::memcpy(&v, buf, 2); return v; }
        case PlyType::u16: { uint16_t v; std::memcpy(&v, buf, 2); return v; }
        case PlyType::i32: { int32_t v; std::memcpy(&v, buf, 4); return v; }
        case PlyType::u32: { uint32_t v; std::memcpy(&v, buf, 4); return v; }
        case PlyType::f32: { float v; std::memcpy(&v, buf, 4); return v; }
        case PlyType::f64: { double v; std::memcpy(&v, buf, 8); return v; }
    }
    return 0;
}

}  // namespace

std::vector<std::string> read_ply_comments(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw fail(path, "cannot open");
    return parse_ply_header(in, path).comments;
}

Mesh read_ply(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw fail(path, "cannot open");
    in.seekg(0, std::ios::end);
    const long long file_size = (long long)in.tellg();
    in.seekg(0);
    const PlyHeader h = parse_ply_header(in, path);
    const bool ascii = h.format == "ascii";
    if (!ascii && h.format != "binary_little_endian")
        throw fail(path, "unsupported PLY format '" + h.format + "' (ascii or binary_little_endian)");

    auto read_value = [&](PlyType t) -> double {
        if (!ascii) return read_binary(in, t, path);
        double v;
        if (!(in >> v)) throw fail(path, "truncated PLY body");
        return v;
    };

    Mesh mesh;
    std::vector<long long> poly;
    for (const PlyElement& e : h.elements) {
        const bool is_vertex = e.name == "vertex", is_face = e.name == "face";
        if (e.count > (1LL << 31)) throw fail(path, "PLY element count too large");
        if (e.props.empty()) {
            if (is_vertex && e.count > 0) throw fail(path, "PLY vertex element has no properties");
            continue;  // nothing stored per element
        }
        // Every element with a property takes at least one byte (binary) or two characters (ASCII).
        if (e.count > file_size) throw fail(path, "PLY element '" + e.name + "' count " + std::to_string(e.count) +
                                                        " exceeds the file size (" + std::to_string(file_size) + " bytes)");
        if (is_vertex) mesh.positions.reserve(size_t(e.count));
        for (long long i = 0; i < e.count; ++i) {
            Vec3 p;
            for (const PlyProperty& prop : e.props) {
                if (prop.is_list) {
                    const double k = read_value(prop.count_type);
                    if (!(k >= 0 && k <= 1000)) throw fail(path, "bad PLY list length");  // NaN too
                    poly.resize(size_t(k));
                    const bool indices = is_face && (prop.name == "vertex_indices" || prop.name == "vertex_index");
                    for (auto& v : poly) {
                        const double d = read_value(prop.type);
                        if (!indices) continue;  // other lists (texture coordinates...) are skipped
                        // Converting an out-of-range double to an integer is undefined: range-check first.
                        if (!(d >= 0 && d < 4294967296.0)) throw fail(path, "face index out of range");
                        v = (long long)d;
                    }
                    if (indices) add_polygon(mesh, poly, path);
                } else {
                    const double v = read_value(prop.type);
                    if (prop.name == "x") p.x = v;
                    else if (prop.name == "y") p.y = v;
                    else if (prop.name == "z") p.z = v;
                }
            }
            if (is_vertex) {
                check_finite(p, path);
                mesh.positions.push_back(p);
            }
        }
        // Faces may only refer to vertices already read; PLY puts vertices first in practice.
    }
    return mesh;
}

void write_ply(const std::string& path, const Mesh& mesh, const std::vector<std::string>& comments) {
    std::ofstream out(path, std::ios::binary);
    if (!out) throw MeshFormatError(path + ": cannot open for writing");
    out << "ply\nformat binary_little_endian 1.0\n";
    for (const std::string& c : comments) out << "comment " << c << '\n';
    out << "element vertex " << mesh.positions.size() << "\n"
        << "property double x\nproperty double y\nproperty double z\n"
        << "element face " << mesh.triangles.size() << "\n"
        << "property list uchar uint vertex_indices\nend_header\n";
    static_assert(sizeof(Vec3) == 24, "Vec3 is written as three doubles");
    out.write(reinterpret_cast<const char*>(mesh.positions.data()), std::streamsize(mesh.positions.size() * sizeof(Vec3)));
    std::vector<char> buf(mesh.triangles.size() * 13);
    char* w = buf.data();
    for (const Triangle& t : mesh.triangles) {
        *w++ = 3;
        std::memcpy(w, t.data(), 12);
        w += 12;
    }
    out.write(buf.data(), std::streamsize(buf.size()));
    if (!out) throw MeshFormatError(path + ": write failed");
}

}  // namespace terrain
