// Subdivision objects in the solver: the refinement levels are the element tree.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "dirclust/io/scene_io.h"
#include "dirclust/solver.h"

using namespace dirclust;
namespace fs = std::filesystem;

namespace {

fs::path writeCubeCage(const std::string& name) {
    const fs::path dir = fs::temp_directory_path() / ("dirclust-subdiv-solve-" + name);
    fs::create_directories(dir);
    std::ofstream obj(dir / "cage.obj");
    obj << "v -0.5 -0.5 -0.5\nv 0.5 -0.5 -0.5\nv 0.5 0.5 -0.5\nv -0.5 0.5 -0.5\n"
           "v -0.5 -0.5 0.5\nv 0.5 -0.5 0.5\nv 0.5 0.5 0.5\nv -0.5 0.5 0.5\n"
           "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 4 8 7 3\nf 1 5 8 4\nf 2 3 7 6\n";
    return dir;
}

Scene sceneWithBlob(const fs::path& dir, const std::string& materials, const std::string& extra) {
    const std::string text = R"({"format": "dirclust-scene/1", "materials": {)" + materials + R"(},
      "objects": [
        {"name": "room", "material": "wall", "box": {"min": [-2, -2, -2], "max": [2, 2, 2], "inward": true}},
        {"name": "blob", "material": "blob", "subdivision": {"mesh": "cage.obj", "level": 3}})" +
                             extra + "]}";
    return io::parseSceneJson(text, dir / "scene.json");
}

double objectRadiosity(const Scene& scene, const Solution& sol, const std::string& name) {
    for (size_t o = 0; o < scene.objects.size(); ++o)
        if (scene.objects[o].name == name) {
            double b = 0, a = 0;
            for (size_t p = 0; p < sol.polygonArea[o].size(); ++p) {
                b += sol.polygonRadiosity[o][p].g * sol.polygonArea[o][p];
                a += sol.polygonArea[o][p];
            }
            return b / a;
        }
    return -1;
}

}  // namespace

TEST(SubdivisionSolve, FurnaceIsUniformAroundASubdividedBlob) {
    // Everything emits Le = 1/π and reflects ρ = 0.5 in a closed room: B = πLe/(1−ρ) = 2 on
    // the room and on the curved limit surface alike (0.5% as for the flat furnace).
    const fs::path dir = writeCubeCage("furnace");
    const Scene scene = sceneWithBlob(dir,
                                      R"("wall": {"reflectance": [0.5,0.5,0.5], "emission": [0.3183098861837907,0.3183098861837907,0.3183098861837907]},
                                         "blob": {"reflectance": [0.5,0.5,0.5], "emission": [0.3183098861837907,0.3183098861837907,0.3183098861837907]})",
                                      "");
    SolverOptions opt;
    Solver solver(scene, opt);
    solver.solve();
    const Solution sol = solver.solution();
    for (const char* name : {"room", "blob"}) EXPECT_NEAR(objectRadiosity(scene, sol, name), 2.0, 0.01) << name;
}
