// The solver's refinement schedule (refine/schedule.h), as `Solver::solve` runs it, with a
// fixed number of sweeps after every pass, for the white-box tests of the solver's
// internals (detail::Impl).
#pragma once

#include "refine/schedule.h"
#include "solver_impl.h"

namespace dirclust::test {

/// Builds the hierarchy and runs the refinement schedule from epsilonStartFactor·ε down to
/// ε, each pass followed by `sweeps` gather/push-pull sweeps (so that clusters radiate for
/// the next pass), instead of the solve's extrapolated sweeps to convergence on the last.
inline void refineAndSweep(detail::Impl& d, int sweeps) {
    d.start = 0;  // no deadline is given: elapsed() only times the passes
    d.build();
    d.refinement.initialLinks(d.links);
    detail::runRefinementSchedule(d, 0, [&](const detail::SchedulePass&) {
        for (int sweep = 0; sweep < sweeps; ++sweep) {
            d.sweeps.gather(false);
            d.sweeps.pushPull(false);
        }
        return true;
    });
}

}  // namespace dirclust::test
