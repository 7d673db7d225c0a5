// White-box test of link refinement (refine.cpp): every link is refined on an estimate of
// its transfer (the oracle) that is independent of its own samples; that estimate must not
// be zero where the link carries light, or the link is never refined however much it carries.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "solver_impl.h"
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
    d.start = 0;
    d.build();
    d.initialLinks();
    // The solver's passes, a few sweeps each (so that clusters radiate), down to ε.
    for (double eps = options.epsilon * 8;; eps = std::max(options.epsilon, eps / 2)) {
        const bool refined = d.refinePass(eps, 0);
        d.collectLeaves();
        d.sortLinks();
        d.computeClosure();
        for (int sweep = 0; sweep < 4; ++sweep) {
            d.gather(false);
            d.pushPull(false);
        }
        if (eps <= options.epsilon && !refined) break;
    }
    // The power each link carries at the current radiosities: B_s F A_r, or I_s(ω) G P_r(−ω).
    double total = 0, zeroOracle = 0;
    size_t zeroCount = 0;
    for (const Link& l : d.links) {
        if (l.source == l.receiver) continue;
        const Vec3 w{l.direction[0], l.direction[1], l.direction[2]};
        const double p = l.kind == LinkKind::Exact
                             ? d.elements[detail::refIndex(l.source)].radiosity.maxComponent() * l.transfer * d.areaOf(l.receiver)
                             : d.intensity(l.source, w, false).maxComponent() * l.transfer * d.projectedArea(l.receiver, -w);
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

INSTANTIATE_TEST_SUITE_P(Seeds, Refinement, ::testing::Values(1u, 2u, 3u));

}  // namespace
}  // namespace dirclust
