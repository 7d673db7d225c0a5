// Directional clustering against isotropic clustering where the paper says it matters
// (Sillion, Drettakis, Soler 1995, Plates 1 and 2), measured against the Monte Carlo
// reference on the bundled examples at the default ε.
#include <gtest/gtest.h>

#include <cmath>

#include "dirclust/io/scene_io.h"
#include "dirclust/solver.h"
#include "dirclust/validate/reference.h"

using namespace dirclust;

namespace {

struct ObjectError {
    double relRms = 0;    ///< error metric of docs/format.md restricted to the object's faces
    double refNoise = 0;  ///< the same norm of the reference's standard errors
};

ObjectError objectError(const Scene& scene, const std::vector<std::vector<Rgb>>& b, const validate::ReferenceResult& ref,
                        const std::string& name) {
    ObjectError e;
    double num = 0, den = 0, noise = 0;
    for (size_t o = 0; o < scene.objects.size(); ++o) {
        if (scene.objects[o].name != name) continue;
        for (size_t p = 0; p < b[o].size(); ++p)
            for (int ch = 0; ch < 3; ++ch) {
                const double a = ref.area[o][p];
                num += a * std::pow(b[o][p][ch] - ref.radiosity[o][p][ch], 2);
                den += a * std::pow(ref.radiosity[o][p][ch], 2);
                noise += a * std::pow(ref.stdError[o][p][ch], 2);
            }
    }
    e.relRms = std::sqrt(num / den);
    e.refNoise = std::sqrt(noise / den);
    return e;
}

std::vector<std::vector<Rgb>> solve(const Scene& scene, Clustering clustering, VisibilityMode visibility) {
    SolverOptions opt;
    opt.clustering = clustering;
    opt.visibility = visibility;
    Solver solver(scene, opt);
    solver.solve();
    return solver.solution().polygonRadiosity;
}

/// Integrated properties of the pattern on an object: its power Σ A B (green channel)
/// and the x coordinate of its centroid, with their standard errors when `se` is given
/// (first-order propagation of independent per-face errors).
struct Pattern {
    double power = 0, powerSe = 0, centroidX = 0, centroidSe = 0;
};

Pattern pattern(const Scene& scene, const std::vector<std::vector<Rgb>>& b, const std::string& name,
                const std::vector<std::vector<Rgb>>* se = nullptr) {
    Pattern p;
    double sx = 0;
    size_t o = 0;
    while (o < scene.objects.size() && scene.objects[o].name != name) ++o;
    const Object& obj = scene.objects.at(o);
    for (const Face& f : obj.faces) {
        const double a = faceArea(obj, f);
        p.power += a * b[o][f.polygon].g;
        sx += a * b[o][f.polygon].g * faceCentroid(obj, f).x;
    }
    p.centroidX = sx / p.power;
    if (se) {
        double vp = 0, vc = 0;
        for (const Face& f : obj.faces) {
            const double a = faceArea(obj, f), e = (*se)[o][f.polygon].g;
            vp += a * a * e * e;
            const double dc = a * (faceCentroid(obj, f).x - p.centroidX) / p.power;
            vc += dc * dc * e * e;
        }
        p.powerSe = std::sqrt(vp);
        p.centroidSe = std::sqrt(vc);
    }
    return p;
}

}  // namespace

TEST(Clustering, CubesCeilingPatternIsDisplacedByDirectionalClusters) {
    // Plate 2: the ceiling sees only light reflected by the cluster of cubes, which is lit
    // from below and from the side (−x). Its lit faces radiate toward −x, so the pattern on
    // the ceiling is displaced toward the light; an isotropic cluster radiates the same in
    // every direction and centres it over the cluster.
    const Scene scene = io::loadScene(DIRCLUST_SOURCE_DIR "/examples/cubes/scene.json");
    validate::ReferenceOptions ro;
    // The power's standard error 0.005 and the centroid's 0.006 (at 1024 samples: 0.008,
    // with the isotropic-directional margin on the power down to 3.3 of them).
    ro.samples = 2048;
    const validate::ReferenceResult ref = validate::runReference(scene, ro);
    const auto directional = solve(scene, Clustering::Directional, VisibilityMode::Rays);
    const auto isotropic = solve(scene, Clustering::Isotropic, VisibilityMode::Rays);
    // Per-face reference errors on the ceiling are large (it is lit only by paths that
    // find the cluster), so the comparison uses integrated properties of the pattern, whose
    // reference noise is ~1/sqrt(faces) smaller: its power and its centroid.
    const Pattern pr = pattern(scene, ref.radiosity, "ceiling", &ref.stdError);
    const Pattern pd = pattern(scene, directional, "ceiling");
    const Pattern pi = pattern(scene, isotropic, "ceiling");
    std::printf("ceiling power: reference %.4g ± %.2g, directional %.4g, isotropic %.4g\n", pr.power, pr.powerSe,
                pd.power, pi.power);
    std::printf("ceiling centroid x: reference %.3f ± %.3f, directional %.3f, isotropic %.3f\n", pr.centroidX,
                pr.centroidSe, pd.centroidX, pi.centroidX);
    // The reference's noise (3 standard errors) must be small against what is judged.
    ASSERT_LT(3 * pr.powerSe, std::abs(pi.power - pr.power) - std::abs(pd.power - pr.power));
    ASSERT_LT(3 * pr.centroidSe, std::abs(pi.centroidX - pr.centroidX) - std::abs(pd.centroidX - pr.centroidX));
    EXPECT_LT(std::abs(pd.power - pr.power), std::abs(pi.power - pr.power));
    EXPECT_LT(pd.centroidX, pi.centroidX) << "directional clusters must displace the pattern toward the light (−x)";
    EXPECT_LT(std::abs(pd.centroidX - pr.centroidX), std::abs(pi.centroidX - pr.centroidX));
    // What reaches the ceiling comes through many links, each below the refinement
    // threshold, whose errors share a sign; the directional solve puts 10% too much there
    // (26% before links with a zero oracle were refined and before the variation across a
    // radiating cluster was held to kSourceVariationFraction). Bounded at 15%.
    EXPECT_LT(std::abs(pd.power - pr.power), 0.15 * pr.power);
}

TEST(Clustering, SlantedPlatesShadowNeedsDirectionalExtinction) {
    // Plate 1: light travels along the plates' plane, where the cluster's projected area is
    // far below its average, so directional extinction lets light through that isotropic
    // extinction blocks.
    const Scene scene = io::loadScene(DIRCLUST_SOURCE_DIR "/examples/slanted-plates/scene.json");
    validate::ReferenceOptions ro;
    ro.samples = 512;
    const validate::ReferenceResult ref = validate::runReference(scene, ro);
    const auto directional = solve(scene, Clustering::Directional, VisibilityMode::Extinction);
    const auto isotropic = solve(scene, Clustering::Directional, VisibilityMode::IsotropicExtinction);
    const ObjectError ed = objectError(scene, directional, ref, "floor");
    const ObjectError ei = objectError(scene, isotropic, ref, "floor");
    std::printf("floor error: directional extinction %.3f, isotropic extinction %.3f (reference noise %.3f)\n",
                ed.relRms, ei.relRms, ed.refNoise);
    ASSERT_LT(3 * ed.refNoise, ei.relRms - ed.relRms) << "reference too noisy to decide";
    EXPECT_LT(ed.relRms, ei.relRms);
}
