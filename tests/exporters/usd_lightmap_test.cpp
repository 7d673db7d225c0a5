// scene.usda with lightmaps: vertexRadiance, writeUsda's extras,
// and three.js's USDLoader (an independent reader) loading what a solve writes.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>

#include "dirclust/error.h"
#include "dirclust/io/lightmap.h"
#include "dirclust/io/output_stage.h"
#include "dirclust/io/subdivision.h"
#include "dirclust/io/usd.h"
#include "dirclust/io/usd_writer.h"
#include "dirclust/io/vertex_radiance.h"
#include "dirclust/solver.h"
#include "solution_fixtures.h"

namespace dirclust::io {
namespace {

namespace fs = std::filesystem;

const fs::path kCheckDir = fs::path(DIRCLUST_SOURCE_DIR) / "tests" / "usd_three";

fs::path freshDir(const std::string& name) {
    const fs::path dir = fs::path(testing::TempDir()) / name;
    fs::remove_all(dir);
    fs::create_directories(dir);
    return dir;
}

std::string runNode(const std::string& script, const fs::path& usda, int& status) {
    const fs::path errors = usda.parent_path() / "node_stderr.txt";
    const std::string command = "node \"" + (kCheckDir / script).string() + "\" \"" + usda.string() + "\" 2> \"" +
                                errors.string() + "\"";
    FILE* pipe = popen(command.c_str(), "r");
    if (!pipe) {
        status = -1;
        return command;
    }
    std::string output;
    std::array<char, 4096> buffer{};
    for (size_t n; (n = fread(buffer.data(), 1, buffer.size(), pipe)) > 0;) output.append(buffer.data(), n);
    status = pclose(pipe);
    if (status != 0) {
        std::ifstream e(errors);
        output = command + "\n" + std::string((std::istreambuf_iterator<char>(e)), std::istreambuf_iterator<char>());
    }
    return output;
}

bool threeAvailable(std::string& why) {
    if (!fs::exists(kCheckDir / "node_modules" / "three" / "examples" / "jsm" / "loaders" / "USDLoader.js")) {
        why = "three.js is not installed in " + (kCheckDir / "node_modules").string() +
              ": run scripts/test.sh (it runs npm ci --prefix tests/usd_three)";
        return false;
    }
    if (std::system("node --version > /dev/null 2>&1") != 0) {
        why = "node is not on PATH";
        return false;
    }
    return true;
}

/// B at a point of the room fixture's left wall (linear, so reconstructed exactly).
Rgb leftWallRadiosity(const Vec3& p) { return Rgb{1.2 + 0.2 * p.y, 0.2 + 0.05 * p.z, 0.2}; }

TEST(VertexRadiance, LinearFieldGivesBOverPiAtEveryVertex) {
    const test::RoomScene room = test::makeRoom();
    const std::vector<std::vector<Rgb>> radiance = vertexRadiance(room.scene, room.solution);
    ASSERT_EQ(radiance.size(), room.scene.objects.size());
    uint32_t left = 0;
    while (room.scene.objects[left].name != "left wall") ++left;
    const Object& wall = room.scene.objects[left];
    ASSERT_EQ(radiance[left].size(), wall.positions.size());
    for (size_t v = 0; v < wall.positions.size(); ++v) {
        const Rgb expected = leftWallRadiosity(wall.positions[v]) / kPi;
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(radiance[left][v][c], expected[c], 1e-9) << "vertex " << v << " channel " << c;
    }
    // The lamp's leaf is uniform B = 5π: radiance 5.
    const uint32_t lamp = uint32_t(room.scene.objects.size() - 1);
    for (const Rgb& c : radiance[lamp]) EXPECT_NEAR(c.r, 5.0, 1e-9);
}

TEST(UsdLightmaps, WritesTextureNetworkStAndDisplayColor) {
    const test::RoomScene room = test::makeRoom();
    LightmapOptions options;
    options.layout = LightmapLayout::PerObject;
    std::vector<std::string> files;
    for (size_t o = 0; o < room.scene.objects.size(); ++o)
        files.push_back("lightmaps/" + lightmapFileStems(room.scene)[o] + ".exr");
    const UsdExtras extras =
        usdLightmapExtras(room.scene, room.solution, options, lightmapBindings(room.scene, options, files, {}));
    const std::string text = writeUsda(room.scene, &extras);
    for (const char* expected :
         {"def Scope \"Lightmaps\"", "uniform token info:id = \"UsdUVTexture\"",
          "asset inputs:file = @lightmaps/left_wall.exr@", "asset inputs:file = @lightmaps/right_wall.exr@",
          "token inputs:sourceColorSpace = \"raw\"", "uniform token info:id = \"UsdPrimvarReader_float2\"",
          "string inputs:varname = \"st1\"",
          "float2 inputs:st.connect = </World/Lightmaps/left_wall/PrimvarSt.outputs:result>",
          "color3f inputs:emissiveColor.connect = </World/Lightmaps/left_wall/Lightmap.outputs:rgb>",
          "rel material:binding = </World/Lightmaps/left_wall>",
          "custom rel dirclust:physicalMaterial = </World/Looks/red>", "texCoord2f[] primvars:st1 = ",
          "color3f[] primvars:displayColor = ", "interpolation = \"vertex\""})
        EXPECT_NE(text.find(expected), std::string::npos) << expected << "\n" << text.substr(0, 3000);
    // Without extras, nothing of this is written.
    const std::string plain = writeUsda(room.scene);
    EXPECT_EQ(plain.find("Lightmaps"), std::string::npos);
    EXPECT_EQ(plain.find("displayColor"), std::string::npos);
    // An object whose lightmap was not written binds its physical material.
    const UsdExtras some =
        usdLightmapExtras(room.scene, room.solution, options, lightmapBindings(room.scene, options, {files[0]}, {}));
    const std::string partial = writeUsda(room.scene, &some);
    EXPECT_NE(partial.find("rel material:binding = </World/Lightmaps/floor>"), std::string::npos);
    EXPECT_NE(partial.find("rel material:binding = </World/Looks/red>"), std::string::npos);
}

TEST(UsdLightmaps, ExtrasThatDoNotFitTheSceneAreErrors) {
    const test::RoomScene room = test::makeRoom();
    UsdExtras extras;
    extras.objects.resize(2);
    try {
        writeUsda(room.scene, &extras);
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_STREQ(e.what(), "writeUsda: extras for 2 objects, the scene has 6");
    }
    extras.objects.assign(room.scene.objects.size(), {});
    extras.objects[0].vertexColors.resize(1);
    try {
        writeUsda(room.scene, &extras);
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_STREQ(e.what(), "writeUsda: object \"floor\": 1 vertex colours for 4 positions");
    }
    extras.objects[0] = {};
    extras.objects[1].lightmapFile = "lightmaps/ceiling.exr";
    try {
        writeUsda(room.scene, &extras);
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_STREQ(e.what(), "writeUsda: object \"ceiling\": lightmap \"lightmaps/ceiling.exr\" without UVs");
    }
    extras.objects[1].faceUvs.resize(1);
    extras.objects[1].lightmapFile = "a@b.exr";
    try {
        writeUsda(room.scene, &extras);
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_STREQ(e.what(),
                     "writeUsda: object \"ceiling\": lightmap path \"a@b.exr\" cannot be written as a USD asset path");
    }
}

/// A cage whose pentagon is a fan of three level-0 triangles: lightmap UVs that differ
/// between the fan's triangles cannot be cage face-varying UVs, so no lightmap is bound.
TEST(UsdLightmaps, SubdivisionCageKeepsItsFacesWhenUvsDoNotFit) {
    Scene scene;
    test::addMaterial(scene, "white", {0.5, 0.5, 0.5});
    Object o;
    o.name = "tent";
    SubdivisionSource s;
    s.scheme = "catmull-clark";
    s.level = 1;
    s.cagePositions = {{0, 0, 0}, {1, 0, 0}, {1.5, 1, 0}, {0.5, 1.7, 0}, {-0.5, 1, 0}};
    s.cageFaces = {{0, 1, 2, 3, 4}};
    o.subdivision = s;
    refineSubdivision(o, "tent");
    scene.objects.push_back(o);
    ASSERT_EQ(scene.objects[0].faces.size(), 3u);
    UsdExtras extras;
    extras.objects.resize(1);
    extras.objects[0].lightmapFile = "lightmaps/tent.exr";
    for (int f = 0; f < 3; ++f)  // one chart per triangle: shared corners disagree
        extras.objects[0].faceUvs.push_back({Vec2{0.1 + 0.3 * f, 0.1}, Vec2{0.3 + 0.3 * f, 0.1}, Vec2{0.2 + 0.3 * f, 0.3}, Vec2{}});
    const std::string text = writeUsda(scene, &extras);
    EXPECT_NE(text.find("the lightmap UVs do not fit the cage faces"), std::string::npos) << text;
    EXPECT_EQ(text.find("texCoord2f[] primvars:st"), std::string::npos) << text;
    EXPECT_NE(text.find("rel material:binding = </World/Looks/white>"), std::string::npos) << text;
    // Agreeing UVs (one planar chart) are written on the cage.
    for (int f = 0; f < 3; ++f) {
        const Face& face = scene.objects[0].faces[size_t(f)];
        for (int k = 0; k < 3; ++k) {
            const Vec3& p = s.cagePositions[face.v[k]];
            extras.objects[0].faceUvs[size_t(f)][k] = {0.2 + 0.3 * p.x, 0.1 + 0.4 * p.y};
        }
    }
    const std::string fitted = writeUsda(scene, &extras);
    EXPECT_NE(fitted.find("int[] primvars:st1:indices = [0, 1, 2, 3, 4]"), std::string::npos) << fitted;
    EXPECT_NE(fitted.find("rel material:binding = </World/Lightmaps/tent>"), std::string::npos) << fitted;
}

/// A small scene through the solver, lightmaps and scene.usda as solve writes them, then
/// three.js: every mesh is found with UVs and its lightmap's path, which exists.
TEST(UsdLightmaps, ThreeJsFindsEveryLightmapOfASolvedScene) {
    std::string why;
    if (!threeAvailable(why)) GTEST_SKIP() << why;

    Scene scene;
    const uint32_t white = test::addMaterial(scene, "white", {0.7, 0.7, 0.7});
    const uint32_t lamp = test::addMaterial(scene, "lamp", {0.5, 0.5, 0.5}, {4, 4, 4});
    test::addQuads(scene, "floor", white, {{Vec3{-2, 0, -2}, Vec3{-2, 0, 2}, Vec3{2, 0, 2}, Vec3{2, 0, -2}}});
    test::addQuads(scene, "lamp", lamp, {{Vec3{-0.5, 3, -0.5}, Vec3{0.5, 3, -0.5}, Vec3{0.5, 3, 0.5}, Vec3{-0.5, 3, 0.5}}});
    Object blob;
    blob.name = "blob";
    blob.material = white;
    SubdivisionSource s;
    s.scheme = "catmull-clark";
    s.level = 2;
    for (int i = 0; i < 8; ++i)
        s.cagePositions.push_back({(i & 1) ? 0.5 : -0.5, (i & 2) ? 1.2 : 0.2, (i & 4) ? 0.5 : -0.5});
    s.cageFaces = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    blob.subdivision = s;
    refineSubdivision(blob, "blob");
    scene.objects.push_back(blob);

    SolverOptions solverOptions;
    solverOptions.epsilon = 2e-2;
    Solver solver(scene, solverOptions);
    solver.solve();
    const Solution solution = solver.solution();

    const fs::path dir = freshDir("dirclust_usd_lightmaps");
    // The default layout: one atlas page shared by the three meshes, read through st1.
    LightmapOptions options;
    options.targetTexels = 20000;
    options.preview = false;
    OutputStage stage(dir);
    LightmapStats stats;
    const std::vector<std::string> lightmaps = writeLightmaps(stage, scene, solution, options, nullptr, nullptr, &stats);
    const UsdExtras extras =
        usdLightmapExtras(scene, solution, options, lightmapBindings(scene, options, lightmaps, stats.layout));
    stage.writeText("scene.usda", writeUsda(scene, &extras));
    stage.commit();
    ASSERT_EQ(lightmaps, (std::vector<std::string>{"lightmaps/atlas0.exr", "lightmaps/atlas.json"}));

    int status = 0;
    const std::string output = runNode("check_lightmaps.mjs", dir / "scene.usda", status);
    ASSERT_EQ(status, 0) << output;
    const nlohmann::json result = nlohmann::json::parse(output);
    const std::map<std::string, std::pair<size_t, size_t>> expected = {
        // name: (three.js vertices = 3 × triangles, USD points)
        {"floor", {6, 4}}, {"lamp", {6, 4}}, {"blob", {36, 8}}};
    ASSERT_EQ(result.at("meshes").size(), expected.size()) << output;
    for (const auto& m : result.at("meshes")) {
        const std::string name = m.at("name");
        ASSERT_TRUE(expected.count(name)) << name;
        EXPECT_EQ(m.at("vertices").get<size_t>(), expected.at(name).first) << name;
        ASSERT_FALSE(m.at("uvs1").is_null()) << name << ": no uv1 attribute (primvars:st1)";
        EXPECT_EQ(m.at("uvs1").get<size_t>(), m.at("vertices").get<size_t>()) << name;
        ASSERT_FALSE(m.at("emissiveMap").is_null()) << name << ": no lightmap texture";
        EXPECT_EQ(m.at("emissiveChannel"), 1) << name << ": the lightmap must read uv1";
        const fs::path texture = m.at("emissiveMap").get<std::string>();
        EXPECT_EQ(texture.lexically_normal(), (dir / "lightmaps" / "atlas0.exr").lexically_normal()) << name;
        EXPECT_TRUE(fs::exists(texture)) << texture;
        EXPECT_TRUE(m.at("map").is_null()) << name << ": the lightmap is emission, not albedo";
    }
    ASSERT_EQ(result.at("prims").size(), expected.size()) << output;
    for (const auto& p : result.at("prims")) {
        const std::string name = fs::path(p.at("path").get<std::string>()).filename();
        ASSERT_TRUE(expected.count(name)) << name;
        EXPECT_EQ(p.at("points").get<size_t>(), expected.at(name).second) << name;
        EXPECT_EQ(p.at("displayColors").get<size_t>(), expected.at(name).second) << name;
    }
}

}  // namespace
}  // namespace dirclust::io
