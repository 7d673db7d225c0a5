// Embedding dirclust: a scene built in code, solved, and its radiosity read back.
//
// Two parallel unit squares one unit apart, face to face. The upper one emits (radiance
// 1/π, so its exitance is B_e = 1) and reflects nothing; the lower one reflects everything
// (ρ = 1). Nothing else is in the scene, so no light returns to the emitter and the
// receiver's area-averaged radiosity is ρ F B_e = F, the form factor between the squares,
// which has a closed form. The program prints both and exits 1 when they differ by more
// than 1%.
#include <cmath>
#include <cstdio>
#include <string>

#include "dirclust/dirclust.h"

namespace {

/// Form factor between two directly opposed parallel a × b rectangles at distance c
/// (Howell's catalogue, configuration C-11).
double parallelRectangles(double a, double b, double c) {
    const double x = a / c, y = b / c;
    const double x1 = std::sqrt(1 + x * x), y1 = std::sqrt(1 + y * y);
    return 2 / (dirclust::kPi * x * y) *
           (std::log(x1 * y1 / std::sqrt(1 + x * x + y * y)) + x * y1 * std::atan(x / y1) +
            y * x1 * std::atan(y / x1) - x * std::atan(x) - y * std::atan(y));
}

}  // namespace

int main() {
    using namespace dirclust;
    setLogSink([](LogLevel level, const std::string& message) {  // the library never prints
        if (level == LogLevel::Warning || level == LogLevel::Error) std::fprintf(stderr, "%s\n", message.c_str());
    });

    Scene scene;
    const uint32_t lamp = addMaterial(scene, "lamp", Rgb(0), Rgb(1 / kPi));
    const uint32_t white = addMaterial(scene, "white", Rgb(1));
    // A quad's front is given by the right-hand rule: the receiver faces +z, the lamp −z.
    addQuad(scene, "receiver", white, {0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0});
    addQuad(scene, "lamp", lamp, {0, 0, 1}, {0, 1, 1}, {1, 1, 1}, {1, 0, 1});

    SolverOptions options;
    options.epsilon = 1e-4;  // refine links down to 1e-4 of the emitted power
    Solver solver(scene, options);
    solver.solve();
    const Solution solution = solver.solution();

    // Radiosity per input polygon: solution.polygonRadiosity[object][polygon], with areas in
    // solution.polygonArea; the receiver is one polygon of object 0.
    const Rgb b = solution.polygonRadiosity[0][0];
    const double exact = parallelRectangles(1, 1, 1);
    const double relError = std::fabs(b.r - exact) / exact;
    const SolverStats& stats = solver.stats();
    std::printf("dirclust %s: %llu elements, %llu links, %d iterations\n", kVersion,
                (unsigned long long)stats.elements, (unsigned long long)stats.links, stats.iterations);
    std::printf("receiver radiosity B = (%.6f, %.6f, %.6f)\n", b.r, b.g, b.b);
    std::printf("closed-form form factor F = %.6f; relative error %.3g%% (tolerance 1%%)\n", exact, 100 * relError);
    if (!(relError <= 0.01)) {
        std::fprintf(stderr, "embed: the solved radiosity is more than 1%% off the closed form\n");
        return 1;
    }
    return 0;
}
