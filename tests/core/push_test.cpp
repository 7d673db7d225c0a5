// White-box tests of the immediate push (sweeps/push_pull.cpp): the irradiance a root
// element gets through the clusters above it, summed once per distinct normal below each
// cluster (its normal slots), must be what walking that root's own cluster chain gives.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "solver_impl.h"
#include "solver_passes.h"
#include "test_scenes.h"

namespace dirclust {
namespace {

using detail::Impl;

/// A closed room (a lit ceiling) holding two boxes, and with `ball` a faceted ball of
/// 12 × 24 facets: the clusters holding the ball have more normals than the 32 a cluster's
/// slots may hold, so pushes above them walk the clusters' links per root.
Scene roomWithBoxes(bool ball) {
    Scene scene;
    const uint32_t white = test::addMaterial(scene, "white", Rgb(0.7));
    const uint32_t light = test::addMaterial(scene, "light", Rgb(0.5), Rgb(4.0));
    test::addBox(scene, "room", white, {0, 0, 0}, {4, 3, 4}, true, 4);
    test::addQuad(scene, "lamp", light, {1.5, 2.99, 1.5}, {1.5, 2.99, 2.5}, {2.5, 2.99, 2.5}, {2.5, 2.99, 1.5});
    test::addBox(scene, "box_a", white, {0.5, 0, 0.5}, {1.3, 0.8, 1.3}, false, 2);
    test::addBox(scene, "box_b", white, {2.6, 0, 0.7}, {3.3, 1.4, 1.4}, false, 2);
    if (!ball) return scene;
    test::addFacetedBall(scene, "ball", white, {2.0, 1.0, 2.8}, 0.6, 12, 24);
    return scene;
}

struct PushCounts {
    size_t roots = 0;       ///< roots whose push comes from a slot
    size_t lit = 0;         ///< of those, roots that received light through their clusters
    size_t slots = 0;
    size_t reachTop = 0;    ///< roots whose slot chain reaches the root cluster
    size_t walkAbove = 0;   ///< roots whose slot chain ends below it (ancestors walked)
    size_t pushWork = 0;    ///< cluster links summed: one per slot and link, and the walks below
    size_t walkWork = 0;    ///< cluster links summed if every root walked its whole chain
};

/// Solves `scene` a few sweeps per pass down to ε, then compares every root's push from its
/// slot with the walk over its own cluster chain.
PushCounts comparePushes(const Scene& scene) {
    SolverOptions options;
    options.epsilon = 2e-3;
    options.validate();
    Impl d(scene, options);
    test::refineAndSweep(d, 3);
    // A sweep's gather sets the links' impulses; the push then fills the slots from them.
    d.sweeps.gather(false);
    d.sweeps.pushPull(false);
    PushCounts counts;
    counts.slots = d.sweeps.slotNormal.size();
    auto linksOf = [&](uint32_t c) { return size_t(d.sweeps.clusterLinkBegin[c + 1] - d.sweeps.clusterLinkBegin[c]); };
    for (uint32_t c : d.sweeps.slotCluster) counts.pushWork += linksOf(c);
    double y[shCount(kMaxShOrder)];
    for (uint32_t r = 0; r < d.h.roots.size(); ++r) {
        EXPECT_EQ(d.h.roots[r], r);  // the push shares by root only when root i is element i
        const detail::Element& e = d.h.elements[r];
        if (e.cluster == detail::kNone) continue;
        size_t walk = 0;
        for (uint32_t c = e.cluster; c != detail::kNone; c = d.h.clusters[c].parent) walk += linksOf(c);
        counts.walkWork += walk;
        const uint32_t slot = d.sweeps.rootSlot[r];
        if (slot == detail::kNone) {
            counts.pushWork += walk;
            continue;
        }
        ++counts.roots;
        const uint32_t first = d.sweeps.slotCluster[slot];
        for (uint32_t c = e.cluster; c != first; c = d.h.clusters[c].parent) counts.pushWork += linksOf(c);
        uint32_t top = slot;
        while (d.sweeps.slotParent[top] != detail::kNone) top = d.sweeps.slotParent[top];
        ++(d.h.clusters[d.sweeps.slotCluster[top]].parent == detail::kNone ? counts.reachTop : counts.walkAbove);
        // What the push gives: the clusters below the first with slots, then the slot.
        Rgb surface, light, below, belowLight;
        d.sweeps.pushFromClusters(e.cluster, e.normal, surface, light, -1, nullptr, nullptr, y);
        d.sweeps.pushFromClusters(e.cluster, e.normal, below, belowLight, -1, nullptr, nullptr, y, first);
        const Rgb pushed = below + d.sweeps.slotPush[slot][0], pushedLight = belowLight + d.sweeps.slotPush[slot][1];
        // The same terms summed in another order (top-down instead of bottom-up), with the
        // slot's normal, which is within 1 − kSameNormal = 1e-12 of the root's in cosine:
        // agreement to 1e-9 of the sum leaves room for the ~1e-16 rounding of each of a few
        // thousand terms and the 1e-12 of the cosines.
        for (int ch = 0; ch < 3; ++ch) {
            EXPECT_NEAR(pushed[ch], surface[ch], 1e-9 * std::max(surface[ch], 1e-30)) << "root " << r;
            EXPECT_NEAR(pushedLight[ch], light[ch], 1e-9 * std::max(light[ch], 1e-30)) << "root " << r;
        }
        if (surface.maxComponent() > 0) ++counts.lit;
    }
    return counts;
}

TEST(Push, NormalSlotsGiveWhatEachRootsClusterChainGives) {
    // Six normals in the whole scene (the room's and the boxes' faces): every root's chain
    // of slots reaches the root cluster, and fewer cluster links are summed than by walking
    // each root's chain (3.5k against 6.2k here; the fewer normals against roots below a
    // cluster, the larger the saving).
    const PushCounts boxes = comparePushes(roomWithBoxes(false));
    EXPECT_EQ(boxes.walkAbove, 0u);
    EXPECT_GT(boxes.reachTop, 0u);
    EXPECT_GT(boxes.lit, boxes.roots / 2);  // not vacuous: the comparisons saw light
    EXPECT_LT(boxes.pushWork, boxes.walkWork);
    // With the ball, the clusters above its facets have no slots: the push walks them.
    const PushCounts ball = comparePushes(roomWithBoxes(true));
    EXPECT_GT(ball.walkAbove, 0u);
    EXPECT_GT(ball.lit, ball.roots / 2);
    EXPECT_LT(ball.pushWork, ball.walkWork);
}

}  // namespace
}  // namespace dirclust
