#include "dirclust/glossy.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>
#include <string>

#include "dirclust/error.h"

namespace dirclust {

namespace {

// Largest Funk–Hecke order of the specular kernel. Gaussian-like decay λ_k ≈ λ_0·e^{−k²/2e}
// reaches 1e-9 at k ≈ 6.4√e, so this covers exponents up to ≈ 6000 at full accuracy;
// beyond, kernelTailBound grows and says so.
constexpr int kMaxKernelOrder = 512;
// Relative size of the first neglected eigenvalue.
constexpr double kKernelTolerance = 1e-9;
// Impulse kernel columns are dropped from the end while the sum of what they could add
// stays below this (absolute, per coefficient, per unit E⊥ and k_s).
constexpr double kImpulseDropTolerance = 1e-11;

// Gauss–Legendre nodes and weights on [0, 1], exact for polynomials of degree <= 2n−1.
void gaussLegendreUnit(int n, std::vector<double>& x, std::vector<double>& w) {
    gaussLegendre(n, x, w);
    for (size_t i = 0; i < x.size(); ++i) {
        x[i] = 0.5 * (1 + x[i]);
        w[i] *= 0.5;
    }
}

// Normalised associated Legendre functions P̄_l^m(x), with Y_lm = P̄_l^m(cos θ)·{1,
// √2 cos mφ, √2 sin |m|φ} as in sh.h (no Condon–Shortley phase), by the stable three-term
// recurrence in normalised form (valid to high l). Its coefficients are tabulated once
// (thread-safe static) because the kernel evaluates hundreds of degrees per direction.
struct LegendreTable {
    static constexpr int kDegrees = kMaxKernelOrder + 1;
    std::vector<double> a, b, start;  // a, b: [m][l]; start: P̄_m^m / sin^m θ
    LegendreTable() : a(size_t((kMaxShOrder + 1) * kDegrees)), b(a.size()), start(size_t(kMaxShOrder + 1)) {
        double pmm = 0.5 / std::sqrt(kPi);
        for (int m = 0; m <= kMaxShOrder; ++m) {
            if (m > 0) pmm *= std::sqrt((2 * m + 1) / (2.0 * m));
            start[size_t(m)] = pmm;
            for (int l = m + 2; l < kDegrees; ++l) {
                const double l2 = double(l) * l, m2 = double(m) * m, lm1 = l - 1.0;
                a[size_t(m * kDegrees + l)] = std::sqrt((4 * l2 - 1) / (l2 - m2));
                b[size_t(m * kDegrees + l)] = std::sqrt((lm1 * lm1 - m2) / (4 * lm1 * lm1 - 1));
            }
        }
    }
};

// out[l − m] = P̄_l^m(x) for l = m..maxL (maxL <= kMaxKernelOrder, m <= kMaxShOrder).
void normalisedLegendre(int m, int maxL, double x, double* out) {
    static const LegendreTable table;
    const double s = std::sqrt(std::max(0.0, 1 - x * x));
    double pmm = table.start[size_t(m)];
    for (int k = 1; k <= m; ++k) pmm *= s;
    out[0] = pmm;
    if (maxL == m) return;
    double pPrev = pmm, p = std::sqrt(2 * m + 3.0) * x * pmm;
    out[1] = p;
    const double* a = &table.a[size_t(m * LegendreTable::kDegrees)];
    const double* b = &table.b[size_t(m * LegendreTable::kDegrees)];
    for (int l = m + 2; l <= maxL; ++l) {
        const double next = a[l] * (x * p - b[l] * pPrev);
        pPrev = p;
        p = next;
        out[l - m] = p;
    }
}

void checkOrder(const char* what, int order) {
    if (order < 0 || order > kMaxShOrder) {
        std::ostringstream s;
        s << "glossy transfer: " << what << " = " << order << " is outside [0, " << kMaxShOrder
          << "]";
        throw Error(s.str());
    }
}

void checkMaterial(const Material& material) {
    const std::string name = "material '" + material.name + "'";
    if (!std::isfinite(material.exponent) || material.exponent < 0) {
        std::ostringstream s;
        s << "glossy transfer: " << name << " exponent = " << material.exponent
          << " is not a finite number >= 0";
        throw Error(s.str());
    }
    for (int c = 0; c < 3; ++c) {
        const double kd = material.diffuse[c], ks = material.specular[c];
        if (!std::isfinite(kd) || kd < 0 || !std::isfinite(ks) || ks < 0) {
            std::ostringstream s;
            s << "glossy transfer: " << name << " channel " << c << ": diffuse = " << kd
              << ", specular = " << ks << " must be finite and >= 0";
            throw Error(s.str());
        }
    }
}

}  // namespace

double phongLobeCoefficient(double exponent, int l) {
    DC_CHECK(exponent >= 0 && l >= 0);
    // ∫₀¹ x^e P_l(x) dx = (e − l + 2)/(e + l + 1)·∫₀¹ x^e P_{l−2}(x) dx, starting from
    // 1/(e+1) and 1/(e+2); every factor has modulus < 1, so the recurrence is stable.
    double integral = (l % 2 == 0) ? 1 / (exponent + 1) : 1 / (exponent + 2);
    for (int k = 2 + l % 2; k <= l; k += 2) integral *= (exponent - k + 2) / (exponent + k + 1);
    return (exponent + 2) * integral;
}

int glossyOrderForExponent(double exponent, int cap, double relativeL2Error) {
    if (cap < 2 || cap > kMaxShOrder) {
        std::ostringstream s;
        s << "glossy order: cap = " << cap << " is outside [2, " << kMaxShOrder << "]";
        throw Error(s.str());
    }
    if (!std::isfinite(exponent) || exponent < 0) {
        std::ostringstream s;
        s << "glossy order: exponent = " << exponent << " is not a finite number >= 0";
        throw Error(s.str());
    }
    if (!(relativeL2Error > 0 && relativeL2Error < 1)) {
        std::ostringstream s;
        s << "glossy order: relative L2 error = " << relativeL2Error << " is outside (0, 1)";
        throw Error(s.str());
    }
    // The lobe g about its axis has zonal coefficients λ_l·√((2l+1)/4π) (Funk–Hecke) and
    // ‖g‖² = (e+2)²/(2π(2e+1)); the truncation error² is the energy of the bands above L.
    const double energy = (exponent + 2) * (exponent + 2) / (2 * kPi * (2 * exponent + 1));
    double kept = 0;
    for (int l = 0; l <= cap; ++l) {
        const double lambda = phongLobeCoefficient(exponent, l);
        kept += lambda * lambda * (2 * l + 1) / (4 * kPi);
        if (l >= 2 && energy - kept <= relativeL2Error * relativeL2Error * energy) return l;
    }
    return cap;
}

double evalClamped(int order, const double* coeffs, const Vec3& w) {
    return std::max(0.0, shEvalSum(order, coeffs, w));
}

// ---------------------------------------------------------------------------------------

namespace {

Vec3 checkedNormal(const Vec3& n) {
    if (!isFinite(n) || std::abs(length(n) - 1) > 1e-6) {
        std::ostringstream s;
        s << "SH frame: normal (" << n.x << ", " << n.y << ", " << n.z << ") is not unit";
        throw Error(s.str());
    }
    return normalize(n);
}

int checkedOrder(int order) {
    checkOrder("frame order", order);
    return order;
}

// R_x(±90°) for every order, built once (thread-safe static initialisation).
struct QuarterTurns {
    std::vector<ShRotation> plus, minus;
    QuarterTurns() {
        const double xPlus[9] = {1, 0, 0, 0, 0, -1, 0, 1, 0};   // y → z, z → −y
        const double xMinus[9] = {1, 0, 0, 0, 0, 1, 0, -1, 0};  // its transpose
        for (int order = 0; order <= kMaxShOrder; ++order) {
            plus.emplace_back(order, xPlus);
            minus.emplace_back(order, xMinus);
        }
    }
};
const QuarterTurns& quarterTurns() {
    static const QuarterTurns turns;
    return turns;
}

// Rotates the SH function by angle α about z, in place: (c₊, c₋) of cos mφ, sin mφ become
// (c₊ cos mα − c₋ sin mα, c₊ sin mα + c₋ cos mα); `sign` = −1 rotates by −α.
void rotateAboutZ(int order, const double* cosM, const double* sinM, double sign, double* c) {
    for (int l = 1; l <= order; ++l)
        for (int m = 1; m <= l; ++m) {
            const double cp = c[shIndex(l, m)], cm = c[shIndex(l, -m)];
            const double s = sign * sinM[m];
            c[shIndex(l, m)] = cp * cosM[m] - cm * s;
            c[shIndex(l, -m)] = cp * s + cm * cosM[m];
        }
}

}  // namespace

ShFrame::ShFrame(int order, const Vec3& normal)
    : m_order(checkedOrder(order)), m_normal(checkedNormal(normal)) {
    const double theta = std::acos(std::clamp(m_normal.z, -1.0, 1.0));
    const double phi = (m_normal.x == 0 && m_normal.y == 0) ? 0.0 : std::atan2(m_normal.y, m_normal.x);
    const double ct = std::cos(theta), st = std::sin(theta), cp = std::cos(phi), sp = std::sin(phi);
    m_tangent = {ct * cp, ct * sp, -st};
    m_bitangent = {-sp, cp, 0};
    for (int m = 0; m <= order; ++m) {
        m_cosPhi[size_t(m)] = std::cos(m * phi);
        m_sinPhi[size_t(m)] = std::sin(m * phi);
        m_cosTheta[size_t(m)] = std::cos(m * theta);
        m_sinTheta[size_t(m)] = std::sin(m * theta);
    }
    m_xPlus90 = &quarterTurns().plus[size_t(order)];
    m_xMinus90 = &quarterTurns().minus[size_t(order)];
}

// localFromWorld = R_y(−θ)·R_z(−φ) = R_x(−90°)·R_z(−θ)·R_x(90°)·R_z(−φ), applied right to left.
void ShFrame::toLocal(const double* world, double* local) const {
    std::array<double, shCount(kMaxShOrder)> a, b;
    const int n = shCount(m_order);
    std::copy(world, world + n, a.begin());
    rotateAboutZ(m_order, m_cosPhi.data(), m_sinPhi.data(), -1, a.data());
    m_xPlus90->apply(a.data(), b.data());
    rotateAboutZ(m_order, m_cosTheta.data(), m_sinTheta.data(), -1, b.data());
    m_xMinus90->apply(b.data(), a.data());
    std::copy(a.begin(), a.begin() + n, local);
}

// worldFromLocal = R_z(φ)·R_y(θ) = R_z(φ)·R_x(−90°)·R_z(θ)·R_x(90°).
void ShFrame::toWorld(const double* local, double* world) const {
    std::array<double, shCount(kMaxShOrder)> a, b;
    const int n = shCount(m_order);
    std::copy(local, local + n, a.begin());
    m_xPlus90->apply(a.data(), b.data());
    rotateAboutZ(m_order, m_cosTheta.data(), m_sinTheta.data(), +1, b.data());
    m_xMinus90->apply(b.data(), a.data());
    rotateAboutZ(m_order, m_cosPhi.data(), m_sinPhi.data(), +1, a.data());
    std::copy(a.begin(), a.begin() + n, world);
}

Vec3 ShFrame::directionToLocal(const Vec3& w) const {
    return {dot(m_tangent, w), dot(m_bitangent, w), dot(m_normal, w)};
}

// ---------------------------------------------------------------------------------------

GlossyTransfer::GlossyTransfer(const Material& material, int orderIn, int orderOut,
                               ShWindow window)
    : m_orderIn(orderIn),
      m_orderOut(orderOut),
      m_window(window),
      m_twoSided(material.twoSided) {
    checkOrder("orderIn", orderIn);
    checkOrder("orderOut", orderOut);
    checkMaterial(material);
    m_kd = material.diffuse;
    m_glossy = material.model == BrdfModel::Phong && !material.specular.isBlack();
    m_ks = m_glossy ? material.specular : Rgb();
    m_exponent = material.exponent;

    const int lMax = std::max(orderIn, orderOut);
    const int mMax = std::min(orderIn, orderOut);
    std::vector<double> windowFactor(size_t(orderOut + 1));
    for (int l = 0; l <= orderOut; ++l) windowFactor[size_t(l)] = shWindowFactor(window, l, orderOut);
    auto sign = [](int k) { return (k % 2 == 0) ? 1.0 : -1.0; };
    // Two-sided: M + S·M·S, i.e. entries with odd l + l' cancel and even ones double.
    auto sides = [&](int l, int lp) { return m_twoSided ? ((l + lp) % 2 == 0 ? 2.0 : 0.0) : 1.0; };

    // Diffuse: a_l = Â_l Y_l0(+z), t_l' = Â_l' Y_l'0(−z) = (−1)^l' a_l'.
    std::vector<double> a(size_t(lMax + 1));
    for (int l = 0; l <= lMax; ++l)
        a[size_t(l)] = tangentSphereCoefficient(l) * std::sqrt((2 * l + 1) / (4 * kPi));
    m_diffuseImpulse.resize(size_t(orderOut + 1));
    for (int l = 0; l <= orderOut; ++l) m_diffuseImpulse[size_t(l)] = windowFactor[size_t(l)] * a[size_t(l)] * kInvPi;

    m_blocks.resize(size_t(mMax + 1));
    for (int m = 0; m <= mMax; ++m) {
        Block& block = m_blocks[size_t(m)];
        block.rows = orderOut - m + 1;
        block.cols = orderIn - m + 1;
        block.diffuse.assign(size_t(block.rows * block.cols), 0.0);
        block.specular.assign(size_t(block.rows * block.cols), 0.0);
        if (m != 0) continue;
        for (int l = 0; l <= orderOut; ++l)
            for (int lp = 0; lp <= orderIn; ++lp)
                block.diffuse[size_t(l * block.cols + lp)] = windowFactor[size_t(l)] * kInvPi *
                                                            a[size_t(l)] * sign(lp) * a[size_t(lp)] *
                                                            sides(l, lp);
    }
    if (!m_glossy) return;

    // Kernel order: first K >= lMax + 2 after which every |λ_k| is below the tolerance
    // (|λ_k| decreases along each parity, so the next two bound all the rest).
    std::vector<double> lambda(size_t(kMaxKernelOrder + 3));
    for (int k = 0; k < int(lambda.size()); ++k) lambda[size_t(k)] = phongLobeCoefficient(m_exponent, k);
    const double lambda0 = lambda[0];
    int kernel = std::min(lMax + 2, kMaxKernelOrder);
    while (kernel < kMaxKernelOrder &&
           std::max(std::abs(lambda[size_t(kernel + 1)]), std::abs(lambda[size_t(kernel + 2)])) >
               kKernelTolerance * lambda0)
        ++kernel;
    m_kernelOrder = kernel;
    const double lambdaTail =
        std::max(std::abs(lambda[size_t(kernel + 1)]), std::abs(lambda[size_t(kernel + 2)]));

    // W^m_ak = 2π ∫₀¹ P̄_a^m P̄_k^m x dx: the integrand is a polynomial of degree a + k + 1
    // (the (1−x²)^{m/2} factors pair up), so n nodes with 2n − 1 >= lMax + K + 1 are exact;
    // ‖Y_a T_z‖² = 2π ∫₀¹ (P̄_a^m)² x² dx has degree 2·lMax + 2 <= that too.
    const int nodes = (lMax + kernel + 2) / 2 + 2;
    std::vector<double> xs, ws;
    gaussLegendreUnit(nodes, xs, ws);
    std::vector<double> legendre(size_t(kernel + 1));
    double worstTail = 0;  // max over rows of ‖Y_a T_z‖² − Σ_{k<=K} W_ak²
    m_impulseKernel.resize(size_t(orderOut + 1));
    for (int m = 0; m <= orderOut; ++m) {
        const int rows = lMax - m + 1, cols = kernel - m + 1;
        std::vector<double> w(size_t(rows * cols), 0.0), normSquared(size_t(rows), 0.0);
        for (int q = 0; q < nodes; ++q) {
            const double x = xs[size_t(q)];
            normalisedLegendre(m, kernel, x, legendre.data());
            const double wx = 2 * kPi * ws[size_t(q)] * x;
            for (int r = 0; r < rows; ++r) {
                const double pr = wx * legendre[size_t(r)];
                normSquared[size_t(r)] += pr * x * legendre[size_t(r)];
                double* row = &w[size_t(r * cols)];
                for (int c = 0; c < cols; ++c) row[c] += pr * legendre[size_t(c)];
            }
        }
        for (int r = 0; r < rows; ++r) {
            double kept = 0;
            for (int c = 0; c < cols; ++c) kept += w[size_t(r * cols + c)] * w[size_t(r * cols + c)];
            worstTail = std::max(worstTail, std::max(0.0, normSquared[size_t(r)] - kept));
        }

        // Impulse kernel: w_l·W_lk·λ_k for output rows, trailing negligible columns dropped
        // (|Y_km| <= √((2k+1)/2π) bounds what each column can add).
        const int outRows = orderOut - m + 1;
        std::vector<double>& kernelRows = m_impulseKernel[size_t(m)];
        kernelRows.assign(size_t(outRows * cols), 0.0);
        for (int r = 0; r < outRows; ++r)
            for (int c = 0; c < cols; ++c)
                kernelRows[size_t(r * cols + c)] =
                    windowFactor[size_t(m + r)] * w[size_t(r * cols + c)] * lambda[size_t(m + c)];
        int keep = cols;
        double dropped = 0;
        while (keep > 1) {
            double column = 0;
            // Unwindowed values, so that every window keeps the same columns (and I_00).
            for (int r = 0; r < outRows; ++r)
                column = std::max(column, std::abs(w[size_t(r * cols + keep - 1)] * lambda[size_t(m + keep - 1)]));
            dropped += column * std::sqrt((2.0 * (m + keep - 1) + 1) / (2 * kPi));
            if (dropped > kImpulseDropTolerance) break;
            --keep;
        }
        if (keep < cols) {
            std::vector<double> compact(size_t(outRows * keep));
            for (int r = 0; r < outRows; ++r)
                for (int c = 0; c < keep; ++c) compact[size_t(r * keep + c)] = kernelRows[size_t(r * cols + c)];
            kernelRows.swap(compact);
        }

        if (m > mMax) continue;
        // M_s block: Σ_k W_lk λ_k W_kl' (−1)^{l'+m}, W symmetric.
        Block& block = m_blocks[size_t(m)];
        for (int l = m; l <= orderOut; ++l)
            for (int lp = m; lp <= orderIn; ++lp) {
                const double* rowOut = &w[size_t((l - m) * cols)];
                const double* rowIn = &w[size_t((lp - m) * cols)];
                double s = 0;
                for (int c = 0; c < cols; ++c) s += rowOut[c] * lambda[size_t(m + c)] * rowIn[c];
                block.specular[size_t((l - m) * block.cols + (lp - m))] =
                    windowFactor[size_t(l)] * s * sign(lp + m) * sides(l, lp);
            }
    }
    // Matrix: |Σ_{k>K} W_ik λ_k W_kj| <= sup_{k>K}|λ_k|·‖W_i,>K‖·‖W_j,>K‖ (Cauchy–Schwarz).
    // Impulse: |Σ_{k>K} W_lk λ_k Y_km(r)| <= ‖W_l,>K‖·(Σ_{k>K} λ_k²·(2k+1)/2π)^{1/2}, using
    // |Y_km| <= √((2k+1)/2π); the series is summed to 64·K: |λ_k| falls as k^−(e+3/2) or
    // faster, so its terms fall at least as k⁻² and the rest is below 1/63 of the sum.
    // Plus the dropped impulse columns.
    double series = 0;
    {
        double even = phongLobeCoefficient(m_exponent, kernel + 1 + (kernel + 1) % 2);
        double odd = phongLobeCoefficient(m_exponent, kernel + 1 + kernel % 2);
        for (int k = kernel + 1; k <= 64 * kernel; ++k) {
            double& lam = (k % 2 == 0) ? even : odd;
            series += lam * lam * (2 * k + 1) / (2 * kPi);
            lam *= (m_exponent - k) / (m_exponent + k + 3);  // λ_{k+2}/λ_k
        }
        series *= 1 + 1.0 / 63;
    }
    const double matrixBound = lambdaTail * worstTail;
    const double impulseBound = std::sqrt(worstTail * series) + kImpulseDropTolerance;
    m_kernelTailBound = std::max(matrixBound, impulseBound) * (m_twoSided ? 2 : 1);
}

void GlossyTransfer::applyLocal(int channel, double area, const double* in, double* out) const {
    DC_CHECK(channel >= 0 && channel < 3);
    const double kd = m_kd[channel] * area, ks = m_ks[channel] * area;
    for (int i = 0; i < shCount(m_orderOut); ++i) out[i] = 0;
    for (int m = 0; m < int(m_blocks.size()); ++m) {
        const Block& block = m_blocks[size_t(m)];
        for (int r = 0; r < block.rows; ++r) {
            const int l = m + r;
            const double* d = &block.diffuse[size_t(r * block.cols)];
            const double* s = &block.specular[size_t(r * block.cols)];
            double plus = 0, minus = 0;
            for (int c = 0; c < block.cols; ++c) {
                const int lp = m + c;
                const double coefficient = kd * d[c] + ks * s[c];
                plus += coefficient * in[shIndex(lp, m)];
                if (m > 0) minus += coefficient * in[shIndex(lp, -m)];
            }
            out[shIndex(l, m)] = plus;
            if (m > 0) out[shIndex(l, -m)] = minus;
        }
    }
}

void GlossyTransfer::apply(int channel, const ShFrame& frame, double area,
                           const double* incidentWorld, double* intensityWorld) const {
    DC_CHECK_GE(frame.order(), std::max(m_orderIn, m_orderOut));
    // Band-diagonal rotations: pad to the frame's order, rotate, keep the prefix.
    std::array<double, shCount(kMaxShOrder)> padded{}, local{}, result{};
    for (int i = 0; i < shCount(m_orderIn); ++i) padded[size_t(i)] = incidentWorld[i];
    frame.toLocal(padded.data(), local.data());
    applyLocal(channel, area, local.data(), padded.data());
    for (int i = shCount(m_orderOut); i < shCount(frame.order()); ++i) padded[size_t(i)] = 0;
    frame.toWorld(padded.data(), result.data());
    for (int i = 0; i < shCount(m_orderOut); ++i) intensityWorld[i] = result[size_t(i)];
}

void GlossyTransfer::apply(int channel, const Vec3& n, double area, const double* incidentWorld,
                           double* intensityWorld) const {
    apply(channel, ShFrame(std::max(m_orderIn, m_orderOut), n), area, incidentWorld, intensityWorld);
}

void GlossyTransfer::addImpulseLocal(int channel, double area, double irradiancePerp,
                                     const Vec3& direction, double* out) const {
    DC_CHECK(channel >= 0 && channel < 3);
    // Light travelling up (ω_z > 0) reaches the back side; a two-sided element reflects it
    // as the mirror image (z → −z) of the front-side response, S·c.
    const bool back = direction.z > 0;
    if (back && !m_twoSided) return;
    const Vec3 front{direction.x, direction.y, -std::abs(direction.z)};
    const double irradiance = irradiancePerp * (-front.z) * area;  // E⊥·T_z(−ω)·A
    if (irradiance == 0) return;
    auto mirror = [&](int l, int m) { return back && ((l + m) % 2 != 0) ? -1.0 : 1.0; };

    const double kd = m_kd[channel] * irradiance;
    if (kd != 0)
        for (int l = 0; l <= m_orderOut; ++l) out[shIndex(l, 0)] += kd * m_diffuseImpulse[size_t(l)] * mirror(l, 0);

    const double ks = m_ks[channel] * irradiance;
    if (!m_glossy || ks == 0) return;
    // Mirror direction r = P·ω (upper hemisphere); c_lm = Σ_k w_l W_lk λ_k Y_km(r).
    const Vec3 r{front.x, front.y, -front.z};
    const double sinTheta = std::hypot(r.x, r.y);
    const double phi = sinTheta > 0 ? std::atan2(r.y, r.x) : 0.0;
    std::array<double, kMaxKernelOrder + 1> legendre;
    for (int m = 0; m <= m_orderOut; ++m) {
        const std::vector<double>& kernel = m_impulseKernel[size_t(m)];
        const int rows = m_orderOut - m + 1;
        const int cols = int(kernel.size()) / rows;
        normalisedLegendre(m, m + cols - 1, r.z, legendre.data());
        const double cosPart = m == 0 ? 1.0 : std::sqrt(2.0) * std::cos(m * phi);
        const double sinPart = std::sqrt(2.0) * std::sin(m * phi);
        for (int row = 0; row < rows; ++row) {
            const double* k = &kernel[size_t(row * cols)];
            double s = 0;
            for (int c = 0; c < cols; ++c) s += k[c] * legendre[size_t(c)];
            const int l = m + row;
            out[shIndex(l, m)] += ks * s * cosPart * mirror(l, m);
            if (m > 0) out[shIndex(l, -m)] += ks * s * sinPart * mirror(l, -m);
        }
    }
}

void GlossyTransfer::addImpulse(int channel, const ShFrame& frame, double area,
                                double irradiancePerp, const Vec3& direction,
                                double* intensityWorld) const {
    DC_CHECK_GE(frame.order(), m_orderOut);
    std::array<double, shCount(kMaxShOrder)> local{}, world{};
    addImpulseLocal(channel, area, irradiancePerp, frame.directionToLocal(direction), local.data());
    frame.toWorld(local.data(), world.data());
    for (int i = 0; i < shCount(m_orderOut); ++i) intensityWorld[i] += world[size_t(i)];
}

}  // namespace dirclust
