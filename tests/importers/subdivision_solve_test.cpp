// Subdivision objects in the solver: the refinement levels are the element tree.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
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

Rgb objectRadiosityRgb(const Scene& scene, const Solution& sol, const std::string& name) {
    for (size_t o = 0; o < scene.objects.size(); ++o)
        if (scene.objects[o].name == name) {
            Rgb b;
            double a = 0;
            for (size_t p = 0; p < sol.polygonArea[o].size(); ++p) {
                b += sol.polygonRadiosity[o][p] * sol.polygonArea[o][p];
                a += sol.polygonArea[o][p];
            }
            return b / a;
        }
    return Rgb(-1.0);
}

double objectRadiosity(const Scene& scene, const Solution& sol, const std::string& name) {
    return objectRadiosityRgb(scene, sol, name).g;
}

/// The finest level of a refined subdivision object imported as a plain mesh, as the mesh
/// readers do (appendPolygon: each face its own input polygon, quads that are not planar
/// within 1e-3 of their size split in two), with no element tree.
Object flattened(const Object& subdivided) {
    Object flat;
    flat.name = subdivided.name;
    flat.material = subdivided.material;
    flat.positions = subdivided.positions;
    for (const Face& f : subdivided.levels.back().faces) {
        const std::vector<uint32_t> indices(f.v.begin(), f.v.begin() + f.count);
        appendPolygon(flat, indices, flat.polygonCount++);
    }
    return flat;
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

TEST(SubdivisionSolve, HierarchyMatchesTheFlatLimitMeshWithFewerElements) {
    // Issue 4: a level-4 Catmull-Clark blob (the creased cube of examples/subdivision, 0.3
    // above the floor) solved on its element tree gives the same per-object radiosity as
    // its level-4 limit mesh imported flat (1536 quads, each a root), with fewer elements at
    // the same ε.
    //
    // Coarse elements stand for their finest descendants (total area, area-weighted normal
    // and centre, sample points and closure probes on the finest faces). Without that, their
    // flat faces between limit points (19% less area, tilted normals, sample points inside
    // the surface, every closure probe hitting the object itself) put this blob 18% too
    // bright (0.6726; docs/subdivision.md).
    //
    // Links from a coarse curved element estimate its form factor from one finest face at a
    // time, weighted by A/a: where the receiver comes close (the floor under the blob) that
    // has a heavy tail, so such links are refined like close cluster links (the oracle's
    // tooClose rule, refine/oracle.cpp). Before, 1 random stream in 6 gave the floor 6% too
    // much light.
    //
    // Tolerance 1%, from what separates two correct solutions here:
    // - Monte Carlo noise: each link's transfer is a stratified 4-ray estimate, relative
    //   error about spread·4^(-3/4) (+ 0.5/√4 where partly visible); an object's average sums
    //   hundreds of links, and links onto coarse curved receivers carry a control variate
    //   (the unoccluded form factor integrated over the receiver without rays). Over seeds
    //   1-3 at ε = 3e-4 the blob spreads by 0.3% (hierarchy) and 0.8% (flat), the floor by
    //   0.5% and 0.6%.
    // - Discretisation at ε: from ε = 3e-4 to 1e-4 the means over those seeds move by 0.2%
    //   (blob) and 0.3% (floor) for the hierarchy, 0.1% and 0.4% flat. The default ε = 1e-3 is
    //   too coarse for the flat mesh to be a 1% reference (its blob is 1536 roots in
    //   clusters, whose links to the floor refine late).
    // Measured over seeds 1-3 (hierarchy / flat): blob 0.5737-0.5756 / 0.5751-0.5795, floor
    // 0.3251-0.3268 / 0.3260-0.3279, elements 1048-1132 / 2174-2186; the Monte Carlo
    // reference (`dirclust reference --samples 1048576`, tracing the limit mesh) is blob
    // 0.5773 ± 0.0002, floor 0.3273 ± 0.0002.
    const fs::path dir = fs::temp_directory_path() / "dirclust-subdiv-solve-flat";
    fs::create_directories(dir);
    {
        std::ofstream obj(dir / "cage.obj");
        obj << "v -0.5 0.0 -0.5\nv 0.5 0.0 -0.5\nv -0.5 1.0 -0.5\nv 0.5 1.0 -0.5\n"
               "v -0.5 0.0 0.5\nv 0.5 0.0 0.5\nv -0.5 1.0 0.5\nv 0.5 1.0 0.5\n"
               "f 1 3 4 2\nf 5 6 8 7\nf 1 2 6 5\nf 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n";
    }
    const Scene hierarchy = io::parseSceneJson(R"({"format": "dirclust-scene/1",
      "materials": {"floor": {"reflectance": [0.6, 0.6, 0.6]},
                    "clay": {"reflectance": [0.75, 0.45, 0.3]},
                    "lamp": {"reflectance": [0.5, 0.5, 0.5], "emission": [8, 8, 8]}},
      "objects": [
        {"name": "floor", "material": "floor", "quad": [[-3, 0, -3], [-3, 0, 3], [3, 0, 3], [3, 0, -3]]},
        {"name": "blob", "material": "clay",
         "subdivision": {"mesh": "cage.obj", "scheme": "catmull-clark", "level": 4,
                         "creases": [[2, 3, 4], [3, 7, 4], [7, 6, 4], [6, 2, 4]]},
         "transform": {"translate": [0, 0.3, 0]}},
        {"name": "lamp", "material": "lamp",
         "quad": [[-0.6, 2.5, -0.6], [0.6, 2.5, -0.6], [0.6, 2.5, 0.6], [-0.6, 2.5, 0.6]]}]})",
                                               dir / "scene.json");
    ASSERT_EQ(hierarchy.objects[1].levels.size(), 4u);
    Scene flat = hierarchy;
    flat.objects[1] = flattened(hierarchy.objects[1]);
    ASSERT_EQ(flat.objects[1].polygonCount, 1536u);

    SolverOptions opt;
    opt.epsilon = 3e-4;
    Solver a(hierarchy, opt), b(flat, opt);
    a.solve();
    b.solve();
    const Solution sa = a.solution(), sb = b.solution();
    for (const char* name : {"floor", "blob", "lamp"}) {
        const Rgb ba = objectRadiosityRgb(hierarchy, sa, name), bb = objectRadiosityRgb(flat, sb, name);
        for (int ch = 0; ch < 3; ++ch)
            EXPECT_NEAR(ba[ch] / bb[ch], 1.0, 0.01) << name << " channel " << ch << ": hierarchy " << ba[ch]
                                                    << ", flat " << bb[ch];
    }
    EXPECT_LT(a.stats().elements, b.stats().elements);
    std::printf("hierarchy: blob %.4f floor %.4f, %llu elements; flat: blob %.4f floor %.4f, %llu elements\n",
                objectRadiosity(hierarchy, sa, "blob"), objectRadiosity(hierarchy, sa, "floor"),
                (unsigned long long)a.stats().elements, objectRadiosity(flat, sb, "blob"),
                objectRadiosity(flat, sb, "floor"), (unsigned long long)b.stats().elements);
}
