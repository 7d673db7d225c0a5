#include "dirclust/sh.h"

#include <array>
#include <cmath>

#include "dirclust/error.h"

namespace dirclust {

namespace {

struct ShTables {
    // K_lm·√2 for m > 0, K_l0 for m = 0; (2m−1)!! for P̃_m^m.
    std::array<double, shCount(kMaxShOrder)> normalisation{};
    std::array<double, kMaxShOrder + 1> doubleFactorial{};
    ShTables() {
        for (int l = 0; l <= kMaxShOrder; ++l)
            for (int m = 0; m <= l; ++m) {
                double ratio = 1;  // (l−m)!/(l+m)!
                for (int k = l - m + 1; k <= l + m; ++k) ratio /= k;
                double k = std::sqrt((2 * l + 1) / (4 * kPi) * ratio);
                normalisation[size_t(shIndex(l, m))] = m == 0 ? k : k * std::sqrt(2.0);
            }
        doubleFactorial[0] = 1;
        for (int m = 1; m <= kMaxShOrder; ++m) doubleFactorial[size_t(m)] = doubleFactorial[size_t(m - 1)] * (2 * m - 1);
    }
};
const ShTables& tables() {
    static const ShTables t;
    return t;
}

/// Orders 0-2 (the default cluster order: a quarter of the solver's SH evaluations are
/// in the gather's hot loop) unrolled, with the same operations as the recurrence below, so
/// the values are bit for bit the same.
template <typename T>
void evaluateLow(int order, const Vec3& w, T* out, const ShTables& t) {
    const auto& k = t.normalisation;
    out[0] = T(k[0] * 1.0);
    if (order == 0) return;
    const double z = w.z;
    // m = 0: P̃_1 = z, P̃_2 = (3 z P̃_1 − 1)/2; m = 1: P̃ = 1, 3 z; m = 2: P̃ = 3.
    out[shIndex(1, 0)] = T(k[size_t(shIndex(1, 0))] * (z * 1 * 1.0));
    const double c1 = 1 * w.x - 0 * w.y, s1 = 1 * w.y + 0 * w.x;
    out[shIndex(1, 1)] = T(k[size_t(shIndex(1, 1))] * 1.0 * c1);
    out[shIndex(1, -1)] = T(k[size_t(shIndex(1, 1))] * 1.0 * s1);
    if (order == 1) return;
    const double p20 = ((2 * 2 - 1) * z * (z * 1 * 1.0) - (2 + 0 - 1) * 1.0) / (2 - 0);
    out[shIndex(2, 0)] = T(k[size_t(shIndex(2, 0))] * p20);
    const double p21 = z * (2 * 1 + 1) * 1.0;
    out[shIndex(2, 1)] = T(k[size_t(shIndex(2, 1))] * p21 * c1);
    out[shIndex(2, -1)] = T(k[size_t(shIndex(2, 1))] * p21 * s1);
    const double c2 = c1 * w.x - s1 * w.y, s2 = c1 * w.y + s1 * w.x;
    out[shIndex(2, 2)] = T(k[size_t(shIndex(2, 2))] * 3.0 * c2);
    out[shIndex(2, -2)] = T(k[size_t(shIndex(2, 2))] * 3.0 * s2);
}

template <typename T>
void evaluate(int order, const Vec3& w, T* out) {
    DC_CHECK(order >= 0 && order <= kMaxShOrder);
    const ShTables& t = tables();
    if (order <= 2) return evaluateLow(order, w, out, t);
    const double z = w.z;
    // Re/Im of (x + iy)^m = sin^m θ·(cos mφ, sin mφ); P̃_l^m = P_l^m / sin^m θ by recurrence.
    double cm = 1, sm = 0;
    for (int m = 0; m <= order; ++m) {
        double pmm = t.doubleFactorial[size_t(m)];
        double pPrev = 0, p = pmm;
        for (int l = m; l <= order; ++l) {
            if (l == m + 1) {
                pPrev = p;
                p = z * (2 * m + 1) * pmm;
            } else if (l > m + 1) {
                const double next = ((2 * l - 1) * z * p - (l + m - 1) * pPrev) / (l - m);
                pPrev = p;
                p = next;
            }
            const double k = t.normalisation[size_t(shIndex(l, m))] * p;
            if (m == 0) {
                out[shIndex(l, 0)] = T(k);
            } else {
                out[shIndex(l, m)] = T(k * cm);
                out[shIndex(l, -m)] = T(k * sm);
            }
        }
        const double c = cm * w.x - sm * w.y;
        sm = cm * w.y + sm * w.x;
        cm = c;
    }
}

}  // namespace

void shEvaluate(int order, const Vec3& w, double* out) { evaluate(order, w, out); }
void shEvaluate(int order, const Vec3& w, float* out) { evaluate(order, w, out); }

double tangentSphereCoefficient(int l) {
    if (l == 0) return kPi;
    if (l == 1) return 2 * kPi / 3;
    if (l % 2 == 1) return 0;
    // 2π·(−1)^{l/2−1}/((l+2)(l−1)) · l!/(2^l ((l/2)!)²); the last factor is C(l, l/2)/2^l.
    double binom = 1;
    for (int k = 1; k <= l / 2; ++k) binom = binom * (l / 2 + k) / k;
    const double sign = ((l / 2 - 1) % 2 == 0) ? 1.0 : -1.0;
    return 2 * kPi * sign / ((l + 2.0) * (l - 1.0)) * binom / std::pow(2.0, l);
}

double absCosineCoefficient(int l) { return l % 2 == 0 ? 2 * tangentSphereCoefficient(l) : 0.0; }

double shWindowFactor(ShWindow window, int l, int order) {
    const double x = kPi * l / (order + 1.0);
    switch (window) {
        case ShWindow::None: return 1;
        case ShWindow::Hanning: return 0.5 * (1 + std::cos(x));
        case ShWindow::Lanczos: return l == 0 ? 1.0 : std::sin(x) / x;
    }
    return 1;
}

void shAddTangentSphere(int order, const Vec3& n, double scale, double* out, ShWindow window) {
    std::array<double, shCount(kMaxShOrder)> y;
    shEvaluate(order, n, y.data());
    for (int l = 0; l <= order; ++l) {
        const double a = tangentSphereCoefficient(l) * shWindowFactor(window, l, order) * scale;
        if (a == 0) continue;
        for (int m = -l; m <= l; ++m) out[shIndex(l, m)] += a * y[size_t(shIndex(l, m))];
    }
}

double shEvalSum(int order, const double* coeffs, const Vec3& w) {
    std::array<double, shCount(kMaxShOrder)> y;
    shEvaluate(order, w, y.data());
    double s = 0;
    for (int i = 0; i < shCount(order); ++i) s += coeffs[i] * y[size_t(i)];
    return s;
}

void gaussLegendre(int n, std::vector<double>& x, std::vector<double>& w) {
    DC_CHECK(n >= 1);
    x.assign(size_t(n), 0.0);
    w.assign(size_t(n), 0.0);
    for (int i = 0; i < n; ++i) {
        // Newton iteration on P_n from the Chebyshev-like initial guess.
        double r = std::cos(kPi * (i + 0.75) / (n + 0.5));
        double dp = 1;
        for (int it = 0; it < 100; ++it) {
            double p0 = 1, p1 = r;
            for (int k = 2; k <= n; ++k) {
                const double p2 = ((2 * k - 1) * r * p1 - (k - 1) * p0) / k;
                p0 = p1;
                p1 = p2;
            }
            dp = n * (r * p1 - p0) / (r * r - 1);
            const double dr = p1 / dp;
            r -= dr;
            if (std::abs(dr) < 1e-15) break;
        }
        x[size_t(i)] = r;
        w[size_t(i)] = 2 / ((1 - r * r) * dp * dp);
    }
}

ShQuadrature::ShQuadrature(int degree) {
    DC_CHECK(degree >= 0);
    // Gauss–Legendre with n nodes is exact to degree 2n−1 in cos θ; φ with 2n nodes is exact
    // for trigonometric degree < 2n; together exact for spherical polynomials of degree <= 2n−1.
    const int n = degree / 2 + 1;
    std::vector<double> x, wgt;
    gaussLegendre(n, x, wgt);
    const int nPhi = 2 * n;
    for (int i = 0; i < n; ++i) {
        const double z = x[size_t(i)];
        const double s = std::sqrt(std::max(0.0, 1 - z * z));
        for (int j = 0; j < nPhi; ++j) {
            const double phi = 2 * kPi * (j + 0.5) / nPhi;
            m_directions.push_back({s * std::cos(phi), s * std::sin(phi), z});
            m_weights.push_back(wgt[size_t(i)] * 2 * kPi / nPhi);
        }
    }
}

ShRotation::ShRotation(int order, const double* M) : m_order(order) {
    DC_CHECK(order >= 0 && order <= kMaxShOrder);
    // R_ij = ∫ Y_i(ω) Y_j(Mᵀω) dω; the integrand has degree 2l per band, so a quadrature of
    // degree 2·order is exact and R is the exact rotation (band-diagonal).
    ShQuadrature q(2 * order);
    m_bands.resize(size_t(order + 1));
    for (int l = 0; l <= order; ++l) m_bands[size_t(l)].assign(size_t((2 * l + 1) * (2 * l + 1)), 0.0);
    std::vector<double> y(size_t(shCount(order))), yr(size_t(shCount(order)));
    for (size_t k = 0; k < q.size(); ++k) {
        const Vec3& w = q.direction(k);
        const Vec3 wr{M[0] * w.x + M[3] * w.y + M[6] * w.z, M[1] * w.x + M[4] * w.y + M[7] * w.z,
                      M[2] * w.x + M[5] * w.y + M[8] * w.z};
        shEvaluate(order, w, y.data());
        shEvaluate(order, wr, yr.data());
        for (int l = 0; l <= order; ++l) {
            const int d = 2 * l + 1;
            for (int a = 0; a < d; ++a)
                for (int b = 0; b < d; ++b)
                    m_bands[size_t(l)][size_t(a * d + b)] +=
                        q.weight(k) * y[size_t(l * l + a)] * yr[size_t(l * l + b)];
        }
    }
}

void ShRotation::apply(const double* in, double* out) const {
    for (int l = 0; l <= m_order; ++l) {
        const int d = 2 * l + 1;
        const auto& R = m_bands[size_t(l)];
        for (int a = 0; a < d; ++a) {
            double s = 0;
            for (int b = 0; b < d; ++b) s += R[size_t(a * d + b)] * in[l * l + b];
            out[l * l + a] = s;
        }
    }
}

}  // namespace dirclust
