// Raster posts triangulated cell by cell (TriangulateOptions::grid_cells) against the general
// Delaunay triangulation of the same points: every grid triangle has an empty circumcircle, so it
// must be one of the general algorithm's triangles; the two may differ only at the outline.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <set>

#include "terrain/ingest/ingest.h"
#include "terrain/triangulate/delaunay.h"
#include "tests/triangulate/tin_checks.h"

using namespace terrain;

namespace {
const std::string kData = TERRAIN_TEST_DATA;
const std::string kSamples = TERRAIN_SAMPLES;

// Same triangle whatever its first corner.
Triangle canonical(Triangle t) {
    std::rotate(t.begin(), std::min_element(t.begin(), t.end()), t.end());
    return t;
}

std::set<Triangle> triangle_set(const Mesh& m) {
    std::set<Triangle> s;
    for (const Triangle& t : m.triangles) s.insert(canonical(t));
    return s;
}

TriangulateOptions grid_options(const IngestResult& r, double factor) {
    TriangulateOptions o;
    o.max_edge_factor = factor;
    o.post_spacing = r.post_spacing_m;
    o.grid_width = r.raster_width;
    o.grid_cells = &r.raster_cells;
    return o;
}

// w x h posts with spacing (sx, sy), row r shifted east by shear * r, random heights.
struct SyntheticGrid {
    std::vector<Vec3> pts;
    std::vector<uint32_t> cells;
    int width;
};
SyntheticGrid synthetic(int w, int h, double sx, double sy, double shear, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> z(0, 50);
    SyntheticGrid g{{}, {}, w};
    for (int r = 0; r < h; ++r)
        for (int c = 0; c < w; ++c) {
            g.pts.push_back({c * sx + shear * r, -r * sy, z(rng)});  // rows run south, as in a north-up raster
            g.cells.push_back(static_cast<uint32_t>(r * w + c));
        }
    return g;
}
}  // namespace

TEST(TriangulateGrid, BlancaIsTheDelaunayTinInsideTheOutline) {
    const IngestResult r = ingest(kSamples + "/blanca.asc");
    ASSERT_EQ(r.raster_cells.size(), 300u * 300u);
    TriangulateStats st;
    const Mesh grid = triangulate(r.enu, grid_options(r, 3), &st);
    EXPECT_EQ(st.method, "grid");
    EXPECT_EQ(grid.triangles.size(), 2u * 299 * 299);  // no nodata: every cell, two triangles
    EXPECT_EQ(st.dropped_long_triangles, 0u);
    EXPECT_EQ(test::check_tin(grid, r.enu, 500), 0u);

    TriangulateOptions general = grid_options(r, 0);
    general.grid_cells = nullptr;
    TriangulateStats gst;
    const Mesh full = triangulate(r.enu, general, &gst);
    EXPECT_EQ(gst.method, "delaunay");
    const std::set<Triangle> all = triangle_set(full);
    for (const Triangle& t : grid.triangles) EXPECT_TRUE(all.count(canonical(t))) << t[0] << " " << t[1] << " " << t[2];
    // What only the general TIN has are hull slivers: triangles with all corners on the outline.
    auto on_outline = [&](uint32_t v) {
        const uint32_t c = r.raster_cells[v] % 300, row = r.raster_cells[v] / 300;
        return c == 0 || c == 299 || row == 0 || row == 299;
    };
    const std::set<Triangle> mine = triangle_set(grid);
    size_t extra = 0;
    for (const Triangle& t : all)
        if (!mine.count(t)) {
            ++extra;
            EXPECT_TRUE(on_outline(t[0]) && on_outline(t[1]) && on_outline(t[2]));
        }
    EXPECT_EQ(extra, full.triangles.size() - grid.triangles.size());
}

TEST(TriangulateGrid, NodataCellsStayHoles) {
    const IngestResult r = ingest(kSamples + "/terra_elev_luxembourg.tif");
    ASSERT_GT(r.counts.nodata, 0u);
    ASSERT_EQ(r.raster_cells.size(), r.enu.size());
    TriangulateStats st;
    const Mesh grid = triangulate(r.enu, grid_options(r, 3), &st);
    EXPECT_EQ(st.method, "grid");
    test::check_tin(grid, r.enu, 400);
    // A cell with a nodata corner keeps at most the one triangle of its three data posts, so no
    // triangle spans more than one cell and none can cover a nodata post.
    EXPECT_LE(test::max_edge_xy(grid), 1.5 * r.post_spacing_m);
    // Every grid triangle is Delaunay, so the general TIN without the hole rule contains it.
    TriangulateOptions general = grid_options(r, 0);
    general.grid_cells = nullptr;
    const std::set<Triangle> all = triangle_set(triangulate(r.enu, general));
    size_t missing = 0;
    for (const Triangle& t : grid.triangles) missing += all.count(canonical(t)) ? 0 : 1;
    EXPECT_EQ(missing, 0u);
}

TEST(TriangulateGrid, RegularGridWithRandomHeights) {
    for (unsigned seed : {1u, 2u}) {
        const SyntheticGrid g = synthetic(40, 30, 10, 7, 0, seed);
        TriangulateOptions o;
        o.post_spacing = 10;
        o.grid_width = g.width;
        o.grid_cells = &g.cells;
        TriangulateStats st;
        const Mesh m = triangulate(g.pts, o, &st);
        EXPECT_EQ(st.method, "grid");
        EXPECT_EQ(m.triangles.size(), 2u * 39 * 29);
        EXPECT_EQ(test::check_tin(m, g.pts, 300, seed), 0u);
    }
}

TEST(TriangulateGrid, HoleRuleAppliesToCells) {
    // Square cells of 1 m: every triangle has a diagonal of 1.41 m, longer than 1.3 x the spacing.
    const SyntheticGrid g = synthetic(10, 10, 1, 1, 0, 3);
    TriangulateOptions o;
    o.post_spacing = 1;
    o.max_edge_factor = 1.3;
    o.grid_width = g.width;
    o.grid_cells = &g.cells;
    TriangulateStats st;
    const Mesh m = triangulate(g.pts, o, &st);
    EXPECT_EQ(st.method, "grid");
    EXPECT_EQ(m.triangles.size(), 0u);
    EXPECT_EQ(st.dropped_long_triangles, 2u * 9 * 9);
}

TEST(TriangulateGrid, ShearedOrInvalidGridsTakeTheGeneralPath) {
    // Rows shifted by 3 cells each: the cells are thin parallelograms and the edges between rows
    // are not locally Delaunay, so the grid is not the Delaunay TIN.
    const SyntheticGrid sheared = synthetic(20, 20, 1, 0.25, 3, 4);  // binary-exact: columns stay exactly collinear
    TriangulateOptions o;
    o.max_edge_factor = 0;
    o.grid_width = sheared.width;
    o.grid_cells = &sheared.cells;
    TriangulateStats st;
    const Mesh m = triangulate(sheared.pts, o, &st);
    EXPECT_EQ(st.method, "delaunay");
    EXPECT_EQ(test::check_tin(m, sheared.pts, 300), 0u);

    // Two points claiming one cell.
    SyntheticGrid dup = synthetic(5, 5, 1, 1, 0, 5);
    dup.cells[7] = dup.cells[8];
    o.grid_width = dup.width;
    o.grid_cells = &dup.cells;
    triangulate(dup.pts, o, &st);
    EXPECT_EQ(st.method, "delaunay");

    // Rows out of order: cells fold over each other.
    SyntheticGrid folded = synthetic(5, 6, 1, 1, 0, 6);
    std::swap(folded.cells[5 * 2 + 1], folded.cells[5 * 4 + 1]);
    o.grid_width = folded.width;
    o.grid_cells = &folded.cells;
    triangulate(folded.pts, o, &st);
    EXPECT_EQ(st.method, "delaunay");
}
