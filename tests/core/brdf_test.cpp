// BRDFs of brdf.h: reciprocity, energy conservation, the Lambertian limit of Phong, and
// the sampling routines against their pdfs.
#include "dirclust/brdf.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "support/sampling.h"

using namespace dirclust;

namespace {

using test::Uniform;
using test::uniformSphere;

Material lambertian(double rho) {
    Material m;
    m.diffuse = Rgb(rho);
    return m;
}

Material phong(double kd, double ks, double exponent, bool twoSided = false) {
    Material m;
    m.model = BrdfModel::Phong;
    m.diffuse = Rgb(kd);
    m.specular = Rgb(ks);
    m.exponent = exponent;
    m.twoSided = twoSided;
    return m;
}

// Incoming direction at `thetaDeg` from n in the plane of n and t.
Vec3 atAngle(const Vec3& n, const Vec3& t, double thetaDeg) {
    const double a = thetaDeg * kPi / 180;
    return normalize(n * std::cos(a) + t * std::sin(a));
}

const Vec3 kNormal = normalize(Vec3{0.3, -0.2, 0.9});

}  // namespace

TEST(Brdf, Reciprocity) {
    Uniform u(12345);
    const std::vector<Material> materials = {lambertian(0.7), phong(0.2, 0.7, 1),
                                             phong(0.1, 0.8, 40), phong(0.0, 1.0, 1000, true)};
    for (const Material& m : materials)
        for (int i = 0; i < 2000; ++i) {
            const Vec3 wi = uniformSphere(u), wo = uniformSphere(u);
            const Rgb a = brdfEval(m, kNormal, wi, wo), b = brdfEval(m, kNormal, wo, wi);
            for (int c = 0; c < 3; ++c)
                EXPECT_NEAR(a[c], b[c], 1e-12 * std::max(1.0, std::abs(a[c])))
                    << "exponent " << m.exponent << " sample " << i;
        }
}

TEST(Brdf, SidesOneAndTwoSided) {
    const Vec3 up = kNormal, down = -kNormal;
    Vec3 t, b;
    orthonormalBasis(kNormal, t, b);
    const Vec3 wi = atAngle(up, t, 30), wo = atAngle(up, -t, 30);
    const Vec3 wiBack = atAngle(down, t, 30), woBack = atAngle(down, -t, 30);
    const Material one = phong(0.3, 0.6, 20), two = phong(0.3, 0.6, 20, true);
    EXPECT_GT(brdfEval(one, kNormal, wi, wo).r, 0);
    EXPECT_EQ(brdfEval(one, kNormal, wiBack, woBack).r, 0);  // back of a one-sided surface
    EXPECT_EQ(brdfEval(two, kNormal, wi, woBack).r, 0);      // no transmission
    // A two-sided surface seen from the back behaves as if its normal were flipped.
    const double front = brdfEval(one, kNormal, wi, wo).r;
    EXPECT_NEAR(brdfEval(two, kNormal, wiBack, woBack).r, front, 1e-12 * front);
    EXPECT_NEAR(brdfEval(two, kNormal, wiBack, woBack).r, brdfEval(two, down, wiBack, woBack).r,
                1e-12 * front);
    EXPECT_EQ(brdfPdf(one, kNormal, woBack, wiBack), 0);
    EXPECT_GT(brdfPdf(two, kNormal, woBack, wiBack), 0);
    EXPECT_EQ(directionalAlbedo(one, kNormal, wiBack, 100).r, 0);
    EXPECT_NEAR(directionalAlbedo(two, kNormal, wiBack, 4000).r,
                directionalAlbedo(one, kNormal, wi, 4000).r, 1e-12);
}

TEST(Brdf, PhongValueOnTheMirrorDirection) {
    Vec3 t, b;
    orthonormalBasis(kNormal, t, b);
    const Vec3 wi = atAngle(kNormal, t, 40), mirror = atAngle(kNormal, -t, 40);
    const double e = 25;
    const Rgb f = brdfEval(phong(0.2, 0.5, e), kNormal, wi, mirror);
    EXPECT_NEAR(f.g, 0.2 / kPi + 0.5 * (e + 2) / (2 * kPi), 1e-12);
}

TEST(Brdf, PhongWithoutSpecularIsLambertian) {
    Uniform u(12345);
    const Material l = lambertian(0.6), p = phong(0.6, 0.0, 30);
    for (int i = 0; i < 500; ++i) {
        const Vec3 wi = uniformSphere(u), wo = uniformSphere(u);
        EXPECT_DOUBLE_EQ(brdfEval(l, kNormal, wi, wo).r, brdfEval(p, kNormal, wi, wo).r) << i;
        EXPECT_DOUBLE_EQ(brdfPdf(l, kNormal, wo, wi), brdfPdf(p, kNormal, wo, wi)) << i;
        const double a = u(), b = u(), c = u();
        const BrdfSample sl = sampleBrdf(l, kNormal, wo, a, b, c);
        const BrdfSample sp = sampleBrdf(p, kNormal, wo, a, b, c);
        EXPECT_EQ(sl.wi, sp.wi) << i;
        EXPECT_DOUBLE_EQ(sl.weight.r, sp.weight.r) << i;
        if (dot(wi, kNormal) > 0) {
            EXPECT_DOUBLE_EQ(directionalAlbedo(l, kNormal, wi, 64).r, directionalAlbedo(p, kNormal, wi, 64).r) << i;
        }
    }
    EXPECT_DOUBLE_EQ(directionalAlbedo(l, kNormal, kNormal, 1).r, 0.6);
}

// directionalAlbedo's error bound (brdf.h): at most k_s·(e+2)/(e+1)·2/cells, because the
// s-integrand has total variation <= 2 and the midpoint rule errs by at most
// variation/cells. With k_d + k_s = 1, albedo <= 1 must then hold within that bound at every
// angle, and at normal incidence albedo = k_d + k_s exactly.
TEST(Brdf, DirectionalAlbedoAtMostOne) {
    const int cells = 20000;
    Vec3 t, b;
    orthonormalBasis(kNormal, t, b);
    for (double kd : {0.0, 0.3})
        for (double e : {1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0}) {
            const Material m = phong(kd, 1 - kd, e);
            const double bound = (1 - kd) * (e + 2) / (e + 1) * 2.0 / cells;
            EXPECT_NEAR(directionalAlbedo(m, kNormal, kNormal, cells).r, 1.0, bound) << "e " << e;
            double previous = 2;
            for (int deg = 0; deg <= 89; ++deg) {
                const double albedo =
                    directionalAlbedo(m, kNormal, atAngle(kNormal, t, deg), cells).r;
                EXPECT_LE(albedo, 1.0 + bound) << "exponent " << e << " angle " << deg;
                EXPECT_GT(albedo, kd) << "exponent " << e << " angle " << deg;
                // Not required by physics, but true of this lobe: grazing loses more of it.
                EXPECT_LE(albedo, previous + 2 * bound) << "exponent " << e << " angle " << deg;
                previous = albedo;
            }
        }
}

// The albedo quadrature against an independent estimate: E[f·cos/pdf] over directions drawn
// by sampleBrdf. This holds only if sampleBrdf draws from brdfPdf and both agree with
// brdfEval, so it checks all three; the tolerance is 4 computed standard errors plus the
// quadrature bound.
TEST(Brdf, SamplingEstimatesTheAlbedo) {
    Uniform u(12345);
    Vec3 t, b;
    orthonormalBasis(kNormal, t, b);
    for (double e : {1.0, 30.0, 1000.0})
        for (double deg : {0.0, 45.0, 80.0}) {
            const Material m = phong(0.25, 0.7, e);
            const Vec3 wo = atAngle(kNormal, t, deg);
            const int n = 100000;
            double sum = 0, sum2 = 0;
            for (int i = 0; i < n; ++i) {
                const BrdfSample s = sampleBrdf(m, kNormal, wo, u(), u(), u());
                if (s.pdf > 0) {
                    EXPECT_NEAR(s.pdf, brdfPdf(m, kNormal, wo, s.wi), 1e-9 * s.pdf);
                    EXPECT_NEAR(std::sqrt(lengthSquared(s.wi)), 1.0, 1e-12);
                }
                sum += s.weight.r;
                sum2 += s.weight.r * s.weight.r;
            }
            const double mean = sum / n;
            const double se = std::sqrt(std::max(0.0, sum2 / n - mean * mean) / (n - 1));
            // Reciprocity lets the albedo for incoming wo be compared with the outgoing integral.
            const double albedo = directionalAlbedo(m, kNormal, wo, 20000).r;
            EXPECT_NEAR(mean, albedo, 4 * se + 3 * 0.7 / 20000)
                << "exponent " << e << " angle " << deg;
            EXPECT_LT(se, 0.01) << "exponent " << e << " angle " << deg;
        }
}

// ∫ brdfPdf dω over the sphere, by the midpoint rule in (t, φ) about the mirror axis with
// cos α = 1 − 2t⁴, which puts cells where a lobe of exponent up to 1000 lives
// (1 − cos α ~ 1/e). For these cell counts the Phong term's midpoint error is below 1e-6
// (h²/24·max|g''|) and the clamped cosine term, Lipschitz with a kink along the horizon,
// errs by O(h²) per kinked cell, about 1e-5 in all; 1e-4 is the tolerance. Exponent 0 makes
// the lobe a uniform cap that jumps at cos α = 0, where the rule errs by up to the jump times
// the width of one cell there (dμ = 8t³/nt at t = 2^(-1/4)), which is added.
TEST(Brdf, SamplingPdfIntegratesToOne) {
    Vec3 t, b;
    orthonormalBasis(kNormal, t, b);
    const int nt = 2000, nphi = 256;
    for (double kd : {0.0, 0.4, 1.0})
        for (double e : {0.0, 1.0, 10.0, 100.0, 1000.0})
            for (double deg : {0.0, 60.0, 89.0}) {
                const Material m = phong(kd, 1 - kd, e);
                const Vec3 wo = atAngle(kNormal, t, deg);
                const Vec3 axis = reflect(wo, kNormal);
                Vec3 a1, a2;
                orthonormalBasis(axis, a1, a2);
                double integral = 0;
                for (int i = 0; i < nt; ++i) {
                    const double s = (i + 0.5) / nt;
                    const double mu = 1 - 2 * s * s * s * s;
                    const double dmu = 8 * s * s * s / nt;
                    const double sinA = std::sqrt(std::max(0.0, 1 - mu * mu));
                    for (int j = 0; j < nphi; ++j) {
                        const double phi = 2 * kPi * (j + 0.5) / nphi;
                        const Vec3 w =
                            axis * mu + a1 * (sinA * std::cos(phi)) + a2 * (sinA * std::sin(phi));
                        integral += brdfPdf(m, kNormal, wo, w) * dmu * (2 * kPi / nphi);
                    }
                }
                const double jump = e == 0 ? (1 - kd) * 8 * std::pow(0.5, 0.75) / nt : 0.0;
                EXPECT_NEAR(integral, 1.0, 1e-4 + jump)
                    << "kd " << kd << " exponent " << e << " angle " << deg;
            }
}
