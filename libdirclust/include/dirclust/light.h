// Radiant intensity of point lights (docs/how-it-works.md). Pure functions, thread-safe, no I/O.
#pragma once

#include "dirclust/scene.h"
#include "dirclust/vec.h"

namespace dirclust {

/// Angular profile of a spot light in [0,1] for the cosine of the angle between the spot
/// axis and the emission direction: smoothstep(cos(cone), cos(cone − falloff), cosToAxis),
/// i.e. 0 outside the cone (angle >= cone_deg), 1 inside the inner cone
/// (angle <= cone_deg − falloff_deg) and t²(3 − 2t) in between, with t the linear position
/// in cosine. The inner angle is clamped at 0 (falloff_deg >= cone_deg fades from the
/// axis), and falloff_deg = 0 gives a hard edge (1 inside the cone, 0 outside).
double spotProfile(const Light& light, double cosToAxis);

/// Radiant intensity I(ω) in W/sr per channel emitted along `dirFromLight` (any non-zero
/// length; normalised here). Point: `intensity`; Spot: `intensity`·spotProfile;
/// ShDistribution: Σ_lm c_lm Y_lm(ω) of sh.h per channel, clamped at 0. Throws
/// dirclust::Error when the SH coefficient count is not (L+1)² with L <= kMaxShOrder.
Rgb lightIntensity(const Light& light, const Vec3& dirFromLight);

/// Total power ∫ I(ω) dω in W per channel: 4π·I (point), 2π·I·((1 − c₁) + (c₁ − c₀)/2)
/// with c₀ = cos(cone), c₁ = cos(inner angle) (spot; the smoothstep averages 1/2 over its
/// range in cosine), and for SH a product quadrature of the clamped distribution
/// (Gauss–Legendre × uniform azimuth, 64 × 128 nodes; clamping makes it inexact at the
/// zero crossings, to about 1e-4 relative for smooth distributions).
Rgb lightPower(const Light& light);

/// SH order L of a ShDistribution light from its coefficient count; throws dirclust::Error
/// naming the light when the count is not a square (L+1)² with L <= kMaxShOrder.
int lightShOrder(const Light& light);

}  // namespace dirclust
