// Real spherical harmonics.
//
// Convention: real, orthonormal over the unit sphere (∫ Y_lm Y_l'm' dω = δ_ll' δ_mm'),
// WITHOUT the Condon–Shortley phase, indexed i = l(l+1) + m, 0 <= l <= L, -l <= m <= l:
//   Y_00 = 1/(2√π),  Y_1,-1 = √(3/4π)·y,  Y_10 = √(3/4π)·z,  Y_11 = √(3/4π)·x
// (all positive along their axis). For m > 0: Y_lm = √2 K_lm P_l^m(z) cos(mφ), for m < 0:
// √2 K_l|m| P_l^|m|(z) sin(|m|φ), with K_lm = √((2l+1)/(4π)·(l−m)!/(l+m)!) and P_l^m the
// associated Legendre function without the (−1)^m factor. Orders up to kMaxShOrder.
#pragma once

#include <vector>

#include "dirclust/vec.h"

namespace dirclust {

constexpr int kMaxShOrder = 16;

constexpr int shCount(int order) { return (order + 1) * (order + 1); }
constexpr int shIndex(int l, int m) { return l * (l + 1) + m; }

/// Evaluates all Y_lm(w), l <= order, into out[0..shCount(order)). `w` must be unit.
/// Thread-safe; no allocation.
void shEvaluate(int order, const Vec3& w, double* out);
void shEvaluate(int order, const Vec3& w, float* out);

/// Convolution coefficient Â_l of the tangent-sphere function T_n(ω) = max(0, n·ω):
/// T_n(ω) = Σ_lm Â_l Y_lm(n) Y_lm(ω). Â_0 = π, Â_1 = 2π/3, Â_2 = π/4, 0 for odd l > 1.
double tangentSphereCoefficient(int l);
/// Coefficient of |n·ω|: 2Â_l for even l, 0 for odd l.
double absCosineCoefficient(int l);

/// Per-band window factors that damp ringing: None (1), Hanning (1+cos(πl/(L+1)))/2,
/// Lanczos sigma sinc(πl/(L+1)).
enum class ShWindow { None, Hanning, Lanczos };
double shWindowFactor(ShWindow window, int l, int order);

/// Adds scale·T_n(·) to an SH vector: out_lm += scale·Â_l·w_l·Y_lm(n).
void shAddTangentSphere(int order, const Vec3& n, double scale, double* out,
                        ShWindow window = ShWindow::None);

/// Evaluates f(w) = Σ coeffs_i Y_i(w).
double shEvalSum(int order, const double* coeffs, const Vec3& w);

/// Gauss–Legendre nodes and weights on [−1, 1] (n >= 1): exact for polynomials of degree
/// <= 2n − 1. Newton iteration on P_n to 1e-15.
void gaussLegendre(int n, std::vector<double>& x, std::vector<double>& w);

/// A product quadrature on the sphere (Gauss–Legendre in cos θ × uniform in φ) that
/// integrates every polynomial of degree <= 2·order + extra exactly. Nodes are unit
/// vectors; weights sum to 4π.
class ShQuadrature {
public:
    explicit ShQuadrature(int degree);
    size_t size() const { return m_weights.size(); }
    const Vec3& direction(size_t i) const { return m_directions[i]; }
    double weight(size_t i) const { return m_weights[i]; }

private:
    std::vector<Vec3> m_directions;
    std::vector<double> m_weights;
};

/// Projects f onto SH of `order` with the quadrature: coeffs_i = Σ_q w_q f(ω_q) Y_i(ω_q).
template <typename F>
void shProject(int order, const ShQuadrature& quadrature, F&& f, double* coeffs) {
    std::vector<double> y(size_t(shCount(order)));
    for (int i = 0; i < shCount(order); ++i) coeffs[i] = 0;
    for (size_t q = 0; q < quadrature.size(); ++q) {
        shEvaluate(order, quadrature.direction(q), y.data());
        const double v = f(quadrature.direction(q)) * quadrature.weight(q);
        for (int i = 0; i < shCount(order); ++i) coeffs[i] += v * y[size_t(i)];
    }
}

/// Rotation of SH coefficient vectors: the matrix R such that (R c)(ω) = c(Mᵀω) for the
/// 3×3 rotation M (row-major), i.e. the function rotated by M. Built by projection with an
/// exact quadrature, block-diagonal per band.
class ShRotation {
public:
    ShRotation(int order, const double* rotationRowMajor3x3);
    void apply(const double* in, double* out) const;
    int order() const { return m_order; }

private:
    int m_order;
    std::vector<std::vector<double>> m_bands;  // (2l+1)^2 per band, row-major
};

}  // namespace dirclust
