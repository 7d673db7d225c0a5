// Glossy transfer of glossy.h: the SH outgoing intensity of an element against direct
// numerical projection of A·T_n(ω)·f_r(−ω_k→ω)·E⊥·T_n(−ω_k) with brdf.h's f_r, rotation
// covariance, the Lambertian limit, energy against brdf.h's directional albedo, clamping
// and windowing, and the truncation error table of docs/glossy.md.
#include "dirclust/glossy.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

#include "dirclust/brdf.h"
#include "dirclust/error.h"
#include "support/sampling.h"

using namespace dirclust;

namespace {

using test::Uniform;
using test::uniformSphere;

Material lambertian(double rho) {
    Material m;
    m.name = "matte";
    m.diffuse = Rgb(rho);
    return m;
}

Material phong(double kd, double ks, double exponent, bool twoSided = false) {
    Material m;
    m.name = "gloss";
    m.model = BrdfModel::Phong;
    m.diffuse = Rgb(kd);
    m.specular = Rgb(ks);
    m.exponent = exponent;
    m.twoSided = twoSided;
    return m;
}

// Propagation direction of light arriving at `thetaDeg` from the normal n, from the side
// of the tangent t (so −ω is the direction toward the light).
Vec3 arriving(const Vec3& n, const Vec3& t, double thetaDeg) {
    const double a = thetaDeg * kPi / 180;
    return -normalize(n * std::cos(a) + t * std::sin(a));
}

// Gauss–Legendre on [lo, hi] (sh.h's nodes on [−1, 1], mapped).
void gaussLegendre(int n, double lo, double hi, std::vector<double>& x, std::vector<double>& w) {
    dirclust::gaussLegendre(n, x, w);
    for (size_t i = 0; i < x.size(); ++i) {
        x[i] = lo + (hi - lo) * 0.5 * (1 + x[i]);
        w[i] *= 0.5 * (hi - lo);
    }
}

// Integrates F(ω) over the part of the sphere where side·ω > 0, in polar coordinates
// (μ = cos α, φ) about the unit axis r, written so that every piece is smooth: μ is split
// at 0 (kink of the Phong lobe) and at ±sin θ (θ = angle between side and r, where the
// circle of constant μ starts to cross the horizon, with a square-root singularity that
// the substitution μ = μ* ± (…)·t² removes); φ runs over the arc above the horizon only.
// Converges spectrally; the tests compare two resolutions to bound its error.
// A narrow lobe (exponent e) is resolved by splitting the smooth piece at 1 − peakWidth.
void integrateAbove(const Vec3& side, const Vec3& r, int nodes,
                    const std::function<void(const Vec3&, double)>& F, double peakWidth = 0) {
    Vec3 u, v;
    orthonormalBasis(r, u, v);
    const double cosTheta = std::clamp(dot(side, r), -1.0, 1.0);
    const double su = dot(side, u), sv = dot(side, v);
    const double sinTheta = std::hypot(su, sv), phiN = std::atan2(sv, su);
    std::vector<double> t, tw, ph, pw;
    gaussLegendre(nodes, 0, 1, t, tw);
    auto ring = [&](double mu, double weight) {
        const double s = std::sqrt(std::max(0.0, 1 - mu * mu));
        const double a = mu * cosTheta, b = s * sinTheta;  // side·ω = a + b cos(φ − φN)
        if (b <= std::abs(a)) {
            if (a <= 0) return;
            const int nPhi = nodes;  // full circle: periodic trapezoid
            for (int j = 0; j < nPhi; ++j) {
                const double phi = 2 * kPi * (j + 0.5) / nPhi;
                F(mu * r + s * (std::cos(phi) * u + std::sin(phi) * v), weight * 2 * kPi / nPhi);
            }
            return;
        }
        const double half = std::acos(std::clamp(-a / b, -1.0, 1.0));
        gaussLegendre(nodes, phiN - half, phiN + half, ph, pw);
        for (int j = 0; j < nodes; ++j)
            F(mu * r + s * (std::cos(ph[size_t(j)]) * u + std::sin(ph[size_t(j)]) * v),
              weight * pw[size_t(j)]);
    };
    const double s = sinTheta;
    // Pieces [−s, 0], [0, s] (singular at ±s) and [s, 1] (smooth; includes the lobe peak).
    for (int i = 0; i < nodes; ++i) {
        const double ti = t[size_t(i)], wi = tw[size_t(i)];
        if (s > 0) {
            ring(-s + s * ti * ti, wi * 2 * s * ti);  // from −s toward 0
            ring(s - s * ti * ti, wi * 2 * s * ti);   // from s toward 0
        }
        const double split = (peakWidth > 0 && 1 - peakWidth > s) ? 1 - peakWidth : 1.0;
        ring(s + (split - s) * ti, wi * (split - s));
        if (split < 1) ring(split + (1 - split) * ti, wi * (1 - split));
    }
}

// Direct projection of A·T_side(ω)·f_r(−ω_k → ω)·E⊥·T_side(−ω_k) (f_r from brdf.h) onto SH.
std::vector<double> directProjection(const Material& material, int channel, const Vec3& n,
                                     double area, double irradiancePerp, const Vec3& direction,
                                     int order, int nodes) {
    std::vector<double> coeffs(size_t(shCount(order)), 0.0), y(size_t(shCount(order)));
    const Vec3 wi = -direction;
    const Vec3 side = reflectingSide(material, n, wi);
    if (side == Vec3{0, 0, 0}) return coeffs;
    const double irradiance = irradiancePerp * dot(side, wi);
    // μ^e < e^{-30} below 1 − 30/e: the lobe lives in the top piece.
    const double peakWidth = material.isGlossy() ? std::min(1.0, 30 / (material.exponent + 1)) : 0.0;
    integrateAbove(side, reflect(wi, side), nodes, [&](const Vec3& w, double weight) {
        const double value = area * dot(side, w) * brdfEval(material, n, wi, w)[channel] * irradiance;
        shEvaluate(order, w, y.data());
        for (size_t i = 0; i < y.size(); ++i) coeffs[i] += weight * value * y[i];
    }, peakWidth);
    return coeffs;
}

double maxAbs(const std::vector<double>& v) {
    double m = 0;
    for (double x : v) m = std::max(m, std::abs(x));
    return m;
}

double maxAbsDiff(const std::vector<double>& a, const std::vector<double>& b) {
    double m = 0;
    for (size_t i = 0; i < a.size(); ++i) m = std::max(m, std::abs(a[i] - b[i]));
    return m;
}

std::vector<double> impulseResponse(const GlossyTransfer& transfer, int channel, const Vec3& n,
                                    double area, double irradiancePerp, const Vec3& direction) {
    std::vector<double> out(size_t(shCount(transfer.orderOut())), 0.0);
    const ShFrame frame(transfer.orderOut(), n);
    transfer.addImpulse(channel, frame, area, irradiancePerp, direction, out.data());
    return out;
}

// Row-major rotation by `angle` about unit `axis` (Rodrigues).
std::array<double, 9> rotation(const Vec3& axis, double angle) {
    const double c = std::cos(angle), s = std::sin(angle), k = 1 - c;
    const Vec3 a = axis;
    return {c + a.x * a.x * k,       a.x * a.y * k - a.z * s, a.x * a.z * k + a.y * s,
            a.y * a.x * k + a.z * s, c + a.y * a.y * k,       a.y * a.z * k - a.x * s,
            a.z * a.x * k - a.y * s, a.z * a.y * k + a.x * s, c + a.z * a.z * k};
}
Vec3 times(const std::array<double, 9>& m, const Vec3& v) {
    return {m[0] * v.x + m[1] * v.y + m[2] * v.z, m[3] * v.x + m[4] * v.y + m[5] * v.z,
            m[6] * v.x + m[7] * v.y + m[8] * v.z};
}

const Vec3 kTilted = normalize(Vec3{0.3, -0.5, 0.81});

}  // namespace

TEST(GlossySh, MirrorIsParitySign) {
    // The mirror z → −z that maps an incoming direction to its reflection in the local frame
    // acts on real SH without the Condon–Shortley phase as Y_lm(x,y,−z) = (−1)^{l+m} Y_lm.
    Uniform u(777);
    double a[shCount(16)], b[shCount(16)];
    for (int s = 0; s < 50; ++s) {
        const Vec3 w = uniformSphere(u);
        shEvaluate(16, w, a);
        shEvaluate(16, {w.x, w.y, -w.z}, b);
        for (int l = 0; l <= 16; ++l)
            for (int m = -l; m <= l; ++m)
                ASSERT_NEAR(b[shIndex(l, m)], ((l + m) % 2 == 0 ? 1 : -1) * a[shIndex(l, m)], 1e-11)
                    << "l " << l << " m " << m;
    }
}

TEST(GlossySh, FrameMatchesShRotation) {
    // ShFrame composes z-rotations with fixed 90° x-rotations; it must equal sh.h's
    // ShRotation of its own localFromWorld matrix (rows tangent, bitangent, normal), map n to
    // +z, and satisfy f_local(localFromWorld·ω) = f_world(ω). All exact: rounding only.
    Uniform u(777);
    std::vector<Vec3> normals = {{0, 0, 1}, {0, 0, -1}, {1, 0, 0}, kTilted};
    for (int i = 0; i < 4; ++i) normals.push_back(uniformSphere(u));
    for (int order : {0, 3, 16})
        for (const Vec3& n : normals) {
            const ShFrame frame(order, n);
            const Vec3 t = frame.tangent(), b = frame.bitangent();
            const double localFromWorld[9] = {t.x, t.y, t.z, b.x, b.y, b.z, n.x, n.y, n.z};
            const ShRotation reference(order, localFromWorld);
            EXPECT_NEAR(dot(t, b), 0.0, 1e-15);
            EXPECT_NEAR(length(cross(t, b) - n), 0.0, 1e-15);
            const Vec3 z = frame.directionToLocal(n);
            EXPECT_NEAR(z.z, 1.0, 1e-15);
            std::vector<double> world(size_t(shCount(order))), local(world.size()), expected(world.size()), back(world.size());
            for (double& c : world) c = u() - 0.5;
            frame.toLocal(world.data(), local.data());
            reference.apply(world.data(), expected.data());
            EXPECT_LE(maxAbsDiff(local, expected), 1e-12) << "order " << order << " n " << n.x << "," << n.y << "," << n.z;
            frame.toWorld(local.data(), back.data());
            EXPECT_LE(maxAbsDiff(back, world), 1e-12);
            const Vec3 w = uniformSphere(u);
            EXPECT_NEAR(shEvalSum(order, local.data(), frame.directionToLocal(w)), shEvalSum(order, world.data(), w), 1e-12);
            frame.toLocal(back.data(), back.data());  // aliasing allowed
            EXPECT_LE(maxAbsDiff(back, local), 1e-12);
        }
}

TEST(Glossy, PhongLobeCoefficientClosedForms) {
    // λ_0 = (e+2)/(e+1) is the lobe's integral; for e = 1 the lobe is (3/2π)·T, so
    // λ_l = (3/2π)·Â_l; for e = 0 it is 1/π on a hemisphere. A 64-node Gauss–Legendre rule on
    // [0,1] integrates (e+2)·c^e·P_l(c) exactly for integer e + l <= 127.
    for (double e : {0.0, 1.0, 3.5, 40.0, 1000.0})
        EXPECT_NEAR(phongLobeCoefficient(e, 0), (e + 2) / (e + 1), 1e-14) << "e " << e;
    for (int l = 0; l <= 30; ++l)
        EXPECT_NEAR(phongLobeCoefficient(1, l), 3 / (2 * kPi) * tangentSphereCoefficient(l), 1e-14)
            << "l " << l;
    std::vector<double> x, w;
    gaussLegendre(64, 0, 1, x, w);
    for (double e : {0.0, 10.0, 40.0})
        for (int l = 0; l <= 40; ++l) {
            double s = 0;
            for (size_t q = 0; q < x.size(); ++q) {
                double p0 = 1, p1 = x[q];
                for (int k = 2; k <= l; ++k) {
                    const double p2 = ((2 * k - 1) * x[q] * p1 - (k - 1) * p0) / k;
                    p0 = p1;
                    p1 = p2;
                }
                s += w[q] * (e + 2) * std::pow(x[q], e) * (l == 0 ? 1.0 : p1);
            }
            EXPECT_NEAR(phongLobeCoefficient(e, l), s, 1e-12) << "e " << e << " l " << l;
        }
}

TEST(Glossy, ImpulseMatchesDirectProjection) {
    // addImpulse is exact up to kernelTailBound per unit k_s·A·E; the direct projection
    // converges spectrally, and its error is bounded by the difference of two resolutions
    // (measured: below 1e-12 of the largest coefficient). 1e-12 of the scale covers rounding.
    const int order = 12;
    Uniform u(777);
    const std::vector<Vec3> normals = {{0, 0, 1}, {-1, 0, 0}, kTilted, uniformSphere(u)};
    const double area = 2.5, irradiancePerp = 1.7;
    for (double e : {1.0, 10.0, 40.0, 200.0})
        for (bool twoSided : {false, true}) {
            const Material material = phong(0.15, 0.75, e, twoSided);
            const GlossyTransfer transfer(material, order, order);
            for (const Vec3& n : normals)
                for (double theta : {0.0, 35.0, 80.0, 145.0}) {  // 145°: from behind
                    if (!twoSided && n.z == 1 && theta == 145) continue;  // covered below
                    Vec3 t, b;
                    orthonormalBasis(n, t, b);
                    const Vec3 dir = arriving(n, normalize(t + 0.3 * b), theta);
                    const auto got = impulseResponse(transfer, 0, n, area, irradiancePerp, dir);
                    const auto ref = directProjection(material, 0, n, area, irradiancePerp, dir, order, 40);
                    const auto coarse = directProjection(material, 0, n, area, irradiancePerp, dir, order, 28);
                    const double scale = maxAbs(ref);
                    const double irradiance = area * irradiancePerp * std::abs(std::cos(theta * kPi / 180));
                    const double tol = maxAbsDiff(ref, coarse) + 1e-12 * scale +
                                       transfer.kernelTailBound() * 0.75 * irradiance;
                    if (!twoSided && theta > 90) {
                        EXPECT_EQ(maxAbs(got), 0.0) << "one-sided element lit from behind";
                        continue;
                    }
                    EXPECT_LE(maxAbsDiff(got, ref), tol)
                        << "e " << e << " two-sided " << twoSided << " theta " << theta << " n "
                        << n.x << "," << n.y << "," << n.z << " scale " << scale;
                }
        }
}

TEST(Glossy, MatrixMatchesIntegratedImpulses) {
    // For a band-limited D, M·D is the exact projection of ∫ D(ω') I_ω'(·) dω' with I_ω' the
    // impulse response; that integrand is smooth on each hemisphere about n (the T_n(−ω')
    // kink lies on their boundary), so Gauss–Legendre in n·ω' converges spectrally; two
    // resolutions bound the quadrature error.
    const int orderIn = 6, orderOut = 8;
    Uniform u(777);
    std::vector<double> incident(size_t(shCount(orderIn)));
    for (double& c : incident) c = u() - 0.5;
    incident[0] = 2;
    for (double e : {10.0, 200.0})
        for (bool twoSided : {false, true}) {
            const Material material = phong(0.2, 0.6, e, twoSided);
            const GlossyTransfer transfer(material, orderIn, orderOut);
            const ShFrame frame(orderOut, kTilted);
            std::vector<double> got(size_t(shCount(orderOut)));
            transfer.apply(1, frame, 0.8, incident.data(), got.data());
            Vec3 t, b;
            orthonormalBasis(kTilted, t, b);
            auto integrate = [&](int nodes) {
                std::vector<double> sum(size_t(shCount(orderOut)), 0.0);
                std::vector<double> z, w;
                for (double hemisphere : {-1.0, 1.0}) {
                    gaussLegendre(nodes, 0, 1, z, w);
                    for (int i = 0; i < nodes; ++i) {
                        const double c = hemisphere * z[size_t(i)], s = std::sqrt(1 - c * c);
                        for (int j = 0; j < 2 * nodes; ++j) {
                            const double phi = kPi * (j + 0.5) / nodes;
                            const Vec3 dir = c * kTilted + s * (std::cos(phi) * t + std::sin(phi) * b);
                            const double density = shEvalSum(orderIn, incident.data(), dir);
                            transfer.addImpulse(1, frame, 0.8, density * w[size_t(i)] * kPi / nodes, dir, sum.data());
                        }
                    }
                }
                return sum;
            };
            const auto ref = integrate(40), coarse = integrate(28);
            const double tol = maxAbsDiff(ref, coarse) + 1e-12 * maxAbs(ref);
            EXPECT_LE(maxAbsDiff(got, ref), tol) << "e " << e << " two-sided " << twoSided;
        }
}

TEST(Glossy, RotatingTheSceneRotatesTheResult) {
    // Rotating n and the light by Q must give R_Q times the result (R_Q = ShRotation(Q),
    // exact); the element frames differ (orthonormalBasis is not covariant), so this also
    // checks that M commutes with rotations about the normal. Only rounding remains.
    const int order = 10;
    const Material material = phong(0.1, 0.8, 40);
    const GlossyTransfer transfer(material, order, order);
    Uniform u(777);
    std::vector<double> incident(size_t(shCount(order)));
    for (double& c : incident) c = u() - 0.5;
    for (int trial = 0; trial < 5; ++trial) {
        const auto q = rotation(uniformSphere(u), 2 * kPi * u());
        const ShRotation rotate(order, q.data());
        Vec3 t, b;
        orthonormalBasis(kTilted, t, b);
        const Vec3 dir = arriving(kTilted, t, 50);
        const Vec3 n2 = times(q, kTilted), dir2 = times(q, dir);

        const auto impulse = impulseResponse(transfer, 0, kTilted, 1.3, 0.9, dir);
        const auto impulse2 = impulseResponse(transfer, 0, n2, 1.3, 0.9, dir2);
        std::vector<double> rotated(impulse.size());
        rotate.apply(impulse.data(), rotated.data());
        EXPECT_LE(maxAbsDiff(rotated, impulse2), 1e-11 * maxAbs(impulse)) << "trial " << trial;

        std::vector<double> out(size_t(shCount(order))), out2(out.size()), incident2(incident.size());
        transfer.apply(0, kTilted, 1.3, incident.data(), out.data());
        rotate.apply(incident.data(), incident2.data());
        transfer.apply(0, n2, 1.3, incident2.data(), out2.data());
        rotate.apply(out.data(), rotated.data());
        EXPECT_LE(maxAbsDiff(rotated, out2), 1e-11 * maxAbs(out)) << "trial " << trial;
    }
}

TEST(Glossy, PhongWithoutSpecularIsLambertian) {
    // I(ω) = A·(ρ/π)·E·T_n(ω) projected: coefficients A·(ρ/π)·E·w_l·Â_l·Y_lm(n), with E the
    // impulse's irradiance, or for an SH distribution E = ∫ D(ω') T_n(−ω') dω' =
    // Σ D_lm Â_l Y_lm(−n) (exact for band-limited D). Closed forms: only rounding remains.
    const int orderIn = 5, orderOut = 8;
    Uniform u(777);
    std::vector<double> incident(size_t(shCount(orderIn)));
    for (double& c : incident) c = u() - 0.3;
    std::vector<double> tangentBack(size_t(shCount(orderIn)), 0.0);
    shAddTangentSphere(orderIn, -kTilted, 1.0, tangentBack.data());
    double irradianceD = 0;
    for (size_t i = 0; i < incident.size(); ++i) irradianceD += incident[i] * tangentBack[i];
    Vec3 t, b;
    orthonormalBasis(kTilted, t, b);
    const Vec3 dir = arriving(kTilted, b, 40);
    for (ShWindow window : {ShWindow::None, ShWindow::Lanczos}) {
        const GlossyTransfer glossy(phong(0.6, 0.0, 40), orderIn, orderOut, window);
        const GlossyTransfer matte(lambertian(0.6), orderIn, orderOut, window);
        std::vector<double> expected(size_t(shCount(orderOut)), 0.0), got(expected.size()), got2(expected.size());
        const double area = 1.7, irradiance = 2.0 * std::cos(40 * kPi / 180);
        shAddTangentSphere(orderOut, kTilted, area * 0.6 / kPi * irradiance, expected.data(), window);
        for (const GlossyTransfer* transfer : {&glossy, &matte}) {
            const auto impulse = impulseResponse(*transfer, 2, kTilted, area, 2.0, dir);
            EXPECT_LE(maxAbsDiff(impulse, expected), 1e-13 * maxAbs(expected));
        }
        std::fill(expected.begin(), expected.end(), 0.0);
        shAddTangentSphere(orderOut, kTilted, area * 0.6 / kPi * irradianceD, expected.data(), window);
        glossy.apply(2, kTilted, area, incident.data(), got.data());
        matte.apply(2, kTilted, area, incident.data(), got2.data());
        EXPECT_LE(maxAbsDiff(got, expected), 1e-12 * maxAbs(expected));
        EXPECT_LE(maxAbsDiff(got2, expected), 1e-12 * maxAbs(expected));
    }
}

TEST(Glossy, ImpulseEnergyIsDirectionalAlbedo) {
    // ∫ I dω = √(4π)·I_00 exactly (Y_00 is constant), unchanged by output truncation and by
    // windows (factor 1 at l = 0). So ∫ I dω/(A·E) must equal brdf.h's directionalAlbedo
    // within its stated error 3·k_s/samples plus √(4π)·k_s·kernelTailBound, and stay <= 1.
    const int samples = 20000;
    Vec3 t, b;
    orthonormalBasis(kTilted, t, b);
    for (double e : {1.0, 10.0, 40.0, 200.0, 1000.0}) {
        const Material material = phong(0.15, 0.85, e);
        const GlossyTransfer transfer(material, 8, 8);
        const GlossyTransfer hanning(material, 8, 8, ShWindow::Hanning);
        for (double theta : {0.0, 30.0, 60.0, 85.0}) {
            const Vec3 dir = arriving(kTilted, t, theta);
            const double area = 0.7, irradiancePerp = 3.0;
            const double irradiance = irradiancePerp * std::cos(theta * kPi / 180);
            const auto out = impulseResponse(transfer, 0, kTilted, area, irradiancePerp, dir);
            const auto outWindowed = impulseResponse(hanning, 0, kTilted, area, irradiancePerp, dir);
            const double ratio = std::sqrt(4 * kPi) * out[0] / (area * irradiance);
            const double albedo = directionalAlbedo(material, kTilted, -dir, samples)[0];
            const double tol = 3 * 0.85 / samples + std::sqrt(4 * kPi) * 0.85 * transfer.kernelTailBound() + 1e-13;
            EXPECT_NEAR(ratio, albedo, tol) << "e " << e << " theta " << theta;
            EXPECT_LE(ratio, 1 + tol) << "e " << e << " theta " << theta;
            EXPECT_NEAR(outWindowed[0], out[0], 1e-14 * out[0]) << "e " << e << " theta " << theta;
        }
    }
}

TEST(Glossy, BandLimitedIncidentEnergy) {
    // With D band-limited to orderIn, ∫ I dω/A = Σ_j e_j D_j where e_j = √(4π)·M_00,j must
    // be the projection of the exact energy functional T_z(−ω')·ρ(−ω') (ρ = directional
    // albedo, zonal, so only m = 0). Tolerance: brdf.h's albedo error 3k_s/samples times
    // ∫|Y_l0|·T <= π·√((2l+1)/4π), plus the difference of two Gauss–Legendre resolutions.
    // Then prints what band-limiting does to energy: the reconstructed functional overshoots
    // the exact one near the normal and is not zero for light from behind.
    const Material material = phong(0.1, 0.8, 40);
    const int samples = 4000;
    auto albedoCosine = [&](double z) {  // T_z(−ω')·ρ(−ω') for ω' = (√(1−z²), 0, z)
        if (z >= 0) return 0.0;
        const Vec3 toLight{-std::sqrt(1 - z * z), 0, -z};
        return -z * directionalAlbedo(material, {0, 0, 1}, toLight, samples)[0];
    };
    auto exactCoefficient = [&](int l, int nodes) {
        std::vector<double> z, w, y(size_t(shCount(l)));
        gaussLegendre(nodes, -1, 0, z, w);
        double s = 0;
        for (int i = 0; i < nodes; ++i) {
            shEvaluate(l, {std::sqrt(1 - z[size_t(i)] * z[size_t(i)]), 0, z[size_t(i)]}, y.data());
            s += 2 * kPi * w[size_t(i)] * y[size_t(shIndex(l, 0))] * albedoCosine(z[size_t(i)]);
        }
        return s;
    };
    for (int orderIn : {2, 4, 8}) {
        const GlossyTransfer transfer(material, orderIn, 8);
        std::vector<double> basis(size_t(shCount(orderIn)), 0.0), out(size_t(shCount(8)));
        std::vector<double> functional(basis.size());
        for (size_t j = 0; j < basis.size(); ++j) {
            basis[j] = 1;
            transfer.applyLocal(0, 1.0, basis.data(), out.data());
            functional[j] = std::sqrt(4 * kPi) * out[0];
            basis[j] = 0;
        }
        for (int l = 0; l <= orderIn; ++l) {
            for (int m = 1; m <= l; ++m) {
                EXPECT_NEAR(functional[size_t(shIndex(l, m))], 0.0, 1e-14);
                EXPECT_NEAR(functional[size_t(shIndex(l, -m))], 0.0, 1e-14);
            }
            const double fine = exactCoefficient(l, 24), coarse = exactCoefficient(l, 16);
            const double tol = std::abs(fine - coarse) + 3 * 0.8 / samples * kPi * std::sqrt((2 * l + 1) / (4 * kPi)) + 1e-12;
            EXPECT_NEAR(functional[size_t(shIndex(l, 0))], fine, tol) << "orderIn " << orderIn << " l " << l;
        }
        double overshoot = 0, behindMax = 0, behindMin = 0;
        for (int i = 0; i <= 400; ++i) {
            const double z = -1 + 2.0 * i / 400;
            const double value = shEvalSum(orderIn, functional.data(), {std::sqrt(std::max(0.0, 1 - z * z)), 0, z});
            if (z < 0) {
                overshoot = std::max(overshoot, value - albedoCosine(z));
            } else {
                behindMax = std::max(behindMax, value);
                behindMin = std::min(behindMin, value);
            }
        }
        std::printf("[glossy] band-limited incident light, orderIn %d, e = 40, k_d+k_s = 0.9: "
                    "energy per unit E-perp overshoots the exact albedo-cosine by up to %+.4f, "
                    "light from behind yields %+.4f .. %+.4f\n",
                    orderIn, overshoot, behindMin, behindMax);
    }
}

TEST(Glossy, ClampingAndWindowsAgainstRinging) {
    // Exponent 40 at order 8 is beyond what order 8 resolves, so the projected lobe rings
    // negative. evalClamped never is; Hanning and Lanczos damp the negative lobes (at the
    // cost of a lower, wider highlight) and leave the energy √(4π)·I_00 unchanged.
    const Material material = phong(0.0, 0.9, 40);
    Vec3 t, b;
    orthonormalBasis(kTilted, t, b);
    const Vec3 dir = arriving(kTilted, t, 30);
    std::vector<Vec3> grid;
    const int points = 20000;
    for (int i = 0; i < points; ++i) {  // Fibonacci sphere
        const double z = 1 - (2 * i + 1.0) / points, r = std::sqrt(1 - z * z);
        const double phi = i * kPi * (3 - std::sqrt(5.0));
        grid.push_back({r * std::cos(phi), r * std::sin(phi), z});
    }
    double minimum[3], energy[3];
    const ShWindow windows[3] = {ShWindow::None, ShWindow::Hanning, ShWindow::Lanczos};
    const char* names[3] = {"none", "Hanning", "Lanczos"};
    for (int k = 0; k < 3; ++k) {
        const GlossyTransfer transfer(material, 8, 8, windows[k]);
        const auto out = impulseResponse(transfer, 0, kTilted, 1.0, 1.0, dir);
        double lowest = 1e300, peak = 0, clampedSum = 0;
        for (const Vec3& w : grid) {
            const double value = shEvalSum(8, out.data(), w);
            const double clamped = evalClamped(8, out.data(), w);
            ASSERT_GE(clamped, 0.0);
            ASSERT_EQ(clamped, std::max(0.0, value));
            lowest = std::min(lowest, value);
            peak = std::max(peak, value);
            clampedSum += clamped * 4 * kPi / points;
        }
        minimum[k] = lowest;
        energy[k] = std::sqrt(4 * kPi) * out[0];
        std::printf("[glossy] e = 40, order 8, 30 deg, window %-7s: min %+.5f, peak %.5f W/sr per "
                    "W/m2 (min/peak %+.2f%%); clamping adds %+.2f%% energy\n",
                    names[k], lowest, peak, 100 * lowest / peak, 100 * (clampedSum / energy[k] - 1));
    }
    EXPECT_LT(minimum[0], 0.0);
    EXPECT_GT(minimum[1], minimum[0]);
    EXPECT_GT(minimum[2], minimum[0]);
    EXPECT_NEAR(energy[1], energy[0], 1e-13);
    EXPECT_NEAR(energy[2], energy[0], 1e-13);
}

TEST(Glossy, OrderForExponent) {
    // The chosen order L is the first >= 2 whose truncated lobe meets the L2 target: the
    // relative error sqrt(1 − Σ_{l<=L} λ_l²(2l+1)/4π / ‖g‖²) is <= 5% at L and > 5% at L − 1.
    auto error = [](double e, int order) {
        const double energy = (e + 2) * (e + 2) / (2 * kPi * (2 * e + 1));
        double kept = 0;
        for (int l = 0; l <= order; ++l)
            kept += std::pow(phongLobeCoefficient(e, l), 2) * (2 * l + 1) / (4 * kPi);
        return std::sqrt(std::max(0.0, 1 - kept / energy));
    };
    int previous = 0;
    for (double e : {1.0, 2.0, 5.0, 10.0, 20.0, 40.0, 60.0, 100.0, 1000.0}) {
        const int order = glossyOrderForExponent(e, kMaxShOrder);
        std::printf("[glossy] exponent %6g: order %2d (L2 error %.3f); at 95%% energy: order %2d\n",
                    e, order, error(e, order), glossyOrderForExponent(e, kMaxShOrder, std::sqrt(0.05)));
        // Monotone once the lobe is narrower than the cosine: e = 1 has a kink at the
        // horizon that e = 2 smooths, so e = 1 needs a higher order than e = 2.
        if (e > 2) {
            EXPECT_GE(order, previous) << "e " << e;
        }
        previous = order;
        if (order < kMaxShOrder) {
            EXPECT_LE(error(e, order), 0.05) << "e " << e;
        }
        if (order > 2) {
            EXPECT_GT(error(e, order - 1), 0.05) << "e " << e;
        }
        EXPECT_LE(glossyOrderForExponent(e, 8), 8);
    }
    EXPECT_EQ(glossyOrderForExponent(1000, 8), 8);
    EXPECT_EQ(glossyOrderForExponent(1, 8, 0.99), 2);
}

TEST(Glossy, MisuseIsReported) {
    auto message = [](const std::function<void()>& f) {
        try {
            f();
        } catch (const Error& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    const Material good = phong(0.2, 0.7, 40);
    Material badExponent = good;
    badExponent.exponent = -3;
    Material badSpecular = good;
    badSpecular.specular = Rgb(0.5, -0.1, 0.5);
    EXPECT_EQ(message([&] { GlossyTransfer(good, 17, 8); }),
              "glossy transfer: orderIn = 17 is outside [0, 16]");
    EXPECT_EQ(message([&] { GlossyTransfer(good, 8, -1); }),
              "glossy transfer: orderOut = -1 is outside [0, 16]");
    EXPECT_EQ(message([&] { GlossyTransfer(badExponent, 8, 8); }),
              "glossy transfer: material 'gloss' exponent = -3 is not a finite number >= 0");
    EXPECT_EQ(message([&] { GlossyTransfer(badSpecular, 8, 8); }),
              "glossy transfer: material 'gloss' channel 1: diffuse = 0.2, specular = -0.1 must "
              "be finite and >= 0");
    EXPECT_EQ(message([&] { ShFrame(8, {0, 0, 2}); }), "SH frame: normal (0, 0, 2) is not unit");
    EXPECT_EQ(message([&] { ShFrame(20, {0, 0, 1}); }), "glossy transfer: frame order = 20 is outside [0, 16]");
    EXPECT_EQ(message([&] { glossyOrderForExponent(40, 1); }), "glossy order: cap = 1 is outside [2, 16]");
    EXPECT_EQ(message([&] { glossyOrderForExponent(-1, 8); }),
              "glossy order: exponent = -1 is not a finite number >= 0");
    EXPECT_EQ(message([&] { glossyOrderForExponent(40, 8, 0); }),
              "glossy order: relative L2 error = 0 is outside (0, 1)");
    // A frame of too low an order is a programming error.
    const GlossyTransfer transfer(good, 8, 8);
    std::vector<double> in(size_t(shCount(8)), 0.0), out(in.size());
    EXPECT_THROW(transfer.apply(0, ShFrame(4, {0, 0, 1}), 1.0, in.data(), out.data()), InternalError);
}

namespace {

// Error of the order-L intensity of a pure specular element (k_s = 1, A = 1, irradiance
// E = 1) lit at thetaDeg, against the exact I(ω) = T_z(ω)·g(ω·r):
// - l2: ‖I_L − I‖/‖I‖ with ‖I_L − I‖² = ‖I‖² − 2⟨I_L, I⟩ + ‖I_L‖², where ⟨I_L, I⟩ = c_L·c
//   because the unwindowed coefficients c are the exact projections of I; ‖I‖² in closed
//   form at normal incidence, (e+2)²/(2π(2e+3)), else by integrateAbove;
// - peak: |I_L(ω*) − I(ω*)|/I(ω*) at the exact maximum ω* (in the plane of incidence,
//   between n and r, where tan β + e·tan(β − θ) = 0);
// - minimum: min over a Fibonacci grid of I_L, relative to I(ω*) (only when withMinimum).
struct LobeError {
    double l2 = 0, peak = 0, minimum = 0;
};

// Transfers are cached: the table and the scan reuse each (exponent, order, window).
const GlossyTransfer& specularTransfer(double e, int order, ShWindow window) {
    static std::map<std::tuple<double, int, int>, std::unique_ptr<GlossyTransfer>> cache;
    auto& slot = cache[{e, order, int(window)}];
    if (!slot) slot = std::make_unique<GlossyTransfer>(phong(0.0, 1.0, e), order, order, window);
    return *slot;
}

LobeError lobeError(double e, double thetaDeg, int order, ShWindow window, bool withMinimum) {
    const GlossyTransfer& exact = specularTransfer(e, order, ShWindow::None);
    const GlossyTransfer& windowed = specularTransfer(e, order, window);
    const double theta = thetaDeg * kPi / 180;
    // Toward the light: (sin θ, 0, cos θ); mirror direction r = (−sin θ, 0, cos θ).
    const Vec3 dir = arriving({0, 0, 1}, {1, 0, 0}, thetaDeg), r{-std::sin(theta), 0, std::cos(theta)};
    std::vector<double> c(size_t(shCount(order)), 0.0), cw(c.size(), 0.0);
    exact.addImpulseLocal(0, 1.0, 1 / std::cos(theta), dir, c.data());
    windowed.addImpulseLocal(0, 1.0, 1 / std::cos(theta), dir, cw.data());
    auto intensity = [&](const Vec3& w) {
        const double cosAlpha = dot(w, r);
        return w.z > 0 && cosAlpha > 0 ? w.z * (e + 2) / (2 * kPi) * std::pow(cosAlpha, e) : 0.0;
    };
    double normSquared = (e + 2) * (e + 2) / (2 * kPi * (2 * e + 3));
    if (thetaDeg != 0) {
        normSquared = 0;
        integrateAbove({0, 0, 1}, r, 48, [&](const Vec3& w, double weight) {
            normSquared += weight * std::pow(intensity(w), 2);
        }, std::min(1.0, 30 / (e + 1)));
    }
    double cross = 0, own = 0;
    for (size_t i = 0; i < c.size(); ++i) {
        cross += cw[i] * c[i];
        own += cw[i] * cw[i];
    }
    LobeError result;
    result.l2 = std::sqrt(std::max(0.0, normSquared - 2 * cross + own) / normSquared);
    // The maximum of cos β·cos^e(θ − β) along (−sin β, 0, cos β): tan β = e·tan(θ − β),
    // β in [0, θ]; f(β) = tan β − e·tan(θ − β) increases from f(0) <= 0.
    double lo = 0, hi = theta;
    for (int it = 0; it < 100; ++it) {
        const double mid = 0.5 * (lo + hi);
        (std::tan(mid) - e * std::tan(theta - mid) < 0 ? lo : hi) = mid;
    }
    const Vec3 peakDir{-std::sin(lo), 0, std::cos(lo)};
    const double peak = intensity(peakDir);
    result.peak = std::abs(shEvalSum(order, cw.data(), peakDir) - peak) / peak;
    if (withMinimum) {
        double lowest = 0;
        const int points = 4000;
        for (int i = 0; i < points; ++i) {
            const double z = 1 - (2 * i + 1.0) / points, s = std::sqrt(1 - z * z);
            const double phi = i * kPi * (3 - std::sqrt(5.0));
            lowest = std::min(lowest, shEvalSum(order, cw.data(), {s * std::cos(phi), s * std::sin(phi), z}));
        }
        result.minimum = lowest / peak;
    }
    return result;
}

}  // namespace

TEST(Glossy, TruncationTable) {
    // The module's normal-incidence output is the zonal projection of (e+2)/(2π)·c^{e+1}:
    // coefficients √((2l+1)/4π)·(e+2)/(e+3)·λ_l(e+1), exact up to kernelTailBound.
    for (double e : {1.0, 40.0, 1000.0}) {
        const GlossyTransfer transfer(phong(0, 1, e), 16, 16);
        std::vector<double> c(size_t(shCount(16)), 0.0);
        transfer.addImpulseLocal(0, 1.0, 1.0, {0, 0, -1}, c.data());
        for (int l = 0; l <= 16; ++l)
            EXPECT_NEAR(c[size_t(shIndex(l, 0))],
                        std::sqrt((2 * l + 1) / (4 * kPi)) * (e + 2) / (e + 3) * phongLobeCoefficient(e + 1, l),
                        transfer.kernelTailBound() + 1e-14) << "e " << e << " l " << l;
    }
    // Printed for docs/glossy.md: relative L2 / peak error and the most negative value
    // (per cent of the peak) against order, at normal and at 60° incidence.
    const ShWindow windows[3] = {ShWindow::None, ShWindow::Hanning, ShWindow::Lanczos};
    const char* names[3] = {"none", "Hanning", "Lanczos"};
    for (double theta : {0.0, 60.0}) {
        std::printf("\n[glossy] incidence %g deg: L2 %% / peak %% / min %% of peak\n", theta);
        std::printf("| exponent | window | L=2 | L=4 | L=8 | L=12 | L=16 |\n|---|---|---|---|---|---|---|\n");
        for (double e : {1.0, 10.0, 40.0, 100.0, 1000.0})
            for (int k = 0; k < 3; ++k) {
                std::printf("| %g | %s |", e, names[k]);
                for (int order : {2, 4, 8, 12, 16}) {
                    const LobeError err = lobeError(e, theta, order, windows[k], true);
                    std::printf(" %.1f / %.1f / %.1f |", 100 * err.l2, 100 * err.peak, 100 * err.minimum);
                }
                std::printf("\n");
            }
    }
    // Largest exponent e (3% geometric grid from 1) up to which every smaller e on the grid
    // keeps the order-8 result within 5%, per window and measure; the windows damp even the
    // e = 1 lobe by more than that at order 8 (table), so their scan stops at once.
    for (double theta : {0.0, 60.0})
        for (int k = 0; k < 3; ++k) {
            if (theta != 0 && k != 0) continue;
            double lastL2 = 0, lastPeak = 0;
            bool l2Ok = true, peakOk = true;
            for (double e = 1; e <= 1000 && (l2Ok || peakOk); e *= 1.03) {
                const LobeError err = lobeError(e, theta, 8, windows[k], false);
                l2Ok = l2Ok && err.l2 <= 0.05;
                peakOk = peakOk && err.peak <= 0.05;
                if (l2Ok) lastL2 = e;
                if (peakOk) lastPeak = e;
            }
            std::printf("[glossy] order 8, %g deg, window %-7s: within 5%% L2 up to e = %.1f, within 5%% "
                        "peak up to e = %.1f (0: not even e = 1)\n",
                        theta, names[k], lastL2, lastPeak);
            if (k == 0) {
                EXPECT_GE(lastL2, 10.0);  // order 8 resolves e = 10 (table: 2.3% / 3.3%)
            }
        }
}
