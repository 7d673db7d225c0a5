// Link refinement (paper 3.2): from one self-link of the root cluster (and one link from
// each point light), links whose estimated transfer is too large, or whose ends are too
// close for a point-to-point estimate (the oracle, refine/oracle.h), are replaced by links
// to the children of the larger end. A pass refines at one ε until no link needs it; the
// passes from coarse to fine ε are the schedule (refine/schedule.h).
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "dirclust/solver.h"
#include "hierarchy/hierarchy.h"
#include "links/evaluate.h"
#include "links/link.h"
#include "refine/oracle.h"

namespace dirclust::detail {

/// Where a pass stops splitting links (it then keeps every remaining link as it is: a
/// valid, coarser solution).
struct PassLimits {
    uint64_t maxLinks = 0;
    size_t maxMemoryBytes = 0;  ///< 0: no limit
    /// Estimated bytes of the solver's data after one more split with this many links.
    std::function<size_t(size_t)> bytesAfterSplit;
    double deadline = 0;  ///< in elapsed() seconds; 0: no limit
    std::function<double()> elapsed;
};

struct PassResult {
    bool refined = false;        ///< some link was split
    bool memoryLimited = false;  ///< stopped at maxLinks or maxMemoryBytes
    bool deadlineReached = false;
};

class Refinement {
public:
    Refinement(Hierarchy& h, const SolverOptions& options) : h_(h), options_(options) {}

    /// The links refinement starts from: the root cluster's self-link and a link from each
    /// light to it; without clustering, every pair of input faces and every light to each.
    void initialLinks(LargeVector<Link>& links) const;

    /// One pass at threshold ε·(emitted power). Work proceeds in waves: the links of a wave
    /// are decided in parallel (the oracle, evaluating them first unless too close), then
    /// split in order, then their children written in parallel; the children form the next
    /// wave. The result does not depend on the thread count.
    PassResult pass(LargeVector<Link>& links, const LinkEvaluator& eval, double epsilon, const PassLimits& limits);

    /// The link buffer a pass leaves for the next one; the sort by receiver reuses it.
    LargeVector<Link>& spare() { return spare_; }
    /// Frees the pass buffers (after the last pass).
    void releaseBuffers();

private:
    /// What becomes of each link of a wave.
    enum Action : uint8_t { Keep, SplitSource, SplitReceiver, SplitSelf };
    /// The oracle on every link of the wave, in parallel: action_.
    void decide(LargeVector<Link>& wave, const Oracle& oracle, const LinkEvaluator& eval);
    /// In wave order: the limits, the splits of elements, and where each link goes (its
    /// slot in `kept`, or its first child's in the next wave); returns the next wave's size.
    uint64_t place(const LargeVector<Link>& wave, uint64_t& keptCount, const PassLimits& limits, PassResult& result, bool& stop);
    /// The kept links and the children, in parallel.
    void write(const LargeVector<Link>& wave, LargeVector<Link>& kept, LargeVector<Link>& next) const;
    /// The links that replace a refined link (decided, with its end's children in place):
    /// emit(source, receiver, inherits) for each, in order.
    template <class Emit>
    void forEachChild(const Link& l, uint8_t action, Emit&& emit) const;

    Hierarchy& h_;
    const SolverOptions& options_;
    LargeVector<Link> spare_;
    std::vector<uint8_t> action_;
    std::vector<uint32_t> slot_;  ///< links are indexed in 32 bits (SolverOptions::maxLinks)
};

}  // namespace dirclust::detail
