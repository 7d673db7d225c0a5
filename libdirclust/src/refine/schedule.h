// The refinement schedule (BF refinement with decreasing ε): the passes Solver::solve runs,
// from options.epsilonStartFactor·ε halving down to ε, each followed by gather–push–pull
// sweeps so that the next pass decides on a solution that has propagated. The tests and
// benchmarks that need a refined hierarchy run this same schedule.
#pragma once

#include <functional>

namespace dirclust::detail {

struct Impl;

/// One pass of the schedule, as the sweeps after it see it.
struct SchedulePass {
    int index = 0;         ///< 0 for the first pass
    double epsilon = 0;    ///< the pass's threshold, relative to the emitted power
    bool last = false;     ///< the hierarchy is final: the sweeps run to convergence
};

/// The sweeps after a pass; returns false to end the schedule (cancelled, out of time).
using PassSweeps = std::function<bool(const SchedulePass&)>;

/// Runs the schedule on a built solver with its initial links (Impl::build,
/// Refinement::initialLinks). After each pass the leaves, the links by receiver and the
/// closure factors are brought up to date and `sweeps` runs. The pass at ε is the last once
/// it refines nothing or adds fewer than options.refinementSettle of the links; a pass
/// stopped by the memory limit or `deadline` (elapsed() seconds, 0: none) is the last too.
/// Returns the seconds spent refining (the passes and the link sort, not the sweeps).
double runRefinementSchedule(Impl& d, double deadline, const PassSweeps& sweeps);

}  // namespace dirclust::detail
