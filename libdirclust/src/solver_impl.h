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
#include "links/evaluate.h"
#include "links/link.h"
#include "refine/pass.h"
#include "rng.h"

namespace dirclust::detail {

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

    /// Link evaluation against the hierarchy and the visibility scene (links/evaluate.h).
    LinkEvaluator evaluator() const { return {h, *visibility, options}; }

    LargeVector<Link> links;
    Refinement refinement{h, options};
    std::vector<uint32_t> linkBegin;  ///< CSR over receivers after sortLinks()
    std::vector<NodeRef> receivers;   ///< receiver of each CSR row
    LargeVector<std::array<double, 3>> impulse;  ///< E⊥ per link (immediate push)
    std::vector<uint32_t> clusterLinkBegin;  ///< per cluster: its links in `links`
    uint32_t firstClusterLink = 0;           ///< links[firstClusterLink..] have cluster receivers
    /// Per cluster-receiver link (from firstClusterLink): direction, and 1 if from a light.
    LargeVector<std::array<float, 4>> pushDirection;

    /// Estimated bytes of the solver's data after one more split with `linkCount` links
    /// (solver.cpp): what the refinement's memory limit is checked against.
    size_t bytesAfterSplit(size_t linkCount) const;

    // gather.cpp
    /// Links by receiver, the CSR rows and the per-link arrays; with `releaseBuffers` the
    /// refinement's buffers are freed first (Refinement::releaseBuffers).
    void sortLinks(bool releaseBuffers = false);
    /// Frees the per-link arrays of the sweeps (impulse, pushDirection) while refining.
    void releaseSweepArrays();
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
