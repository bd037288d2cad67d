// Triangulation of the repository's real terrain, after ingest.
#include <gtest/gtest.h>

#include <fstream>

#include "terrain/ingest/ingest.h"
#include "terrain/triangulate/delaunay.h"
#include "tests/triangulate/tin_checks.h"

using namespace terrain;

namespace {
const std::string kData = TERRAIN_TEST_DATA;
const std::string kSamples = TERRAIN_SAMPLES;

// Nodata post positions (lon, lat) of luxembourg.asc, read from its text.
std::vector<Vec3> nodata_posts(const std::string& path) {
    std::ifstream f(path);
    std::string key;
    double ncols = 0, nrows = 0, xll = 0, yll = 0, cell = 0, nodata = 0, v = 0;
    for (int i = 0; i < 6; ++i) {
        f >> key >> v;
        for (char& c : key) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
        if (key == "ncols") ncols = v;
        if (key == "nrows") nrows = v;
        if (key == "xllcorner") xll = v;
        if (key == "yllcorner") yll = v;
        if (key == "cellsize") cell = v;
        if (key == "nodata_value") nodata = v;
    }
    std::vector<Vec3> out;
    for (int r = 0; r < nrows; ++r)
        for (int c = 0; c < ncols; ++c) {
            f >> v;
            if (v == nodata) out.push_back({xll + (c + 0.5) * cell, yll + (nrows - r - 0.5) * cell, 0});
        }
    return out;
}

// trinidad.nc names neither CRS nor unit: WGS 84 lon/lat, heights in feet (PROVENANCE).
IngestOptions trinidad_options() {
    IngestOptions o;
    o.crs = "EPSG:4326";
    o.z_units = "ft";
    return o;
}

size_t nodata_posts_covered(const Mesh& m, const std::vector<Vec3>& posts_enu) {
    size_t covered = 0;
    for (const Vec3& p : posts_enu)
        for (const Triangle& t : m.triangles)
            if (test::strictly_inside(m.positions[t[0]], m.positions[t[1]], m.positions[t[2]], p, 1e-3)) {
                ++covered;
                break;
            }
    return covered;
}
}  // namespace

TEST(TriangulateLuxembourg, NodataHolesAreNotBridged) {
    const IngestResult r = ingest(kSamples + "/terra_elev_luxembourg.tif");
    ASSERT_GT(r.counts.nodata, 0u);
    TriangulateOptions opt;
    opt.post_spacing = r.post_spacing_m;
    opt.max_edge_factor = 3;
    TriangulateStats st;
    const Mesh m = triangulate(r.enu, opt, &st);
    const size_t unused = test::check_tin(m, r.enu, 400);
    EXPECT_EQ(unused, st.unused_vertices);
    EXPECT_LE(test::max_edge_xy(m), 3 * r.post_spacing_m);
    EXPECT_GT(st.dropped_long_triangles, 0u);  // the country outline is concave
    EXPECT_LT(unused, r.enu.size() / 100);

    // Nodata posts, in the same ENU frame (height does not matter at this scale: < 1 m of 600 m).
    std::vector<Vec3> holes;
    for (const Vec3& g : nodata_posts(kData + "/luxembourg.asc")) holes.push_back(r.frame.forward({g.x, g.y, r.frame.h0()}));
    ASSERT_EQ(holes.size(), r.counts.nodata);
    // A factor just above the cell diagonal (1.19 x the larger side) keeps only half-cells between
    // three data posts, so no nodata post may lie inside any triangle.
    opt.max_edge_factor = 1.25;
    EXPECT_EQ(nodata_posts_covered(triangulate(r.enu, opt), holes), 0u);
    // Without the rule the convex hull covers nodata posts: the check above has teeth.
    opt.max_edge_factor = 0;
    EXPECT_GT(nodata_posts_covered(triangulate(r.enu, opt), holes), 100u);
}

TEST(TriangulateTrinidad, CropOfTheFullDem) {
    // Read all 2.9 M samples, keep a 300 x 300 post window around Blanca Peak, ingest and triangulate it.
    SourcePoints src = read_points(kData + "/trinidad.nc");
    ASSERT_EQ(src.points.size(), 2883601u);
    std::vector<Vec3> crop;
    for (const Vec3& p : src.points)
        if (p.x > -105.611 && p.x < -105.361 && p.y > 37.452 && p.y < 37.702) crop.push_back(p);
    src.points = std::move(crop);
    EXPECT_EQ(src.points.size(), 300u * 300u);  // as samples/blanca.asc, cut from this file
    const IngestResult r = ingest_points(std::move(src), trinidad_options(), "trinidad.nc");
    TriangulateOptions opt;
    opt.post_spacing = r.post_spacing_m;
    TriangulateStats st;
    const Mesh m = triangulate(r.enu, opt, &st);
    EXPECT_EQ(test::check_tin(m, r.enu, 300), 0u);
    EXPECT_EQ(st.unused_vertices, 0u);
    // 2 per cell, plus at most a sliver per boundary post where a row of constant latitude bows
    // inwards in the tangent plane.
    EXPECT_GE(m.triangles.size(), 2u * 299 * 299);
    EXPECT_LE(m.triangles.size(), 2u * 299 * 299 + 4 * 300);
    EXPECT_LE(test::max_edge_xy(m), 3 * r.post_spacing_m);
}

TEST(TriangulateHaystack, LidarCloud) {
    const IngestResult r = ingest(kSamples + "/Haystack_Rock.las");
    TriangulateStats st;
    const Mesh m = triangulate(r.enu, {}, &st);
    const size_t unused = test::check_tin(m, r.enu, 400);
    EXPECT_EQ(unused, st.unused_vertices);
    EXPECT_EQ(st.points, r.enu.size());
    EXPECT_EQ(st.delaunay_triangles, m.triangles.size() + st.dropped_long_triangles);
    EXPECT_LT(unused, r.enu.size() / 100);
    EXPECT_LT(st.dropped_long_triangles, st.delaunay_triangles / 10);
    EXPECT_GT(m.triangles.size(), r.enu.size());  // about 2 per point
}
