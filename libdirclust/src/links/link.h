// A link: a transfer of light from a source node (element, cluster or point light) to a
// receiver node, with what its evaluation (links/evaluate.h) and the refinement oracle
// (refine/oracle.h) know of it.
#pragma once

#include <array>
#include <cstdint>

#include "dirclust/solver.h"
#include "hierarchy/nodes.h"

namespace dirclust::detail {

enum class LinkKind : uint8_t { Exact, Intensity };

struct Link {
    NodeRef source = 0, receiver = 0;
    float transfer = 0;          ///< Exact: form factor F (E = F·B); Intensity: G (E⊥ = I·G)
    std::array<float, 3> direction{};  ///< unit, source → receiver
    float spread = 0;            ///< relative spread of the kernel over sample pairs
    /// What the refinement oracle uses in place of `transfer`, independent of the samples
    /// that estimated it (deciding on a link's own noisy estimate keeps the links that
    /// drew low and replaces the ones that drew high, a bias towards dark): the unoccluded
    /// kernel over other sample points, times the visible fraction of the parent link.
    float oracle = 0;
    LinkKind kind = LinkKind::Intensity;
    /// Not yet, or with the source's radiosity still zero (a cluster source's visible
    /// fraction is weighted by its members' radiosity: evaluated again once there is some),
    /// or for good.
    enum class Evaluated : uint8_t { No, WithoutWeights, Yes };
    Evaluated evaluated = Evaluated::No;
    bool boosted = false;  ///< refined from a partially visible link: more rays
    /// Relative spread (max − min)/(max + min) of the oracle's kernel samples, in 1/255:
    /// how much the transfer varies across the link's ends.
    uint8_t oracleSpread = 0;
    /// Visible fraction in 1/255: before evaluation what the parent passed down
    /// (childVisible, refine/; 255 for the first links), after it the link's own.
    uint8_t visible = 255;
    /// The visible fraction the link was created with (its `visible` before evaluation), in
    /// 1/255: the prior its own rays update for its children (childVisible).
    uint8_t inheritedVisible = 255;
    bool partial() const { return visible > 0 && visible < 255; }  ///< neither fully visible nor blocked
};

/// Some but not all of a link's visibility rays were blocked (never with extinction
/// visibility, whose transmittance carries no sampling noise).
inline bool raysPartlyBlocked(const SolverOptions& options, const Link& l) {
    return options.visibility == VisibilityMode::Rays && l.partial();
}

}  // namespace dirclust::detail
