#include "dirclust/brdf.h"

#include <cmath>

namespace dirclust {

namespace {

// cos^e α·(e+2)/(2π) for cos α > 0; pow(x, 0) = 1 keeps e = 0 a uniform cap.
double phongLobe(double cosAlpha, double exponent) {
    if (!(cosAlpha > 0)) return 0;
    return std::pow(std::min(cosAlpha, 1.0), exponent) * (exponent + 2) * (0.5 * kInvPi);
}

Vec3 fromLocal(const Vec3& axis, double x, double y, double z) {
    Vec3 t, b;
    orthonormalBasis(axis, t, b);
    return normalize(t * x + b * y + axis * z);
}

}  // namespace

Vec3 reflectingSide(const Material& material, const Vec3& n, const Vec3& w) {
    const double c = dot(n, w);
    if (c > 0) return n;
    if (c < 0 && material.twoSided) return -n;
    return {0, 0, 0};
}

Rgb brdfEval(const Material& material, const Vec3& n, const Vec3& wi, const Vec3& wo) {
    const Vec3 side = reflectingSide(material, n, wo);
    if (!(dot(side, wi) > 0)) return {};
    Rgb f = material.diffuse * kInvPi;
    if (material.model == BrdfModel::Phong && !material.specular.isBlack())
        f += material.specular * phongLobe(dot(reflect(wi, side), wo), material.exponent);
    return f;
}

Vec3 sampleCosineHemisphere(const Vec3& axis, double u1, double u2) {
    const double r = std::sqrt(u1);
    const double phi = 2 * kPi * u2;
    return fromLocal(axis, r * std::cos(phi), r * std::sin(phi), std::sqrt(std::max(0.0, 1 - u1)));
}

double cosineHemispherePdf(const Vec3& axis, const Vec3& w) {
    return std::max(0.0, dot(axis, w)) * kInvPi;
}

Vec3 samplePhongLobe(const Vec3& axis, double exponent, double u1, double u2) {
    // Inverse of the cdf 1 − cos^(e+1) α, written with 1 − u1 so that u1 = 0 gives the axis.
    const double cosAlpha = std::pow(1 - u1, 1 / (exponent + 1));
    const double sinAlpha = std::sqrt(std::max(0.0, 1 - cosAlpha * cosAlpha));
    const double phi = 2 * kPi * u2;
    return fromLocal(axis, sinAlpha * std::cos(phi), sinAlpha * std::sin(phi), cosAlpha);
}

double phongLobePdf(const Vec3& axis, double exponent, const Vec3& w) {
    const double c = dot(axis, w);
    if (!(c > 0)) return 0;
    return std::pow(std::min(c, 1.0), exponent) * (exponent + 1) * (0.5 * kInvPi);
}

double cosineLobeProbability(const Material& material) {
    if (material.model != BrdfModel::Phong) return 1;
    const double kd = std::max(0.0, material.diffuse.sum());
    const double ks = std::max(0.0, material.specular.sum());
    return kd + ks > 0 ? kd / (kd + ks) : 1.0;
}

BrdfSample sampleBrdf(const Material& material, const Vec3& n, const Vec3& wo, double uLobe,
                      double u1, double u2) {
    BrdfSample s;
    const Vec3 side = reflectingSide(material, n, wo);
    if (side == Vec3{0, 0, 0}) return s;
    const double pCosine = cosineLobeProbability(material);
    s.wi = uLobe < pCosine ? sampleCosineHemisphere(side, u1, u2)
                           : samplePhongLobe(reflect(wo, side), material.exponent, u1, u2);
    s.pdf = brdfPdf(material, n, wo, s.wi);
    const double cosIn = dot(side, s.wi);
    if (s.pdf > 0 && cosIn > 0) s.weight = brdfEval(material, n, s.wi, wo) * (cosIn / s.pdf);
    return s;
}

double brdfPdf(const Material& material, const Vec3& n, const Vec3& wo, const Vec3& wi) {
    const Vec3 side = reflectingSide(material, n, wo);
    if (side == Vec3{0, 0, 0}) return 0;
    const double pCosine = cosineLobeProbability(material);
    double pdf = pCosine * cosineHemispherePdf(side, wi);
    if (pCosine < 1) pdf += (1 - pCosine) * phongLobePdf(reflect(wo, side), material.exponent, wi);
    return pdf;
}

Rgb directionalAlbedo(const Material& material, const Vec3& n, const Vec3& wi, int samples) {
    const Vec3 side = reflectingSide(material, n, wi);
    if (side == Vec3{0, 0, 0}) return {};
    Rgb albedo = material.diffuse;
    if (material.model != BrdfModel::Phong || material.specular.isBlack()) return albedo;

    const double e = material.exponent;
    const double cosTheta = std::min(1.0, dot(side, wi));  // angle of the mirror direction too
    const double sinTheta = std::sqrt(std::max(0.0, 1 - cosTheta * cosTheta));
    const int cells = std::max(1, samples);
    double integral = 0;
    for (int k = 0; k < cells; ++k) {
        const double s = (k + 0.5) / cells;
        const double mu = std::pow(s, 1 / (e + 1));
        // n·w = a + b cos φ for w at angle α (cos α = μ) from the mirror direction.
        const double a = mu * cosTheta;
        const double b = std::sqrt(std::max(0.0, 1 - mu * mu)) * sinTheta;
        double meanPositive;
        if (b <= std::abs(a)) {
            meanPositive = a > 0 ? a : 0;
        } else {
            const double phi0 = std::acos(-a / b);
            meanPositive = (a * phi0 + b * std::sin(phi0)) * kInvPi;
        }
        integral += meanPositive;
    }
    integral /= cells;
    albedo += material.specular * ((e + 2) / (e + 1) * integral);
    return albedo;
}

}  // namespace dirclust
