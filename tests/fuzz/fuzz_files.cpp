// Harnesses of the file parsers (see fuzz_targets.h). The readers take a path, so the bytes go
// through an in-memory file; the invariants below are what the rest of the pipeline relies on.
#include <sys/mman.h>
#include <unistd.h>
#include <zlib.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <optional>
#include <vector>

#include "api/problem.h"
#include "api/upload_probe.h"
#include "terrain/io/point_source.h"
#include "terrain/io/readers.h"
#include "terrain/mesh/mesh_io.h"
#include "terrain/pm/progressive_mesh.h"
#include "tests/fuzz/fuzz_targets.h"

namespace terrain::fuzz {

namespace {

int memfd(const char* name) {
    const int fd = memfd_create(name, 0);
    if (fd < 0) throw Violation(std::string("memfd_create failed: ") + std::strerror(errno));
    return fd;
}

std::string write_fd(int fd, const uint8_t* data, size_t size) {
    if (ftruncate(fd, 0) != 0) throw Violation("ftruncate failed");
    for (size_t done = 0; done < size;) {
        const ssize_t n = pwrite(fd, data + done, size - done, static_cast<off_t>(done));
        if (n <= 0) throw Violation("pwrite failed");
        done += static_cast<size_t>(n);
    }
    return "/proc/self/fd/" + std::to_string(fd);
}

void require(bool ok, const std::string& what) {
    if (!ok) throw Violation(what);
}

bool finite(const Vec3& p) { return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z); }

// The upload probe answers 400/415 before anything is stored, so it may only reject what the
// reader would reject too: a file the reader turns into points must pass the probe.
void probe_must_accept(const std::string& path, const char* format) {
    try {
        api::probe_upload(path, format);
    } catch (const api::ApiError& e) {
        throw Violation(std::string("the reader accepts this ") + format + " file but the upload probe rejects it: " + e.what());
    }
}

}  // namespace

std::string as_file(const uint8_t* data, size_t size) {
    static const int fd = memfd("fuzz-input");
    return write_fd(fd, data, size);
}

int las(const uint8_t* data, size_t size) {
    const std::string path = as_file(data, size);
    SourcePoints s;
    try {
        s = io_detail::read_las(path);
    } catch (const ReadError&) {
        return 0;
    }
    require(s.points.size() == s.declared_points, "LAS: point count differs from the header's");
    for (const Vec3& p : s.points) require(finite(p), "LAS: non-finite point accepted");
    require(std::isfinite(s.z_to_metres) && s.z_to_metres > 0, "LAS: bad z unit factor");
    if (!s.points.empty()) probe_must_accept(path, "las");
    return 1;
}

int xyz(const uint8_t* data, size_t size) {
    const std::string path = as_file(data, size);
    SourcePoints s;
    try {
        s = io_detail::read_xyz(path);
    } catch (const ReadError&) {
        return 0;
    }
    for (const Vec3& p : s.points) require(finite(p), "XYZ: non-finite point accepted");
    require(s.declared_points == s.points.size(), "XYZ: declared count differs");
    // The probe looks at the first five lines only; a file with points in its first five lines
    // must pass it.
    size_t lines = 0;
    for (size_t i = 0; i < size && i < 64 * 1024; ++i) lines += data[i] == '\n';
    if (s.points.size() >= 1 && lines < 5) probe_must_accept(path, "xyz");
    return 1;
}

int mesh(const uint8_t* data, size_t size) {
    const std::string path = as_file(data, size);
    auto starts = [&](const char* magic) { return size >= std::strlen(magic) && std::memcmp(data, magic, std::strlen(magic)) == 0; };
    Mesh m;
    try {
        if (starts("ply")) m = read_ply(path);
        else if (starts("OFF")) m = read_off(path);
        else m = read_obj(path);
    } catch (const MeshFormatError&) {
        return 0;
    }
    for (const Vec3& p : m.positions) require(finite(p), "mesh: non-finite vertex accepted");
    for (const Triangle& t : m.triangles)
        for (uint32_t c : t) require(c < m.positions.size(), "mesh: triangle index out of range");
    return 1;
}

int pm(const uint8_t* data, size_t size) {
    // The file ends in a CRC-32 of everything before it; a mutated input would almost never get past
    // it, so the harness rewrites the checksum and the loader's structural checks are what is fuzzed.
    std::vector<uint8_t> bytes(data, data + size);
    if (bytes.size() >= 8) {
        const uint32_t crc = uint32_t(crc32(0L, bytes.data(), uInt(bytes.size() - 4)));
        std::memcpy(bytes.data() + bytes.size() - 4, &crc, 4);
    }
    const std::string path = as_file(bytes.data(), bytes.size());
    std::optional<ProgressiveMesh> loaded;
    try {
        loaded.emplace(ProgressiveMesh::load(path));
    } catch (const std::runtime_error&) {
        return 0;
    }
    ProgressiveMesh& p = *loaded;
    // The file is a complete description: saving what was loaded writes the same records in the
    // forest order save() uses (the same size: a loaded forest has no dead nodes; a version-1 file
    // comes back as version 2, 8 bytes more per node), the loader takes that back with the same
    // cut, and saving again gives the same bytes.
    static const int out_fd = memfd("fuzz-output");
    auto saved = [&](const ProgressiveMesh& m) {
        const std::string out = write_fd(out_fd, nullptr, 0);
        m.save(out);
        std::ifstream in(out, std::ios::binary);
        return std::make_pair(out, std::vector<uint8_t>((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>()));
    };
    const auto [out, again] = saved(p);
    uint32_t version = 0;
    std::memcpy(&version, bytes.data() + 4, 4);  // the loader accepted it: at least a header
    const size_t grown = version == 1 ? 8 * p.node_count() : 0;
    require(again.size() == bytes.size() + grown, "PM: save(load(file)) is not the size of the file");
    const ProgressiveMesh back = ProgressiveMesh::load(out);
    require(saved(back).second == again, "PM: save(load(save(load(file)))) differs from save(load(file))");
    auto cut_by_leaves = [](const ProgressiveMesh& m) {
        std::vector<std::array<uint32_t, 3>> ts;
        for (uint32_t t = 0; t < m.original().triangles.size(); ++t)
            if (m.is_alive(t)) {
                const auto c = m.current_triangle(t);
                ts.push_back({m.node(c[0]).position_leaf, m.node(c[1]).position_leaf, m.node(c[2]).position_leaf});
            } else {
                ts.push_back({kNone, kNone, kNone});
            }
        return ts;
    };
    require(cut_by_leaves(back) == cut_by_leaves(p), "PM: the saved and reloaded cut differs");
    // Every cut the loader accepts must stay usable: refine everything, then coarsen it back.
    const Mesh& o = p.original();
    if (!o.positions.empty() && o.positions.size() <= 4096) {
        XYBox all{INFINITY, INFINITY, -INFINITY, -INFINITY};
        for (const Vec3& v : o.positions)
            all = {std::min(all.min_x, v.x), std::min(all.min_y, v.y), std::max(all.max_x, v.x), std::max(all.max_y, v.y)};
        // A forest whose records contradict each other in a way load() cannot see must be reported
        // as CorruptForest (the service then drops the mesh), never crash or loop.
        try {
            p.refine(all, 0);
            const Mesh fine = p.current_mesh();
            require(validate_manifold(fine).empty(), "PM: refining a loaded mesh broke the manifold");
            p.coarsen(all, 1e300);
            require(validate_manifold(p.current_mesh()).empty(), "PM: coarsening a loaded mesh broke the manifold");
        } catch (const CorruptForest&) {
            return 0;
        }
    }
    return 1;
}

}  // namespace terrain::fuzz
