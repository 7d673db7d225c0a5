// Closed-form checks of the solver: form factors, the furnace, energy balance, scale
// invariance and determinism.
#include <gtest/gtest.h>

#include <cmath>

#include "dirclust/error.h"
#include "dirclust/form_factor.h"
#include "dirclust/sh.h"
#include "dirclust/solver.h"
#include "test_scenes.h"

using namespace dirclust;
using namespace dirclust::test;

namespace {

/// Red channel of an object's area-averaged radiosity (every test scene here is grey).
double radiosityOf(const Scene& scene, const Solution& sol, const std::string& name) {
    return objectRadiosity(scene, sol, name).r;
}

}  // namespace

TEST(Solver, FurnaceQuick) {
    Scene scene;
    const uint32_t m = addMaterial(scene, "grey", Rgb(0.9), Rgb(1.0 / kPi));
    addBox(scene, "room", m, {0, 0, 0}, {1, 1, 1}, true, 2);
    SolverOptions opt;
    Solver solver(scene, opt);
    solver.solve();
    const Solution sol = solver.solution();
    const double expected = 1.0 / (1 - 0.9);
    for (int f = 0; f < 6; ++f)
        EXPECT_NEAR(radiosityOf(scene, sol, "room_" + std::to_string(f)), expected, 0.005 * expected) << f;
    std::printf("links %llu iterations %d residual %g\n", (unsigned long long)solver.stats().links,
                solver.stats().iterations, solver.stats().residual);
}

namespace {

// Emitter ρ = 0 with Le = 1/π (Be = 1), receiver ρ = 1: the receiver's average radiosity is
// the form factor from receiver to emitter (no interreflection can occur).
double solvedFormFactor(Scene& scene, double epsilon) {
    SolverOptions opt;
    opt.epsilon = epsilon;
    opt.rays = 4;
    Solver solver(scene, opt);
    solver.solve();
    return radiosityOf(scene, solver.solution(), "receiver");
}

}  // namespace

TEST(Solver, ParallelRectanglesFormFactor) {
    for (double c : {0.5, 1.0, 2.0}) {
        for (double a : {1.0, 2.0}) {
            Scene scene;
            const uint32_t lamp = addMaterial(scene, "lamp", Rgb(0), Rgb(1 / kPi));
            const uint32_t white = addMaterial(scene, "white", Rgb(1));
            addQuad(scene, "receiver", white, {0, 0, 0}, {a, 0, 0}, {a, 1, 0}, {0, 1, 0});
            addQuad(scene, "emitter", lamp, {0, 0, c}, {0, 1, c}, {a, 1, c}, {a, 0, c});
            const double expected = parallelRectanglesFormFactor(a, 1, c);
            // Within 1% once refined (the bound); the receiver is integrated by a
            // midpoint rule over its refined elements and the emitter exactly.
            EXPECT_NEAR(solvedFormFactor(scene, 1e-4), expected, 0.01 * expected) << "a " << a << " c " << c;
        }
    }
}

TEST(Solver, PerpendicularRectanglesFormFactor) {
    for (double h : {0.5, 1.0, 2.0}) {
        Scene scene;
        const uint32_t lamp = addMaterial(scene, "lamp", Rgb(0), Rgb(1 / kPi));
        const uint32_t white = addMaterial(scene, "white", Rgb(1));
        // Receiver (surface 1, width w = 1) in z = 0 facing +z; emitter in x = 0 facing +x.
        addQuad(scene, "receiver", white, {0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0});
        addQuad(scene, "emitter", lamp, {0, 0, 0}, {0, 1, 0}, {0, 1, h}, {0, 0, h});
        const double expected = perpendicularRectanglesFormFactor(1, h, 1);
        EXPECT_NEAR(solvedFormFactor(scene, 1e-4), expected, 0.01 * expected) << "h " << h;
    }
}

class FurnaceTest : public ::testing::TestWithParam<std::tuple<double, Clustering>> {};

TEST_P(FurnaceTest, UniformRadiosity) {
    const double rho = std::get<0>(GetParam());
    Scene scene;
    const uint32_t m = addMaterial(scene, "grey", Rgb(rho), Rgb(1.0 / kPi));
    // A tessellated room, so that clusters exist and cluster links are used.
    addBox(scene, "room", m, {0, 0, 0}, {2, 1, 1.5}, true, 4);
    SolverOptions opt;
    opt.clustering = std::get<1>(GetParam());
    opt.epsilon = 1e-2;
    Solver solver(scene, opt);
    solver.solve();
    const Solution sol = solver.solution();
    const double expected = 1.0 / (1 - rho);  // B = π Le / (1 − ρ)
    for (size_t o = 0; o < scene.objects.size(); ++o)
        for (size_t p = 0; p < sol.polygonRadiosity[o].size(); ++p)
            ASSERT_NEAR(sol.polygonRadiosity[o][p].g, expected, 0.005 * expected)
                << scene.objects[o].name << " polygon " << p << " iterations " << solver.stats().iterations;
    EXPECT_LT(solver.stats().iterations, 100) << "stiff solve must not need thousands of sweeps";
    std::printf("rho %g %s: %d iterations, residual %.3g, links %llu\n", rho, toString(opt.clustering).c_str(),
                solver.stats().iterations, solver.stats().residual, (unsigned long long)solver.stats().links);
}

INSTANTIATE_TEST_SUITE_P(AllModes, FurnaceTest,
                         ::testing::Combine(::testing::Values(0.5, 0.9, 0.99, 0.999),
                                            ::testing::Values(Clustering::Directional, Clustering::Isotropic,
                                                              Clustering::None)));

namespace {

/// 64 small, partly overlapping cubes on a floor under a square lamp: touching and
/// interpenetrating surfaces (docs/how-it-works.md), in an open scene.
Scene overlappingCubes(double scale = 1.0) {
    Scene scene;
    const uint32_t lamp = addMaterial(scene, "lamp", Rgb(0), Rgb(5));
    const uint32_t white = addMaterial(scene, "white", Rgb(0.8, 0.7, 0.6));
    addQuad(scene, "floor", white, Vec3{-2, 0, -2} * scale, Vec3{-2, 0, 2} * scale, Vec3{2, 0, 2} * scale,
            Vec3{2, 0, -2} * scale, 4);
    addQuad(scene, "lamp", lamp, Vec3{-0.5, 3, -0.5} * scale, Vec3{0.5, 3, -0.5} * scale, Vec3{0.5, 3, 0.5} * scale,
            Vec3{-0.5, 3, 0.5} * scale);
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j)
            for (int k = 0; k < 4; ++k) {
                // pitch 0.25, size 0.3: neighbours overlap by 0.05
                const Vec3 lo{-0.5 + 0.25 * i, 0.25 * k, -0.5 + 0.25 * j};
                addBox(scene, "cube" + std::to_string(i * 16 + j * 4 + k), white, lo * scale,
                       (lo + Vec3{0.3, 0.3, 0.3}) * scale, false);
            }
    return scene;
}

}  // namespace

class EnergyTest : public ::testing::TestWithParam<Clustering> {};

TEST_P(EnergyTest, BalanceAndNoGainOnOverlappingCubes) {
    Scene scene = overlappingCubes();
    SolverOptions opt;
    opt.clustering = GetParam();
    opt.epsilon = 1e-3;
    Solver solver(scene, opt);
    solver.solve();
    const SolverStats& s = solver.stats();
    // Balance: emitted = absorbed + escaped once converged (tolerance 1e-4 on the
    // extrapolated change bounds the imbalance well below 0.1%).
    EXPECT_LT(s.balanceRel, 1e-3) << "emitted " << s.emitted << " absorbed " << s.absorbed << " escaped " << s.escaped;
    // No energy gain: links never deliver more than was sent out, so the escaped power
    // (sent minus received) is non-negative. Rounding allows 1e-9 of the emitted power.
    EXPECT_GE(s.escaped, -1e-9 * s.emitted);
    EXPECT_TRUE(s.converged) << s.stopReason;
    for (const SolutionElement& e : solver.solution().elements)
        for (int ch = 0; ch < 3; ++ch) ASSERT_TRUE(std::isfinite(e.radiosity[ch]) && e.radiosity[ch] >= 0);
}

INSTANTIATE_TEST_SUITE_P(AllModes, EnergyTest,
                         ::testing::Values(Clustering::Directional, Clustering::Isotropic, Clustering::None));

TEST(Solver, ScaleInvariance) {
    // Radiosity under area emitters depends only on angles: scaling the scene by 1e-4 or
    // 1e4 must give the same answer. The solver maps the scene to a unit frame snapped to a
    // 2^-40 grid, so a scaled copy yields the same numbers except where a coordinate falls
    // within rounding of a grid boundary: the solutions agree to rounding (1e-9 allows the
    // last digits of the final rescaling of areas).
    std::vector<Rgb> reference;
    for (double scale : {1.0, 1e-4, 1e4}) {
        Scene scene;
        const uint32_t lamp = addMaterial(scene, "lamp", Rgb(0), Rgb(5));
        const uint32_t white = addMaterial(scene, "white", Rgb(0.7, 0.6, 0.5));
        addBox(scene, "room", white, Vec3{0, 0, 0} * scale, Vec3{3, 2, 3} * scale, true, 3);
        addBox(scene, "block", white, Vec3{1, 0.4, 1} * scale, Vec3{1.8, 1.2, 1.6} * scale, false);
        addQuad(scene, "lamp", lamp, Vec3{1.2, 1.9, 1.2} * scale, Vec3{1.8, 1.9, 1.2} * scale,
                Vec3{1.8, 1.9, 1.8} * scale, Vec3{1.2, 1.9, 1.8} * scale);
        SolverOptions opt;
        opt.epsilon = 1e-2;
        Solver solver(scene, opt);
        solver.solve();
        const Solution sol = solver.solution();
        std::vector<Rgb> values;
        for (const auto& obj : sol.polygonRadiosity)
            for (const Rgb& b : obj) values.push_back(b);
        if (reference.empty()) {
            reference = values;
            continue;
        }
        ASSERT_EQ(values.size(), reference.size());
        double num = 0, den = 0;
        for (size_t i = 0; i < values.size(); ++i)
            for (int ch = 0; ch < 3; ++ch) {
                num += std::pow(values[i][ch] - reference[i][ch], 2);
                den += std::pow(reference[i][ch], 2);
            }
        EXPECT_LT(std::sqrt(num / den), 1e-9) << "scale " << scale;
    }
}

TEST(Solver, DeterministicAcrossThreadCounts) {
    std::vector<double> first;
    for (int threads : {1, 2, 4}) {
        Scene scene = overlappingCubes();
        SolverOptions opt;
        opt.threads = threads;
        Solver solver(scene, opt);
        solver.solve();
        std::vector<double> values;
        for (const auto& obj : solver.solution().polygonRadiosity)
            for (const Rgb& b : obj) values.insert(values.end(), {b.r, b.g, b.b});
        if (first.empty()) first = values;
        else EXPECT_EQ(values, first) << "threads " << threads;  // bit for bit
    }
}

TEST(Solver, ErrorEstimateGrowsWithEpsilon) {
    // A coarser threshold leaves coarser links, whose kernels vary more over their sample
    // pairs: the solver's own error estimate must say so. With 16 rays a link: at the
    // default 4, this scene's estimate reaches below ε = 1e-3 the floor set by the sampling
    // noise of partly visible links (0.5/√n each, which refinement does not shrink), where
    // it varies with the random streams (0.0036-0.0074 at 1e-4 over seeds 1-3, against
    // 0.0069-0.0099 at 1e-3, and at 1e-2 0.0130-0.0151 against 0.0154-0.0164 at 1e-1); at
    // 16 rays (floor halved) it is 0.0015/0.0029-0.0030/0.0059-0.0064/0.0075-0.0094 for the
    // four ε over the same seeds.
    std::vector<double> estimates;
    for (double eps : {1e-4, 1e-3, 1e-2, 1e-1}) {
        Scene scene;
        const uint32_t lamp = addMaterial(scene, "lamp", Rgb(0), Rgb(5));
        const uint32_t white = addMaterial(scene, "white", Rgb(0.7, 0.6, 0.5));
        addBox(scene, "room", white, {0, 0, 0}, {3, 2, 3}, true, 3);
        addBox(scene, "block", white, {1, 0, 1}, {1.8, 1.2, 1.6}, false);
        addQuad(scene, "lamp", lamp, {1.2, 1.9, 1.2}, {1.8, 1.9, 1.2}, {1.8, 1.9, 1.8}, {1.2, 1.9, 1.8});
        SolverOptions opt;
        opt.epsilon = eps;
        opt.rays = 16;
        Solver solver(scene, opt);
        solver.solve();
        estimates.push_back(solver.stats().errorEstimate);
    }
    for (size_t i = 1; i < estimates.size(); ++i)
        EXPECT_GT(estimates[i], estimates[i - 1]) << "epsilon index " << i;
}

TEST(Solver, NearCoincidentSurfacesGainNoEnergy) {
    // A floor covered by a second floor 1e-4 above it (3e-5 of the scene's size), both
    // facing up, under a lamp. The covered floor sees only the back of the upper one, which
    // radiates nothing: it must stay dark, and the solve must not create energy (escaped
    // power >= 0). Ray offsets are 1e-6 of the scene size, so gaps below that are not
    // resolved (single-precision rays).
    Scene scene;
    const uint32_t lamp = addMaterial(scene, "lamp", Rgb(0), Rgb(5));
    const uint32_t white = addMaterial(scene, "white", Rgb(0.8));
    addQuad(scene, "hidden", white, {0, 0, 0}, {0, 0, 2}, {2, 0, 2}, {2, 0, 0}, 2);
    addQuad(scene, "upper", white, {0, 1e-4, 0}, {0, 1e-4, 2}, {2, 1e-4, 2}, {2, 1e-4, 0}, 2);
    addQuad(scene, "lamp", lamp, {0.8, 2, 0.8}, {1.2, 2, 0.8}, {1.2, 2, 1.2}, {0.8, 2, 1.2});
    for (Clustering c : {Clustering::Directional, Clustering::None}) {
        SolverOptions opt;
        opt.clustering = c;
        Solver solver(scene, opt);
        solver.solve();
        const SolverStats& s = solver.stats();
        EXPECT_GE(s.escaped, -1e-9 * s.emitted) << toString(c);
        const Solution sol = solver.solution();
        // Without clusters every link is element to element and exact about who sees whom.
        // A cluster link ignores visibility inside the receiving cluster (paper 3.2), so
        // with clustering the covered floor shares the light of the one covering it (the
        // power delivered stays right, which the escaped check above holds it to).
        if (c == Clustering::None) {
            for (const Rgb& b : sol.polygonRadiosity[0]) EXPECT_LT(b.g, 1e-6) << "the covered floor is lit";
        }
        for (const Rgb& b : sol.polygonRadiosity[1]) EXPECT_GT(b.g, 0.01) << toString(c);
    }
}

// Memory limit, one layer below the CLI's test: a limit the unrefined
// hierarchy already exceeds is an error; one between the unrefined and the refined sizes
// stops refinement with a valid solution and the solver's data within the limit.
TEST(Solver, MemoryLimitStopsRefinementWithinTheLimit) {
    Scene scene;
    const uint32_t grey = addMaterial(scene, "grey", Rgb(0.7));
    const uint32_t lamp = addMaterial(scene, "lamp", Rgb(0.0), Rgb(1.0 / kPi));
    addBox(scene, "room", grey, {0, 0, 0}, {1, 1, 1}, true, 4);
    addQuad(scene, "lamp", lamp, {0.4, 0.4, 0.99}, {0.6, 0.4, 0.99}, {0.6, 0.6, 0.99}, {0.4, 0.6, 0.99});
    SolverOptions opt;
    opt.epsilon = 1e-4;
    Solver free(scene, opt);
    free.solve();
    const SolverStats full = free.stats();
    ASSERT_FALSE(full.memoryLimited);

    opt.maxMemoryBytes = 1000;
    Solver tiny(scene, opt);
    EXPECT_THROW(tiny.solve(), Error);

    opt.maxMemoryBytes = full.bytesSolver / 2;
    Solver capped(scene, opt);
    capped.solve();
    const SolverStats& st = capped.stats();
    EXPECT_TRUE(st.memoryLimited);
    EXPECT_EQ(st.stopReason, "memory limit");
    EXPECT_LT(st.links, full.links);
    // The estimate counts capacities and growth transients, so what is held stays below it.
    EXPECT_LE(st.bytesSolver, opt.maxMemoryBytes);
    EXPECT_TRUE(st.converged);
    // Coarser links, the same energy balance: emitted = absorbed + escaped to round-off.
    EXPECT_LT(st.balanceRel, 1e-12);
}

// A closed room (4 m, one polygon per wall) around a box, lit by a lamp just under the
// ceiling: the lamp and the box's top faces share a cluster. An order-2 cluster's I(ω) rings
// negative behind the lamp's lobe and cancelled the box's reflected light there, and the
// refinement oracle, reading that cancelled intensity, never split the cluster: 17.5% of the
// emitted power went missing in a room that lets nothing out. The oracle now bounds the
// hidden light by the ringing of the truncated cosine lobe.
TEST(Solver, ClosedRoomKeepsTheLightOfAClusterThatHoldsAnEmitter) {
    Scene scene;
    const uint32_t wall = addMaterial(scene, "wall", Rgb(0.6));
    const uint32_t box = addMaterial(scene, "box", Rgb(0.7));
    const uint32_t lamp = addMaterial(scene, "lamp", Rgb(0.0), Rgb(10.0));
    addBox(scene, "room", wall, {-2, -2, -2}, {2, 2, 2}, true);
    addBox(scene, "box", box, {-0.4, -0.4, -0.4}, {0.4, 0.4, 0.4}, false);
    addQuad(scene, "lamp", lamp, {-0.5, 1.99, -0.5}, {0.5, 1.99, -0.5}, {0.5, 1.99, 0.5}, {-0.5, 1.99, 0.5});
    for (const Clustering c : {Clustering::Directional, Clustering::Isotropic, Clustering::None}) {
        SolverOptions opt;
        opt.clustering = c;
        Solver solver(scene, opt);
        solver.solve();
        const SolverStats& s = solver.stats();
        // Nothing escapes a closed room. What remains at the default ε is the cluster and
        // point-to-polygon approximations and closure normalisation's over-correction,
        // which gives all three modes about −3% here (no clustering too); 5% bounds it.
        EXPECT_LT(std::abs(s.escaped) / s.emitted, 0.05) << toString(c) << ": escaped " << s.escaped << " of " << s.emitted;
    }
}

TEST(Solver, ClusterLinkBetweenNearbyCubesCarriesTheFaceToFaceFormFactor) {
    // Two unit cubes 0.6 apart along x: the emitter (every face Be = 1, ρ = 0) and a
    // receiver of low reflectance, so that the oracle keeps the one link between the two
    // cube clusters. Only the receiver's −x face sees the emitter (its +x face), so that
    // face's irradiance B/ρ is the form factor F between facing unit squares 0.6 apart.
    const double gap = 0.6, rho = 0.01;
    Scene scene;
    const uint32_t lamp = addMaterial(scene, "lamp", Rgb(0), Rgb(1 / kPi));
    const uint32_t dim = addMaterial(scene, "dim", Rgb(rho));
    addBox(scene, "emitter", lamp, {-1, 0, 0}, {0, 1, 1}, false);
    addBox(scene, "receiver", dim, {gap, 0, 0}, {gap + 1, 1, 1}, false);
    SolverOptions opt;
    opt.epsilon = 0.05;
    opt.rays = 1024;  // the link's own sampling noise then stays near 1%
    // A cube's projected area |x| + |y| + |z| has cubic symmetry, which order 2 cannot hold:
    // its order-2 projection is the constant 1.5, so the link would carry 1.5× the face's
    // intensity along an axis (measured: E = 0.426). At order 16 the projection is within a
    // few percent of 1 along the axes.
    opt.shOrder = 16;
    opt.closureNormalisation = false;
    Solver solver(scene, opt);
    solver.solve();
    ASSERT_GT(solver.stats().clusterLinks, 0u);
    const Solution sol = solver.solution();
    const double exact = parallelRectanglesFormFactor(1, 1, gap);
    const double irradiance = radiosityOf(scene, sol, "receiver_4") / rho;  // face 4: x = lo, facing −x
    // The link's E is I_s(ω)·mean[1/(r² + P_s/π)] over pairs of points on the facing
    // surfaces (the disk form: the on-axis form factor of a disk of the source's projected
    // area), with I_s and P_s as the solver holds them: the order-16 truncations of the
    // cube's Σ_faces T_n(ω) = Σ_l Â_l Y_l(n) Y_l(ω), evaluated along +x (a few per cent
    // above 1 there). The expected value is that mean by quadrature over the two unit
    // squares; it differs from F by the disk form's approximation at this gap (5% low,
    // expected / P_s against F; a property of the formula, not of the solver, so not
    // asserted here).
    double coeffs[shCount(16)] = {};
    for (const Vec3& n : {Vec3{1, 0, 0}, Vec3{-1, 0, 0}, Vec3{0, 1, 0}, Vec3{0, -1, 0}, Vec3{0, 0, 1}, Vec3{0, 0, -1}})
        shAddTangentSphere(16, n, 1.0, coeffs);
    const double projected = shEvalSum(16, coeffs, Vec3{1, 0, 0});  // P_s(+x); I_s = B·P_s/π, B = 1
    EXPECT_GT(projected, 1.0);
    constexpr int q = 12;  // midpoint rule per coordinate: the integrand is smooth, error < 0.1%
    double mean = 0;
    for (int a = 0; a < q; ++a)
        for (int b = 0; b < q; ++b)
            for (int c = 0; c < q; ++c)
                for (int d = 0; d < q; ++d) {
                    const double dy = (a - c) / double(q), dz = (b - d) / double(q);
                    mean += 1.0 / (gap * gap + dy * dy + dz * dz + projected * kInvPi);
                }
    const double expected = projected * kInvPi * mean / std::pow(q, 4);
    // Tolerance: the noise of 1024 stratified pairs (~1%, 3σ).
    EXPECT_NEAR(irradiance, expected, 0.03 * expected) << "F " << exact << ", disk-form mean " << expected;
    // With the points spread over all six faces of the emitter, as before, the link carried
    // 0.188, 47% less than F.
    for (int f : {0, 1, 2, 3, 5}) EXPECT_LT(radiosityOf(scene, sol, "receiver_" + std::to_string(f)), 1e-3 * rho * exact) << f;
}

namespace {

/// A lamp (0.5 × 0.5, facing +x) inside a black box (the +x wall left out if `open`), and a
/// dim receiving box 3 away along +x.
Scene lanternScene(bool open) {
    Scene scene;
    const uint32_t lamp = addMaterial(scene, "lamp", Rgb(0), Rgb(1 / kPi));
    const uint32_t black = addMaterial(scene, "black", Rgb(0));
    const uint32_t dim = addMaterial(scene, "dim", Rgb(0.01));
    addQuad(scene, "lamp", lamp, {0, 0.25, 0.25}, {0, 0.75, 0.25}, {0, 0.75, 0.75}, {0, 0.25, 0.75});
    addBox(scene, "box", black, {-0.5, 0, 0}, {0.5, 1, 1}, false);
    if (open) scene.objects.erase(scene.objects.begin() + long(objectIndex(scene, "box_5")));  // the +x wall
    addBox(scene, "receiver", dim, {3.5, 0, 0}, {4.5, 1, 1}, false);
    return scene;
}

double lanternLight(bool open, Clustering clustering) {
    const Scene scene = lanternScene(open);
    SolverOptions opt;
    opt.clustering = clustering;
    opt.epsilon = 0.05;  // keeps the link between the lantern's cluster and the receiver's
    opt.rays = 64;
    Solver solver(scene, opt);
    solver.solve();
    if (clustering != Clustering::None) {
        EXPECT_GT(solver.stats().clusterLinks, 0u);
    }
    return radiosityOf(scene, solver.solution(), "receiver_4");  // x = lo, facing the lantern
}

}  // namespace

TEST(Solver, ClusterSourceIsShadowedByItsOwnSurfaces) {
    // A cluster's I(ω) sums all its members, so a link from it must test the rays from its
    // members through the rest of the cluster: a lamp shut inside a black box lights
    // nothing. (Testing only the part of each ray outside the source cluster's bounds, as
    // paper 3.2 leaves intra-cluster visibility, let the lamp's light through the walls.)
    EXPECT_EQ(lanternLight(false, Clustering::Directional), 0.0);
    // Opened toward the receiver, the cluster link carries what the element links without
    // clustering do: 10% covers the point-to-point (disk-form) estimate at this distance
    // (3 sizes of the lantern) and 64 rays' noise.
    const double clustered = lanternLight(true, Clustering::Directional), exact = lanternLight(true, Clustering::None);
    EXPECT_GT(exact, 0.0);
    EXPECT_NEAR(clustered, exact, 0.10 * exact);
}

namespace {

/// The Cornell box's floor (ρ = 0.5, one polygon) under its lamp, with the two blocks black
/// and no walls: the floor's radiosity is half its direct irradiance, and the blocks' shadows
/// make many of its links partially visible.
Scene penumbraScene() {
    Scene scene;
    const uint32_t lamp = addMaterial(scene, "lamp", Rgb(0), Rgb(1 / kPi));
    const uint32_t grey = addMaterial(scene, "grey", Rgb(0.5));
    const uint32_t black = addMaterial(scene, "black", Rgb(0));
    addQuad(scene, "floor", grey, {0, 0, 0}, {5.5, 0, 0}, {5.5, 5.6, 0}, {0, 5.6, 0});
    addQuad(scene, "emitter", lamp, {2.13, 2.27, 5.48}, {2.13, 3.32, 5.48}, {3.43, 3.32, 5.48}, {3.43, 2.27, 5.48});
    addBox(scene, "short_block", black, {1.3, 0.65, 0}, {2.9, 2.25, 1.65}, false);
    addBox(scene, "tall_block", black, {2.65, 2.4, 0}, {4.25, 4.0, 3.3}, false);
    return scene;
}

double floorRadiosity(const Scene& scene, int rays, uint64_t seed) {
    SolverOptions opt;
    opt.rays = rays;
    opt.seed = seed;
    Solver solver(scene, opt);
    solver.solve();
    return radiosityOf(scene, solver.solution(), "floor");
}

}  // namespace

TEST(Solver, FewVisibilityRaysGiveTheSameMeanAsMany) {
    // A link's transfer is an unbiased estimate whatever its number of rays, so the mean
    // over seeds of a 4-ray solve must match a 1024-ray solve. When the oracle decided on
    // the link's own estimate, links whose rays happened to be blocked more were kept and
    // the others refined away: this floor came out 3.9% dark at 4 rays.
    const Scene scene = penumbraScene();
    constexpr int kSeeds = 64;
    double sum = 0, sum2 = 0;
    for (int k = 0; k < kSeeds; ++k) {
        const double b = floorRadiosity(scene, 4, 1000 + uint64_t(k));
        sum += b;
        sum2 += b * b;
    }
    const double mean = sum / kSeeds;
    const double sigma = std::sqrt(std::max(0.0, sum2 / kSeeds - mean * mean) * kSeeds / (kSeeds - 1));
    const double reference = floorRadiosity(scene, 1024, 7);
    // 3σ of the difference: the 4-ray mean's standard error σ/√64, and the 1024-ray solve's
    // own noise, at most σ/16 (stratified noise falls at least as 1/√rays). A floor of 0.2%
    // of the mean stands in for σ if the seeds happen to agree closely. (Measured: σ is 3.6%
    // of the mean, the tolerance 2.0%, the difference 0.3%; with the old oracle 3.9%.)
    const double tolerance = 3 * std::max(sigma, 0.002 * mean) * (1 / std::sqrt(double(kSeeds)) + 1.0 / 16);
    EXPECT_NEAR(mean, reference, tolerance) << "4-ray mean " << mean << " sigma " << sigma << ", 1024 rays " << reference;
}

TEST(Solver, ExactLinkWeighsVisibilityByTheKernel) {
    // A tiny receiver under a 4×4 emitter at height 1, with a black 1×1 blocker at height 0.5
    // hiding the emitter's central 2×2 from it: the irradiance is the form factor to the
    // emitter less the one to the hidden square, F(4×4) − F(2×2) = 0.831 − 0.554. The hidden
    // quarter of the emitter's area carries two thirds of the form factor, so weighing the
    // visible fraction by area would give 0.75·F(4×4), 2.25× too much.
    Scene scene;
    const uint32_t lamp = addMaterial(scene, "lamp", Rgb(0), Rgb(1 / kPi));
    const uint32_t white = addMaterial(scene, "white", Rgb(1));
    const uint32_t black = addMaterial(scene, "black", Rgb(0));
    const double h = 0.005;
    addQuad(scene, "receiver", white, {-h, -h, 0}, {h, -h, 0}, {h, h, 0}, {-h, h, 0});
    addQuad(scene, "emitter", lamp, {-2, -2, 1}, {-2, 2, 1}, {2, 2, 1}, {2, -2, 1});
    addQuad(scene, "blocker", black, {-0.5, -0.5, 0.5}, {0.5, -0.5, 0.5}, {0.5, 0.5, 0.5}, {-0.5, 0.5, 0.5});
    const Vec3 full[4] = {{-2, -2, 1}, {-2, 2, 1}, {2, 2, 1}, {2, -2, 1}};
    const Vec3 hidden[4] = {{-1, -1, 1}, {-1, 1, 1}, {1, 1, 1}, {1, -1, 1}};
    const double exact = pointToPolygonFormFactor({0, 0, 0}, {0, 0, 1}, full, 4) - pointToPolygonFormFactor({0, 0, 0}, {0, 0, 1}, hidden, 4);
    for (uint64_t seed : {1u, 2u, 3u}) {
        SolverOptions opt;
        opt.rays = 1024;
        opt.seed = seed;
        opt.closureNormalisation = false;
        Solver solver(scene, opt);
        solver.solve();
        const double e = radiosityOf(scene, solver.solution(), "receiver");
        // The kernel-weighted fraction over 1024 stratified pairs (weights in the disk form
        // of a 1/1024 source cell, within 0.5% of the point kernel here): over 16 seeds
        // the mean is 0.15% high and σ 0.5%, so 2% is 4σ, and far from the area-weighted 2.25×.
        EXPECT_NEAR(e, exact, 0.02 * exact) << "seed " << seed;
    }
}
