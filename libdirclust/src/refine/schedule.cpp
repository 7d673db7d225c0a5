// The refinement schedule (refine/schedule.h).
#include "refine/schedule.h"

#include <algorithm>

#include "solver_impl.h"

namespace dirclust::detail {

double runRefinementSchedule(Impl& d, double deadline, const PassSweeps& sweeps) {
    const SolverOptions& opt = d.options;
    PassLimits limits;
    limits.maxLinks = opt.maxLinks;
    limits.maxMemoryBytes = opt.maxMemoryBytes;
    limits.bytesAfterSplit = [&d](size_t linkCount) { return d.bytesAfterSplit(linkCount); };
    limits.deadline = deadline;
    limits.elapsed = [&d] { return d.elapsed(); };
    double eps = opt.epsilon * std::max(1.0, opt.epsilonStartFactor);
    double refineTime = 0;
    for (int pass = 0;; ++pass) {
        const double t0 = d.elapsed();
        const size_t linksBefore = d.links.size();
        // The per-link arrays of the sweeps are rebuilt after the pass (sortLinks): not held
        // through it.
        d.sweeps.releaseLinkArrays();
        const PassResult result = d.refinement.pass(d.links, d.evaluator(), eps, limits);
        if (result.memoryLimited) d.stats.memoryLimited = true;
        if (result.deadlineReached) d.stats.budgetExhausted = true;
        // At the target ε each pass re-reads the refined solution; once a pass changes less
        // than opt.refinementSettle of the links, the hierarchy has settled and this pass is
        // the last (cubes: passes 7-10 added 0.6% of the links for 20% of the time).
        const bool settled = eps <= opt.epsilon && pass > 0 &&
                             double(d.links.size()) < double(linksBefore) * (1 + opt.refinementSettle);
        if (d.stats.memoryLimited) d.stats.stopReason = "memory limit";
        const bool last = (eps <= opt.epsilon && (!result.refined || settled)) || d.stats.budgetExhausted || d.stats.memoryLimited;
        d.h.collectLeaves();
        d.sortLinks(last);  // after the last pass, the refinement's buffers go before the sweeps' arrays come
        d.sweeps.computeClosure();
        d.stats.refinementPasses = pass + 1;
        refineTime += d.elapsed() - t0;
        if (!sweeps({pass, eps, last}) || last) break;
        eps = std::max(opt.epsilon, eps * 0.5);
    }
    return refineTime;
}

}  // namespace dirclust::detail
