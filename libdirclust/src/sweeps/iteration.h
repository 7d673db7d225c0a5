// The sweeps after a refinement pass: gather–push–pull repeated until the solution stops
// changing, with an ambient (dominant-mode) extrapolation once the change shrinks at a
// steady ratio.
#pragma once

#include <array>
#include <functional>
#include <vector>

#include "sweeps/sweeps.h"

namespace dirclust::detail {

/// The solution's convergence, carried across the sweeps of all passes.
struct Convergence {
    int iterations = 0;         ///< sweeps run
    double residual = 1;        ///< Σ A|ΔB| / Σ A|B| over the leaves, last sweep
    double lambda = 0;          ///< the last estimate of the dominant eigenvalue λ
    double iterationError = 1;  ///< residual · λ/(1−λ): the change still to come
};

struct SweepControl {
    int maxSweeps = 0;
    double tolerance = 0;  ///< converged once iterationError < tolerance (after the first sweep)
    /// Called after each sweep with its iteration error; false cancels.
    std::function<bool(double iterationError)> progress;
    std::function<bool()> outOfTime;  ///< checked after each sweep
};

enum class SweepEnd { Done, Converged, Cancelled, OutOfTime };

/// Up to control.maxSweeps sweeps (Sweeps::gather, Sweeps::pushPull) with the ambient
/// extrapolation between them.
SweepEnd runSweeps(Sweeps& sweeps, const SweepControl& control, Convergence& convergence);

/// Ambient extrapolation: once successive changes shrink at a steady ratio λ (the dominant
/// eigenvalue of the transfer operator), the remaining change is λ/(1−λ) times the last
/// one; it is added (per channel) to the leaves' radiosity and glossy intensity. The sweep
/// after an extrapolation checks it, and undoes it if the change did not shrink.
class AmbientExtrapolation {
public:
    /// The change of one sweep per channel, area-weighted over the leaves.
    struct Change {
        std::array<double, 3> change{0, 0, 0}, total{0, 0, 0};
        double changeAll = 0, totalAll = 0;
    };

    explicit AmbientExtrapolation(Sweeps& sweeps) : s_(sweeps) {}
    /// Before a sweep: keeps the iterate the change is measured against.
    void remember();
    /// After the sweep: its change against the remembered iterate.
    Change measure() const;
    /// After the sweep that followed an extrapolation: returns to the iterate before it
    /// (and leaves extrapolation off for a while) if the change did not shrink.
    bool undoIfWorse(const Change& c);
    /// λ per channel from this change and the last; returns the largest.
    double observe(const Change& c, bool afterFirstSweep);
    /// Extrapolates when λ has been steady (and large enough to be worth it).
    void step(const Change& c, double lambda);

private:
    void extrapolate();
    Sweeps& s_;
    std::vector<Rgb> previous_;             ///< leaf radiosity before the sweep
    std::vector<double> previousGlossy_;    ///< glossyOut before the sweep
    std::vector<Rgb> jacobiIterate_;        ///< leaf radiosity before the extrapolation
    std::vector<double> jacobiGlossy_;
    std::array<double, 3> lam_{0, 0, 0}, prevChange_{0, 0, 0}, prevLambda_{0, 0, 0};
    int stableCount_ = 0, cooldown_ = 0;
    bool extrapolated_ = false;
    double changeBeforeExtrapolation_ = 0;
};

}  // namespace dirclust::detail
