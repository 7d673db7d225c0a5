// Spherical harmonics: orthonormality, sign convention, closed forms of the tangent-sphere
// and |cos| functions, projection round trips, rotation.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "dirclust/sh.h"

using namespace dirclust;

namespace {
// Legendre polynomial P_l(x) by recurrence.
double legendre(int l, double x) {
    double p0 = 1, p1 = x;
    if (l == 0) return 1;
    for (int k = 2; k <= l; ++k) {
        const double p2 = ((2 * k - 1) * x * p1 - (k - 1) * p0) / k;
        p0 = p1;
        p1 = p2;
    }
    return p1;
}
}  // namespace

TEST(Sh, OrthonormalByQuadrature) {
    // The quadrature of degree 2L integrates products Y_i Y_j (degree <= 2L) exactly, so
    // the Gram matrix is the identity up to rounding (~1e-13 accumulated over ~300 nodes).
    for (int order : {2, 8, 16}) {
        ShQuadrature q(2 * order);
        const int n = shCount(order);
        std::vector<double> gram(static_cast<size_t>(n * n), 0.0), y(static_cast<size_t>(n));
        for (size_t k = 0; k < q.size(); ++k) {
            shEvaluate(order, q.direction(k), y.data());
            for (int i = 0; i < n; ++i)
                for (int j = 0; j < n; ++j) gram[size_t(i * n + j)] += q.weight(k) * y[size_t(i)] * y[size_t(j)];
        }
        for (int i = 0; i < n; ++i)
            for (int j = 0; j < n; ++j)
                ASSERT_NEAR(gram[size_t(i * n + j)], i == j ? 1.0 : 0.0, 1e-10) << "order " << order << " i " << i << " j " << j;
    }
}

TEST(Sh, LowOrdersUnrolledAgreeBitForBitWithTheRecurrence) {
    // Orders 0-2 are unrolled (sh.cpp) with the recurrence's own operations; order 3 runs the
    // recurrence, whose first nine values are the same terms: equal, not merely close.
    for (int k = 0; k < 2000; ++k) {
        const double t = std::acos(1 - 2 * (k + 0.5) / 2000), p = 2.399963229728653 * k;  // golden-angle spiral
        const Vec3 w{std::sin(t) * std::cos(p), std::sin(t) * std::sin(p), std::cos(t)};
        double full[16], low[9];
        float fullF[16], lowF[9];
        shEvaluate(3, w, full);
        shEvaluate(3, w, fullF);
        for (int order = 0; order <= 2; ++order) {
            shEvaluate(order, w, low);
            shEvaluate(order, w, lowF);
            for (int i = 0; i < shCount(order); ++i) {
                ASSERT_EQ(low[i], full[i]) << "order " << order << " index " << i << " direction " << k;
                ASSERT_EQ(lowF[i], fullF[i]) << "order " << order << " index " << i << " direction " << k;
            }
        }
    }
}

TEST(Sh, SignConventionNoCondonShortley) {
    // Documented in sh.h: Y_1,-1 ∝ +y, Y_10 ∝ +z, Y_11 ∝ +x, and Y_22 ∝ +(x²−y²).
    double y[9];
    const double c1 = std::sqrt(3 / (4 * kPi));
    shEvaluate(2, {1, 0, 0}, y);
    EXPECT_NEAR(y[shIndex(1, 1)], c1, 1e-14);
    EXPECT_NEAR(y[shIndex(2, 2)], std::sqrt(15 / (16 * kPi)), 1e-14);
    shEvaluate(2, {0, 1, 0}, y);
    EXPECT_NEAR(y[shIndex(1, -1)], c1, 1e-14);
    shEvaluate(2, {0, 0, 1}, y);
    EXPECT_NEAR(y[shIndex(1, 0)], c1, 1e-14);
    EXPECT_NEAR(y[0], 0.5 / std::sqrt(kPi), 1e-14);
    // Y_2,-2 = √(15/4π)·xy at (1,1,0)/√2 → √(15/4π)/2
    const double s = 1 / std::sqrt(2.0);
    shEvaluate(2, {s, s, 0}, y);
    EXPECT_NEAR(y[shIndex(2, -2)], std::sqrt(15 / (4 * kPi)) * 0.5, 1e-14);
}

TEST(Sh, AdditionTheorem) {
    // Σ_m Y_lm(a) Y_lm(b) = (2l+1)/(4π) P_l(a·b): checks every normalisation constant.
    const Vec3 a = normalize(Vec3{0.3, -0.5, 0.8}), b = normalize(Vec3{-0.7, 0.2, 0.1});
    std::vector<double> ya(size_t(shCount(16))), yb(size_t(shCount(16)));
    shEvaluate(16, a, ya.data());
    shEvaluate(16, b, yb.data());
    for (int l = 0; l <= 16; ++l) {
        double s = 0;
        for (int m = -l; m <= l; ++m) s += ya[size_t(shIndex(l, m))] * yb[size_t(shIndex(l, m))];
        EXPECT_NEAR(s, (2 * l + 1) / (4 * kPi) * legendre(l, dot(a, b)), 1e-12) << "l " << l;
    }
}

TEST(Sh, TangentSphereCoefficientsClosedForm) {
    EXPECT_NEAR(tangentSphereCoefficient(0), kPi, 1e-15);
    EXPECT_NEAR(tangentSphereCoefficient(1), 2 * kPi / 3, 1e-15);
    EXPECT_NEAR(tangentSphereCoefficient(2), kPi / 4, 1e-15);
    EXPECT_NEAR(tangentSphereCoefficient(3), 0, 1e-15);
    EXPECT_NEAR(tangentSphereCoefficient(4), -kPi / 24, 1e-15);
    EXPECT_NEAR(tangentSphereCoefficient(6), kPi / 64, 1e-15);
    // Â_l = 2π ∫₀¹ x P_l(x) dx by composite Simpson with 2000 intervals: the integrand is a
    // polynomial of degree l+1 <= 17, so the error (h⁴·max|f⁗|/180, |f⁗| < 17⁴·2) is < 1e-9.
    for (int l = 0; l <= 16; ++l) {
        const int intervals = 2000;
        const double h = 1.0 / intervals;
        double s = 0;
        for (int k = 0; k <= intervals; ++k) {
            const double x = k * h;
            const double w = (k == 0 || k == intervals) ? 1 : (k % 2 ? 4 : 2);
            s += w * x * legendre(l, x);
        }
        EXPECT_NEAR(tangentSphereCoefficient(l), 2 * kPi * s * h / 3, 1e-9) << "l " << l;
    }
}

TEST(Sh, TangentSphereProjectionMatchesClosedForm) {
    // Numerical projection of T_n(ω) onto SH must equal Â_l Y_lm(n). T is only C0 at the
    // horizon, so a fine quadrature (degree 400) converges to ~1e-5.
    const Vec3 n = normalize(Vec3{0.2, 0.4, -0.9});
    const int order = 6;
    ShQuadrature q(400);
    std::vector<double> projected(size_t(shCount(order))), closed(size_t(shCount(order)), 0.0);
    shProject(order, q, [&](const Vec3& w) { return std::max(0.0, dot(n, w)); }, projected.data());
    shAddTangentSphere(order, n, 1.0, closed.data());
    for (int i = 0; i < shCount(order); ++i) EXPECT_NEAR(projected[size_t(i)], closed[size_t(i)], 2e-4) << i;
    // |n·ω| has coefficients 2Â_l for even l and 0 for odd l.
    std::vector<double> absProj(size_t(shCount(order))), y(size_t(shCount(order)));
    shProject(order, q, [&](const Vec3& w) { return std::abs(dot(n, w)); }, absProj.data());
    shEvaluate(order, n, y.data());
    for (int l = 0; l <= order; ++l)
        for (int m = -l; m <= l; ++m)
            EXPECT_NEAR(absProj[size_t(shIndex(l, m))], absCosineCoefficient(l) * y[size_t(shIndex(l, m))], 2e-4);
}

TEST(Sh, ProjectionEvaluationRoundTrip) {
    // A band-limited function is reproduced exactly by projection then evaluation.
    const int order = 5;
    std::vector<double> c(size_t(shCount(order)));
    for (int i = 0; i < shCount(order); ++i) c[size_t(i)] = std::sin(1.7 * i + 0.3);
    ShQuadrature q(2 * order);
    std::vector<double> back(size_t(shCount(order)));
    shProject(order, q, [&](const Vec3& w) { return shEvalSum(order, c.data(), w); }, back.data());
    for (int i = 0; i < shCount(order); ++i) EXPECT_NEAR(back[size_t(i)], c[size_t(i)], 1e-12);
}

TEST(Sh, ClampedCosineOvershootAtOrder2) {
    // docs/how-it-works.md: at L = 2 the clamped cosine overshoots by ~6% at the peak and is ~+6% of
    // the peak in the opposite direction; this is what clamping at 0 has to handle.
    std::vector<double> c(9, 0.0);
    shAddTangentSphere(2, {0, 0, 1}, 1.0, c.data());
    const double peak = shEvalSum(2, c.data(), {0, 0, 1});
    const double back = shEvalSum(2, c.data(), {0, 0, -1});
    EXPECT_NEAR(peak, 1.0 + 1.0 / 16, 1e-12);  // 1/4 + 1/2 + 5/16 = 17/16
    EXPECT_NEAR(back, 1.0 / 16, 1e-12);        // 1/4 − 1/2 + 5/16
}

TEST(Sh, RotationInvariance) {
    // Rotating the coefficients of T_n must give the coefficients of T_{Mn}, and rotation
    // preserves the per-band norm.
    const double a = 0.7, b = -0.4;
    const double Rz[9] = {std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1};
    const double Rx[9] = {1, 0, 0, 0, std::cos(b), -std::sin(b), 0, std::sin(b), std::cos(b)};
    double M[9];
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            M[i * 3 + j] = 0;
            for (int k = 0; k < 3; ++k) M[i * 3 + j] += Rz[i * 3 + k] * Rx[k * 3 + j];
        }
    const int order = 8;
    const Vec3 n = normalize(Vec3{0.1, 0.8, 0.3});
    const Vec3 Mn{M[0] * n.x + M[1] * n.y + M[2] * n.z, M[3] * n.x + M[4] * n.y + M[5] * n.z,
                  M[6] * n.x + M[7] * n.y + M[8] * n.z};
    std::vector<double> c(size_t(shCount(order)), 0.0), cr(size_t(shCount(order))), expected(size_t(shCount(order)), 0.0);
    shAddTangentSphere(order, n, 1.0, c.data());
    shAddTangentSphere(order, Mn, 1.0, expected.data());
    ShRotation rot(order, M);
    rot.apply(c.data(), cr.data());
    for (int i = 0; i < shCount(order); ++i) EXPECT_NEAR(cr[size_t(i)], expected[size_t(i)], 1e-11) << i;
}

TEST(Sh, WindowsDampHighBands) {
    for (ShWindow w : {ShWindow::Hanning, ShWindow::Lanczos}) {
        EXPECT_DOUBLE_EQ(shWindowFactor(w, 0, 4), 1.0);
        for (int l = 1; l <= 4; ++l) {
            EXPECT_LT(shWindowFactor(w, l, 4), shWindowFactor(w, l - 1, 4));
            EXPECT_GT(shWindowFactor(w, l, 4), 0.0);
        }
    }
}
