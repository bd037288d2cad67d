#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <map>
#include <random>
#include <set>

#include "terrain/mesh/mesh.h"
#include "terrain/mesh/mesh_io.h"

using namespace terrain;

TEST(Mesh, ValidateDetectsDuplicateAndFlippedFaces) {
    Mesh m;
    m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}};
    m.triangles = {{0, 1, 2}, {1, 3, 2}};
    EXPECT_EQ(validate_manifold(m), "");
    EXPECT_EQ(euler_characteristic(m), 1);
    EXPECT_EQ(count_non_ccw_xy(m), 0u);

    Mesh dup = m;
    dup.triangles.push_back({2, 0, 1});
    EXPECT_NE(validate_manifold(dup).find("duplicate"), std::string::npos);

    Mesh flipped = m;
    flipped.triangles[1] = {1, 2, 3};  // same edge 1->2 used twice, and clockwise in xy
    EXPECT_NE(validate_manifold(flipped), "");
    EXPECT_EQ(count_non_ccw_xy(flipped), 1u);
}

TEST(Mesh, CowIsClosedManifoldOfGenusZero) {
    const Mesh cow = read_mesh(TERRAIN_TEST_DATA "/cgal_cow.off");
    EXPECT_EQ(cow.vertex_count(), 2904u);
    EXPECT_EQ(cow.face_count(), 5804u);
    EXPECT_EQ(validate_manifold(cow), "");
    EXPECT_EQ(euler_characteristic(cow), 2);
}

TEST(Mesh, CompactDropsUnusedVertices) {
    Mesh m;
    m.positions = {{9, 9, 9}, {0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    m.triangles = {{1, 2, 3}};
    const Mesh c = compact(m);
    ASSERT_EQ(c.vertex_count(), 3u);
    EXPECT_EQ(c.triangles[0], (Triangle{0, 1, 2}));
    EXPECT_EQ(c.positions[0].x, 0.0);
}

namespace {

// The straightforward in-order scan with hash sets that validate_manifold() must agree with,
// message for message (it sorts instead, for speed).
std::string validate_by_scan(const Mesh& mesh) {
    const size_t n = mesh.positions.size();
    std::set<std::array<uint32_t, 3>> faces;
    std::set<std::pair<uint32_t, uint32_t>> directed;
    for (size_t f = 0; f < mesh.triangles.size(); ++f) {
        const Triangle& t = mesh.triangles[f];
        for (uint32_t v : t)
            if (v >= n) return "triangle " + std::to_string(f) + " has vertex index out of range";
        if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) return "triangle " + std::to_string(f) + " repeats a vertex";
        Triangle s = t;
        std::sort(s.begin(), s.end());
        if (!faces.insert(s).second)
            return "duplicate face " + std::to_string(s[0]) + "," + std::to_string(s[1]) + "," + std::to_string(s[2]);
        for (int i = 0; i < 3; ++i)
            if (!directed.insert({t[i], t[(i + 1) % 3]}).second)
                return "directed edge " + std::to_string(t[i]) + "->" + std::to_string(t[(i + 1) % 3]) +
                       " used twice (non-manifold or inconsistent orientation)";
    }
    return {};
}

}  // namespace

// Property: on the cow with 1-3 random defects (a face repeated in another rotation, a flipped
// face, an index out of range, a repeated vertex, a face reusing a directed edge), at random
// places, the sorting validator names the same first problem as an in-order scan.
TEST(Mesh, ValidateNamesTheFirstProblemAsAnInOrderScanWould) {
    const Mesh cow = read_mesh(TERRAIN_TEST_DATA "/cgal_cow.off");
    std::mt19937 rng(20261214);
    std::map<std::string, int> kinds;
    for (int round = 0; round < 300; ++round) {
        Mesh m = cow;
        const int defects = 1 + int(rng() % 3);
        for (int d = 0; d < defects; ++d) {
            const size_t f = rng() % m.triangles.size(), g = rng() % m.triangles.size();
            Triangle& t = m.triangles[f];
            switch (rng() % 5) {
                case 0: m.triangles[g] = {t[1], t[2], t[0]}; break;
                case 1: std::swap(t[0], t[1]); break;
                case 2: t[rng() % 3] = uint32_t(m.positions.size() + rng() % 3); break;
                case 3: t[2] = t[0]; break;
                case 4: m.triangles[g] = {t[0], t[1], uint32_t(rng() % m.positions.size())}; break;
            }
        }
        const std::string want = validate_by_scan(m);
        ASSERT_EQ(validate_manifold(m), want) << "round " << round;
        for (const char* kind : {"out of range", "repeats a vertex", "duplicate face", "used twice"})
            if (want.find(kind) != std::string::npos) ++kinds[kind];
    }
    EXPECT_EQ(validate_manifold(cow), "");
    EXPECT_EQ(kinds.size(), 4u) << "the defects should reach every kind of message";
}

// border_successors against its definition (a directed edge whose reverse no triangle holds; the
// highest head where a pinched vertex has several), on the closed bunny and on grids with random
// triangles dropped: holes, pinched vertices and split borders.
static std::vector<uint32_t> border_successors_by_definition(const Mesh& m) {
    std::set<std::pair<uint32_t, uint32_t>> edges;
    for (const Triangle& t : m.triangles)
        for (int k = 0; k < 3; ++k) edges.insert({t[k], t[(k + 1) % 3]});
    std::vector<uint32_t> next(m.positions.size(), UINT32_MAX);
    for (const auto& [a, b] : edges)
        if (!edges.count({b, a}) && (next[a] == UINT32_MAX || b > next[a])) next[a] = b;
    return next;
}

TEST(Mesh, BorderSuccessorsFollowTheHalfEdgesWithoutTwin) {
    const Mesh bunny = read_mesh(TERRAIN_TEST_DATA "/bunny.off");  // closed: no border at all
    const std::vector<uint32_t> none = border_successors(bunny);
    EXPECT_EQ(none, border_successors_by_definition(bunny));
    EXPECT_EQ(std::count(none.begin(), none.end(), UINT32_MAX), long(bunny.vertex_count()));

    std::mt19937 rng(11);
    for (int round = 0; round < 20; ++round) {
        const int n = 12;
        Mesh grid;
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i) grid.positions.push_back({double(i), double(j), 0});
        for (int j = 0; j + 1 < n; ++j)
            for (int i = 0; i + 1 < n; ++i) {
                const uint32_t a = j * n + i, b = a + 1, c = a + n, d = c + 1;
                std::array<Triangle, 2> two = rng() % 2 ? std::array<Triangle, 2>{{{a, b, d}, {a, d, c}}}
                                                        : std::array<Triangle, 2>{{{a, b, c}, {b, d, c}}};
                for (const Triangle& t : two)
                    if (rng() % 100 >= 15) grid.triangles.push_back(t);
            }
        const std::vector<uint32_t> got = border_successors(grid);
        const std::vector<uint32_t> want = border_successors_by_definition(grid);
        ASSERT_EQ(got, want) << "round " << round;
        if (round == 0) {  // the dropped triangles leave pinched vertices: several border edges leave one vertex
            std::map<uint32_t, int> out;
            std::set<std::pair<uint32_t, uint32_t>> edges;
            for (const Triangle& t : grid.triangles)
                for (int k = 0; k < 3; ++k) edges.insert({t[k], t[(k + 1) % 3]});
            for (const auto& [a, b] : edges) out[a] += !edges.count({b, a});
            EXPECT_GT(std::count_if(out.begin(), out.end(), [](const auto& e) { return e.second > 1; }), 0);
        }
    }
}
