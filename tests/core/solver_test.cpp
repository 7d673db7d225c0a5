// Closed-form checks of the solver: form factors, the furnace, energy balance, scale
// invariance and determinism.
#include <gtest/gtest.h>

#include <cmath>

#include "dirclust/form_factor.h"
#include "dirclust/solver.h"
#include "test_scenes.h"

using namespace dirclust;
using namespace dirclust::test;

namespace {

double objectRadiosity(const Scene& scene, const Solution& sol, const std::string& name, int ch = 0) {
    for (size_t o = 0; o < scene.objects.size(); ++o) {
        if (scene.objects[o].name != name) continue;
        double b = 0, a = 0;
        for (size_t p = 0; p < sol.polygonRadiosity[o].size(); ++p) {
            b += sol.polygonRadiosity[o][p][ch] * sol.polygonArea[o][p];
            a += sol.polygonArea[o][p];
        }
        return b / a;
    }
    ADD_FAILURE() << "no object " << name;
    return 0;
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
        EXPECT_NEAR(objectRadiosity(scene, sol, "room_" + std::to_string(f)), expected, 0.005 * expected) << f;
    std::printf("links %llu iterations %d residual %g\n", (unsigned long long)solver.stats().links,
                solver.stats().iterations, solver.stats().residual);
}
