// Point-light intensity profiles of light.h.
#include "dirclust/light.h"

#include <gtest/gtest.h>

#include <cmath>

#include "dirclust/error.h"
#include "dirclust/sh.h"

using namespace dirclust;

namespace {

Light spot(double coneDeg, double falloffDeg) {
    Light l;
    l.name = "spot";
    l.type = LightType::Spot;
    l.intensity = Rgb(2, 3, 4);
    l.direction = normalize(Vec3{1, -2, 0.5});
    l.coneDeg = coneDeg;
    l.falloffDeg = falloffDeg;
    return l;
}

double cosDeg(double deg) { return std::cos(deg * kPi / 180); }

// ∫ I dω by the midpoint rule in cos θ about the spot axis (the profile depends on θ only).
Rgb integratePower(const Light& light, int cells) {
    Vec3 t, b;
    orthonormalBasis(light.direction, t, b);
    Rgb power;
    for (int i = 0; i < cells; ++i) {
        const double mu = -1 + 2 * (i + 0.5) / cells;
        const Vec3 w = light.direction * mu + t * std::sqrt(1 - mu * mu);
        power += lightIntensity(light, w) * (2.0 / cells * 2 * kPi);
    }
    return power;
}

}  // namespace

TEST(Light, SpotProfile) {
    const Light l = spot(30, 10);
    EXPECT_DOUBLE_EQ(spotProfile(l, 1.0), 1.0);
    EXPECT_DOUBLE_EQ(spotProfile(l, cosDeg(20)), 1.0);  // inner edge
    EXPECT_DOUBLE_EQ(spotProfile(l, cosDeg(30)), 0.0);  // outer edge
    EXPECT_DOUBLE_EQ(spotProfile(l, cosDeg(60)), 0.0);
    const double mid = 0.5 * (cosDeg(30) + cosDeg(20));  // smoothstep(1/2) = 1/2
    EXPECT_NEAR(spotProfile(l, mid), 0.5, 1e-12);
    const double quarter = cosDeg(30) + 0.25 * (cosDeg(20) - cosDeg(30));
    EXPECT_NEAR(spotProfile(l, quarter), 0.25 * 0.25 * 2.5, 1e-12);
    const Light hard = spot(30, 0);
    EXPECT_EQ(spotProfile(hard, cosDeg(29.9)), 1.0);
    EXPECT_EQ(spotProfile(hard, cosDeg(30.1)), 0.0);
    const Light wide = spot(20, 40);  // falloff beyond the cone: fades from the axis
    EXPECT_LT(spotProfile(wide, cosDeg(5)), 1.0);
    EXPECT_NEAR(spotProfile(wide, 1.0), 1.0, 1e-12);
}

TEST(Light, IntensityAlongDirections) {
    const Light l = spot(30, 10);
    const Rgb onAxis = lightIntensity(l, l.direction * 7.0);  // any length
    EXPECT_DOUBLE_EQ(onAxis.b, 4.0);
    EXPECT_EQ(lightIntensity(l, -l.direction).g, 0.0);
    Light point;
    point.intensity = Rgb(5);
    EXPECT_DOUBLE_EQ(lightIntensity(point, {0, 0, -3}).r, 5.0);
    EXPECT_DOUBLE_EQ(lightPower(point).r, 20 * kPi);
}

// The closed-form spot power against a quadrature of lightIntensity: the midpoint rule in
// cos θ with 2·10⁵ cells; the integrand is C¹ (smoothstep) except at a hard edge, where a
// jump of I contributes at most I·h = 4·1e-5·2π.
TEST(Light, SpotPowerMatchesIntegral) {
    for (auto [cone, falloff] : {std::pair{30.0, 10.0}, {45.0, 0.0}, {20.0, 40.0}, {170.0, 30.0}}) {
        const Light l = spot(cone, falloff);
        const Rgb exact = lightPower(l), numeric = integratePower(l, 200000);
        for (int c = 0; c < 3; ++c)
            EXPECT_NEAR(numeric[c], exact[c], 4 * 1e-5 * 2 * kPi) << cone << " " << falloff;
    }
}

TEST(Light, ShDistribution) {
    Light l;
    l.name = "sh";
    l.type = LightType::ShDistribution;
    l.shCoefficients.assign(4, Rgb{});
    l.shCoefficients[0] = Rgb(1, 2, 3);  // constant I = c00·Y00
    const double y00 = 0.5 / std::sqrt(kPi);
    EXPECT_NEAR(lightIntensity(l, {0.3, 0.4, -0.2}).g, 2 * y00, 1e-12);
    EXPECT_NEAR(lightPower(l).b, 3 * y00 * 4 * kPi, 1e-9);
    // A clamped dipole: I = max(0, c·Y10) integrates to c·sqrt(3/4π)·π.
    l.shCoefficients[0] = Rgb{};
    l.shCoefficients[size_t(shIndex(1, 0))] = Rgb(1);
    EXPECT_EQ(lightIntensity(l, {0, 0, -1}).r, 0.0);
    EXPECT_NEAR(lightPower(l).r, std::sqrt(3 / (4 * kPi)) * kPi, 1e-3);
    l.shCoefficients.resize(5);
    try {
        lightIntensity(l, {0, 0, 1});
        FAIL() << "expected an error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("light 'sh': 5 SH coefficients"), std::string::npos)
            << e.what();
    }
}
