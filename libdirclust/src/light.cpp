#include "dirclust/light.h"

#include <array>
#include <cmath>
#include <vector>

#include "dirclust/error.h"
#include "dirclust/sh.h"

namespace dirclust {

namespace {

constexpr double kDegToRad = kPi / 180.0;

// Cosines of the outer (zero) and inner (full) cone angles of a spot.
void spotEdges(const Light& light, double& cosOuter, double& cosInner) {
    const double cone = std::min(std::max(light.coneDeg, 0.0), 180.0);
    const double inner = std::max(0.0, cone - std::max(light.falloffDeg, 0.0));
    cosOuter = std::cos(cone * kDegToRad);
    cosInner = std::cos(inner * kDegToRad);
}

Rgb shIntensity(const Light& light, const Vec3& w, int order) {
    std::array<double, shCount(kMaxShOrder)> y;
    shEvaluate(order, w, y.data());
    Rgb sum;
    for (int i = 0; i < shCount(order); ++i) sum += light.shCoefficients[size_t(i)] * y[size_t(i)];
    return {std::max(0.0, sum.r), std::max(0.0, sum.g), std::max(0.0, sum.b)};
}

}  // namespace

int lightShOrder(const Light& light) {
    const size_t count = light.shCoefficients.size();
    for (int order = 0; order <= kMaxShOrder; ++order)
        if (size_t(shCount(order)) == count) return order;
    throw Error("light '" + light.name + "': " + std::to_string(count) +
                " SH coefficients per channel is not (L+1)^2 for an order L <= " +
                std::to_string(kMaxShOrder));
}

double spotProfile(const Light& light, double cosToAxis) {
    double cosOuter, cosInner;
    spotEdges(light, cosOuter, cosInner);
    if (cosToAxis <= cosOuter) return 0;
    if (!(cosInner > cosOuter)) return 1;  // hard edge
    const double t = std::min(1.0, (cosToAxis - cosOuter) / (cosInner - cosOuter));
    return t * t * (3 - 2 * t);
}

Rgb lightIntensity(const Light& light, const Vec3& dirFromLight) {
    switch (light.type) {
        case LightType::Point:
            return light.intensity;
        case LightType::Spot:
            return light.intensity *
                   spotProfile(light, dot(normalize(dirFromLight), normalize(light.direction)));
        case LightType::ShDistribution:
            return shIntensity(light, normalize(dirFromLight), lightShOrder(light));
    }
    return {};
}

Rgb lightPower(const Light& light) {
    switch (light.type) {
        case LightType::Point:
            return light.intensity * (4 * kPi);
        case LightType::Spot: {
            double cosOuter, cosInner;
            spotEdges(light, cosOuter, cosInner);
            if (!(cosInner > cosOuter)) cosInner = cosOuter;
            return light.intensity * (2 * kPi * ((1 - cosInner) + 0.5 * (cosInner - cosOuter)));
        }
        case LightType::ShDistribution: {
            const int order = lightShOrder(light);
            const ShQuadrature quadrature(127);
            Rgb power;
            for (size_t q = 0; q < quadrature.size(); ++q)
                power += shIntensity(light, quadrature.direction(q), order) * quadrature.weight(q);
            return power;
        }
    }
    return {};
}

}  // namespace dirclust
