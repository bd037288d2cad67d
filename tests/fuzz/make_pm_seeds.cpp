// Writes the seed corpus of the progressive-mesh loader (tests/fuzz/corpus/pm/): small real meshes
// (a 7x7 block of tests/data/luxembourg.asc as a terrain TIN, the start of cgal_cow.off as a general
// surface), partly collapsed and partly re-expanded so the files hold a non-trivial forest and cut.
// Usage: make_pm_seeds <output dir>   (target make_pm_seeds, not built by default)
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>

#include "terrain/mesh/mesh_io.h"
#include "terrain/pm/progressive_mesh.h"

using namespace terrain;

static Mesh luxembourg_block(int n) {
    std::ifstream in(TERRAIN_TEST_DATA "/luxembourg.asc");
    std::string key;
    double value, cell = 0;
    int ncols = 0;
    for (int i = 0; i < 6 && in >> key >> value; ++i) {
        if (key == "ncols") ncols = int(value);
        if (key == "cellsize") cell = value;
    }
    Mesh m;
    for (int r = 0; r < n; ++r)
        for (int c = 0; c < ncols; ++c) {
            in >> value;
            if (c < n) m.positions.push_back({c * cell, -r * cell, value});
        }
    for (int r = 0; r + 1 < n; ++r)
        for (int c = 0; c + 1 < n; ++c) {
            const uint32_t a = r * n + c, b = a + 1, d = a + n, e = d + 1;  // rows go south: keep xy CCW
            m.triangles.push_back({a, d, b});
            m.triangles.push_back({b, d, e});
        }
    return m;
}

// Collapses legal edges until `count` collapses were made, then expands every `expand_every`-th.
static void coarsen(ProgressiveMesh& pm, int count, int expand_every) {
    std::vector<uint32_t> made;
    for (bool progress = true; progress && int(made.size()) < count;) {
        progress = false;
        for (uint32_t t = 0; t < pm.original().triangles.size() && int(made.size()) < count; ++t) {
            if (!pm.is_alive(t)) continue;
            const auto c = pm.current_triangle(t);
            const uint32_t id = pm.collapse(c[0], c[1]);
            if (id != kNone) made.push_back(id), progress = true;
        }
    }
    for (size_t i = made.size(); i-- > 0;)
        if (expand_every && i % expand_every == 0) pm.expand(made[i]);
}

int main(int argc, char** argv) {
    if (argc != 2) {
        std::cerr << "usage: make_pm_seeds <output dir>\n";
        return 2;
    }
    const std::string dir = argv[1];
    ProgressiveMesh lux(luxembourg_block(7), SurfaceKind::terrain);
    lux.save(dir + "/valid-luxembourg-7x7-original.tlpm");
    coarsen(lux, 20, 3);
    lux.save(dir + "/valid-luxembourg-7x7-cut.tlpm");
    ProgressiveMesh cow(read_off(dir + "/../mesh/valid-cow.off"), SurfaceKind::general);
    coarsen(cow, 25, 4);
    cow.save(dir + "/valid-cow-cut.tlpm");
    std::cout << "wrote 3 seeds to " << dir << "\n";
}
