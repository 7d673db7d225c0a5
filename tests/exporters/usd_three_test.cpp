// writeUsda against an independent reader: three.js's USDLoader under Node
// (tests/usd_three/check_usda.mjs) must load what dirclust writes and find every mesh with
// the vertex count and bounds written. three.js triangulates polygons as fans and
// de-indexes them, so a mesh of polygons with n_i vertices has 3 * sum(n_i - 2) vertices;
// subdivision objects are written as their cage, which three.js shows unrefined.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <array>
#include <optional>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "dirclust/io/subdivision.h"
#include "dirclust/io/usd.h"
#include "dirclust/io/usd_writer.h"
#include "support/files.h"
#include "support/temp_dir.h"

namespace dirclust::io {
namespace {

namespace fs = std::filesystem;

const fs::path kCheckDir = fs::path(DIRCLUST_SOURCE_DIR) / "tests" / "usd_three";

struct Expected {
    std::string name;
    size_t vertices;
    Vec3 lo, hi;
    std::optional<Rgb> color;  ///< diffuse of a Lambertian material
};

Scene sceneAndExpectations(std::vector<Expected>& expected) {
    Scene s;
    s.metersPerUnit = 1;
    Material white;
    white.name = "white";
    white.diffuse = {0.73, 0.71, 0.69};
    Material red;
    red.name = "red";
    red.diffuse = {0.63, 0.065, 0.05};
    s.materials = {white, red};

    Object floor;
    floor.name = "floor";
    floor.positions = {{0, 0, 0}, {0, 0, 5.6}, {5.6, 0, 5.6}, {5.6, 0, 0}};
    appendPolygon(floor, {0, 1, 2, 3}, 0);
    floor.polygonCount = 1;
    s.objects.push_back(floor);
    expected.push_back({"floor", 6, {0, 0, 0}, {5.6, 0, 5.6}, white.diffuse});

    const std::vector<std::vector<uint32_t>> quads = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                                                      {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    Object box;
    box.name = "tall box";  // written as tall_box
    box.material = 1;
    for (int i = 0; i < 8; ++i)
        box.positions.push_back({(i & 1) ? 2.0 : 1.0, (i & 2) ? 3.3 : 0.0, (i & 4) ? 2.0 : 1.0});
    for (uint32_t q = 0; q < quads.size(); ++q) appendPolygon(box, quads[q], q);
    box.polygonCount = 6;
    s.objects.push_back(box);
    expected.push_back({"tall_box", 36, {1, 0, 1}, {2, 3.3, 2}, red.diffuse});

    Object hexagon;
    hexagon.name = "hexagon";
    for (int i = 0; i < 6; ++i) {
        const double a = 2 * kPi * i / 6;
        hexagon.positions.push_back({3 + std::cos(a), 2, 3 - std::sin(a)});
    }
    appendPolygon(hexagon, {0, 1, 2, 3, 4, 5}, 0);
    hexagon.polygonCount = 1;
    s.objects.push_back(hexagon);
    expected.push_back({"hexagon", 12, {2, 2, 3 - std::sin(kPi / 3)}, {4, 2, 3 + std::sin(kPi / 3)},
                        white.diffuse});

    Object blob;
    blob.name = "blob";
    SubdivisionSource src;
    src.scheme = "catmull-clark";
    src.level = 3;
    for (int i = 0; i < 8; ++i)
        src.cagePositions.push_back({(i & 1) ? 4.5 : 3.5, (i & 2) ? 1.0 : 0.0, (i & 4) ? 1.0 : 0.0});
    src.cageFaces = quads;
    src.creases = {{4, 5, 2}};
    blob.subdivision = src;
    refineSubdivision(blob, "blob");
    s.objects.push_back(blob);
    expected.push_back({"blob", 36, {3.5, 0, 0}, {4.5, 1, 1}, white.diffuse});

    Camera camera;
    camera.eye = {2.78, 2.73, -8};
    camera.target = {2.78, 2.73, 0};
    s.camera = camera;
    return s;
}

bool nodeAvailable() { return std::system("node --version > /dev/null 2>&1") == 0; }

TEST(UsdThree, ThreeJsLoadsWhatWriteUsdaWrites) {
    if (!fs::exists(kCheckDir / "node_modules" / "three" / "examples" / "jsm" / "loaders" / "USDLoader.js"))
        GTEST_SKIP() << "three.js is not installed in " << (kCheckDir / "node_modules").string()
                     << ": run scripts/test.sh (it runs npm ci --prefix tests/usd_three)";
    if (!nodeAvailable()) GTEST_SKIP() << "node is not on PATH: run scripts/test.sh on a machine with Node.js";

    std::vector<Expected> expected;
    const Scene scene = sceneAndExpectations(expected);
    const test::TempDir dir("usd_three");
    const fs::path usda = dir.write("scene.usda", writeUsda(scene));
    const fs::path errors = dir / "stderr.txt";

    const std::string command = "node \"" + (kCheckDir / "check_usda.mjs").string() + "\" \"" +
                                usda.string() + "\" 2> \"" + errors.string() + "\"";
    const test::CommandResult run = test::runShell(command);
    ASSERT_EQ(run.status, 0) << command << "\n" << test::readFile(errors);
    const std::string& output = run.output;

    const nlohmann::json result = nlohmann::json::parse(output);
    const auto& meshes = result.at("meshes");
    ASSERT_EQ(meshes.size(), expected.size()) << output;
    for (size_t i = 0; i < expected.size(); ++i) {
        const auto& m = meshes[i];
        const Expected& e = expected[i];
        EXPECT_EQ(m.at("name").get<std::string>(), e.name);
        EXPECT_EQ(m.at("vertices").get<size_t>(), e.vertices) << e.name;
        EXPECT_EQ(m.at("triangles").get<size_t>(), e.vertices / 3) << e.name;
        // Points are written as float: compare at float precision.
        for (int k = 0; k < 3; ++k) {
            EXPECT_NEAR(m.at("min")[size_t(k)].get<double>(), e.lo[k], 1e-6) << e.name << " min " << k;
            EXPECT_NEAR(m.at("max")[size_t(k)].get<double>(), e.hi[k], 1e-6) << e.name << " max " << k;
        }
        if (e.color && !m.at("color").is_null()) {
            for (int k = 0; k < 3; ++k)
                EXPECT_NEAR(m.at("color")[size_t(k)].get<double>(), (*e.color)[k], 1e-6) << e.name;
        }
    }
}

}  // namespace
}  // namespace dirclust::io
