// Internal data of the solver: the hierarchy (hierarchy/), the links, and the arrays of the
// sweeps. Indices, not pointers; SH coefficients in contiguous arrays.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <vector>

#include "dirclust/solver.h"
#include "dirclust/visibility.h"
#include "hierarchy/hierarchy.h"
#include "rng.h"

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
    /// (Impl::childVisible; 255 for the first links), after it the link's own.
    uint8_t visible = 255;
    /// The visible fraction the link was created with (its `visible` before evaluation), in
    /// 1/255: the prior its own rays update for its children (Impl::childVisible).
    uint8_t inheritedVisible = 255;
    bool partial() const { return visible > 0 && visible < 255; }  ///< neither fully visible nor blocked
};

struct Impl {
    const Scene& scene;
    SolverOptions options;
    SolverStats stats;
    Hierarchy h;
    std::unique_ptr<Visibility> visibility;

    /// Hierarchy, Embree, closure probes and the first cluster pull: everything before
    /// refinement (solver.cpp).
    void build();
    double start = 0;

    Impl(const Scene& s, const SolverOptions& o) : scene(s), options(o), h(scene, options) {}

    // transfer.cpp
    void evaluateLink(Link& link) const;
    int samplesOf(const Link& link) const;  ///< sample pairs (rays) of a link
    double transmittance(const Vec3& a, const Vec3& b, NodeRef s, NodeRef r) const;

    LargeVector<Link> links;
    /// A link buffer the refinement passes and the sort reuse, released after the last pass.
    LargeVector<Link> spareLinks;
    std::vector<uint8_t> waveAction;
    std::vector<uint32_t> waveSlot;
    std::vector<uint32_t> linkBegin;  ///< CSR over receivers after sortLinks()
    std::vector<NodeRef> receivers;   ///< receiver of each CSR row
    LargeVector<std::array<double, 3>> impulse;  ///< E⊥ per link (immediate push)
    std::vector<uint32_t> clusterLinkBegin;  ///< per cluster: its links in `links`
    uint32_t firstClusterLink = 0;           ///< links[firstClusterLink..] have cluster receivers
    /// Per cluster-receiver link (from firstClusterLink): direction, and 1 if from a light.
    LargeVector<std::array<float, 4>> pushDirection;

    // refine.cpp
    void initialLinks();
    bool refinePass(double epsilon, double deadline);
    void releaseRefinementBuffers();
    bool needsRefinement(const Link& link, double threshold) const;
    /// Whether a link's ends are too close for a point-to-point estimate and what it could
    /// carry is significant: refined without being evaluated (geometry and bounds only).
    bool tooClose(const Link& link, double threshold) const;
    /// Estimated bytes of the solver's data after one more split with `linkCount` links.
    size_t bytesAfterSplit(size_t linkCount) const;
    /// The visible fraction a refined link passes to its children, for their oracle.
    uint8_t childVisible(const Link& l) const;
    /// Some but not all of a link's visibility rays were blocked (never with extinction
    /// visibility, whose transmittance carries no sampling noise).
    bool raysPartlyBlocked(const Link& l) const { return options.visibility == VisibilityMode::Rays && l.partial(); }

    // gather.cpp
    /// Links by receiver, the CSR rows and the per-link arrays; with `releaseBuffers` the
    /// refinement's buffers are freed first (releaseRefinementBuffers).
    void sortLinks(bool releaseBuffers = false);
    void gather(bool unit);
    void pushPull(bool unit);
    /// Irradiance pushed to a surface of normal `nrm` below `leafCluster` by the links of the
    /// clusters above it (immediate push); with gorder >= 0 also its incident D (glossy).
    void pushFromClusters(uint32_t leafCluster, const Vec3& nrm, Rgb& surface, Rgb& light, int gorder, double* gs,
                          double* gl, double* y, uint32_t stop = kNone) const;  ///< up to, not including, `stop`
    /// The normal slots of the push (gather.cpp): per slot its normal, cluster, and slot in
    /// the parent cluster (kNone if the parent has none); per root its slot in the first
    /// cluster above it that has slots (kNone if none); slots by level, level 0 first.
    void buildNormalSlots();
    std::vector<Vec3> slotNormal;
    std::vector<uint32_t> slotCluster, slotParent, rootSlot, levelSlotBegin;
    std::vector<std::array<Rgb, 2>> slotPush;  ///< per slot, this sweep: surface and light irradiance
    size_t slotBytes() const {
        return slotNormal.capacity() * sizeof(Vec3) + slotPush.capacity() * sizeof(std::array<Rgb, 2>) +
               (slotCluster.capacity() + slotParent.capacity() + rootSlot.capacity() + levelSlotBegin.capacity()) * sizeof(uint32_t);
    }
    /// Per leaf, the last sweep: the irradiance × area that closure normalisation added to
    /// what its links gathered (SolverStats::closurePower).
    std::vector<double> closureAdded;
    void pullElements();
    void pullClusters(bool unit);
    void pullCluster(uint32_t cluster);  ///< one cluster's I(ω) and bound from its children
    /// A glossy slot's outgoing intensity from its incident distributions (BRDF transfer).
    void glossyOutgoing(uint32_t slot, const double* incidentSurface, const double* incidentLight, float closure);
    void computeClosure();
    double elapsed() const;
};

}  // namespace dirclust::detail
