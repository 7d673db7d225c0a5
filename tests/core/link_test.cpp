// White-box tests of link evaluation (links/evaluate.h) and the refinement oracle
// (refine/oracle.h) through their interfaces: the kind each pair of ends gets, the transfer
// of a surface–surface and of a point-light link against closed forms, and the oracle's
// BF rule on an evaluated link.
#include <gtest/gtest.h>

#include <cmath>

#include "refine/oracle.h"
#include "solver_impl.h"
#include "test_scenes.h"

namespace dirclust {
namespace {

using detail::Impl;
using detail::Link;
using detail::LinkType;
using detail::makeRef;
using detail::NodeKind;

/// Two unit squares facing each other one unit apart (a floor and an emitting ceiling), a
/// glossy square off to the side, and a point light between the two.
Scene facingSquares() {
    Scene scene;
    const uint32_t white = test::addMaterial(scene, "white", Rgb(0.5));
    const uint32_t lamp = test::addMaterial(scene, "lamp", Rgb(0.5), Rgb(1.0));
    Material glossy;
    glossy.name = "glossy";
    glossy.model = BrdfModel::Phong;
    glossy.diffuse = Rgb(0.3);
    glossy.specular = Rgb(0.4);
    glossy.exponent = 10;
    scene.materials.push_back(glossy);
    const uint32_t shiny = uint32_t(scene.materials.size() - 1);
    test::addQuad(scene, "floor", white, {0, 0, 0}, {0, 0, 1}, {1, 0, 1}, {1, 0, 0});    // faces +y
    test::addQuad(scene, "ceiling", lamp, {0, 1, 0}, {1, 1, 0}, {1, 1, 1}, {0, 1, 1});   // faces −y
    test::addQuad(scene, "mirror", shiny, {3, 0, 0}, {3, 1, 0}, {3, 1, 1}, {3, 0, 1});  // faces −x
    Light bulb;
    bulb.name = "bulb";
    bulb.type = LightType::Point;
    bulb.position = {0.5, 0.5, 0.5};
    bulb.intensity = Rgb(1);
    scene.lights.push_back(bulb);
    return scene;
}

struct Built {
    Scene scene = facingSquares();
    SolverOptions options;
    std::unique_ptr<Impl> d;
    explicit Built(int rays) {
        options.rays = rays;
        options.validate();
        d = std::make_unique<Impl>(scene, options);
        d->start = 0;
        d->build();
    }
    detail::NodeRef root(uint32_t object) const { return makeRef(NodeKind::Element, d->h.roots[object]); }
    Link evaluated(detail::NodeRef s, detail::NodeRef r) const {
        Link l;
        l.source = s;
        l.receiver = r;
        d->evaluator().evaluate(l);
        return l;
    }
};

TEST(Links, EachPairOfEndsGetsItsKind) {
    const Built b(4);
    const detail::Hierarchy& h = b.d->h;
    auto typeOf = [&](detail::NodeRef s, detail::NodeRef r) {
        Link l;
        l.source = s;
        l.receiver = r;
        return detail::linkType(h, l);
    };
    const detail::NodeRef floor = b.root(0), ceiling = b.root(1), mirror = b.root(2);
    const detail::NodeRef cluster = makeRef(NodeKind::Cluster, 0), light = makeRef(NodeKind::Light, 0);
    EXPECT_EQ(typeOf(ceiling, floor), LinkType::SurfaceToSurface);
    EXPECT_EQ(typeOf(ceiling, mirror), LinkType::FromSurface);  // a glossy receiver
    EXPECT_EQ(typeOf(mirror, floor), LinkType::FromSurface);    // a glossy source
    EXPECT_EQ(typeOf(ceiling, cluster), LinkType::FromSurface);
    EXPECT_EQ(typeOf(cluster, floor), LinkType::FromCluster);
    EXPECT_EQ(typeOf(cluster, cluster), LinkType::FromCluster);
    EXPECT_EQ(typeOf(light, floor), LinkType::FromLight);
    EXPECT_EQ(typeOf(light, cluster), LinkType::FromLight);
    // Only surface–surface links carry a form factor; the others an intensity kernel.
    EXPECT_EQ(b.evaluated(ceiling, floor).kind, detail::LinkKind::Exact);
    EXPECT_EQ(b.evaluated(ceiling, mirror).kind, detail::LinkKind::Intensity);
    EXPECT_EQ(b.evaluated(light, floor).kind, detail::LinkKind::Intensity);
}

TEST(Links, SurfaceToSurfaceCarriesTheFormFactor) {
    // Two unit squares one unit apart: F = 0.19982 (the closed form for parallel coaxial
    // squares). 256 stratified receiver points of the exact point-to-polygon factor.
    const Built b(256);
    const Link l = b.evaluated(b.root(1), b.root(0));
    EXPECT_EQ(l.visible, 255);
    EXPECT_NEAR(l.transfer, 0.19982, 0.002);
    EXPECT_NEAR(l.oracle, 0.19982, 0.01);  // the oracle's own estimate, from other points
}

TEST(Links, PointLightCarriesTheMeanInverseSquare) {
    // E⊥ = I·G with G the mean of 1/r² over the receiver, here the floor half a unit below
    // the light; in the solver's normalised frame lengths are divided by worldScale.
    const Built b(256);
    const Link l = b.evaluated(makeRef(NodeKind::Light, 0), b.root(0));
    constexpr int kGrid = 200;
    double mean = 0;
    for (int i = 0; i < kGrid; ++i)
        for (int j = 0; j < kGrid; ++j) {
            const double x = (i + 0.5) / kGrid - 0.5, z = (j + 0.5) / kGrid - 0.5;
            mean += 1.0 / (x * x + z * z + 0.25);
        }
    mean /= kGrid * kGrid;
    const double scale = b.d->h.worldScale;
    EXPECT_NEAR(l.transfer / (mean * scale * scale), 1.0, 0.01);
}

TEST(Oracle, TransferTooLargeIsTheBfRule) {
    const Built b(16);
    const Link l = b.evaluated(b.root(1), b.root(0));
    detail::Oracle oracle{b.d->h, b.options, 0};
    const double estimate = oracle.transferEstimate(l);
    // B·F·A·ρ: the ceiling's radiosity π·Le, the oracle's form factor, the floor's area
    // (normalised frame) and reflectance.
    const double area = 1.0 / (b.d->h.worldScale * b.d->h.worldScale);
    EXPECT_NEAR(estimate, kPi * 1.0 * double(l.oracle) * area * 0.5, 1e-9 * estimate);
    oracle.threshold = 0.5 * estimate;
    EXPECT_TRUE(oracle.transferTooLarge(estimate));
    EXPECT_TRUE(oracle.needsRefinement(l));
    oracle.threshold = 2 * estimate;
    EXPECT_FALSE(oracle.needsRefinement(l));  // no other rule applies to two unsplit squares
    EXPECT_FALSE(oracle.tooClose(l));         // element to element: the exact kernel holds
}

}  // namespace
}  // namespace dirclust
