// With the file-format libraries: embed_files SCENE FACES_CSV reads a scene file
// (dirclust::importers), solves it with the solver settings it carries, writes faces.csv
// (dirclust::exporters), and prints the relative RMS error of a solve ten times coarser
// against it (dirclust::validate). Exit status 1 on an error, with the message.
#include <cstdio>
#include <fstream>
#include <string>

#include "dirclust/dirclust.h"
#include "dirclust/io/faces_csv.h"
#include "dirclust/io/scene_io.h"
#include "dirclust/validate/compare.h"

namespace {

std::string solveToCsv(const dirclust::Scene& scene, double epsilonFactor) {
    using namespace dirclust;
    SolverOptions options;
    applySceneSettings(scene.solver, options);
    options.epsilon *= epsilonFactor;
    Solver solver(scene, options);
    solver.solve();
    const Solution s = solver.solution();
    return io::formatFacesCsv(scene, s.polygonRadiosity, s.polygonArea, nullptr);
}

}  // namespace

int main(int argc, char** argv) {
    using namespace dirclust;
    if (argc != 3) {
        std::fprintf(stderr, "usage: embed_files SCENE FACES_CSV\n");
        return 1;
    }
    try {
        const Scene scene = io::loadScene(argv[1]);
        const std::string fine = solveToCsv(scene, 1), coarse = solveToCsv(scene, 10);
        std::ofstream(argv[2], std::ios::binary) << fine;
        const validate::CompareResult r = validate::compareFaces(io::parseFacesCsv(coarse, "coarse"),
                                                                 io::parseFacesCsv(fine, argv[2]), "coarse", argv[2]);
        std::printf("%s: %zu faces; a solve at 10x the refinement threshold is %.3g%% off (relative RMS)\n", argv[1],
                    r.faces, 100 * r.relativeRms);
    } catch (const Error& e) {
        std::fprintf(stderr, "embed_files: %s\n", e.what());
        return 1;
    }
    return 0;
}
