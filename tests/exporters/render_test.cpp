#include "dirclust/render.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "dirclust/error.h"
#include "dirclust/sh.h"
#include "solution_fixtures.h"

namespace dirclust {
namespace {

using test::addLeaves;
using test::addMaterial;
using test::addQuads;

// Two root quads of one object in z = 0 facing +z: left x in [-1,0], right x in [0,1],
// y in [-0.5,0.5], with different radiosity functions.
struct Panel {
    Scene scene;
    Solution solution;
};

Panel makePanel(bool twoSided) {
    Panel p;
    const uint32_t m = addMaterial(p.scene, "white", {0.5, 0.5, 0.5}, {}, twoSided);
    const uint32_t o = addQuads(p.scene, "panel", m,
                                {{Vec3{-1, -0.5, 0}, Vec3{0, -0.5, 0}, Vec3{0, 0.5, 0}, Vec3{-1, 0.5, 0}},
                                 {Vec3{0, -0.5, 0}, Vec3{1, -0.5, 0}, Vec3{1, 0.5, 0}, Vec3{0, 0.5, 0}}});
    addLeaves(p.solution, p.scene, o, 0, test::tJunctionGrid(),
              [](const Vec3& x) { return Rgb{1 + 0.5 * x.x, 1.0, 0.5 + 0.2 * x.y}; });
    addLeaves(p.solution, p.scene, o, 1, test::uniformGrid(4),
              [](const Vec3& x) { return Rgb{3 + 0.2 * x.y + x.x * x.x, 2.0, 0.5}; });
    test::finish(p.solution, p.scene);
    return p;
}

Camera frontCamera(double z) {
    Camera c;
    c.eye = {0, 0, z};
    c.target = {0, 0, 0};
    c.up = {0, 1, 0};
    c.vfovDeg = 30;
    return c;
}

TEST(Render, DiffuseFaceMeansMatchFacesCsvAndImageIsNotMirrored) {
    const Panel p = makePanel(false);
    const Camera cam = frontCamera(5);
    const int w = 640, h = 320;
    const Image img = renderSolution(p.scene, p.solution, cam, w, h);
    // Per face, mean over pixels whose whole footprint lies on the face (fronto-parallel,
    // so pixel means are area means).
    Rgb sum[2];
    int count[2] = {0, 0};
    int misses = 0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            double xmin = 1e9, xmax = -1e9, ymin = 1e9, ymax = -1e9;
            for (double dy : {0.0, 1.0})
                for (double dx : {0.0, 1.0}) {
                    const Vec3 d = cameraRayDirection(cam, w, h, x + dx, y + dy);
                    const Vec3 q = cam.eye + d * (-cam.eye.z / d.z);
                    xmin = std::min(xmin, q.x); xmax = std::max(xmax, q.x);
                    ymin = std::min(ymin, q.y); ymax = std::max(ymax, q.y);
                }
            const Rgb v = img.at(x, y);
            if (xmax < -1 || xmin > 1 || ymax < -0.5 || ymin > 0.5) {
                EXPECT_EQ(v.r, 0.0f) << "miss pixel " << x << "," << y;
                ++misses;
                continue;
            }
            if (ymin < -0.5 || ymax > 0.5 || xmin < -1 || xmax > 1) continue;
            if (xmax <= 0) { sum[0] += v; ++count[0]; }
            else if (xmin >= 0) { sum[1] += v; ++count[1]; }
        }
    ASSERT_GT(count[0], 500);
    ASSERT_GT(count[1], 500);
    EXPECT_GT(misses, 100);
    for (int f = 0; f < 2; ++f) {
        const Rgb want = p.solution.polygonRadiosity[0][f] * kInvPi;
        const Rgb got = sum[f] / double(count[f]);
        for (int c = 0; c < 3; ++c)
            EXPECT_NEAR(got[c], want[c], 0.01 * want[c]) << "face " << f << " channel " << c;
    }
    // The left face (B.r about 0.75) is on the left of the image, the right (about 3.3) on the right.
    EXPECT_LT(img.at(w / 2 - w / 8, h / 2).r, img.at(w / 2 + w / 8, h / 2).r);
}

TEST(Render, BackOfOneSidedSurfaceIsBlackTwoSidedIsNot) {
    const Panel one = makePanel(false);
    const Image back = renderSolution(one.scene, one.solution, frontCamera(-5), 32, 16);
    for (float v : back.rgb) ASSERT_EQ(v, 0.0f);
    const Panel two = makePanel(true);
    const Image lit = renderSolution(two.scene, two.solution, frontCamera(-5), 32, 16);
    // The panel spans pixels 10..22; seen from behind, the right face (x > 0, G = 2 against
    // 1, blended smoothly across the seam) is on the left of the image.
    EXPECT_GT(lit.at(12, 8).g, 1.5 / kPi);
    EXPECT_LT(lit.at(20, 8).g, 1.5 / kPi);
    EXPECT_GT(lit.at(12, 8).r, lit.at(20, 8).r);
}

// A face of uniform radiosity B against the black background, its left edge slanted: a
// pixel's exact value is its covered fraction times B/π (the coverage integrated on a 32×32
// grid of each pixel). At 2×2 jittered samples the error across a straight edge falls as
// N^-3/4; the adaptive pass adds 4×4 more where the first four hit different faces (here:
// the face and nothing), which would take it to (20/4)^-3/4 = 0.30 of the 2×2 error if
// every edge pixel were caught. Four samples miss edges that only clip a corner of the
// pixel, so the test asks for a quarter less (measured: 0.113 → 0.065, 0.58).
TEST(Render, AdaptiveSamplingResolvesEdges) {
    Scene scene;
    Solution solution;
    const uint32_t m = addMaterial(scene, "white", {0.5, 0.5, 0.5});
    const std::array<Vec3, 4> quad{Vec3{-0.6, -0.5, 0}, Vec3{0.5, -0.5, 0}, Vec3{0.5, 0.5, 0}, Vec3{-0.35, 0.5, 0}};
    const uint32_t o = addQuads(scene, "panel", m, {quad});
    const double b = 2.0;
    addLeaves(solution, scene, o, 0, test::uniformGrid(1), [&](const Vec3&) { return Rgb(b); });
    test::finish(solution, scene);
    const Camera cam = frontCamera(5);
    const int w = 96, h = 64;
    // Inside the quad (convex, counter-clockwise seen from +z): left of every edge.
    auto inside = [&](const Vec3& p) {
        for (int k = 0; k < 4; ++k) {
            const Vec3 a = quad[size_t(k)], c = quad[size_t((k + 1) % 4)];
            if ((c.x - a.x) * (p.y - a.y) - (c.y - a.y) * (p.x - a.x) < 0) return false;
        }
        return true;
    };
    auto onPlane = [&](double px, double py) {
        const Vec3 d = cameraRayDirection(cam, w, h, px, py);
        return cam.eye + d * (-cam.eye.z / d.z);
    };
    double err[2] = {0, 0};
    int edgePixels = 0;
    RenderOptions plain, adaptive;
    plain.samplesPerAxis = adaptive.samplesPerAxis = 2;
    plain.adaptive = false;
    const Image a = renderSolution(scene, solution, cam, w, h, plain);
    const Image c = renderSolution(scene, solution, cam, w, h, adaptive);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            constexpr int kGrid = 32;
            int covered = 0;
            for (int j = 0; j < kGrid; ++j)
                for (int i = 0; i < kGrid; ++i) covered += inside(onPlane(x + (i + 0.5) / kGrid, y + (j + 0.5) / kGrid));
            const double p = double(covered) / (kGrid * kGrid);
            if (p <= 0.02 || p >= 0.98) continue;
            ++edgePixels;
            const size_t i = (size_t(y) * size_t(w) + size_t(x)) * 3;
            err[0] += std::pow(a.rgb[i] / (b * kInvPi) - p, 2);
            err[1] += std::pow(c.rgb[i] / (b * kInvPi) - p, 2);
        }
    ASSERT_GT(edgePixels, 20);
    const double plainRms = std::sqrt(err[0] / edgePixels), adaptiveRms = std::sqrt(err[1] / edgePixels);
    std::printf("edge pixels %d: 2x2 samples %.3f, adaptive %.3f (RMS of the coverage error)\n", edgePixels, plainRms, adaptiveRms);
    EXPECT_LT(adaptiveRms, 0.75 * plainRms);
}

TEST(Render, IsDeterministicAndMarksEmitters) {
    const test::RoomScene room = test::makeRoom();
    const Image a = renderSolution(room.scene, room.solution, *room.scene.camera, 48, 48);
    const Image b = renderSolution(room.scene, room.solution, *room.scene.camera, 48, 48);
    EXPECT_EQ(a.rgb, b.rgb);
    int emitters = 0;
    for (uint8_t m : a.emitterMask) emitters += m;
    EXPECT_GT(emitters, 0);
    for (float v : a.rgb) ASSERT_TRUE(std::isfinite(v) && v >= 0);
}

// A glossy floor under a small lamp: each leaf's outgoing intensity is a Phong lobe around
// the mirror of the lamp direction (projected to SH by hand), so the brightest floor pixel
// must be where the camera sees the lamp's mirror image.
TEST(Render, GlossyHighlightFollowsTheMirrorDirection) {
    Scene scene;
    const uint32_t m = addMaterial(scene, "gloss", {0.1, 0.1, 0.1});
    scene.materials[m].model = BrdfModel::Phong;
    scene.materials[m].specular = {0.8, 0.8, 0.8};
    scene.materials[m].exponent = 20;
    const uint32_t floor = addQuads(scene, "floor", m,
                                    {{Vec3{-1, 0, -1}, Vec3{-1, 0, 1}, Vec3{1, 0, 1}, Vec3{1, 0, -1}}});
    Solution s;
    addLeaves(s, scene, floor, 0, test::uniformGrid(24), [](const Vec3&) { return Rgb{1, 1, 1}; });
    test::finish(s, scene);
    const Vec3 lamp{0.3, 1.0, -0.2};
    const int order = 8;
    const ShQuadrature quadrature(2 * order + 2);
    for (SolutionElement& e : s.elements) {
        const Vec3 c = (e.corners[0] + e.corners[2]) * 0.5;
        const Vec3 toLamp = normalize(lamp - c);
        const Vec3 mirror = e.normal * (2 * dot(e.normal, toLamp)) - toLamp;
        GlossyIntensity g;
        g.order = order;
        std::vector<double> coeffs(size_t(shCount(order)));
        shProject(order, quadrature, [&](const Vec3& w) {
            return e.area * std::max(0.0, dot(e.normal, w)) * std::pow(std::max(0.0, dot(w, mirror)), 20.0);
        }, coeffs.data());
        for (double x : coeffs) g.coefficients.push_back(Rgb(x));
        e.glossy = int32_t(s.glossy.size());
        s.glossy.push_back(g);
    }
    Camera cam;
    cam.eye = {-0.6, 0.8, 1.6};
    cam.target = {0, 0, 0};
    const int w = 96, h = 96;
    const Image img = renderSolution(scene, s, cam, w, h);
    int bx = 0, by = 0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            if (img.at(x, y).r > img.at(bx, by).r) { bx = x; by = y; }
    // Mirror point: where the line from the eye to the lamp mirrored in y = 0 meets the floor.
    const Vec3 mirrored{lamp.x, -lamp.y, lamp.z};
    const double t = cam.eye.y / (cam.eye.y - mirrored.y);
    const Vec3 hit = cam.eye + (mirrored - cam.eye) * t;
    const Vec3 d = cameraRayDirection(cam, w, h, bx + 0.5, by + 0.5);
    const Vec3 seen = cam.eye + d * (-cam.eye.y / d.y);
    EXPECT_LT(length(seen - hit), 2.0 / 24 * 1.5) << "highlight at " << seen.x << "," << seen.z
                                                   << ", mirror point " << hit.x << "," << hit.z;
}

// Objects with explicit refinement levels (subdivision surfaces) are rendered from their
// leaves rather than their root faces; for a flat object both views agree.
TEST(Render, ObjectsWithLevelsRenderTheirLeaves) {
    const Panel flat = makePanel(false);
    Panel leveled = makePanel(false);
    FaceLevel level;
    level.faces = leveled.scene.objects[0].faces;
    level.parent = {0, 1};
    leveled.scene.objects[0].levels.push_back(level);
    const Image a = renderSolution(flat.scene, flat.solution, frontCamera(5), 64, 32);
    const Image b = renderSolution(leveled.scene, leveled.solution, frontCamera(5), 64, 32);
    double diff = 0, norm = 0;
    for (size_t i = 0; i < a.rgb.size(); ++i) {
        diff += double(a.rgb[i] - b.rgb[i]) * (a.rgb[i] - b.rgb[i]);
        norm += double(a.rgb[i]) * a.rgb[i];
    }
    EXPECT_LT(std::sqrt(diff / norm), 1e-4);
}

TEST(Render, RejectsBadSizes) {
    const Panel p = makePanel(false);
    try {
        renderSolution(p.scene, p.solution, frontCamera(5), 0, 10);
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("0x10"), std::string::npos) << e.what();
    }
}

}  // namespace
}  // namespace dirclust
