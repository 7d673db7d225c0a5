// The Monte Carlo reference against closed forms. Every physical check is
// "within three standard errors", with the standard error the one the reference computes,
// and also asserts that this error is small, so that a pass means something.
#include "dirclust/validate/reference.h"

#include <gtest/gtest.h>

#include "dirclust/sh.h"

#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "dirclust/brdf.h"
#include "dirclust/error.h"
#include "dirclust/form_factor.h"
#include "dirclust/io/exr_image.h"
#include "dirclust/io/lightmap.h"
#include "dirclust/light.h"
#include "support/files.h"
#include "support/temp_dir.h"

using namespace dirclust;
using dirclust::validate::ReferenceOptions;
using dirclust::validate::ReferenceResult;
using dirclust::validate::runReference;

namespace {

uint32_t addMaterial(Scene& scene, double rho, double le, bool twoSided = false) {
    Material m;
    m.name = "m" + std::to_string(scene.materials.size());
    m.diffuse = Rgb(rho);
    m.emission = Rgb(le);
    m.twoSided = twoSided;
    scene.materials.push_back(m);
    return uint32_t(scene.materials.size() - 1);
}

/// One object holding one input polygon with these corners (front side counter-clockwise).
void addPolygon(Scene& scene, const std::string& name, uint32_t material,
                const std::vector<Vec3>& corners) {
    Object o;
    o.name = name;
    o.material = material;
    o.positions = corners;
    std::vector<uint32_t> indices;
    for (uint32_t i = 0; i < corners.size(); ++i) indices.push_back(i);
    EXPECT_EQ(appendPolygon(o, indices, 0), 0u);
    o.polygonCount = 1;
    scene.objects.push_back(o);
}

std::vector<Vec3> regularPolygon(double radius, double z, int sides, bool facingUp) {
    std::vector<Vec3> p;
    for (int k = 0; k < sides; ++k) {
        const double a = 2 * kPi * k / sides * (facingUp ? 1 : -1);
        p.push_back({radius * std::cos(a), radius * std::sin(a), z});
    }
    return p;
}

// Unit squares: emitter on z = 0 facing +z, receiver on z = c facing −z.
Scene parallelSquares(double c, bool twoSidedReceiver = false) {
    Scene s;
    const uint32_t emitter = addMaterial(s, 0, 1 / kPi);  // Be = 1
    const uint32_t receiver = addMaterial(s, 1, 0, twoSidedReceiver);
    addPolygon(s, "emitter", emitter, {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}});
    addPolygon(s, "receiver", receiver, {{0, 0, c}, {0, 1, c}, {1, 1, c}, {1, 0, c}});
    return s;
}

double parallelRectanglesF(double a, double b, double c) {
    const double X = a / c, Y = b / c;
    const double x2 = X * X, y2 = Y * Y;
    return 2 / (kPi * X * Y) *
           (std::log(std::sqrt((1 + x2) * (1 + y2) / (1 + x2 + y2))) +
            X * std::sqrt(1 + y2) * std::atan(X / std::sqrt(1 + y2)) +
            Y * std::sqrt(1 + x2) * std::atan(Y / std::sqrt(1 + x2)) - X * std::atan(X) -
            Y * std::atan(Y));
}

double perpendicularRectanglesF(double l, double w, double h) {
    const double W = w / l, H = h / l, w2 = W * W, h2 = H * H;
    const double logTerm = std::log((1 + w2) * (1 + h2) / (1 + w2 + h2) *
                                    std::pow(w2 * (1 + w2 + h2) / ((1 + w2) * (w2 + h2)), w2) *
                                    std::pow(h2 * (1 + h2 + w2) / ((1 + h2) * (h2 + w2)), h2));
    return 1 / (kPi * W) *
           (W * std::atan(1 / W) + H * std::atan(1 / H) -
            std::sqrt(h2 + w2) * std::atan(1 / std::sqrt(h2 + w2)) + 0.25 * logTerm);
}

double coaxialDisksF(double r1, double r2, double h) {
    const double R1 = r1 / h, R2 = r2 / h;
    const double X = 1 + (1 + R2 * R2) / (R1 * R1);
    return 0.5 * (X - std::sqrt(X * X - 4 * (R2 / R1) * (R2 / R1)));
}

// Gauss–Legendre nodes and weights on [0,1] (sh.h's nodes on [−1, 1], mapped).
void gaussLegendreUnit(int n, std::vector<double>& x, std::vector<double>& w) {
    dirclust::gaussLegendre(n, x, w);
    for (size_t i = 0; i < x.size(); ++i) {
        x[i] = 0.5 * (1 + x[i]);
        w[i] *= 0.5;
    }
}

// Form factor F_1→2 between two disjoint planar polygons by Stokes' theorem (Sparrow):
// F = |1/(2π A1) Σ_edges ∮∮ ln r ds1·ds2|, each edge pair by 16×16 Gauss–Legendre. With
// the polygons a distance >= 1 apart, ln r is analytic on every edge pair and the rule is
// accurate to about 1e-12.
double contourFormFactor(const std::vector<Vec3>& p1, const std::vector<Vec3>& p2) {
    std::vector<double> x, w;
    gaussLegendreUnit(16, x, w);
    double sum = 0;
    for (size_t i = 0; i < p1.size(); ++i) {
        const Vec3 a0 = p1[i], a1 = p1[(i + 1) % p1.size()];
        for (size_t j = 0; j < p2.size(); ++j) {
            const Vec3 b0 = p2[j], b1 = p2[(j + 1) % p2.size()];
            double edge = 0;
            for (size_t s = 0; s < x.size(); ++s)
                for (size_t t = 0; t < x.size(); ++t) {
                    const Vec3 pa = a0 + (a1 - a0) * x[s], pb = b0 + (b1 - b0) * x[t];
                    edge += w[s] * w[t] * std::log(length(pa - pb));
                }
            sum += edge * dot(a1 - a0, b1 - b0);
        }
    }
    double area = 0;
    Vec3 areaVector;
    for (size_t i = 1; i + 1 < p1.size(); ++i)
        areaVector += cross(p1[i] - p1[0], p1[i + 1] - p1[0]);
    area = 0.5 * length(areaVector);
    return std::abs(sum / (2 * kPi * area));
}

ReferenceOptions withSamples(uint64_t samples) {
    ReferenceOptions o;
    o.samples = samples;
    o.seed = 7;
    return o;
}

void expectWithinThreeSe(const ReferenceResult& r, size_t object, double expected, double maxRelSe,
                         const std::string& what) {
    for (int c = 0; c < 3; ++c) {
        const double b = r.radiosity[object][0][c], se = r.stdError[object][0][c];
        EXPECT_NEAR(b, expected, 3 * se) << what << " channel " << c << " se " << se;
        EXPECT_LT(se, maxRelSe * expected) << what << " channel " << c;
        EXPECT_GT(se, 0) << what << " channel " << c;
    }
}

}  // namespace

TEST(Reference, ClosedFormsAreRight) {
    EXPECT_NEAR(parallelRectanglesF(1, 1, 1), 0.19982, 5e-6);
    EXPECT_NEAR(perpendicularRectanglesF(1, 1, 1), 0.20004, 5e-6);
    // The contour integral reproduces the closed form for squares, so it can stand in for
    // the missing closed form of regular 64-gons.
    EXPECT_NEAR(contourFormFactor({{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}},
                                  {{0, 0, 1}, {0, 1, 1}, {1, 1, 1}, {1, 0, 1}}),
                parallelRectanglesF(1, 1, 1), 1e-10);
}

// Receiver ρ = 1, emitter ρ = 0 with Be = 1: B_receiver = F_receiver→emitter exactly.
TEST(Reference, ParallelSquares) {
    const ReferenceResult r = runReference(parallelSquares(1), withSamples(40000));
    expectWithinThreeSe(r, 1, parallelRectanglesF(1, 1, 1), 3e-3, "receiver");
    EXPECT_DOUBLE_EQ(r.radiosity[0][0].g, 1.0);  // emitter: B = π·Le exactly
    EXPECT_EQ(r.stdError[0][0].g, 0.0);
    EXPECT_DOUBLE_EQ(r.area[1][0], 1.0);
    EXPECT_NEAR(r.emittedPower.r, 1.0, 1e-12);
    EXPECT_EQ(r.samplesPerPolygon, 40000u);
    EXPECT_FALSE(r.budgetExhausted);
    EXPECT_GT(r.maxRelativeStdError, 0);
    EXPECT_LT(r.maxRelativeStdError, 3e-3);
}

// An object with an explicit element hierarchy (a subdivision surface) is traced on its
// finest level, its limit mesh, not on its level 0 (the cage, off the surface), and each
// input polygon averages the finest faces below it. Here level 0 is a unit square at
// distance 2 from the emitter and its finest level the same square's quarters at distance
// 1: B must be F at distance 1 (0.19982), not at 2 (0.0558).
TEST(Reference, ExplicitLevelsAreTracedOnTheFinestLevel) {
    Scene s = parallelSquares(2);
    Object& receiver = s.objects[1];
    const uint32_t base = uint32_t(receiver.positions.size());
    for (int j = 0; j <= 2; ++j)
        for (int i = 0; i <= 2; ++i) receiver.positions.push_back({0.5 * j, 0.5 * i, 1});  // (x, y) so the quads face −z
    FaceLevel level;
    for (uint32_t j = 0; j < 2; ++j)
        for (uint32_t i = 0; i < 2; ++i) {
            Face f;
            const uint32_t k = base + j * 3 + i;
            f.v = {k, k + 1, k + 4, k + 3};
            f.count = 4;
            level.faces.push_back(f);
            level.parent.push_back(0);
        }
    receiver.levels.push_back(level);
    const ReferenceResult r = runReference(s, withSamples(40000));
    expectWithinThreeSe(r, 1, parallelRectanglesF(1, 1, 1), 3e-3, "receiver on its finest level");
    EXPECT_NEAR(r.area[1][0], 1.0, 1e-12);
}

// A two-sided receiver's B is the mean of its sides: the lit front (F) and the dark back (0).
TEST(Reference, TwoSidedReceiverAveragesItsSides) {
    const ReferenceResult r = runReference(parallelSquares(1, true), withSamples(40000));
    expectWithinThreeSe(r, 1, 0.5 * parallelRectanglesF(1, 1, 1), 6e-3, "two-sided receiver");
}

TEST(Reference, PerpendicularSquaresSharingAnEdge) {
    Scene s;
    const uint32_t emitter = addMaterial(s, 0, 1 / kPi);
    const uint32_t receiver = addMaterial(s, 1, 0);
    addPolygon(s, "floor", emitter, {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}});
    addPolygon(s, "wall", receiver, {{0, 0, 0}, {0, 1, 0}, {0, 1, 1}, {0, 0, 1}});
    const ReferenceResult r = runReference(s, withSamples(80000));
    expectWithinThreeSe(r, 1, perpendicularRectanglesF(1, 1, 1), 5e-3, "wall");
}

// Disks as regular 64-gons (fanned into triangles, one input polygon each). The exact answer
// for the polygons comes from the contour integral; the disk formula at the equal-area radii
// differs from it by the discretisation error, O(1/64²) ≈ 2.5e-4 relative, checked loosely.
TEST(Reference, CoaxialDisks) {
    const int sides = 64;
    const double r1 = 1.0, r2 = 0.5, h = 1.0;
    Scene s;
    const uint32_t emitter = addMaterial(s, 0, 1 / kPi);
    const uint32_t receiver = addMaterial(s, 1, 0);
    const std::vector<Vec3> e = regularPolygon(r1, 0, sides, true);
    const std::vector<Vec3> d = regularPolygon(r2, h, sides, false);
    addPolygon(s, "emitter", emitter, e);
    addPolygon(s, "receiver", receiver, d);
    ASSERT_EQ(s.objects[1].faces.size(), size_t(sides - 2));

    const double exact = contourFormFactor(d, e);  // F receiver → emitter
    const double equalArea = std::sqrt(std::sin(2 * kPi / sides) * sides / (2 * kPi));
    const double disk = coaxialDisksF(r2 * equalArea, r1 * equalArea, h);
    EXPECT_NEAR(exact, disk, 1e-3 * disk);

    const ReferenceResult r = runReference(s, withSamples(40000));
    expectWithinThreeSe(r, 1, exact, 3e-3, "disk receiver");
}

// A closed room, every wall emitting Le and reflecting ρ: B = π·Le/(1−ρ) everywhere. Paths
// are ended only by Russian roulette, which keeps the estimate unbiased at any ρ.
TEST(Reference, Furnace) {
    for (double rho : {0.5, 0.9, 0.99}) {
        Scene s;
        const double le = 0.7;
        const uint32_t wall = addMaterial(s, rho, le);
        // Inward faces of the box [0,2]×[0,1]×[0,1.5].
        const Vec3 c[8] = {{0, 0, 0},   {2, 0, 0},   {2, 1, 0},   {0, 1, 0},
                           {0, 0, 1.5}, {2, 0, 1.5}, {2, 1, 1.5}, {0, 1, 1.5}};
        const int quads[6][4] = {{0, 1, 2, 3}, {4, 7, 6, 5}, {0, 4, 5, 1},
                                 {3, 2, 6, 7}, {0, 3, 7, 4}, {1, 5, 6, 2}};
        for (int q = 0; q < 6; ++q)
            addPolygon(s, "wall" + std::to_string(q), wall,
                       {c[quads[q][0]], c[quads[q][1]], c[quads[q][2]], c[quads[q][3]]});
        for (const Object& o : s.objects) {
            const Vec3 n = faceNormal(o, o.faces[0]);
            EXPECT_LT(dot(n, faceCentroid(o, o.faces[0]) - Vec3{1, 0.5, 0.75}), 0) << o.name;
        }
        const ReferenceResult r = runReference(s, withSamples(rho < 0.8    ? 8000
                                                              : rho < 0.95 ? 12000
                                                                           : 6000));
        const double expected = kPi * le / (1 - rho);
        for (size_t o = 0; o < 6; ++o)
            expectWithinThreeSe(r, o, expected, rho < 0.95 ? 0.012 : 0.02,
                                "rho " + std::to_string(rho) + " wall " + std::to_string(o));
    }
}

// A point light of intensity I at height h over the centre of a square [−a,a]², ρ = 1: the
// mean irradiance is I·Ω/A, Ω = 4·asin(a²/(a²+h²)) the solid angle of the square from the
// light (∫ h/r³ dA = Ω).
TEST(Reference, PointLightOverASquare) {
    const double a = 0.8, h = 0.6, intensity = 3.0;
    Scene s;
    addPolygon(s, "plane", addMaterial(s, 1, 0), {{-a, -a, 0}, {a, -a, 0}, {a, a, 0}, {-a, a, 0}});
    Light light;
    light.name = "bulb";
    light.position = {0, 0, h};
    light.intensity = Rgb(intensity);
    s.lights.push_back(light);
    const ReferenceResult r = runReference(s, withSamples(40000));
    const double omega = 4 * std::asin(a * a / (a * a + h * h));
    expectWithinThreeSe(r, 0, intensity * omega / (4 * a * a), 3e-3, "plane");
    EXPECT_NEAR(r.emittedPower.r, 4 * kPi * intensity, 1e-12);
}

// A spot pointing down at the square: the expected mean irradiance by a 1000² midpoint rule
// of I(θ)·h/r³ over the square. The integrand is C¹ (the smoothstep edge), so the rule errs
// by O(cell²) ≈ 1e-6 relative, far below the reference's standard error.
TEST(Reference, SpotLightOverASquare) {
    const double a = 1.0, h = 1.0;
    Scene s;
    addPolygon(s, "plane", addMaterial(s, 1, 0), {{-a, -a, 0}, {a, -a, 0}, {a, a, 0}, {-a, a, 0}});
    Light light;
    light.name = "spot";
    light.type = LightType::Spot;
    light.position = {0.1, 0, h};
    light.direction = {0, 0, -1};
    light.intensity = Rgb(2, 1, 0.5);
    light.coneDeg = 35;
    light.falloffDeg = 15;
    s.lights.push_back(light);
    const int n = 1000;
    Rgb sum;
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            const Vec3 x{-a + 2 * a * (i + 0.5) / n, -a + 2 * a * (j + 0.5) / n, 0};
            const Vec3 d = x - light.position;
            const double r2 = lengthSquared(d);
            sum +=
                lightIntensity(light, d) * (h / (r2 * std::sqrt(r2)) * (2 * a / n) * (2 * a / n));
        }
    const Rgb expected = sum / (4 * a * a);
    const ReferenceResult r = runReference(s, withSamples(60000));
    for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(r.radiosity[0][0][c], expected[c], 3 * r.stdError[0][0][c]) << c;
        EXPECT_LT(r.stdError[0][0][c], 0.01 * expected[c]) << c;
    }
}

// A glossy (Phong) receiver over the emitter square. Its exitance is
// M(x) = ∫ Le·cosθx·cosθy/r²·ρ(θx) dA_y with ρ(θ) the directional albedo, integrated here
// by a 24⁴ midpoint rule with ρ tabulated on 4096 angles (linear interpolation, error
// O(1e-7)). The same rule with ρ = 1 reproduces F = 0.19982 (checked), which bounds its
// error well below the reference's standard error.
TEST(Reference, GlossyReceiver) {
    Scene s = parallelSquares(1);
    Material& m = s.materials[1];
    m.model = BrdfModel::Phong;
    m.diffuse = Rgb(0.2);
    m.specular = Rgb(0.75);
    m.exponent = 30;

    const Vec3 n{0, 0, -1};
    const int table = 4096;
    std::vector<double> albedo(table + 1);
    for (int k = 0; k <= table; ++k) {
        const double theta = 0.5 * kPi * k / table;
        albedo[size_t(k)] = directionalAlbedo(m, n, {std::sin(theta), 0, -std::cos(theta)}, 4000).r;
    }
    auto rho = [&](double cosTheta) {
        const double u = std::acos(std::min(1.0, cosTheta)) / (0.5 * kPi) * table;
        const int k = std::min(table - 1, int(u));
        return albedo[size_t(k)] + (u - k) * (albedo[size_t(k + 1)] - albedo[size_t(k)]);
    };
    auto integrate = [](const std::function<double(double)>& weight) {
        const int q = 24;
        double sum = 0;
        for (int i = 0; i < q; ++i)
            for (int j = 0; j < q; ++j)
                for (int k = 0; k < q; ++k)
                    for (int l = 0; l < q; ++l) {
                        const Vec3 x{(i + 0.5) / q, (j + 0.5) / q, 1};
                        const Vec3 y{(k + 0.5) / q, (l + 0.5) / q, 0};
                        const double r2 = lengthSquared(x - y);
                        const double cosTheta = 1 / std::sqrt(r2);  // same at both ends
                        sum += cosTheta * cosTheta / r2 * weight(cosTheta);
                    }
        return sum / (kPi * double(q * q) * double(q * q));  // Le = 1/π, areas 1
    };
    ASSERT_NEAR(integrate([](double) { return 1.0; }), parallelRectanglesF(1, 1, 1), 2e-4);
    const double expected = integrate(rho);

    const ReferenceResult r = runReference(s, withSamples(100000));
    expectWithinThreeSe(r, 1, expected, 6e-3, "glossy receiver");
}

TEST(Reference, DeterministicAcrossThreadCounts) {
    const Scene s = parallelSquares(0.5);
    ReferenceOptions o = withSamples(3000);
    o.threads = 1;
    const ReferenceResult one = runReference(s, o);
    o.threads = 2;
    const ReferenceResult two = runReference(s, o);
    for (size_t obj = 0; obj < 2; ++obj)
        for (int c = 0; c < 3; ++c) {
            EXPECT_EQ(one.radiosity[obj][0][c], two.radiosity[obj][0][c]) << obj;
            EXPECT_EQ(one.stdError[obj][0][c], two.stdError[obj][0][c]) << obj;
        }
    o.seed = 8;
    const ReferenceResult other = runReference(s, o);
    EXPECT_NE(other.radiosity[1][0].r, one.radiosity[1][0].r);
}

TEST(Reference, TimeBudgetStopsEarlyWithValidEstimates) {
    ReferenceOptions o = withSamples(1000000000);
    o.timeBudgetSeconds = 0.2;
    const ReferenceResult r = runReference(parallelSquares(1), o);
    EXPECT_TRUE(r.budgetExhausted);
    EXPECT_LT(r.samplesPerPolygon, o.samples);
    EXPECT_GE(r.samplesPerPolygon, 2u);
    const double b = r.radiosity[1][0].r, se = r.stdError[1][0].r;
    EXPECT_GT(se, 0);
    EXPECT_NEAR(b, parallelRectanglesF(1, 1, 1), 3 * se);
}

// Inside the furnace every primary ray sees radiance B/π = Le/(1−ρ); pixels are independent
// estimates of it, so their mean is held to three standard errors of the pixel spread.
TEST(Reference, ImageOfAFurnace) {
    Scene s;
    const double le = 0.5, rho = 0.5;
    const uint32_t wall = addMaterial(s, rho, le);
    const Vec3 c[8] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0},
                       {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
    const int quads[6][4] = {{0, 1, 2, 3}, {4, 7, 6, 5}, {0, 4, 5, 1},
                             {3, 2, 6, 7}, {0, 3, 7, 4}, {1, 5, 6, 2}};
    for (int q = 0; q < 6; ++q)
        addPolygon(s, "wall" + std::to_string(q), wall,
                   {c[quads[q][0]], c[quads[q][1]], c[quads[q][2]], c[quads[q][3]]});
    s.camera = Camera{{0.5, 0.5, 0.9}, {0.5, 0.4, 0}, {0, 1, 0}, 70, 24, 16};
    ReferenceOptions o = withSamples(2);
    o.image = true;
    o.spp = 4;
    const ReferenceResult r = runReference(s, o);
    ASSERT_EQ(r.imageWidth, 24);
    ASSERT_EQ(r.imageHeight, 16);
    ASSERT_EQ(r.image.size(), size_t(24 * 16 * 3));
    EXPECT_EQ(r.imageSpp, 4);
    double sum = 0, sum2 = 0;
    const size_t n = r.image.size();
    for (float v : r.image) {
        sum += v;
        sum2 += double(v) * v;
    }
    const double mean = sum / n, se = std::sqrt((sum2 / n - mean * mean) / (n - 1));
    EXPECT_NEAR(mean, le / (1 - rho), 3 * se);
    EXPECT_LT(se, 0.02 * le / (1 - rho));
}

// Pixel (0,0) is the top-left: a camera looking down −z with up +y sees the quadrant
// x < 0, y > 0 of a wall there; right = forward × up.
TEST(Reference, ImageOrientation) {
    Scene s;
    const Rgb colours[4] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 0}};  // TL, TR, BL, BR
    const double x0[4] = {-1, 0, -1, 0}, y0[4] = {0, 0, -1, -1};
    for (int q = 0; q < 4; ++q) {
        Material m;
        m.name = "q" + std::to_string(q);
        m.diffuse = Rgb(0);
        m.emission = colours[q];
        s.materials.push_back(m);
        addPolygon(s, m.name, uint32_t(q),
                   {{x0[q], y0[q], 0},
                    {x0[q] + 1, y0[q], 0},
                    {x0[q] + 1, y0[q] + 1, 0},
                    {x0[q], y0[q] + 1, 0}});
    }
    s.camera = Camera{{0, 0, 1}, {0, 0, 0}, {0, 1, 0}, 60, 8, 6};
    ReferenceOptions o = withSamples(2);
    o.image = true;
    o.spp = 1;
    const ReferenceResult r = runReference(s, o);
    auto pixel = [&](int x, int y) {
        const size_t i = 3 * (size_t(y) * 8 + size_t(x));
        return Rgb(r.image[i], r.image[i + 1], r.image[i + 2]);
    };
    const int corners[4][2] = {{0, 0}, {7, 0}, {0, 5}, {7, 5}};
    for (int q = 0; q < 4; ++q)
        for (int c = 0; c < 3; ++c)
            EXPECT_FLOAT_EQ(pixel(corners[q][0], corners[q][1])[c], colours[q][c])
                << "quadrant " << q;
}

namespace {
void expectError(const std::function<void()>& run, const std::string& fragment) {
    try {
        run();
        ADD_FAILURE() << "expected an error containing '" << fragment << "'";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
}
}  // namespace

TEST(Reference, RejectsBadOptionsAndScenes) {
    const Scene s = parallelSquares(1);
    expectError([&] { runReference(s, withSamples(1)); }, "samples = 1 is below 2");
    ReferenceOptions o = withSamples(8);
    o.threads = -1;
    expectError([&] { runReference(s, o); }, "threads = -1 is negative");
    o = withSamples(8);
    o.timeBudgetSeconds = -1;
    expectError([&] { runReference(s, o); }, "time budget");
    o = withSamples(8);
    o.image = true;
    expectError([&] { runReference(s, o); }, "the reference image needs a camera");
    Scene sh = s;
    Light light;
    light.name = "dome";
    light.type = LightType::ShDistribution;
    light.shCoefficients.assign(3, Rgb(1));
    sh.lights.push_back(light);
    expectError([&] { runReference(sh, withSamples(8)); }, "light 'dome': 3 SH coefficients");
}

TEST(Reference, CancelledByProgress) {
    EXPECT_THROW(runReference(parallelSquares(1), withSamples(64),
                              [](const std::string&, double) { return false; }),
                 Cancelled);
}

namespace {

using test::CommandResult;
using test::readFile;
using test::TempDir;

/// Runs the dirclust command with `arguments`; the output is stdout and stderr together.
CommandResult runCommand(const std::string& arguments) {
    return test::runShell(std::string(DIRCLUST_CLI) + " " + arguments + " 2>&1");
}

}  // namespace

// `dirclust reference` and `dirclust compare` end to end on the parallel squares.
TEST(Reference, CommandLine) {
    namespace fs = std::filesystem;
    const TempDir tmp("reference_cli");
    const fs::path& dir = tmp.path();
    std::ofstream(dir / "scene.json") << R"({
  "format": "dirclust-scene/1",
  "camera": {"eye": [0.5, 0.5, 0.9], "target": [0.5, 0.5, 0], "up": [0, 1, 0],
             "vfov_deg": 60, "resolution": [8, 6]},
  "materials": {"lamp": {"reflectance": [0, 0, 0], "emission": [0.3183098861837907, 0.3183098861837907, 0.3183098861837907]},
                "white": {"reflectance": [1, 1, 1]}},
  "objects": [
    {"name": "emitter", "material": "lamp", "quad": [[0,0,0],[1,0,0],[1,1,0],[0,1,0]]},
    {"name": "receiver", "material": "white", "quad": [[0,0,1],[0,1,1],[1,1,1],[1,0,1]]}
  ]
})";
    const fs::path out = dir / "out";
    const CommandResult run =
        runCommand("-q reference " + (dir / "scene.json").string() + " --out " + out.string() +
                   " --samples 4000 --seed 3 --image --spp 2");
    ASSERT_EQ(run.status, 0) << run.output;
    EXPECT_EQ(run.output, "");  // quiet
    const std::string faces = readFile(out / "faces.csv");
    EXPECT_EQ(faces.substr(0, faces.find('\n')), "object,face,area,r,g,b,se_r,se_g,se_b");
    const nlohmann::json report = nlohmann::json::parse(readFile(out / "report.json"));
    EXPECT_EQ(report["method"], "monte-carlo");
    EXPECT_EQ(report["samples"], 4000);
    EXPECT_EQ(report["seed"], 3);
    EXPECT_EQ(report["input"]["polygons"], 2);
    for (const char* key : {"load", "solve", "export", "total"})
        EXPECT_TRUE(report["timing_s"][key].is_number()) << key;
    ASSERT_EQ(report["objects"].size(), 2u);
    EXPECT_EQ(report["objects"][1]["name"], "receiver");
    const double b = report["objects"][1]["radiosity"][0], se = report["objects"][1]["se"][0];
    EXPECT_NEAR(b, parallelRectanglesF(1, 1, 1), 3 * se);
    EXPECT_GT(report["reference"]["max_rel_se"].get<double>(), 0);
    EXPECT_TRUE(fs::exists(out / "render.exr"));
    for (const auto& entry : fs::directory_iterator(out))  // nothing staged is left behind
        EXPECT_EQ(entry.path().filename().string().rfind(".dirclust-tmp", 0), std::string::npos);

    const CommandResult same = runCommand("compare " + out.string() + " " + out.string());
    ASSERT_EQ(same.status, 0) << same.output;
    const nlohmann::json doc = nlohmann::json::parse(same.output);
    EXPECT_EQ(doc["rel_rms"], 0.0);
    EXPECT_EQ(doc["image"]["rel_rms"], 0.0);
    // Noise floor sqrt(Σ A|se|² / Σ A|B|²): the emitter has B = (1,1,1) exactly and se = 0.
    EXPECT_NEAR(doc["reference_noise_rel_rms"].get<double>(), se / std::sqrt(1 + b * b), 1e-6 * se);

    const CommandResult bad = runCommand("reference " + (dir / "scene.json").string() + " --out " +
                                         (dir / "bad").string() + " --samples 1");
    EXPECT_EQ(bad.status, 1);
    EXPECT_NE(bad.output.find("--samples = '1' is below 2"), std::string::npos) << bad.output;
    EXPECT_FALSE(fs::exists(dir / "bad"));
}

// ---------------------------------------------------------------------------------------
// Reference lightmaps: B at the texels' sample points (io::lightmapTexels).

namespace {

using dirclust::validate::LightmapReferenceOptions;
using dirclust::validate::LightmapReferenceResult;
using dirclust::validate::runLightmapReference;

io::LightmapOptions smallLayout(int size) {
    io::LightmapOptions layout;
    layout.layout = io::LightmapLayout::PerObject;
    layout.maxSize = size;
    layout.texelsPerUnit = 0;
    layout.padding = 2;
    return layout;
}

LightmapReferenceOptions texelSamples(uint64_t samples, int threads = 0) {
    LightmapReferenceOptions o;
    o.samplesPerTexel = samples;
    o.seed = 5;
    o.threads = threads;
    return o;
}

/// Checks every sampled texel of the receiver (object 1) against B(x) = F_x→emitter, the
/// exact point-to-polygon form factor at the texel's point x, or at `onSurface(x)`, within
/// 4 standard errors; and the area-weighted mean against `faceMean` (the form factor of
/// the whole receiver) within 4 standard errors of the mean plus the midpoint rule's
/// error, which the exact values at the texels give.
void expectReceiverTexels(const Scene& s, const io::LightmapOptions& layout,
                          const LightmapReferenceResult& r, double faceMean,
                          const std::function<Vec3(const Vec3&)>& onSurface) {
    const Vec3 emitter[4] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
    const io::LightmapTexels texels = io::lightmapTexels(s, 1, layout);
    ASSERT_EQ(r.lightmaps.size(), 2u);
    const validate::ReferenceLightmap& lm = r.lightmaps[1];
    ASSERT_EQ(lm.width, texels.width);
    ASSERT_EQ(lm.height, texels.height);
    EXPECT_EQ(lm.area, texels.area);
    double sum = 0, exactSum = 0, variance = 0, area = 0;
    size_t sampled = 0;
    for (size_t i = 0; i < texels.face.size(); ++i) {
        if (texels.face[i] == io::LightmapTexels::kNoFace) {
            EXPECT_EQ(lm.radiance[3 * i], 0.0f) << i;
            continue;
        }
        ++sampled;
        const double exact =
            pointToPolygonFormFactor(onSurface(texels.point[i]), {0, 0, -1}, emitter, 4);
        for (int c = 0; c < 3; ++c) {
            const double b = kPi * lm.radiance[3 * i + size_t(c)];
            const double se = kPi * lm.stdError[3 * i + size_t(c)];
            EXPECT_GT(se, 0) << i;
            EXPECT_LT(se, 0.02 * exact) << i;
            EXPECT_NEAR(b, exact, 4 * se) << "texel " << i << " channel " << c;
        }
        const double w = texels.area[i];
        sum += w * kPi * lm.radiance[3 * i];
        exactSum += w * exact;
        variance += w * w * std::pow(kPi * lm.stdError[3 * i], 2);
        area += w;
    }
    EXPECT_EQ(sampled, lm.texels);
    EXPECT_GT(sampled, 100u);
    EXPECT_NEAR(area, 1.0, 1e-5);  // the texels cover the receiver exactly
    const double se = std::sqrt(variance) / area;
    EXPECT_NEAR(sum / area, exactSum / area, 4 * se);
    EXPECT_NEAR(sum / area, faceMean, 4 * se + std::abs(exactSum / area - faceMean));
    EXPECT_LT(std::abs(exactSum / area - faceMean), 0.01 * faceMean);  // the midpoint rule
}

}  // namespace

// Unit-square emitter (Be = 1, ρ = 0) over a parallel unit square at distance 1 with ρ = 1:
// B(x) on the receiver is the point form factor to the emitter, and its mean is 0.19982.
TEST(Reference, LightmapTexelsOfParallelSquares) {
    const Scene s = parallelSquares(1);
    const io::LightmapOptions layout = smallLayout(16);
    const LightmapReferenceResult r = runLightmapReference(s, layout, texelSamples(4000));
    expectReceiverTexels(s, layout, r, parallelRectanglesF(1, 1, 1),
                         [](const Vec3& x) { return x; });
    // The emitter's texels: B/π = Le exactly (it reflects nothing), with no spread.
    const validate::ReferenceLightmap& emitter = r.lightmaps[0];
    EXPECT_TRUE(emitter.emitter);
    EXPECT_FALSE(r.lightmaps[1].emitter);
    for (size_t i = 0; i < emitter.area.size(); ++i)
        if (emitter.area[i] > 0) {
            EXPECT_FLOAT_EQ(emitter.radiance[3 * i], float(1 / kPi)) << i;
            EXPECT_EQ(emitter.stdError[3 * i], 0.0f) << i;
        }
    EXPECT_EQ(r.texels, r.lightmaps[0].texels + r.lightmaps[1].texels);
    EXPECT_GT(r.noiseRelativeRms, 0);
    EXPECT_LT(r.noiseRelativeRmsAllButEmitters, 0.01);
}

// Texels of an object with levels lie on its cage (level 0, here at distance 2); they are
// traced at the nearest point of the finest level (distance 1), as its faces are.
TEST(Reference, LightmapTexelsOfExplicitLevelsAreOnTheFinestLevel) {
    Scene s = parallelSquares(2);
    Object& receiver = s.objects[1];
    const uint32_t base = uint32_t(receiver.positions.size());
    for (int j = 0; j <= 2; ++j)
        for (int i = 0; i <= 2; ++i) receiver.positions.push_back({0.5 * j, 0.5 * i, 1});
    FaceLevel level;
    for (uint32_t j = 0; j < 2; ++j)
        for (uint32_t i = 0; i < 2; ++i) {
            Face f;
            const uint32_t k = base + j * 3 + i;
            f.v = {k, k + 1, k + 4, k + 3};
            f.count = 4;
            level.faces.push_back(f);
            level.parent.push_back(0);
        }
    receiver.levels.push_back(level);
    const io::LightmapOptions layout = smallLayout(16);
    const LightmapReferenceResult r = runLightmapReference(s, layout, texelSamples(4000));
    EXPECT_TRUE(r.lightmaps[1].finestLevel);
    expectReceiverTexels(s, layout, r, parallelRectanglesF(1, 1, 1),
                         [](const Vec3& x) { return Vec3{x.x, x.y, 1}; });
}

TEST(Reference, LightmapsAreDeterministicAcrossThreadCounts) {
    const Scene s = parallelSquares(0.5);
    const io::LightmapOptions layout = smallLayout(16);
    const LightmapReferenceResult one = runLightmapReference(s, layout, texelSamples(64, 1));
    const LightmapReferenceResult two = runLightmapReference(s, layout, texelSamples(64, 2));
    ASSERT_EQ(one.lightmaps.size(), two.lightmaps.size());
    for (size_t k = 0; k < one.lightmaps.size(); ++k) {
        EXPECT_EQ(one.lightmaps[k].radiance, two.lightmaps[k].radiance) << k;
        EXPECT_EQ(one.lightmaps[k].stdError, two.lightmaps[k].stdError) << k;
    }
    LightmapReferenceOptions other = texelSamples(64);
    other.seed = 6;
    EXPECT_NE(runLightmapReference(s, layout, other).lightmaps[1].radiance,
              one.lightmaps[1].radiance);
}

TEST(Reference, LightmapsRejectBadOptions) {
    const Scene s = parallelSquares(1);
    expectError([&] { runLightmapReference(s, smallLayout(16), texelSamples(1)); },
                "samples per texel = 1 is below 2");
    expectError([&] { runLightmapReference(s, smallLayout(4), texelSamples(8)); },
                "lightmap_size = 4 is outside 8..16384");
    EXPECT_THROW(runLightmapReference(s, smallLayout(16), texelSamples(8),
                                      [](const std::string&, double) { return false; }),
                 Cancelled);
}

// Two unit squares facing each other at distance 1, the lower one emitting B = 1.
constexpr const char* kParallelSquaresScene = R"({
  "format": "dirclust-scene/1",
  "materials": {"lamp": {"reflectance": [0, 0, 0], "emission": [0.3183098861837907, 0.3183098861837907, 0.3183098861837907]},
                "white": {"reflectance": [1, 1, 1]}},
  "objects": [
    {"name": "emitter", "material": "lamp", "quad": [[0,0,0],[1,0,0],[1,1,0],[0,1,0]]},
    {"name": "receiver", "material": "white", "quad": [[0,0,1],[0,1,1],[1,1,1],[1,0,1]]}
  ]
})";

// `dirclust reference SOLVE_DIR --lightmaps` end to end: on a solve of the parallel squares,
// byte-identical when run twice, and compared by `dirclust compare` with two references.
TEST(Reference, LightmapCommandLine) {
    namespace fs = std::filesystem;
    const TempDir tmp("reference_lightmaps");
    const fs::path& dir = tmp.path();
    fs::create_directories(dir / "empty");
    std::ofstream(dir / "scene.json") << kParallelSquaresScene;
    const std::string solve = (dir / "solve").string();
    const CommandResult solved =
        runCommand("-q solve " + (dir / "scene.json").string() + " --out " + solve +
                   " --lightmaps per-object --lightmap-size 32 --final-gather off");
    ASSERT_EQ(solved.status, 0) << solved.output;

    // The solve's report.json records its layout, which the reference follows; a layout
    // given that does not give the solve's lightmaps is caught and told.
    const CommandResult mismatch = runCommand("-q reference " + solve + " --lightmaps --lightmap-size 64 --out " +
                                              (dir / "never").string());
    EXPECT_EQ(mismatch.status, 1);
    EXPECT_NE(mismatch.output.find("lightmaps/emitter.exr is 32x32"), std::string::npos)
        << mismatch.output;
    EXPECT_NE(mismatch.output.find("--lightmap-size"), std::string::npos) << mismatch.output;
    EXPECT_FALSE(fs::exists(dir / "never"));

    const std::string common = " --lightmaps --lightmap-size 32 --samples-per-texel 64";
    for (const char* run : {"ref1", "ref1again"}) {
        const CommandResult r = runCommand("-q reference " + solve + common + " --seed 1 --out " +
                                           (dir / run).string());
        ASSERT_EQ(r.status, 0) << r.output;
        EXPECT_EQ(r.output, "");
    }
    const CommandResult second = runCommand("-q reference " + solve + common + " --seed 2 --out " +
                                            (dir / "ref2").string());
    ASSERT_EQ(second.status, 0) << second.output;
    for (const char* name : {"emitter.exr", "receiver.exr"})
        EXPECT_EQ(readFile(dir / "ref1/lightmaps" / name),
                  readFile(dir / "ref1again/lightmaps" / name))
            << name;
    EXPECT_NE(readFile(dir / "ref1/lightmaps/receiver.exr"),
              readFile(dir / "ref2/lightmaps/receiver.exr"));

    const nlohmann::json report = nlohmann::json::parse(readFile(dir / "ref1/report.json"));
    EXPECT_EQ(report["method"], "reference-lightmaps");
    EXPECT_EQ(report["samples_per_texel"], 64);
    EXPECT_EQ(report["seed"], 1);
    EXPECT_TRUE(report["timing_s"]["total"].is_number());
    EXPECT_EQ(report["lightmaps"]["lightmap_size"], 32);
    EXPECT_EQ(report["lightmaps"]["layout_from"], "command line");
    ASSERT_EQ(report["objects"].size(), 2u);
    EXPECT_EQ(report["objects"][0]["emitter"], true);
    EXPECT_EQ(report["objects"][1]["file"], "lightmaps/receiver.exr");
    const fs::path receiver = dir / "ref1/lightmaps/receiver.exr";
    const std::vector<float> area = io::readExrChannel(receiver, "area");
    double total = 0;
    for (float a : area) total += a;
    EXPECT_NEAR(total, 1.0, 1e-5);
    const io::ExrRgbImage solvedMap = io::readExrRgb(dir / "solve/lightmaps/receiver.exr");
    EXPECT_EQ(io::readExrRgb(receiver).width, solvedMap.width);

    const CommandResult compared = runCommand("compare " + solve + " " + (dir / "ref1").string() +
                                              " --reference2 " + (dir / "ref2").string());
    ASSERT_EQ(compared.status, 0) << compared.output;
    const nlohmann::json doc = nlohmann::json::parse(compared.output);
    EXPECT_EQ(doc["faces"], 0);
    const nlohmann::json& lightmaps = doc["lightmaps"];
    EXPECT_EQ(lightmaps["texels"].get<size_t>(), report["texels"].get<size_t>());
    for (const char* key : {"rel_rms", "rel_rms_measured", "reference_noise_rel_rms",
                            "rel_rms_noise_removed"})
        EXPECT_TRUE(lightmaps[key].is_number()) << key << " in " << compared.output;
    EXPECT_TRUE(lightmaps["all_but_emitters"]["rel_rms_noise_removed"].is_number());
    // Each reference's own noise is √2 times the mean's, which compare measures; the two
    // estimates agree to a few percent over ~800 texels.
    const double ownNoise = report["noise_rel_rms_all_but_emitters"].get<double>();
    EXPECT_NEAR(
        lightmaps["all_but_emitters"]["reference_noise_rel_rms"].get<double>() * std::sqrt(2.0),
        ownNoise, 0.15 * ownNoise);

    // Bad inputs name the path, exit 1.
    const std::string scene = (dir / "scene.json").string();
    const CommandResult file =
        runCommand("reference " + scene + " --lightmaps --out " + (dir / "bad").string());
    EXPECT_EQ(file.status, 1);
    EXPECT_NE(file.output.find(scene + ": not a directory"), std::string::npos) << file.output;
    const CommandResult empty = runCommand("reference " + (dir / "empty").string() +
                                           " --lightmaps --out " + (dir / "bad").string());
    EXPECT_EQ(empty.status, 1);
    EXPECT_NE(empty.output.find((dir / "empty" / "report.json").string() + ": cannot open"),
              std::string::npos)
        << empty.output;
    const CommandResult missing = runCommand("reference " + (dir / "nowhere").string() +
                                             " --lightmaps --out " + (dir / "bad").string());
    EXPECT_EQ(missing.status, 1);
    EXPECT_NE(missing.output.find((dir / "nowhere").string() + ": no such directory"),
              std::string::npos)
        << missing.output;
    const CommandResult mixed =
        runCommand("reference " + solve + " --lightmaps --image --out " + (dir / "bad").string());
    EXPECT_EQ(mixed.status, 1);
    EXPECT_NE(mixed.output.find("--lightmaps does not take --image"), std::string::npos)
        << mixed.output;
    const CommandResult alone = runCommand("reference " + scene + " --samples-per-texel 8 --out " +
                                           (dir / "bad").string());
    EXPECT_EQ(alone.status, 1);
    EXPECT_NE(alone.output.find("--samples-per-texel needs --lightmaps"), std::string::npos)
        << alone.output;
    EXPECT_FALSE(fs::exists(dir / "bad"));
}

// The atlas (solve's default layout): the reference traces each object's rectangle at the
// atlas's density and writes it per object; compare finds it in the solve's pages through
// lightmaps/atlas.json. The receiver of the parallel squares (final gather on) agrees with
// the reference within its noise plus the gather's own (a few percent per texel at 64
// paths per texel on both sides).
TEST(Reference, LightmapsOfAnAtlasAreComparedObjectByObject) {
    namespace fs = std::filesystem;
    const TempDir tmp("reference_atlas");
    const fs::path& dir = tmp.path();
    std::ofstream(dir / "scene.json") << kParallelSquaresScene;
    const std::string solve = (dir / "solve").string();
    const CommandResult solved = runCommand("-q solve " + (dir / "scene.json").string() + " --out " + solve +
                                            " --texel-density 20 --previews none");
    ASSERT_EQ(solved.status, 0) << solved.output;
    ASSERT_TRUE(fs::exists(dir / "solve/lightmaps/atlas.json"));
    ASSERT_TRUE(fs::exists(dir / "solve/lightmaps/atlas0.exr"));
    EXPECT_FALSE(fs::exists(dir / "solve/lightmaps/atlas0.png"));
    const nlohmann::json solveReport = nlohmann::json::parse(readFile(dir / "solve/report.json"));
    EXPECT_EQ(solveReport["lightmaps"]["layout"], "atlas");
    EXPECT_EQ(solveReport["lightmaps"]["pages"], 1);
    EXPECT_EQ(solveReport["lightmaps"]["charts"], 2);
    EXPECT_EQ(solveReport["lightmaps"]["texels_per_unit"], 20.0);

    for (const auto& [run, seed] : {std::pair{"ref1", "1"}, std::pair{"ref2", "2"}}) {
        const CommandResult r = runCommand("-q reference " + solve + " --lightmaps --samples-per-texel 64 --seed " +
                                           seed + " --out " + (dir / run).string());
        ASSERT_EQ(r.status, 0) << r.output;
    }
    const nlohmann::json report = nlohmann::json::parse(readFile(dir / "ref1/report.json"));
    EXPECT_EQ(report["lightmaps"]["layout"], "atlas");
    ASSERT_EQ(report["objects"].size(), 2u);
    EXPECT_EQ(report["objects"][1]["index"], 1);
    const CommandResult compared =
        runCommand("compare " + solve + " " + (dir / "ref1").string() + " --reference2 " + (dir / "ref2").string());
    ASSERT_EQ(compared.status, 0) << compared.output;
    const nlohmann::json doc = nlohmann::json::parse(compared.output);
    const nlohmann::json& lightmaps = doc["lightmaps"];
    EXPECT_EQ(lightmaps["texels"].get<size_t>(), report["texels"].get<size_t>());
    const double error = lightmaps["all_but_emitters"]["rel_rms_noise_removed"].get<double>();
    EXPECT_LT(error, 0.05) << compared.output;
}
