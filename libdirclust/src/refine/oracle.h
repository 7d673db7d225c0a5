// The refinement oracle (paper 3.2): whether a link must be replaced by links to the
// children of one of its ends. Its criteria are named rules; each reads only the link (its
// oracle estimate, independent of the samples that estimated its transfer) and the
// hierarchy, so they are safe to call in parallel.
//
//   before evaluation   tooClose               ends too close for a point-to-point estimate
//   after evaluation    transferTooLarge       the estimated power exceeds the threshold (BF)
//   (needsRefinement,   sourceRadiosityVaries  an exact link's source radiosity varies
//    in this order)     receiverClusterVaries  the transfer varies across a receiving cluster
//                       sourceClusterVaries    ... across a radiating cluster
//                       spotMayMissReceiver    a spot's cone may cross a receiver between its samples
#pragma once

#include <cstdint>

#include "dirclust/solver.h"
#include "hierarchy/hierarchy.h"
#include "links/link.h"

namespace dirclust::detail {

struct Oracle {
    const Hierarchy& h;
    const SolverOptions& options;
    /// The pass's threshold on the power a link may carry: ε times the emitted power.
    double threshold = 0;

    /// Whether a link's ends are too close for a point-to-point estimate and what it could
    /// carry is significant: refined without being evaluated (geometry and bounds only).
    bool tooClose(const Link& l) const;

    /// The power the link carries by the oracle's estimate of its transfer, times the
    /// receiver's largest reflectance: B·F·A·ρ (exact) or I(ω)·G·P(−ω)·ρ (intensity), with
    /// the clusters' SH ringing added to I and P.
    double transferEstimate(const Link& l) const;
    /// The estimate exceeds the threshold: the classic BF criterion.
    bool transferTooLarge(double estimate) const { return estimate > threshold; }
    /// An exact link whose source has children of unequal radiosity.
    bool sourceRadiosityVaries(const Link& l) const;
    /// An intensity link into a cluster across which its kernel varies.
    bool receiverClusterVaries(const Link& l, double estimate) const;
    /// An intensity link from a cluster across which its kernel varies.
    bool sourceClusterVaries(const Link& l, double estimate) const;
    /// A link from a light whose cone meets the receiver's bounding sphere with a bound on
    /// the transfer above the threshold.
    bool spotMayMissReceiver(const Link& l) const;

    /// Whether an evaluated link must be refined: the first of the rules above that holds.
    bool needsRefinement(const Link& l) const;
};

/// The visible fraction a refined link passes to its children, for their oracle.
uint8_t childVisible(const SolverOptions& options, const Link& l);

}  // namespace dirclust::detail
