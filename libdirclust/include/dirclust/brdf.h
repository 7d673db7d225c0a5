// BRDFs of the scene model (docs/how-it-works.md): evaluation, importance sampling and directional
// albedo. No I/O, no state: every function is pure and thread-safe.
//
// Conventions for every function below:
// - `n` is the unit geometric normal of the surface (front side, scene.h); `wi` points
//   from the surface toward the light, `wo` toward the viewer; all directions are unit.
// - A one-sided material reflects only when both directions are on the front side
//   (n·wi > 0 and n·wo > 0). A two-sided material also reflects when both are on the back,
//   as if its normal were −n. Directions on opposite sides give zero (no transmission).
// - BRDF values are in 1/sr, per colour channel; pdfs are per unit solid angle (1/sr).
//
// Models:
// - Lambertian: f = ρ/π with ρ = Material::diffuse.
// - Modified Phong (Lafortune & Willems 1994): f = k_d/π + k_s·(e+2)/(2π)·cos^e α, with
//   α the angle between wo and the mirror of wi about the normal, cos α clamped at 0,
//   k_d = Material::diffuse, k_s = Material::specular, e = Material::exponent. It is
//   reciprocal, and for k_d + k_s ≤ 1 its directional albedo is ≤ 1 at every angle
//   (equal to k_d + k_s at normal incidence).
#pragma once

#include "dirclust/scene.h"
#include "dirclust/vec.h"

namespace dirclust {

/// f_r(wi → wo) in 1/sr. Zero below the surface (see the header comment for two-sided).
Rgb brdfEval(const Material& material, const Vec3& n, const Vec3& wi, const Vec3& wo);

/// Normal of the side of the surface that `w` lies on, if that side reflects: n when
/// n·w > 0, −n when n·w < 0 and the material is two-sided, otherwise the zero vector.
Vec3 reflectingSide(const Material& material, const Vec3& n, const Vec3& w);

/// Mirror of w about the unit normal n: 2(n·w)n − w.
inline Vec3 reflect(const Vec3& w, const Vec3& n) { return 2.0 * dot(n, w) * n - w; }

/// Cosine-weighted direction on the hemisphere around unit `axis` from two uniform
/// numbers in [0,1); pdf = max(0, axis·w)/π.
Vec3 sampleCosineHemisphere(const Vec3& axis, double u1, double u2);
double cosineHemispherePdf(const Vec3& axis, const Vec3& w);

/// Direction distributed as cos^e α around unit `axis` on the cap α < 90° from two uniform
/// numbers in [0,1); pdf = (e+1)/(2π)·cos^e α (zero outside the cap). exponent >= 0.
Vec3 samplePhongLobe(const Vec3& axis, double exponent, double u1, double u2);
double phongLobePdf(const Vec3& axis, double exponent, const Vec3& w);

/// Probability with which sampleBrdf draws from the cosine lobe rather than the Phong lobe:
/// 1 for Lambertian (and for a material that reflects nothing), otherwise
/// Σk_d / (Σk_d + Σk_s) over the channels.
double cosineLobeProbability(const Material& material);

/// A direction drawn by sampleBrdf with its pdf (1/sr, of the whole mixture) and the
/// estimator weight f_r(wi → wo)·|n·wi| / pdf (zero when the direction does not reflect).
struct BrdfSample {
    Vec3 wi;
    double pdf = 0;
    Rgb weight;
};

/// Importance-samples an incoming direction for outgoing `wo`: with probability
/// cosineLobeProbability a cosine-weighted direction about the reflecting side's normal,
/// otherwise a Phong-lobe direction about the mirror of wo. `uLobe`, `u1`, `u2` are
/// uniform in [0,1). Returns pdf = 0 when wo is on a side that does not reflect.
BrdfSample sampleBrdf(const Material& material, const Vec3& n, const Vec3& wo, double uLobe,
                      double u1, double u2);
/// The pdf of sampleBrdf producing `wi` for outgoing `wo` (1/sr; integrates to 1 over
/// the sphere when wo is on a reflecting side, else identically 0).
double brdfPdf(const Material& material, const Vec3& n, const Vec3& wo, const Vec3& wi);

/// Directional albedo ρ(wi) = ∫ f_r(wi → wo) |n·wo| dwo over the reflecting hemisphere,
/// per channel, dimensionless in [0, k_d + k_s]. The diffuse term is exact (k_d); the
/// Phong term is integrated in coordinates about the mirror direction r of wi: with
/// μ = cos α and s = μ^(e+1) it equals k_s·(e+2)/(e+1)·∫₀¹ ḡ(s^(1/(e+1))) ds, where
/// ḡ(μ) = (1/2π)∫(n·w)⁺ dφ around r has a closed form, and the s-integral uses the
/// midpoint rule with `samples` (>= 1) cells. ḡ is the mean over φ of functions that are
/// unimodal in α and lie in [0,1], so its total variation is at most 2 and the quadrature
/// error is at most k_s·(e+2)/(e+1)·2/samples (<= 3·k_s/samples).
Rgb directionalAlbedo(const Material& material, const Vec3& n, const Vec3& wi, int samples);

}  // namespace dirclust
