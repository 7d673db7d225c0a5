#include "dirclust/reconstruct.h"

#include <gtest/gtest.h>

#include "solution_fixtures.h"

namespace dirclust {
namespace {

using test::addLeaves;
using test::addMaterial;
using test::addQuads;

// Two coplanar root quads side by side ([0,1]² and [1,2]×[0,1] in z = 0), the left one
// refined with T-junctions, the right one 4×4, so T-junctions occur inside a face and
// across the shared face edge.
struct TwoFaces {
    Scene scene;
    Solution solution;
};

TwoFaces makeTwoFaces(const test::RadiosityFunction& b) {
    TwoFaces t;
    const uint32_t m = addMaterial(t.scene, "white", {0.5, 0.5, 0.5});
    const uint32_t o = addQuads(t.scene, "plane", m,
                                {{Vec3{0, 0, 0}, Vec3{1, 0, 0}, Vec3{1, 1, 0}, Vec3{0, 1, 0}},
                                 {Vec3{1, 0, 0}, Vec3{2, 0, 0}, Vec3{2, 1, 0}, Vec3{1, 1, 0}}});
    addLeaves(t.solution, t.scene, o, 0, test::tJunctionGrid(), b);
    addLeaves(t.solution, t.scene, o, 1, test::uniformGrid(3), b);
    test::finish(t.solution, t.scene);
    return t;
}

Rgb linearB(const Vec3& p) { return {2 + 3 * p.x - 0.5 * p.y, 1 + 0.25 * p.x, 0.5 + p.y}; }
Rgb curvedB(const Vec3& p) {
    const double v = 1 + p.x * p.x + std::sin(3 * p.y);
    return {v, 2 * v, 0.5 + v * v};
}

TEST(Reconstruct, ReproducesLinearRadiosityExactly) {
    const TwoFaces t = makeTwoFaces(linearB);
    const RadiosityField field(t.scene, t.solution);
    for (uint32_t face = 0; face < 2; ++face)
        for (int j = 0; j <= 20; ++j)
            for (int i = 0; i <= 20; ++i) {
                const Vec2 param{i / 20.0, j / 20.0};
                const Vec3 p = worldFromRootParam(t.scene.objects[0], t.scene.objects[0].faces[face], param);
                const Rgb got = field.radiosityAt(0, face, param);
                const Rgb want = linearB(p);
                for (int c = 0; c < 3; ++c)
                    ASSERT_NEAR(got[c], want[c], 1e-9) << "face " << face << " at " << p.x << "," << p.y << " channel " << c;
            }
}

TEST(Reconstruct, ContinuousAcrossTJunctionsAndFaces) {
    const TwoFaces t = makeTwoFaces(curvedB);
    const RadiosityField field(t.scene, t.solution);
    const ElementField& f = field.field();
    // For every pair of leaves and every edge point of the first lying on the second's
    // boundary, both leaves must give the same value.
    int checked = 0;
    const auto& els = t.solution.elements;
    for (uint32_t a = 0; a < els.size(); ++a)
        for (int k = 0; k < 4; ++k)
            for (int s = 1; s < 8; ++s) {
                const double x = s / 8.0;
                const Vec2 localA = k == 0 ? Vec2{x, 0} : k == 1 ? Vec2{1, x} : k == 2 ? Vec2{x, 1} : Vec2{0, x};
                const Vec3 p = f.worldFromLocal(a, localA);
                for (uint32_t b = 0; b < els.size(); ++b) {
                    if (b == a) continue;
                    const Vec2 localB = f.localFromWorld(b, p);
                    const bool onBoundary =
                        localB.u > -1e-12 && localB.u < 1 + 1e-12 && localB.v > -1e-12 && localB.v < 1 + 1e-12 &&
                        (std::abs(localB.u) < 1e-12 || std::abs(localB.u - 1) < 1e-12 ||
                         std::abs(localB.v) < 1e-12 || std::abs(localB.v - 1) < 1e-12);
                    if (!onBoundary) continue;
                    double va[3], vb[3];
                    f.evaluate(a, localA, va);
                    f.evaluate(b, localB, vb);
                    for (int c = 0; c < 3; ++c)
                        ASSERT_NEAR(va[c], vb[c], 1e-9 * (1 + std::abs(va[c])))
                            << "leaves " << a << " and " << b << " at " << p.x << "," << p.y;
                    ++checked;
                }
            }
    EXPECT_GT(checked, 200);
}

TEST(Reconstruct, PreservesEachFaceMeanByDefault) {
    const TwoFaces t = makeTwoFaces(curvedB);
    const RadiosityField field(t.scene, t.solution);
    for (uint32_t face = 0; face < 2; ++face) {
        // Both faces are squares: the area mean is the mean over the parameter square.
        Rgb sum;
        const int n = 200;
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i) sum += field.radiosityAt(0, face, {(i + 0.5) / n, (j + 0.5) / n});
        sum = sum / double(n * n);
        const Rgb want = t.solution.polygonRadiosity[0][face];
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(sum[c], want[c], 1e-4 * want[c]) << "face " << face;
    }
}

TEST(Reconstruct, PreservesEachLeafMeanOnRequest) {
    const TwoFaces t = makeTwoFaces(curvedB);
    ReconstructOptions options;
    options.preserveElementMeans = true;
    const RadiosityField field(t.scene, t.solution, options);
    for (uint32_t e = 0; e < t.solution.elements.size(); ++e) {
        // Parallelogram leaves: the area mean is the mean over the local square.
        Rgb sum;
        const int n = 64;
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i) sum += field.radiosityAtElement(e, {(i + 0.5) / n, (j + 0.5) / n});
        sum = sum / double(n * n);
        for (int c = 0; c < 3; ++c)
            EXPECT_NEAR(sum[c], t.solution.elements[e].radiosity[c], 2e-4 * t.solution.elements[e].radiosity[c])
                << "leaf " << e;
    }
}

TEST(Reconstruct, KeepsCreasesAndObjectsApart) {
    Scene scene;
    const uint32_t m = addMaterial(scene, "white", {0.5, 0.5, 0.5});
    // An L: floor (normal +y) and wall (normal +z) sharing the edge z = 0... and a second
    // object coplanar with the floor, touching it along x = 1.
    const uint32_t l = addQuads(scene, "L", m,
                                {{Vec3{0, 0, 0}, Vec3{0, 0, 1}, Vec3{1, 0, 1}, Vec3{1, 0, 0}},
                                 {Vec3{0, 0, 0}, Vec3{1, 0, 0}, Vec3{1, 1, 0}, Vec3{0, 1, 0}}});
    const uint32_t other = addQuads(scene, "other", m, {{Vec3{1, 0, 0}, Vec3{1, 0, 1}, Vec3{2, 0, 1}, Vec3{2, 0, 0}}});
    Solution s;
    addLeaves(s, scene, l, 0, test::uniformGrid(2), [](const Vec3&) { return Rgb{1, 1, 1}; });
    addLeaves(s, scene, l, 1, test::uniformGrid(2), [](const Vec3&) { return Rgb{5, 5, 5}; });
    addLeaves(s, scene, other, 0, test::uniformGrid(2), [](const Vec3&) { return Rgb{9, 9, 9}; });
    test::finish(s, scene);
    const RadiosityField field(scene, s);
    for (int i = 0; i <= 10; ++i) {
        const double x = i / 10.0;
        // Floor: u runs along z, v along x. Its edge z = 0 is the crease with the wall, its
        // edge x = 1 touches "other".
        EXPECT_NEAR(field.radiosityAt(l, 0, {0, x}).r, 1, 1e-12);
        EXPECT_NEAR(field.radiosityAt(l, 0, {x, 1}).r, 1, 1e-12);
        EXPECT_NEAR(field.radiosityAt(l, 1, {x, 0}).r, 5, 1e-12);
        EXPECT_NEAR(field.radiosityAt(other, 0, {x, 0}).r, 9, 1e-12);
    }
}

TEST(Reconstruct, NoNegativeValuesNearSteepGradients) {
    Scene scene;
    const uint32_t m = addMaterial(scene, "white", {0.5, 0.5, 0.5});
    const uint32_t o = addQuads(scene, "q", m, {{Vec3{0, 0, 0}, Vec3{1, 0, 0}, Vec3{1, 1, 0}, Vec3{0, 1, 0}}});
    Solution s;
    addLeaves(s, scene, o, 0, test::uniformGrid(8), [](const Vec3& p) {
        const double v = p.x < 0.5 ? 0.001 : 10.0;
        return Rgb{v, v, v};
    });
    test::finish(s, scene);
    const RadiosityField field(scene, s);
    for (int j = 0; j <= 40; ++j)
        for (int i = 0; i <= 40; ++i) {
            const Rgb b = field.radiosityAt(o, 0, {i / 40.0, j / 40.0});
            ASSERT_GE(b.r, 0.0);
            ASSERT_TRUE(std::isfinite(b.r));
        }
}

TEST(Reconstruct, RootParamRoundTrip) {
    Object o;
    o.positions = {{0, 0, 0}, {2, 0, 0}, {2.5, 1, 0.2}, {-0.3, 1.2, 0.1}};
    Face f;
    f.count = 4;
    f.v = {0, 1, 2, 3};
    for (double u : {0.0, 0.3, 1.0})
        for (double v : {0.0, 0.6, 1.0}) {
            const Vec2 p = rootParamFromWorld(o, f, worldFromRootParam(o, f, {u, v}));
            EXPECT_NEAR(p.u, u, 1e-10);
            EXPECT_NEAR(p.v, v, 1e-10);
        }
}

}  // namespace
}  // namespace dirclust
