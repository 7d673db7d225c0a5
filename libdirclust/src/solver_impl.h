// The solver's internals (detail::Impl behind Solver): a composition of its four parts,
//
//   hierarchy/  Hierarchy      elements, clusters, lights, their radiometry, root sampling
//   links/      LinkEvaluator  the transfer of each link kind, visibility, the oracle's estimate
//   refine/     Refinement     the oracle's rules, one pass in waves, the ε schedule
//   sweeps/     Sweeps         gather, push/pull, closure, iteration with extrapolation
//
// and what joins them: the links, the build sequence, the link sort, the memory model and
// the statistics (solver_impl.cpp). Solver::solve (solver.cpp) drives them.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <vector>

#include "dirclust/solver.h"
#include "dirclust/visibility.h"
#include "hierarchy/hierarchy.h"
#include "links/evaluate.h"
#include "links/link.h"
#include "refine/pass.h"
#include "rng.h"
#include "sweeps/iteration.h"
#include "sweeps/sweeps.h"

namespace dirclust::detail {

struct Impl {
    Impl(const Scene& s, const SolverOptions& o) : scene(s), options(o), h(scene, options) {}

    const Scene& scene;
    SolverOptions options;
    SolverStats stats;
    Hierarchy h;
    std::unique_ptr<Visibility> visibility;  ///< the scene's Embree scene (after build)
    LargeVector<Link> links;
    Refinement refinement{h, options};
    Sweeps sweeps{h, links, options};

    /// Hierarchy, Embree, closure probes, the first cluster pull and the push's normal
    /// slots: everything before refinement.
    void build();
    /// Link evaluation against the hierarchy and the visibility scene (links/evaluate.h).
    LinkEvaluator evaluator() const { return {h, *visibility, options}; }
    /// Links by receiver and the sweeps' per-link arrays (Sweeps::index); with
    /// `releaseBuffers` (after the last pass) the refinement's buffers are freed first.
    void sortLinks(bool releaseBuffers = false);
    /// Estimated bytes of the solver's data after one more split with `linkCount` links:
    /// what the refinement's memory limit is checked against.
    size_t bytesAfterSplit(size_t linkCount) const;
    /// Counts, energy balance, the error estimate and memory into `stats`, after the solve.
    void finishStats(const Convergence& convergence);

    double start = 0;  ///< steady-clock seconds at the start of the solve
    double elapsed() const;
};

}  // namespace dirclust::detail
