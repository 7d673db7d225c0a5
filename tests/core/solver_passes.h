// The solver's refinement passes as `Solver::solve` runs them, for the white-box tests of
// the solver's internals (detail::Impl).
#pragma once

#include <algorithm>

#include "solver_impl.h"

namespace dirclust::test {

/// Builds the hierarchy and runs the refinement passes from 8ε down to ε, each followed by
/// `sweeps` gather/push-pull sweeps (so that clusters radiate for the next pass), until a
/// pass at ε refines nothing. The final pass's sweeps to convergence are left out.
inline void refineAndSweep(detail::Impl& d, const SolverOptions& options, int sweeps) {
    d.start = 0;
    d.build();
    d.initialLinks();
    for (double eps = options.epsilon * 8;; eps = std::max(options.epsilon, eps / 2)) {
        const bool refined = d.refinePass(eps, 0);
        d.h.collectLeaves();
        d.sortLinks();
        d.computeClosure();
        for (int sweep = 0; sweep < sweeps; ++sweep) {
            d.gather(false);
            d.pushPull(false);
        }
        if (eps <= options.epsilon && !refined) break;
    }
}

}  // namespace dirclust::test
