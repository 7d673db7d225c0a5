// White-box tests of how a link draws the roots of a cluster end (hierarchy/root_sampler.h): in
// proportion to area × max(0, n·f) (a receiver), or to power × max(0, n·f) (a source),
// from a table in a small cluster and by rejection from the signed-axis tables in a large
// one. Checked against the target distribution by a chi-square statistic.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <vector>

#include "hierarchy/root_sampler.h"
#include "solver_impl.h"
#include "test_scenes.h"

namespace dirclust {
namespace {

using detail::Impl;

/// Boxes (axis-aligned faces, where the signed-axis proposal is exact) and a faceted ball
/// (oblique faces, where it is an envelope), in a room.
Scene boxesAndBall() {
    Scene scene;
    const uint32_t white = test::addMaterial(scene, "white", Rgb(0.7));
    test::addBox(scene, "room", white, {0, 0, 0}, {4, 3, 4}, true, 2);
    test::addBox(scene, "box", white, {0.5, 0, 0.5}, {1.3, 0.8, 1.3}, false, 2);
    test::addFacetedBall(scene, "ball", white, {2.5, 1.2, 2.5}, 0.7, 8, 12);
    return scene;
}

struct Draws {
    double chiSquarePerDof = 0;
    size_t dof = 0;
    size_t zeroWeight = 0;  ///< draws of roots the target gives no weight
};

/// `count` roots of `cluster` drawn toward `facing`, against p ∝ w·max(0, n·facing).
Draws drawAndCompare(const Impl& d, uint32_t cluster, const Vec3& facing, bool byPower, int count) {
    const detail::RootSampler sampler(d.h, detail::makeRef(detail::NodeKind::Cluster, cluster), facing, byPower);
    const detail::Cluster& c = d.h.clusters[cluster];
    std::map<uint32_t, double> target;
    double total = 0;
    for (uint32_t k = c.rootBegin; k < c.rootEnd; ++k) {
        const detail::Element& e = d.h.elements[d.h.rootOrder[k]];
        const double w = e.area * (byPower ? e.radiosity.sum() : 1.0) * std::max(0.0, dot(e.normal, facing));
        target[d.h.rootOrder[k]] = w;
        total += w;
    }
    std::map<uint32_t, int> seen;
    detail::Rng rng(12345);
    Draws out;
    for (int i = 0; i < count; ++i) {
        const uint32_t root = sampler.root(rng.uniform(), rng);
        ++seen[root];
        if (target.at(root) <= 0) ++out.zeroWeight;
    }
    double chi = 0;
    for (const auto& [root, w] : target) {
        if (w <= 0) continue;
        const double expected = count * w / total;
        const double observed = seen.count(root) ? seen[root] : 0;
        chi += (observed - expected) * (observed - expected) / expected;
        ++out.dof;
    }
    out.dof -= 1;
    out.chiSquarePerDof = chi / double(out.dof);
    return out;
}

TEST(RootSampling, DrawsRootsByProjectedAreaAndPowerTowardADirection) {
    const Scene scene = boxesAndBall();
    SolverOptions options;
    options.validate();
    Impl d(scene, options);
    d.start = 0;
    d.build();
    // Radiosities that differ from root to root (the power tables weigh by them).
    for (uint32_t r = 0; r < d.h.roots.size(); ++r) d.h.elements[d.h.roots[r]].radiosity = Rgb(0.1 + 0.9 * ((r * 37) % 17) / 16.0);
    d.h.updateRootPower();
    // The root cluster (all 120 roots: rejection from the axis tables) and a small one
    // (a table over its roots).
    uint32_t small = detail::kNone;
    for (uint32_t ci = 0; ci < d.h.clusters.size() && small == detail::kNone; ++ci) {
        const uint32_t n = d.h.clusters[ci].rootEnd - d.h.clusters[ci].rootBegin;
        if (n >= 8 && n <= 32) small = ci;
    }
    ASSERT_NE(small, detail::kNone);
    ASSERT_GT(d.h.clusters[0].rootEnd - d.h.clusters[0].rootBegin, 32u);
    const Vec3 facings[] = {normalize(Vec3{0.3, 0.8, -0.5}), {0, 0, 1}, normalize(Vec3{-1, -1, 1})};
    for (const uint32_t cluster : {0u, small})
        for (const Vec3& f : facings)
            for (const bool byPower : {false, true}) {
                // 100k draws: for a correct sampler chi²/dof has mean 1 and standard deviation
                // √(2/dof); the limit is 4.5 standard deviations (a false alarm ~1e-5 per
                // case), while a wrong distribution (the cosine left out, or drawn by area
                // where power was asked) gives chi²/dof in the hundreds at this count.
                const Draws r = drawAndCompare(d, cluster, f, byPower, 100000);
                const double limit = 1 + 4.5 * std::sqrt(2.0 / double(r.dof));
                EXPECT_LT(r.chiSquarePerDof, limit) << "cluster " << cluster << " facing " << f.x << "," << f.y << "," << f.z
                                                    << (byPower ? " by power" : " by area") << " dof " << r.dof;
                // A root facing away can come only from the rejection's cap of 16 draws.
                // The acceptance is 1 on the boxes' faces and about 1/√3 over the ball's for
                // a diagonal direction (Σ|f_a|/4 proposed against 1/4 wanted for uniform
                // normals): 16 rejections in a row are rarer than 1e-5.
                EXPECT_LE(r.zeroWeight, 1u) << "cluster " << cluster;
            }
}

}  // namespace
}  // namespace dirclust
