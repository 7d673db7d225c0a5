// Link evaluation (paper 3.1-3.2): a link's transfer estimated over stratified sample pairs
// on its two ends, with visibility from rays (Embree) or from extinction through the
// clusters in the way; the refinement oracle's own, independent estimate of it; and its
// visible fraction.
//
// The link kinds, each evaluated by its own function (evaluate.cpp):
//
//   kind               source               receiver           transfer            function
//   surface–surface    diffuse element      diffuse element    form factor F       evaluateSurfaceToSurface
//   from a surface     element (either end  element or         G = 1/(r² + P/π)    evaluateFromSurface
//                      glossy, or a         cluster
//                      cluster receiver)
//   from a cluster     cluster              element or         G = 1/(r² + P/π)    evaluateFromCluster
//                                           cluster
//   from a light       point or spot light  element or         G = 1/r² × profile  evaluateFromLight
//                                           cluster
//
// F gives E = F·B (LinkKind::Exact); G gives E⊥ = I(ω)·G (LinkKind::Intensity), which a
// receiving element turns into irradiance with its cosine and a receiving cluster passes to
// its surfaces (sweeps/).
#pragma once

#include <cstdint>

#include "dirclust/solver.h"
#include "dirclust/visibility.h"
#include "hierarchy/hierarchy.h"
#include "links/link.h"

namespace dirclust::detail {

enum class LinkType : uint8_t { SurfaceToSurface, FromSurface, FromCluster, FromLight };

/// The kind of a link, from its two ends.
LinkType linkType(const Hierarchy& h, const Link& link);

/// Sample pairs (and rays) of a link: options.rays, four times that below a partly visible
/// parent and from a point light.
int samplesOf(const SolverOptions& options, const Link& link);

/// Evaluates links against a built hierarchy. Reads only the hierarchy and the link: safe
/// to call in parallel on different links.
struct LinkEvaluator {
    const Hierarchy& h;
    const Visibility& visibility;
    const SolverOptions& options;

    /// Sets the link's kind, direction, transfer, spread, visible fraction and (on its first
    /// evaluation) its oracle, by the function of its kind.
    void evaluate(Link& link) const;

    void evaluateSurfaceToSurface(Link& link) const;
    void evaluateFromSurface(Link& link) const;
    void evaluateFromCluster(Link& link) const;
    void evaluateFromLight(Link& link) const;

    /// Transmittance of the segment a → b through the clusters that lie between the link's
    /// ends s and r, as absorbing media (paper 2.4; extinction.cpp).
    double transmittance(const Vec3& a, const Vec3& b, NodeRef s, NodeRef r) const;
};

}  // namespace dirclust::detail
