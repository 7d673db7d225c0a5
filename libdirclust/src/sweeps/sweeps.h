// The sweeps of the solution (paper 3.3-3.4): gather (every link brings its source's light
// to its receiver), push (what clusters and coarse elements received goes down to the
// leaves, which then compute their radiosity) and pull (leaves' radiosity and glossy
// intensity go back up to elements and clusters, whose I(ω) the next gather reads). Links
// are grouped by receiver so each receiver is written by one task: results are independent
// of the thread count. The ambient extrapolation between sweeps is sweeps/iteration.h.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "dirclust/solver.h"
#include "dirclust/visibility.h"
#include "hierarchy/hierarchy.h"
#include "links/link.h"

namespace dirclust::detail {

/// Sorts links by receiver, in their order within a receiver (a stable sort), through
/// `scratch` (left empty, with its capacity).
void sortByReceiver(LargeVector<Link>& links, LargeVector<Link>& scratch);

struct Sweeps {
    Sweeps(Hierarchy& hierarchy, const LargeVector<Link>& l, const SolverOptions& o) : h(hierarchy), links(l), options(o) {}

    Hierarchy& h;
    const LargeVector<Link>& links;  ///< sorted by receiver (sortByReceiver) before index()
    const SolverOptions& options;

    // ---------------------------------------------------------------- links by receiver (gather.cpp)
    /// The CSR rows over the sorted links and the per-link arrays of the push.
    void index();
    /// Frees the per-link arrays (impulse, pushDirection) while the links change.
    void releaseLinkArrays();
    std::vector<uint32_t> linkBegin;  ///< CSR over receivers after index()
    std::vector<NodeRef> receivers;   ///< receiver of each CSR row
    LargeVector<std::array<double, 3>> impulse;  ///< E⊥ per link (immediate push)
    std::vector<uint32_t> clusterLinkBegin;  ///< per cluster: its links in `links`
    uint32_t firstClusterLink = 0;           ///< links[firstClusterLink..] have cluster receivers
    /// Per cluster-receiver link (from firstClusterLink): direction, and 1 if from a light.
    LargeVector<std::array<float, 4>> pushDirection;

    // ---------------------------------------------------------------- one sweep
    /// Every link's transfer of its source's light (with `unit`, of unit radiosity) into
    /// its receiver: irradiance on elements, E⊥ impulses or stored SH on clusters, the
    /// incident SH of glossy elements (gather.cpp).
    void gather(bool unit);
    /// Push to the leaves, their radiosity (or glossy intensity), and the pull
    /// (push_pull.cpp). With `unit` (closure), the leaves' form-factor sums only.
    void pushPull(bool unit);
    /// StoredIncoming: each cluster's stored distribution added to its children's (pre-order).
    void pushStoredDown();
    /// Immediate push: per root element (root i is element i) the irradiance its clusters'
    /// links give it, through the normal slots, level by level.
    void pushToRoots(std::vector<std::array<Rgb, 2>>& rootPush);
    /// Per leaf: what its ancestors gathered and what its clusters push, closure, and its
    /// radiosity or glossy intensity (with `unit`, the form-factor sums only).
    void pushToLeaves(bool unit, bool rootsFirst, const std::vector<std::array<Rgb, 2>>& rootPush);
    /// Irradiance pushed to a surface of normal `nrm` below `leafCluster` by the links of the
    /// clusters above it (immediate push); with gorder >= 0 also its incident D (glossy).
    void pushFromClusters(uint32_t leafCluster, const Vec3& nrm, Rgb& surface, Rgb& light, int gorder, double* gs,
                          double* gl, double* y, uint32_t stop = kNone) const;  ///< up to, not including, `stop`
    /// Element radiosity, irradiance and glossy intensity from the leaves up.
    void pullElements();
    /// Every cluster's I(ω) and bound from its children, bottom-up one level at a time.
    void pullClusters(bool unit);
    void pullCluster(uint32_t cluster);  ///< one cluster's I(ω) and bound from its children
    /// A glossy slot's outgoing intensity from its incident distributions (BRDF transfer).
    void glossyOutgoing(uint32_t slot, const double* incidentSurface, const double* incidentLight, float closure);

    // ---------------------------------------------------------------- normal slots of the push
    /// Per slot its normal, cluster, and slot in the parent cluster (kNone if the parent has
    /// none); per root its slot in the first cluster above it that has slots (kNone if
    /// none); slots by level, level 0 first. Built once, after the hierarchy.
    void buildNormalSlots();
    std::vector<Vec3> slotNormal;
    std::vector<uint32_t> slotCluster, slotParent, rootSlot, levelSlotBegin;
    std::vector<std::array<Rgb, 2>> slotPush;  ///< per slot, this sweep: surface and light irradiance
    size_t slotBytes() const {
        return slotNormal.capacity() * sizeof(Vec3) + slotPush.capacity() * sizeof(std::array<Rgb, 2>) +
               (slotCluster.capacity() + slotParent.capacity() + rootSlot.capacity() + levelSlotBegin.capacity()) * sizeof(uint32_t);
    }

    // ---------------------------------------------------------------- closure (closure.cpp)
    /// Marks the roots that see a closed environment (all of a set of cosine-distributed
    /// probe rays hit a surface): their closure factors may be normalised.
    void probeClosedRoots(const Visibility& visibility);
    /// Per leaf, the factors that make the form factors of a closed receiver sum to 1, from
    /// one sweep of unit radiosity.
    void computeClosure();
    /// Per leaf, the last sweep: the irradiance × area that closure normalisation added to
    /// what its links gathered (SolverStats::closurePower).
    std::vector<double> closureAdded;
};

}  // namespace dirclust::detail
