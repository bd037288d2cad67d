#include <gtest/gtest.h>

#include <cmath>

#include "terrain/error/hausdorff.h"
#include "terrain/error/vertical_error.h"

using namespace terrain;

namespace {

// (n+1) x (n+1) posts on [0,n]^2 with heights z(x, y); cells split along the main diagonal
// (x+y increasing) or the anti-diagonal.
Mesh grid(int n, bool anti, double (*z)(double, double)) {
    Mesh m;
    for (int y = 0; y <= n; ++y)
        for (int x = 0; x <= n; ++x) m.positions.push_back({double(x), double(y), z(x, y)});
    auto id = [&](int x, int y) { return uint32_t(y * (n + 1) + x); };
    for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x) {
            if (!anti) {
                m.triangles.push_back({id(x, y), id(x + 1, y), id(x + 1, y + 1)});
                m.triangles.push_back({id(x, y), id(x + 1, y + 1), id(x, y + 1)});
            } else {
                m.triangles.push_back({id(x, y), id(x + 1, y), id(x, y + 1)});
                m.triangles.push_back({id(x + 1, y), id(x + 1, y + 1), id(x, y + 1)});
            }
        }
    return m;
}

// The four corners of [0,2]^2 split along the main diagonal, heights taken from `from`.
Mesh corners(const Mesh& from) {
    Mesh s;
    s.positions = {from.positions[0], from.positions[2], from.positions[8], from.positions[6]};
    s.triangles = {{0, 1, 2}, {0, 2, 3}};
    return s;
}

}  // namespace

TEST(VerticalError, BumpOverATiltedPlane) {
    // Posts on the plane z = 0.5x + 0.25y except the centre, raised by h. The simplified mesh (the
    // corners) is that plane, so dz = h at the centre and 0 at the other 8 posts; the original edges
    // through the centre end on the simplified diagonal, so there is no proper crossing.
    const double h = 0.8;
    const Mesh o = grid(2, false, [](double x, double y) { return 0.5 * x + 0.25 * y + (x == 1 && y == 1 ? 0.8 : 0.0); });
    const VerticalError e = vertical_error(o, corners(o));
    EXPECT_EQ(e.posts, 9u);
    EXPECT_EQ(e.crossings, 0u);
    EXPECT_NEAR(e.max, h, 1e-14);
    EXPECT_NEAR(e.max_at_posts, h, 1e-14);
    EXPECT_NEAR(e.rms_at_posts, h / 3, 1e-14);
    EXPECT_NEAR(e.max_at.x, 1, 0);
    EXPECT_EQ(e.posts_outside, 0u);
    EXPECT_EQ(e.flipped_triangles, 0u);

    // The plane itself against its corners: zero everywhere.
    const Mesh flat = grid(2, false, [](double x, double y) { return 0.5 * x + 0.25 * y; });
    EXPECT_NEAR(vertical_error(flat, corners(flat)).max, 0, 1e-14);
}

TEST(VerticalError, MaxAtAnEdgeCrossingNotAtAPost) {
    // Anti-diagonal cells; posts z(1,0) = z(2,1) = 1, z(0,1) = z(1,2) = 1, z(2,0) = z(0,2) = 2, rest 0.
    // Simplified: the corners, split along the main diagonal: lower right plane z = x - y, upper
    // left z = y - x, both 0 on the diagonal. Every post is exact (e.g. (1,0): 1 - 0 = 1), but the
    // anti-diagonals (1,0)-(0,1) and (2,1)-(1,2) cross the simplified diagonal at (0.5,0.5) and
    // (1.5,1.5), where the original is 1 and the simplified 0.
    const Mesh o = grid(2, true, [](double x, double y) { return std::abs(x - y); });
    ASSERT_EQ(validate_manifold(o), "");
    const VerticalError e = vertical_error(o, corners(o));
    EXPECT_EQ(e.posts, 9u);
    EXPECT_NEAR(e.max_at_posts, 0, 1e-14);
    EXPECT_EQ(e.crossings, 2u);
    EXPECT_NEAR(e.max, 1, 1e-14);
    EXPECT_NEAR(e.rms, std::sqrt(2.0 / 11.0), 1e-14);
    EXPECT_NEAR(e.max_at.x + e.max_at.y, e.max_at.x < 1 ? 1.0 : 3.0, 1e-12);
    EXPECT_NEAR(e.max_at.x, e.max_at.y, 1e-12);
    // The vertical error bounds the 3D distance from above.
    const HausdorffResult h = hausdorff(o, corners(o));
    EXPECT_LE(h.hausdorff, e.max + 1e-12);
    EXPECT_GT(h.hausdorff, 0.5);
}

TEST(VerticalError, CountsPostsOutsideAndFlippedTriangles) {
    const Mesh o = grid(2, false, [](double, double) { return 0.0; });
    Mesh half = corners(o);
    half.triangles.pop_back();  // lower-right triangle only: (0,1), (0,2), (1,2) are outside
    const VerticalError e = vertical_error(o, half);
    EXPECT_EQ(e.posts_outside, 3u);
    EXPECT_EQ(e.posts, 6u);

    Mesh flipped = corners(o);
    std::swap(flipped.triangles[1][1], flipped.triangles[1][2]);
    EXPECT_EQ(vertical_error(o, flipped).flipped_triangles, 1u);

    EXPECT_THROW(vertical_error(Mesh{}, o), std::invalid_argument);
}

// A post outside the simplified mesh by no more than border_tolerance_xy(original) (1e-3 of the
// median original border edge) is measured on the nearest triangle's plane, extended; one farther
// out is counted outside. Original: grid(2) on z = x + 2y with post (1, 0) pushed out to -y.
TEST(VerticalError, PostsJustOutsideTheBorderAreMeasuredOnTheExtendedPlane) {
    for (const double out : {0.9e-3, 1.1e-3}) {
        Mesh o = grid(2, false, [](double x, double y) { return x + 2 * y; });
        o.positions[1].y = -out;
        o.positions[1].z = 0.5;  // the plane has 1 - 2 out there
        ASSERT_DOUBLE_EQ(border_tolerance_xy(o), 1e-3);
        Mesh s = corners(o);
        s.positions[0].z = 0, s.positions[1].z = 2, s.positions[2].z = 6, s.positions[3].z = 4;  // z = x + 2y
        const VerticalError e = vertical_error(o, s);
        if (out < 1e-3) {
            EXPECT_EQ(e.posts_outside, 0u);
            EXPECT_EQ(e.posts, 9u);
            EXPECT_NEAR(e.max_at_posts, 0.5 - 2 * out, 1e-12);  // |0.5 - (1 - 2 out)|
        } else {
            EXPECT_EQ(e.posts_outside, 1u);
            EXPECT_EQ(e.posts, 8u);
            EXPECT_NEAR(e.max_at_posts, 0, 1e-12);
        }
    }
}
