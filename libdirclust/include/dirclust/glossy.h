// Glossy scattering in spherical harmonics (docs/how-it-works.md, paper Eq. 12): turns the light
// arriving at a surface element into the radiant intensity it reflects, for any surface
// orientation.
//
// Quantities and conventions (SH as in sh.h: real, orthonormal, no Condon–Shortley phase):
// - Incident light is a distribution over *propagation* directions ω' (unit, pointing from
//   the source to the receiver) of irradiance measured perpendicular to ω' (W/m²/sr, or
//   W/m² per impulse): D(ω') = Σ_k E⊥_k δ(ω' − ω_k), accumulated in SH as
//   D_lm = Σ_k E⊥_k Y_lm(ω_k). The element's irradiance from impulse k is E⊥_k·T_n(−ω_k).
// - Outgoing radiant intensity (W/sr) of an element of area A (m²) and unit normal n:
//     I(ω) = A·T_n(ω)·∫ f_r(−ω' → ω)·T_n(−ω')·D(ω') dω',
//   f_r from brdf.h (the direction toward the light is −ω'). A two-sided material adds the
//   same with −n.
//
// Method. In the element's frame (n = +z) the map D → I/A is linear and commutes with
// rotations about z, so it is a matrix M (shCount(orderOut) × shCount(orderIn)) that is
// block-diagonal in m and the same for ±m. With k_d, k_s of one channel,
// M = k_d·M_d + k_s·M_s:
// - M_d = (1/π)·a·tᵀ (rank one): a_l0 = Â_l·Y_l0(+z) projects T_z(ω), t_l0 = Â_l·Y_l0(−z)
//   is the irradiance functional ∫ D(ω') T_z(−ω') dω'. Exact.
// - M_s: the mirror of the incoming direction is P·ω' with P = diag(1,1,−1), and the
//   Phong lobe g(c) = (e+2)/(2π)·max(0,c)^e is zonal about it. Funk–Hecke with the
//   eigenvalues λ_k = 2π∫ g(c) P_k(c) dc (phongLobeCoefficient; equivalently
//   √(4π/(2k+1)) times the zonal SH coefficient 2π∫ g(c) Y_k0(c) dc) gives
//     M_s = W·diag(λ)·W·S,   W_lk = ∫ Y_lm T_z Y_km dω,   S = diag((−1)^{l+m}),
//   where S is the mirror z → −z on real SH (Y_lm(x,y,−z) = (−1)^{l+m} Y_lm(x,y,z)) and
//   W is the Galerkin matrix of multiplication by T_z, computed exactly by Gauss–Legendre
//   (its integrands are polynomials on the upper hemisphere). The only approximation is
//   the truncation of the Funk–Hecke sum at a kernel order K (kernelOrder()); the
//   resulting error of every entry of M_s is at most kernelTailBound() (≈1e-11 for
//   exponents 2..4000, 2e-9 at e = 1, 1e-6 at e = 0, growing above e ≈ 6000).
// So, up to that bound, M is the exact Galerkin matrix of the operator: given D's
// coefficients, the output is the exact L2 projection of I onto order orderOut. What is
// truncated is the representation itself: D is band-limited to orderIn (an impulse
// becomes a blurred, ringing lobe) and I to orderOut (a narrow highlight is blurred and
// rings; see docs/glossy.md for the measured error against order and exponent).
//
// Energy. ∫ I dω = √(4π)·I_00, which neither the output truncation nor any window changes
// (all windows have factor 1 at l = 0). For the exact operator ∫ I dω = A·Σ_k E_k·ρ(−ω_k)
// ≤ A·Σ_k E_k (directional albedo ρ ≤ 1). Band-limiting D to orderIn replaces the
// albedo-weighted cosine T_n(−ω')·ρ(−ω') by its projection, which overshoots by a few
// per cent near the normal and is not zero below the horizon (at e = 40: +5.4%/−5.9..+10.6%
// of E⊥ at orderIn 2, ±0.4% at orderIn 8); addImpulse avoids this by projecting each
// impulse exactly. Clamping (evalClamped) then adds the energy of the negative lobes: for
// e = 40 at order 8, +58% without a window, +3.7% with Hanning, +5.6% with Lanczos.
#pragma once

#include "dirclust/scene.h"
#include "dirclust/sh.h"
#include "dirclust/vec.h"

#include <array>
#include <vector>

namespace dirclust {

/// Funk–Hecke eigenvalue λ_l = 2π ∫₋₁¹ g(c) P_l(c) dc of the normalised Phong lobe
/// g(c) = (e+2)/(2π)·max(0,c)^e, so that ∫ g(ω·r) Y_lm(ω) dω = λ_l Y_lm(r). Dimensionless;
/// λ_0 = (e+2)/(e+1). Exact (closed-form recurrence). exponent >= 0, l >= 0 (else
/// InternalError). Thread-safe.
double phongLobeCoefficient(double exponent, int l);

/// SH order that the Phong lobe of `exponent` needs: the smallest L >= 2 at which the
/// truncated lobe g has a relative L2 error <= relativeL2Error (the default 5% keeps
/// 99.75% of the lobe's L2 energy; 0.224 keeps 95%), or `cap` if none does (docs/glossy.md
/// tabulates it). cap in [2, kMaxShOrder], exponent >= 0, relativeL2Error in (0, 1);
/// otherwise throws Error. Thread-safe.
int glossyOrderForExponent(double exponent, int cap, double relativeL2Error = 0.05);

/// max(0, Σ coeffs_i Y_i(w)): an SH intensity or radiance evaluated for transfer or output,
/// never negative. coeffs holds shCount(order) values; w is unit. Thread-safe.
double evalClamped(int order, const double* coeffs, const Vec3& w);

/// The rotation between world coordinates and the local frame of a unit normal n = (sin θ
/// cos φ, sin θ sin φ, cos θ): localFromWorld = R_y(−θ)·R_z(−φ) maps n to +z, with tangent
/// (cos θ cos φ, cos θ sin φ, −sin θ) and bitangent (−sin φ, cos φ, 0). SH vectors are
/// rotated exactly as R_z·X₋·R_z·X₊ (R_y(β) = R_x(−90°)·R_z(β)·R_x(90°)): the 90° band
/// matrices are built once per process by sh.h's ShRotation, the z-rotations are cos/sin of
/// mφ and mθ, so construction is O(order) and toLocal/toWorld cost about two dense band
/// products (≈5 µs at order 16; the first frame of the process pays ≈20 ms for the 90°
/// tables). Immutable and thread-safe; cheap to copy.
class ShFrame {
public:
    /// order in [0, kMaxShOrder]; normal unit (|n| within 1e-6 of 1), else throws Error.
    ShFrame(int order, const Vec3& normal);
    int order() const { return m_order; }
    const Vec3& normal() const { return m_normal; }
    const Vec3& tangent() const { return m_tangent; }
    const Vec3& bitangent() const { return m_bitangent; }
    /// SH vectors of shCount(order()) values (in and out may alias): the function f_world
    /// becomes f_local(ω) = f_world(worldFromLocal·ω), and back.
    void toLocal(const double* world, double* local) const;
    void toWorld(const double* local, double* world) const;
    /// A direction in the local frame (n = +z).
    Vec3 directionToLocal(const Vec3& world) const;

private:
    int m_order;
    Vec3 m_normal, m_tangent, m_bitangent;
    // cos(mφ), sin(mφ), cos(mθ), sin(mθ) for m = 0..order.
    std::array<double, kMaxShOrder + 1> m_cosPhi{}, m_sinPhi{}, m_cosTheta{}, m_sinTheta{};
    const ShRotation* m_xPlus90;   // R_x(+90°), shared, of this order
    const ShRotation* m_xMinus90;  // R_x(−90°)
};

/// The BRDF transfer of one material between SH orders (see the header comment).
/// Immutable and thread-safe after construction; apply/addImpulse do not allocate.
class GlossyTransfer {
public:
    /// Precomputes M_d and M_s for `material` (Lambertian or Phong; twoSided honoured).
    /// orderIn, orderOut in [0, kMaxShOrder]; `window` damps the output bands by
    /// shWindowFactor(window, l, orderOut) (energy unchanged). Throws Error on an order out
    /// of range or a negative or non-finite exponent or reflectance. Costs under 2 ms, up to
    /// ≈30 ms at order 16 for exponents below 2 or above ≈4000 (K reaches its cap of 512).
    GlossyTransfer(const Material& material, int orderIn, int orderOut,
                   ShWindow window = ShWindow::None);

    int orderIn() const { return m_orderIn; }
    int orderOut() const { return m_orderOut; }
    ShWindow window() const { return m_window; }
    /// Order K at which the Funk–Hecke sum of the specular part is truncated.
    int kernelOrder() const { return m_kernelOrder; }
    /// Bound on the absolute error, due to that truncation, of every entry of M_s and of
    /// every coefficient addImpulseLocal adds, per unit k_s·A·E⊥·T_n(−ω) (dimensionless).
    double kernelTailBound() const { return m_kernelTailBound; }

    /// intensityLocal = A·M·incidentLocal for colour `channel` (0..2), both in the local
    /// frame: incidentLocal has shCount(orderIn()) values (W/m² per sr of propagation
    /// direction), intensityLocal receives shCount(orderOut()) values (W/sr). area in m².
    /// Cost O(orderOut·orderIn·min(orderIn, orderOut)) (≈1 µs at order 8). Arrays must not
    /// alias.
    void applyLocal(int channel, double area, const double* incidentLocal,
                    double* intensityLocal) const;
    /// The same in world coordinates for the element of `frame` (frame.order() >=
    /// max(orderIn, orderOut), else InternalError). Cost adds two frame rotations. The
    /// arrays may alias.
    void apply(int channel, const ShFrame& frame, double area, const double* incidentWorld,
               double* intensityWorld) const;
    /// Convenience that builds the frame of unit normal n.
    void apply(int channel, const Vec3& n, double area, const double* incidentWorld,
               double* intensityWorld) const;

    /// Adds the exact order-orderOut projection of the intensity reflected from one impulse
    /// (irradiancePerp E⊥ in W/m², unit propagation direction in world coordinates) to
    /// intensityWorld (shCount(orderOut()) values, W/sr). No input truncation: the result
    /// is exact up to kernelTailBound-sized terms. Light arriving from behind a one-sided
    /// element adds nothing. Cost O(orderOut²·K) plus one frame rotation (≈2 µs at order 8,
    /// e = 40); for many impulses accumulate addImpulseLocal in the local frame and rotate
    /// once.
    void addImpulse(int channel, const ShFrame& frame, double area, double irradiancePerp,
                    const Vec3& direction, double* intensityWorld) const;
    /// The same with the direction and the output in the local frame.
    void addImpulseLocal(int channel, double area, double irradiancePerp,
                         const Vec3& directionLocal, double* intensityLocal) const;

private:
    // Block of band m (same for ±m): rows l = m..orderOut, columns l' = m..orderIn.
    struct Block {
        int rows = 0, cols = 0;
        std::vector<double> diffuse, specular;  // row-major, window and two-sidedness folded in
    };
    int m_orderIn, m_orderOut;
    ShWindow m_window;
    Rgb m_kd, m_ks;
    bool m_twoSided;
    bool m_glossy;
    double m_exponent;
    int m_kernelOrder = 0;
    double m_kernelTailBound = 0;
    std::vector<Block> m_blocks;               // index m = 0..min(orderIn, orderOut)
    std::vector<double> m_diffuseImpulse;      // per l <= orderOut: w_l·Â_l·Y_l0(z)/π
    // Per m <= orderOut: rows l = m..orderOut, columns k = m..K: w_l·W_lk·λ_k.
    std::vector<std::vector<double>> m_impulseKernel;
};

}  // namespace dirclust
