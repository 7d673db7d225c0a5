// White-box test of link refinement (refine/): every link is refined on an estimate of
// its transfer (the oracle) that is independent of its own samples; that estimate must not
// be zero where the link carries light, or the link is never refined however much it carries.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "dirclust/form_factor.h"
#include "solver_impl.h"
#include "solver_passes.h"
#include "test_scenes.h"

namespace dirclust {
namespace {

using detail::Impl;
using detail::Link;
using detail::LinkKind;

/// `cubes` in small: a 4 × 4 × 4 block of cubes under a ceiling, lit from the side by a
/// narrow spot, so that most links to and from the block's inside are partly or fully
/// blocked, and the ceiling sees only what the block reflects.
Scene blockUnderCeiling() {
    Scene scene;
    const uint32_t white = test::addMaterial(scene, "white", Rgb(0.8));
    const uint32_t grey = test::addMaterial(scene, "grey", Rgb(0.7));
    test::addQuad(scene, "ceiling", grey, {-1.5, 1.2, -1.5}, {1.5, 1.2, -1.5}, {1.5, 1.2, 1.5}, {-1.5, 1.2, 1.5}, 8);
    const double side = 0.14, pitch = 0.2;
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j)
            for (int k = 0; k < 4; ++k) {
                const Vec3 lo{-0.37 + pitch * i, -0.37 + pitch * j, -0.37 + pitch * k};
                test::addBox(scene, "cube" + std::to_string((i * 4 + j) * 4 + k), white, lo, lo + Vec3(side, side, side), false);
            }
    Light spot;
    spot.name = "spot";
    spot.type = LightType::Spot;
    spot.position = {-3, -0.3, 0};
    spot.direction = normalize(Vec3{3, 0.3, 0});
    spot.intensity = Rgb(100);
    spot.coneDeg = 9;
    spot.falloffDeg = 2;
    scene.lights.push_back(spot);
    return scene;
}

class Refinement : public ::testing::TestWithParam<uint64_t> {};

TEST_P(Refinement, NoLinkThatCarriesLightHasAZeroOracle) {
    const Scene scene = blockUnderCeiling();
    SolverOptions options;  // the defaults: directional, L = 2, ε = 1e-3, 4 rays
    options.seed = GetParam();
    options.validate();
    Impl d(scene, options);
    test::refineAndSweep(d, 4);
    // The power each link carries at the current radiosities: B_s F A_r, or I_s(ω) G P_r(−ω).
    double total = 0, zeroOracle = 0;
    size_t zeroCount = 0;
    for (const Link& l : d.links) {
        if (l.source == l.receiver) continue;
        const Vec3 w{l.direction[0], l.direction[1], l.direction[2]};
        const double p = l.kind == LinkKind::Exact
                             ? d.h.elements[detail::refIndex(l.source)].radiosity.maxComponent() * l.transfer * d.h.areaOf(l.receiver)
                             : d.h.intensity(l.source, w, false).maxComponent() * l.transfer * d.h.projectedArea(l.receiver, -w);
        total += p;
        if (l.oracle == 0 && p > 0) {
            zeroOracle += p;
            ++zeroCount;
        }
    }
    ASSERT_GT(total, 0);
    // A zero oracle is legitimate only where the oracle's own unoccluded kernel samples all
    // gave 0 (pairs facing away from each other) while the link's samples did not: links
    // at the edge of what their ends can see, carrying little (0.011-0.020% of the power
    // here over seeds 1-3). The children of a link whose few rays were all blocked used to
    // inherit an oracle of exactly 0: here they carried 1.2-1.4% of the power (on `cubes`
    // 5%, 110 times the refinement threshold). The bound, 0.1%, sits between the two.
    EXPECT_LT(zeroOracle, 1e-3 * total) << zeroCount << " links with a zero oracle carry " << zeroOracle << " of "
                                          << total;
}

// A wall lit by a point light close to its top edge, and a ceiling on that edge: the wall's
// radiosity falls by orders of magnitude from the top down, and the ceiling sees the top
// best. What the links from the wall deliver to the ceiling must be the exact transfer of
// the wall's own (solved) radiosity, ∫∫ B(y) K(x, y), not the mean radiosity of coarse
// source elements times their form factors.
class SourceVariation : public ::testing::TestWithParam<uint64_t> {};

TEST_P(SourceVariation, ExactLinksCarryTheTransferOfTheirSourcesUnevenRadiosity) {
    Scene scene;
    const uint32_t wallMaterial = test::addMaterial(scene, "wall", Rgb(0.8));
    const uint32_t ceilingMaterial = test::addMaterial(scene, "ceiling", Rgb(0.5));
    test::addQuad(scene, "wall", wallMaterial, {0, 0, 0}, {0, 1, 0}, {0, 1, 1}, {0, 0, 1});        // faces +x
    test::addQuad(scene, "ceiling", ceilingMaterial, {0, 1, 0}, {1, 1, 0}, {1, 1, 1}, {0, 1, 1});  // faces −y
    Light bulb;
    bulb.name = "bulb";
    bulb.type = LightType::Point;
    bulb.position = {0.1, 0.85, 0.5};
    bulb.intensity = Rgb(1);
    scene.lights.push_back(bulb);
    SolverOptions options;
    options.clustering = Clustering::None;  // every link between the two is an element link
    options.seed = GetParam();
    options.validate();
    Impl d(scene, options);
    test::refineAndSweep(d, 4);
    ASSERT_GT(d.h.elements[d.h.roots[0]].normal.x, 0.99);
    ASSERT_LT(d.h.elements[d.h.roots[1]].normal.y, -0.99);
    // Through the links: Σ B_s F A_r over the wall → ceiling links, per unit ceiling area.
    double delivered = 0;
    size_t links = 0;
    for (const Link& l : d.links) {
        if (l.kind != LinkKind::Exact || d.h.elements[detail::refIndex(l.source)].object != 0) continue;
        const detail::Element& er = d.h.elements[detail::refIndex(l.receiver)];
        if (er.object != 1) continue;
        delivered += d.h.elements[detail::refIndex(l.source)].radiosity.r * double(l.transfer) * er.area;
        ++links;
    }
    delivered /= d.h.elements[d.h.roots[1]].area;
    // Exactly: the wall's leaves' radiosities times their point-to-polygon form factors,
    // at the midpoints of a 64 × 64 grid over the ceiling (nothing is in the way; the
    // midpoint rule's error on these smooth, bounded factors is far below 0.1%).
    constexpr int kGrid = 64;
    double exact = 0;
    for (int i = 0; i < kGrid; ++i)
        for (int j = 0; j < kGrid; ++j) {
            const detail::SurfaceSample x = d.h.sampleElement(d.h.roots[1], (i + 0.5) / kGrid, (j + 0.5) / kGrid, 0.5);
            for (uint32_t leaf : d.h.leaves) {
                const detail::Element& e = d.h.elements[leaf];
                if (e.object == 0) exact += e.radiosity.r * pointToPolygonFormFactor(x.point, x.normal, e.corners.data(), e.count);
            }
        }
    exact /= kGrid * kGrid;
    ASSERT_GT(exact, 0);
    // With the mean radiosity of coarse sources (before kSourceVariationFraction): 0.5-5.5%
    // short over seeds 1-4 (151-166 links). Now 1.5-2.2% short (3400 links), what ε itself
    // leaves (0.5% at ε = 1e-5). The bound sits between.
    EXPECT_NEAR(delivered / exact, 1.0, 0.025) << links << " links";
}

INSTANTIATE_TEST_SUITE_P(Seeds, SourceVariation, ::testing::Values(1u, 2u, 3u, 4u));
INSTANTIATE_TEST_SUITE_P(Seeds, Refinement, ::testing::Values(1u, 2u, 3u));

}  // namespace
}  // namespace dirclust
