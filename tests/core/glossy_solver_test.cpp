// Glossy surfaces in the solver: a closed glossy furnace, energy balance with glossy
// clusters, and the outgoing distribution of a lit glossy plane.
#include <gtest/gtest.h>

#include <cmath>

#include "dirclust/brdf.h"
#include "dirclust/solver.h"
#include "test_scenes.h"

using namespace dirclust;
using namespace dirclust::test;

namespace {
uint32_t addPhong(Scene& scene, const std::string& name, double kd, double ks, double exponent, Rgb emission = Rgb()) {
    Material m;
    m.name = name;
    m.model = BrdfModel::Phong;
    m.diffuse = Rgb(kd);
    m.specular = Rgb(ks);
    m.exponent = exponent;
    m.emission = emission;
    scene.materials.push_back(m);
    return uint32_t(scene.materials.size() - 1);
}
}  // namespace

TEST(GlossySolver, FurnaceStaysWithinTheAlbedoBounds) {
    // In a closed room whose walls all emit Le and reflect with a Phong BRDF, the outgoing
    // radiance is Le + L_in·a(ω), a the directional albedo, which drops at grazing angles
    // where the lobe is cut by the horizon. So the exitance B of every face lies between
    // πLe/(1 − a_min) and πLe/(1 − a_max), a_min and a_max the extremes of a over incidence
    // (computed here numerically with brdf.h). SH truncation at the glossy order adds its
    // own error; exponent 10 is resolved at order 8 to well under 1% (docs/glossy.md), so 1%
    // is allowed on top of the bounds.
    const double kd = 0.3, ks = 0.5, exponent = 10;
    Scene scene;
    const uint32_t m = addPhong(scene, "gloss", kd, ks, exponent, Rgb(1 / kPi));
    addBox(scene, "room", m, {0, 0, 0}, {1, 1, 1}, true, 2);
    double aMin = 1, aMax = 0;
    for (int deg = 0; deg < 90; deg += 3) {
        const double t = deg * kPi / 180;
        const double a = directionalAlbedo(scene.materials[m], {0, 0, 1}, {std::sin(t), 0, std::cos(t)}, 20000).g;
        aMin = std::min(aMin, a);
        aMax = std::max(aMax, a);
    }
    SolverOptions opt;
    opt.epsilon = 1e-2;
    Solver solver(scene, opt);
    solver.solve();
    const Solution sol = solver.solution();
    ASSERT_FALSE(sol.glossy.empty()) << "glossy elements must carry SH distributions";
    const double lo = 1 / (1 - aMin), hi = 1 / (1 - aMax);
    for (size_t o = 0; o < scene.objects.size(); ++o)
        for (const Rgb& b : sol.polygonRadiosity[o]) {
            EXPECT_GE(b.g, 0.99 * lo) << scene.objects[o].name;
            EXPECT_LE(b.g, 1.01 * hi) << scene.objects[o].name;
        }
    std::printf("albedo %.4f..%.4f: B bounds %.4f..%.4f, iterations %d\n", aMin, aMax, lo, hi, solver.stats().iterations);
}

TEST(GlossySolver, OpenGlossySceneBalancesEnergy) {
    // Glossy floor and box under a lamp: emitted = absorbed + escaped and nothing gained,
    // with glossy content inside clusters.
    Scene scene;
    const uint32_t lamp = addMaterial(scene, "lamp", Rgb(0), Rgb(5));
    const uint32_t gloss = addPhong(scene, "gloss", 0.2, 0.6, 40);
    const uint32_t white = addMaterial(scene, "white", Rgb(0.7));
    addQuad(scene, "floor", gloss, {-2, 0, -2}, {-2, 0, 2}, {2, 0, 2}, {2, 0, -2}, 4);
    addBox(scene, "box", white, {-0.5, 0, -0.5}, {0.5, 1, 0.5}, false);
    addQuad(scene, "lamp", lamp, {-0.3, 3, 1}, {0.3, 3, 1}, {0.3, 3, 1.6}, {-0.3, 3, 1.6});
    SolverOptions opt;
    Solver solver(scene, opt);
    solver.solve();
    const SolverStats& s = solver.stats();
    EXPECT_TRUE(s.converged) << s.stopReason;
    EXPECT_LT(s.balanceRel, 1e-3);
    EXPECT_GE(s.escaped, -1e-9 * s.emitted);
    EXPECT_GT(s.bytesShElements, 0u);
    for (const SolutionElement& e : solver.solution().elements)
        for (int ch = 0; ch < 3; ++ch) ASSERT_TRUE(std::isfinite(e.radiosity[ch]) && e.radiosity[ch] >= 0);
}

TEST(GlossySolver, HighlightPointsAlongTheMirrorDirection) {
    // A glossy plane lit by a small lamp above and to one side reflects most strongly along
    // the mirror direction of the light, not along its normal.
    Scene scene;
    const uint32_t lamp = addMaterial(scene, "lamp", Rgb(0), Rgb(50));
    const uint32_t gloss = addPhong(scene, "gloss", 0.05, 0.9, 40);
    addQuad(scene, "plane", gloss, {-0.1, 0, -0.1}, {-0.1, 0, 0.1}, {0.1, 0, 0.1}, {0.1, 0, -0.1});
    // lamp at 45° toward −x, facing the plane
    addQuad(scene, "lamp", lamp, {-2.05, 2, -0.05}, {-1.95, 2, -0.05}, {-1.95, 2, 0.05}, {-2.05, 2, 0.05});
    SolverOptions opt;
    Solver solver(scene, opt);
    solver.solve();
    const Solution sol = solver.solution();
    double best = -1;
    Vec3 bestDir;
    for (const SolutionElement& e : sol.elements) {
        if (e.object != 0) continue;
        for (int k = 0; k < 90; ++k) {
            const double t = (k - 44.5) * kPi / 90;  // over the xz half-circle above the plane
            const Vec3 w{std::sin(t), std::cos(t), 0};
            const double L = elementRadiance(sol, e, w).g;
            if (L > best) {
                best = L;
                bestDir = w;
            }
        }
        break;
    }
    const Vec3 mirror = normalize(Vec3{1, 1, 0});  // the light comes from (−1, 1, 0)
    // The peak of a truncated, clamped lobe sits within a few degrees of the mirror
    // direction; the normal (0,1,0) is 45° away.
    EXPECT_GT(dot(bestDir, mirror), std::cos(8 * kPi / 180)) << bestDir.x << " " << bestDir.y;
}
