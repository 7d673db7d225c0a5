// The point-to-polygon form factor against closed forms, integrated over
// the receiving rectangle with a fine midpoint rule.
#include <gtest/gtest.h>

#include "dirclust/form_factor.h"

using namespace dirclust;

namespace {
// Average over an a×b receiver (z = 0, normal +z) of the point form factor to `poly`,
// by the midpoint rule on n×n cells.
double averageOverReceiver(double a, double b, const Vec3* poly, int count, int n, Vec3 normal = {0, 0, 1}) {
    double s = 0;
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) s += pointToPolygonFormFactor({(i + 0.5) / n * a, (j + 0.5) / n * b, 0}, normal, poly, count);
    return s / (n * n);
}
}  // namespace

TEST(FormFactor, ClosedFormValues) {
    EXPECT_NEAR(parallelRectanglesFormFactor(1, 1, 1), 0.19982, 1e-5);
    EXPECT_NEAR(perpendicularRectanglesFormFactor(1, 1, 1), 0.20004, 1e-5);
    // Disks: equal radii at distance = radius: (X − √(X²−4))/2 with X = 3.
    EXPECT_NEAR(coaxialDisksFormFactor(1, 1, 1), 0.5 * (3 - std::sqrt(5.0)), 1e-12);
}

TEST(FormFactor, ParallelRectanglesByContourIntegral) {
    // The integrand is smooth over the receiver but varies on the scale of the distance c,
    // so the midpoint rule error is O((h/c)²)/24 with cell size h: with n = 128 cells per
    // side and c >= 0.25 (h/c <= 1/16) it is below 1e-4 relative.
    for (double c : {0.25, 1.0, 4.0}) {
        const double a = 1, b = 2;
        const Vec3 poly[4] = {{0, 0, c}, {a, 0, c}, {a, b, c}, {0, b, c}};
        EXPECT_NEAR(averageOverReceiver(a, b, poly, 4, 128), parallelRectanglesFormFactor(a, b, c),
                    1e-4 * parallelRectanglesFormFactor(a, b, c)) << "c " << c;
    }
}

TEST(FormFactor, PerpendicularRectanglesByContourIntegral) {
    // Receiver w×l in z = 0 (x in [0,w], y in [0,l]), emitter in x = 0 with height h. The
    // point factor is bounded (→ 1/2 at the shared edge) but has a log-singular derivative
    // there, so the midpoint rule converges like O(log n / n²): 128² cells give ~2e-4.
    for (double h : {0.5, 1.0, 3.0}) {
        const double w = 1, l = 1;
        const Vec3 poly[4] = {{0, 0, 0}, {0, l, 0}, {0, l, h}, {0, 0, h}};
        EXPECT_NEAR(averageOverReceiver(w, l, poly, 4, 128), perpendicularRectanglesFormFactor(w, h, l),
                    1e-3 * perpendicularRectanglesFormFactor(w, h, l)) << "h " << h;
    }
}

TEST(FormFactor, ClippingKeepsItBounded) {
    // A polygon straddling the receiving point's tangent plane, and one touching it: the
    // visible part is clipped, so the factor stays in [0, 1].
    const Vec3 poly[4] = {{-1, -1, -1}, {1, -1, -1}, {1, 1, 1}, {-1, 1, 1}};
    const double f = pointToPolygonFormFactor({0, 0, 0}, {0, 0, 1}, poly, 4);
    EXPECT_GT(f, 0);
    EXPECT_LE(f, 1);
    // An infinite-looking plane just above the point: the hemisphere is covered, F → 1.
    const Vec3 big[4] = {{-1e4, -1e4, 1e-3}, {1e4, -1e4, 1e-3}, {1e4, 1e4, 1e-3}, {-1e4, 1e4, 1e-3}};
    EXPECT_NEAR(pointToPolygonFormFactor({0, 0, 0}, {0, 0, 1}, big, 4), 1.0, 1e-6);
    // Behind the point: nothing.
    const Vec3 behind[3] = {{0, 0, -1}, {1, 0, -1}, {0, 1, -1}};
    EXPECT_EQ(pointToPolygonFormFactor({0, 0, 0}, {0, 0, 1}, behind, 3), 0.0);
}
