// Sweeps to convergence with the ambient extrapolation (sweeps/iteration.h).
#include "sweeps/iteration.h"

#include <algorithm>
#include <cmath>

namespace dirclust::detail {

void AmbientExtrapolation::remember() {
    const Hierarchy& h = s_.h;
    previous_.resize(h.leaves.size());
    for (size_t k = 0; k < h.leaves.size(); ++k) previous_[k] = h.elements[h.leaves[k]].radiosity;
    previousGlossy_ = h.glossyOut;
}

AmbientExtrapolation::Change AmbientExtrapolation::measure() const {
    const Hierarchy& h = s_.h;
    Change c;
    for (size_t k = 0; k < h.leaves.size(); ++k) {
        const Element& e = h.elements[h.leaves[k]];
        for (int ch = 0; ch < 3; ++ch) {
            c.change[size_t(ch)] += std::abs(e.radiosity[ch] - previous_[k][ch]) * e.area;
            c.total[size_t(ch)] += std::abs(e.radiosity[ch]) * e.area;
        }
    }
    c.totalAll = c.total[0] + c.total[1] + c.total[2];
    c.changeAll = c.change[0] + c.change[1] + c.change[2];
    return c;
}

bool AmbientExtrapolation::undoIfWorse(const Change& c) {
    if (!extrapolated_) return false;
    extrapolated_ = false;
    // If it did not shrink the change, the dominant-mode assumption was wrong here.
    if (!(c.changeAll > changeBeforeExtrapolation_)) return false;
    Hierarchy& h = s_.h;
    for (size_t k = 0; k < h.leaves.size(); ++k) h.elements[h.leaves[k]].radiosity = jacobiIterate_[k];
    h.glossyOut = jacobiGlossy_;
    s_.pullElements();
    s_.pullClusters(false);
    cooldown_ = 8;
    stableCount_ = 0;
    std::fill(prevChange_.begin(), prevChange_.end(), 0.0);
    return true;
}

double AmbientExtrapolation::observe(const Change& c, bool afterFirstSweep) {
    std::array<double, 3>& lam = lam_;
    lam = {0, 0, 0};
    bool stable = afterFirstSweep;
    for (int ch = 0; ch < 3; ++ch) {
        lam[size_t(ch)] = prevChange_[size_t(ch)] > 0 ? c.change[size_t(ch)] / prevChange_[size_t(ch)] : 0;
        if (c.change[size_t(ch)] > 1e-14 * std::max(c.total[size_t(ch)], 1e-300))
            stable = stable && lam[size_t(ch)] > 0 && lam[size_t(ch)] < 0.9999 &&
                     std::abs(lam[size_t(ch)] - prevLambda_[size_t(ch)]) < 0.01 * lam[size_t(ch)];
    }
    stableCount_ = stable ? stableCount_ + 1 : 0;
    for (int ch = 0; ch < 3; ++ch) {
        prevLambda_[size_t(ch)] = lam[size_t(ch)];
        prevChange_[size_t(ch)] = c.change[size_t(ch)];
    }
    return std::max({lam[0], lam[1], lam[2]});
}

void AmbientExtrapolation::step(const Change& c, double lambda) {
    if (cooldown_ > 0) {
        --cooldown_;
    } else if (stableCount_ >= 1 && lambda > 0.3) {
        extrapolate();
        s_.pullElements();
        s_.pullClusters(false);  // clusters radiate the extrapolated solution
        extrapolated_ = true;
        changeBeforeExtrapolation_ = c.changeAll;
        stableCount_ = 0;
    }
}

void AmbientExtrapolation::extrapolate() {
    Hierarchy& h = s_.h;
    const std::array<double, 3>& lam = lam_;
    jacobiIterate_.resize(h.leaves.size());
    for (size_t k = 0; k < h.leaves.size(); ++k) {
        Element& e = h.elements[h.leaves[k]];
        jacobiIterate_[k] = e.radiosity;
        for (int ch = 0; ch < 3; ++ch) {
            const double l = lam[size_t(ch)];
            if (!(l > 0 && l < 0.9999)) continue;
            const double delta = e.radiosity[ch] - previous_[k][ch];
            e.radiosity[ch] = std::max(e.emitted[ch], e.radiosity[ch] + l / (1 - l) * delta);
        }
    }
    // Glossy leaves: extrapolate their outgoing distributions the same way.
    jacobiGlossy_ = h.glossyOut;
    for (uint32_t li : h.leaves) {
        const Element& e = h.elements[li];
        if (e.glossy < 0) continue;
        const size_t slot = size_t(e.glossy), n = size_t(shCount(h.glossyOrder[slot]));
        for (int ch = 0; ch < 3; ++ch) {
            const double l = lam[size_t(ch)];
            if (!(l > 0 && l < 0.9999)) continue;
            for (size_t i = 0; i < n; ++i) {
                const size_t j = h.glossyOffset[slot] + size_t(ch) * n + i;
                h.glossyOut[j] += l / (1 - l) * (h.glossyOut[j] - previousGlossy_[j]);
            }
        }
    }
}

SweepEnd runSweeps(Sweeps& sweeps, const SweepControl& control, Convergence& c) {
    AmbientExtrapolation extrapolation(sweeps);
    for (int sweep = 0; sweep < control.maxSweeps; ++sweep) {
        extrapolation.remember();
        sweeps.gather(false);
        sweeps.pushPull(false);
        ++c.iterations;
        const AmbientExtrapolation::Change change = extrapolation.measure();
        c.residual = change.totalAll > 0 ? change.changeAll / change.totalAll : 0;
        if (extrapolation.undoIfWorse(change)) {
            c.residual = 1;
            continue;
        }
        c.lambda = extrapolation.observe(change, sweep > 0);
        c.iterationError = c.residual * (c.lambda > 0 && c.lambda < 1 ? c.lambda / (1 - c.lambda) : 1.0);
        if (!control.progress(c.iterationError)) return SweepEnd::Cancelled;
        if (c.iterationError < control.tolerance && sweep > 0) return SweepEnd::Converged;
        if (control.outOfTime()) return SweepEnd::OutOfTime;
        extrapolation.step(change, c.lambda);
    }
    return SweepEnd::Done;
}

}  // namespace dirclust::detail
