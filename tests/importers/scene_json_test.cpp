// The dirclust-scene/1 importer (docs/format.md): geometry, orientation, transforms, and the
// message of every refusal.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <stdexcept>
#include <string>

#include "dirclust/error.h"
#include "dirclust/io/scene_io.h"
#include "support/expect_error.h"
#include "support/temp_dir.h"

namespace dirclust::io {
namespace {

namespace fs = std::filesystem;

const fs::path kData = fs::path(DIRCLUST_TEST_DATA_DIR) / "importers";

using test::TempDir;

/// Parses `text` as if it were kData/scene.json (so "cube.obj" resolves to the test data).
Scene parse(const std::string& text) { return parseSceneJson(text, kData / "scene.json"); }

const char* const kMaterials = R"({"white": {"reflectance": [0.5, 0.5, 0.5]}, "lamp": {"emission": [1, 1, 1]}})";
const char* const kFloor = R"({"name": "floor", "material": "lamp", "quad": [[0,0,0],[0,0,1],[1,0,1],[1,0,0]]})";

/// A valid scene with `objects` (a JSON array body) and extra top-level members.
std::string sceneWith(const std::string& objects, const std::string& extra = "",
                      const std::string& materials = kMaterials) {
    return R"({"format": "dirclust-scene/1", "materials": )" + materials + R"(, "objects": [)" + objects + "]" +
           (extra.empty() ? "" : ", " + extra) + "}";
}

using test::expectError;
void expectParseError(const std::string& text, const std::string& substring) {
    SCOPED_TRACE(text);
    expectError([&] { parse(text); }, substring);
}

double area(const Object& o) {
    double a = 0;
    for (const Face& f : o.faces) a += faceArea(o, f);
    return a;
}

void expectVec(const Vec3& got, const Vec3& want, double tol, const std::string& what) {
    EXPECT_NEAR(got.x, want.x, tol) << what;
    EXPECT_NEAR(got.y, want.y, tol) << what;
    EXPECT_NEAR(got.z, want.z, tol) << what;
}

TEST(SceneJson, ParsesEveryInlineAndMeshGeometry) {
    const Scene scene = parse(R"({
      "format": "dirclust-scene/1", "unit": "cm",
      "camera": {"eye": [0,1,-5], "target": [0,1,0], "up": [0,1,0], "vfov_deg": 45, "resolution": [320, 240]},
      "materials": {
        "white": {"reflectance": [0.7, 0.6, 0.5], "two_sided": true},
        "lamp":  {"emission": [10, 10, 10]},
        "gloss": {"model": "phong", "diffuse": [0.1, 0.2, 0.3], "specular": [0.7, 0.6, 0.5], "exponent": 40}
      },
      "objects": [
        {"name": "floor", "material": "white", "quad": [[0,0,0],[0,0,2],[3,0,2],[3,0,0]]},
        {"name": "pentagon", "material": "gloss", "polygon": [[0,0,0],[2,0,0],[3,1,0],[1,2,0],[-1,1,0]]},
        {"name": "crate", "material": "white", "box": {"min": [1,0,1], "max": [2,3,4]}},
        {"name": "cube", "material": "lamp", "mesh": "cube.obj",
         "transform": {"scale": 2, "rotate_deg": [0, 90, 0], "translate": [10, 0, 0]}},
        {"material": "white", "quad": [[0,5,0],[1,5,0],[1,5,1],[0,5,1]]}
      ],
      "lights": [
        {"name": "bulb", "type": "point", "position": [0,5,0], "intensity": [1,2,3]},
        {"type": "spot", "position": [0,5,0], "intensity": [4,4,4], "direction": [0,-2,0], "cone_deg": 40, "falloff_deg": 10},
        {"name": "sky", "type": "sh", "position": [0,0,0], "coefficients": [[1,1,1],[0,0,0],[0.5,0.5,0.5],[0,0,0]]}
      ],
      "solver": {"clustering": "isotropic", "sh_order": 4, "epsilon": 0.01, "visibility": "extinction", "rays": 16}
    })");
    EXPECT_EQ(scene.unit, "cm");
    EXPECT_DOUBLE_EQ(scene.metersPerUnit, 0.01);
    EXPECT_TRUE(scene.warnings.empty()) << scene.warnings.front();
    EXPECT_EQ(scene.skippedDegenerateFaces, 0u);

    ASSERT_TRUE(scene.camera);
    EXPECT_EQ(scene.camera->width, 320);
    EXPECT_EQ(scene.camera->height, 240);
    EXPECT_DOUBLE_EQ(scene.camera->vfovDeg, 45);

    ASSERT_EQ(scene.materials.size(), 3u);  // in file order
    EXPECT_EQ(scene.materials[0].name, "white");
    EXPECT_EQ(scene.materials[0].diffuse.g, 0.6);
    EXPECT_TRUE(scene.materials[0].twoSided);
    EXPECT_TRUE(scene.materials[1].isEmitter());
    EXPECT_EQ(scene.materials[1].diffuse.r, 0.5);  // default reflectance
    EXPECT_EQ(scene.materials[2].model, BrdfModel::Phong);
    EXPECT_EQ(scene.materials[2].specular.r, 0.7);
    EXPECT_EQ(scene.materials[2].exponent, 40);

    ASSERT_EQ(scene.objects.size(), 5u);
    const Object& floor = scene.objects[0];
    EXPECT_EQ(floor.material, 0u);
    EXPECT_EQ(floor.faces.size(), 1u);
    EXPECT_EQ(floor.polygonCount, 1u);
    EXPECT_DOUBLE_EQ(area(floor), 6);
    expectVec(faceNormal(floor, floor.faces[0]), {0, 1, 0}, 1e-15, "floor normal");

    const Object& pentagon = scene.objects[1];
    EXPECT_EQ(pentagon.material, 2u);
    EXPECT_EQ(pentagon.faces.size(), 3u);  // fanned into triangles
    EXPECT_EQ(pentagon.polygonCount, 1u);
    for (const Face& f : pentagon.faces) EXPECT_EQ(f.polygon, 0u);
    EXPECT_DOUBLE_EQ(area(pentagon), 5);

    const Object& crate = scene.objects[2];
    EXPECT_EQ(crate.faces.size(), 6u);
    EXPECT_EQ(crate.polygonCount, 6u);
    EXPECT_DOUBLE_EQ(area(crate), 2 * (1 * 3 + 1 * 3 + 3 * 3));

    const Object& cube = scene.objects[3];
    EXPECT_EQ(cube.faces.size(), 6u);
    EXPECT_EQ(cube.polygonCount, 6u);
    EXPECT_FALSE(cube.uvs.empty());
    EXPECT_NEAR(area(cube), 24, 1e-12);
    Vec3 lo{1e9, 1e9, 1e9}, hi{-1e9, -1e9, -1e9};
    for (const Vec3& p : cube.positions) {
        lo = vmin(lo, p);
        hi = vmax(hi, p);
    }
    expectVec(lo, {10, 0, -2}, 1e-12, "cube min");  // scaled, +x turned to -z, moved
    expectVec(hi, {12, 2, 0}, 1e-12, "cube max");
    // Polygon 5 of cube.obj faces +x; rotated 90 degrees about y it faces -z.
    ASSERT_EQ(cube.faces[5].polygon, 5u);
    expectVec(faceNormal(cube, cube.faces[5]), {0, 0, -1}, 1e-12, "cube face 5 normal");

    EXPECT_EQ(scene.objects[4].name, "object4");

    ASSERT_EQ(scene.lights.size(), 3u);
    EXPECT_EQ(scene.lights[0].type, LightType::Point);
    EXPECT_EQ(scene.lights[0].intensity.b, 3);
    EXPECT_EQ(scene.lights[1].name, "light1");
    EXPECT_EQ(scene.lights[1].type, LightType::Spot);
    expectVec(scene.lights[1].direction, {0, -1, 0}, 0, "spot direction");
    EXPECT_EQ(scene.lights[1].coneDeg, 40);
    EXPECT_EQ(scene.lights[1].falloffDeg, 10);
    EXPECT_EQ(scene.lights[2].type, LightType::ShDistribution);
    EXPECT_EQ(scene.lights[2].shCoefficients.size(), 4u);

    EXPECT_EQ(scene.solver.clustering, "isotropic");
    EXPECT_EQ(scene.solver.shOrder, 4);
    EXPECT_EQ(scene.solver.epsilon, 0.01);
    EXPECT_EQ(scene.solver.visibility, "extinction");
    EXPECT_EQ(scene.solver.rays, 16);
    EXPECT_EQ(scene.polygonCount(), 1u + 1 + 6 + 6 + 1);
}

TEST(SceneJson, TransformIsScaleThenRotateXYZThenTranslate) {
    // One quad per transform; corner 1 of each starts at (1,0,0), corner 3 at (0,1,0).
    const std::string quad = R"("quad": [[0,0,0],[1,0,0],[1,1,0],[0,1,0]])";
    const Scene scene = parse(sceneWith(
        std::string(kFloor) +
        R"(, {"name": "y90", "material": "white", "transform": {"rotate_deg": [0, 90, 0], "translate": [1, 2, 3]}, )" + quad +
        R"(}, {"name": "x90y90", "material": "white", "transform": {"rotate_deg": [90, 90, 0]}, )" + quad +
        R"(}, {"name": "scaled", "material": "white", "transform": {"scale": [2, 1, 1], "rotate_deg": [0, 0, 90]}, )" + quad + "}"));
    const Object& y90 = scene.objects[1];
    expectVec(y90.positions[1], Vec3{0, 0, -1} + Vec3{1, 2, 3}, 0, "+x about y by 90 -> -z, then translated");
    // Rotation about x first: +y -> +z, then about y: +z -> +x (y first would give +z).
    expectVec(scene.objects[2].positions[3], {1, 0, 0}, 0, "x then y");
    // Scale before rotation: (1,0,0) -> (2,0,0) -> about z by 90 -> (0,2,0).
    expectVec(scene.objects[3].positions[1], {0, 2, 0}, 0, "scale then rotate");
    expectVec(scene.objects[3].positions[3], {-1, 0, 0}, 0, "scale then rotate");
}

TEST(SceneJson, MirrorTransformKeepsTheFrontSide) {
    const Scene scene = parse(sceneWith(std::string(kFloor) +
        R"(, {"name": "m", "material": "white", "transform": {"scale": [-1, 1, 1]}, "quad": [[0,0,0],[1,0,0],[1,1,0],[0,1,0]]})"));
    const Object& m = scene.objects[1];
    expectVec(faceNormal(m, m.faces[0]), {0, 0, 1}, 1e-15, "mirrored quad still faces +z");
    EXPECT_DOUBLE_EQ(area(m), 1);
}

TEST(SceneJson, BoxFacesOutwardOrInward) {
    const Scene scene = parse(sceneWith(
        R"({"name": "out", "material": "lamp", "box": {"min": [-1, 0, 2], "max": [1, 1, 5]}},
           {"name": "room", "material": "white", "box": {"min": [-1, 0, 2], "max": [1, 1, 5], "inward": true}})"));
    const Vec3 centre{0, 0.5, 3.5};
    for (int k = 0; k < 2; ++k) {
        const Object& box = scene.objects[k];
        ASSERT_EQ(box.faces.size(), 6u);
        EXPECT_EQ(box.polygonCount, 6u);
        EXPECT_DOUBLE_EQ(area(box), 2 * (2 * 1 + 2 * 3 + 1 * 3));
        for (size_t f = 0; f < 6; ++f) {
            const double side = dot(faceNormal(box, box.faces[f]), faceCentroid(box, box.faces[f]) - centre);
            if (k == 0) EXPECT_GT(side, 0) << "outward box, face " << f;
            else EXPECT_LT(side, 0) << "room, face " << f;
        }
    }
}

TEST(SceneJson, PolygonOfFiveVerticesIsOnePolygonOfThreeTriangles) {
    const Scene scene = parse(sceneWith(
        R"({"name": "p", "material": "lamp", "polygon": [[0,0,0],[2,0,0],[3,1,0],[1,2,0],[-1,1,0]]})"));
    const Object& p = scene.objects[0];
    EXPECT_EQ(p.polygonCount, 1u);
    ASSERT_EQ(p.faces.size(), 3u);
    for (const Face& f : p.faces) {
        EXPECT_EQ(f.count, 3);
        EXPECT_EQ(f.polygon, 0u);
        expectVec(faceNormal(p, f), {0, 0, 1}, 1e-15, "pentagon triangle");
    }
}

TEST(SceneJson, LoadSceneResolvesFilesNextToTheScene) {
    TempDir dir;
    fs::create_directory(dir.path() / "meshes");
    fs::copy_file(kData / "cube.obj", dir.path() / "meshes" / "cube.obj");
    const fs::path file = dir.write("scene.json", sceneWith(R"({"name": "c", "material": "lamp", "mesh": "meshes/cube.obj"})"));
    const Scene scene = loadScene(file);
    EXPECT_EQ(scene.path, file.string());
    ASSERT_EQ(scene.objects.size(), 1u);
    EXPECT_EQ(scene.objects[0].faces.size(), 6u);
}

TEST(SceneJson, SubdivisionBlockIsParsedAndTransformed) {
    const Scene scene = parse(sceneWith(R"({"name": "blob", "material": "lamp", "transform": {"translate": [0, 5, 0]},
        "subdivision": {"mesh": "cube.obj", "scheme": "catmull-clark", "level": 1,
                        "creases": [[0, 1, 2.5]], "corners": [[6, 1]], "boundary": "edge-and-corner"}})"));
    const Object& blob = scene.objects[0];
    ASSERT_TRUE(blob.subdivision);
    const SubdivisionSource& s = *blob.subdivision;
    EXPECT_EQ(s.scheme, "catmull-clark");
    EXPECT_EQ(s.level, 1);
    EXPECT_EQ(s.boundary, "edge-and-corner");
    ASSERT_EQ(s.cagePositions.size(), 8u);
    expectVec(s.cagePositions[6], {1, 6, 1}, 0, "cage vertex 6 translated");
    EXPECT_EQ(s.cageFaces.size(), 6u);
    ASSERT_EQ(s.creases.size(), 1u);
    EXPECT_EQ(s.creases[0][2], 2.5);
    ASSERT_EQ(s.corners.size(), 1u);
    EXPECT_EQ(s.corners[0][0], 6);
    EXPECT_FALSE(blob.faces.empty());
}

// ---- warnings ---------------------------------------------------------------------

TEST(SceneJson, DegenerateFacesAreSkippedWithAWarning) {
    // The fan of this pentagon has one zero-area triangle (vertices 1 and 2 coincide).
    const Scene scene = parse(sceneWith(std::string(kFloor) +
        R"(, {"name": "sliver", "material": "white", "polygon": [[0,0,0],[1,0,0],[1,0,0],[1,1,0],[0,1,0]]})"));
    EXPECT_EQ(scene.skippedDegenerateFaces, 1u);
    ASSERT_EQ(scene.warnings.size(), 1u);
    EXPECT_NE(scene.warnings[0].find("scene.json: objects[1] (sliver): 1 degenerate face skipped"), std::string::npos)
        << scene.warnings[0];
    EXPECT_EQ(scene.objects[1].faces.size(), 2u);
    EXPECT_EQ(scene.objects[1].polygonCount, 1u);
}

TEST(SceneJson, NoEmitterIsOnlyAWarning) {
    const Scene scene = parse(sceneWith(R"({"material": "white", "quad": [[0,0,0],[0,0,1],[1,0,1],[1,0,0]]})"));
    ASSERT_EQ(scene.warnings.size(), 1u);
    EXPECT_NE(scene.warnings[0].find("scene.json: no emitters"), std::string::npos) << scene.warnings[0];
}

// ---- refusals ----------------------------------------------------------------------

TEST(SceneJson, MalformedJsonGivesLineAndColumn) {
    expectParseError("{\n  \"format\": \"dirclust-scene/1\",\n  \"objects\": [1,,2]\n}",
                     "scene.json: line 3, column 17: malformed JSON: syntax error");
    expectParseError("{\n  \"format\": \"dirclust-scene/1\"", "scene.json: line 2, column 31: malformed JSON");
    expectParseError("", "scene.json: line 1, column 1: malformed JSON");
    expectParseError("[1, 2]", "scene.json: expected a JSON object at the top level, got [1,2]");
}

TEST(SceneJson, NumberBeyondDoubleIsRefused) {
    expectParseError(sceneWith(R"({"material": "lamp", "quad": [[0,0,0],[0,0,1],[1e400,0,1],[1,0,0]]})"),
                     "scene.json: line 1, column ");
    expectParseError(sceneWith(R"({"material": "lamp", "quad": [[0,0,0],[0,0,1],[1e400,0,1],[1,0,0]]})"),
                     "number 1e400 is out of range (not a finite double)");
    // Finite in the file, infinite after the transform.
    expectParseError(sceneWith(R"({"name": "far", "material": "lamp", "transform": {"scale": 1e300},
                                   "quad": [[0,0,0],[0,0,1e10],[1,0,1],[1,0,0]]})"),
                     "scene.json: objects[0] (far): the transform makes vertex 1 non-finite");
}

TEST(SceneJson, UnknownKeysNameTheirPath) {
    expectParseError(sceneWith(std::string(kFloor) + R"(, {"material": "white", "quad": [[0,0,0],[0,0,1],[1,0,1],[1,0,0]]},
                                                  {"material": "white", "trnsform": {}, "quad": []})"),
                     "scene.json: objects[2].trnsform: unknown key");
    expectParseError(sceneWith(kFloor, R"("camra": {})"), "scene.json: camra: unknown key");
    expectParseError(sceneWith(kFloor, "", R"({"lamp": {"emission": [1,1,1], "colour": [1,0,0]}})"),
                     "scene.json: materials.lamp.colour: unknown key");
    expectParseError(sceneWith(R"({"material": "lamp", "box": {"min": [0,0,0], "max": [1,1,1], "inwards": true}})"),
                     "scene.json: objects[0].box.inwards: unknown key");
    expectParseError(sceneWith(kFloor, R"("solver": {"epsilon": 0.1, "order": 2})"), "scene.json: solver.order: unknown key");
}

TEST(SceneJson, DuplicateKeysAreRefused) {
    expectParseError(sceneWith(kFloor, "", R"({"lamp": {"emission": [1,1,1]}, "lamp": {"emission": [2,2,2]}})"),
                     "scene.json: materials.lamp: duplicate key");
    expectParseError(sceneWith(std::string(kFloor) + R"(, {"material": "lamp", "material": "white", "quad": []})"),
                     "scene.json: objects[1].material: duplicate key");
}

TEST(SceneJson, WrongTypesNameKeyAndValue) {
    expectParseError(sceneWith(kFloor, "", R"({"lamp": {"emission": [1,1,1]}, "white": {"reflectance": "red"}})"),
                     "scene.json: materials.white.reflectance: expected an array of 3 numbers, got \"red\"");
    expectParseError(sceneWith(R"({"material": "lamp", "quad": [[0,0,0],[0,0,1],[1,0,1]]})"),
                     "scene.json: objects[0].quad: expected an array of 4 points [x,y,z], got [[0,0,0],[0,0,1],[1,0,1]]");
    expectParseError(sceneWith(R"({"material": "lamp", "polygon": [[0,0,0],[0,0,"1"],[1,0,1]]})"),
                     "scene.json: objects[0].polygon[1]: expected an array of 3 numbers, got [0,0,\"1\"]");
    expectParseError(sceneWith(kFloor, R"("camera": {"resolution": [64.5, 64]})"),
                     "scene.json: camera.resolution[0]: expected an integer, got 64.5");
    expectParseError(sceneWith(R"({"material": 3, "quad": []})"), "scene.json: objects[0].material: expected a string, got 3");
    expectParseError(sceneWith(kFloor, R"("objects2": 1)"), "scene.json: objects2: unknown key");
    expectParseError(sceneWith(kFloor, R"("lights": {})"), "scene.json: lights: expected an array of lights, got an object");
}

TEST(SceneJson, FormatAndUnit) {
    expectParseError(R"({"objects": []})", "scene.json: format: missing (expected \"dirclust-scene/1\")");
    expectParseError(R"({"format": "dirclust-scene/2"})", "scene.json: format: expected \"dirclust-scene/1\", got \"dirclust-scene/2\"");
    expectParseError(sceneWith(kFloor, R"("unit": "furlong")"), "scene.json: unit: \"furlong\" is not one of \"m\", \"cm\"");
    EXPECT_DOUBLE_EQ(parse(sceneWith(kFloor, R"("unit": "ft")")).metersPerUnit, 0.3048);
    EXPECT_DOUBLE_EQ(parse(sceneWith(kFloor, R"("unit": "in")")).metersPerUnit, 0.0254);
}

TEST(SceneJson, MaterialValuesAreRangeChecked) {
    expectParseError(sceneWith(kFloor, "", R"({"lamp": {"emission": [1,1,1]}, "white": {"reflectance": [0.5, 1.4, 0.5]}})"),
                     "scene.json: materials.white.reflectance[1] = 1.4 is above 1");
    expectParseError(sceneWith(kFloor, "", R"({"lamp": {"emission": [-1, 1, 1]}})"),
                     "scene.json: materials.lamp.emission[0] = -1 is below 0");
    expectParseError(sceneWith(kFloor, "", R"({"lamp": {"emission": [1,1,1]},
                               "gloss": {"model": "phong", "diffuse": [0.5,0.1,0.1], "specular": [0.7,0.7,0.7], "exponent": 10}})"),
                     "scene.json: materials.gloss: diffuse + specular = 1.2 in channel 0 is above 1");
    expectParseError(sceneWith(kFloor, "", R"({"lamp": {"emission": [1,1,1]}, "g": {"model": "phong", "exponent": 1e6}})"),
                     "scene.json: materials.g.exponent = 1000000 is above 100000");
    expectParseError(sceneWith(kFloor, "", R"({"lamp": {"emission": [1,1,1]}, "g": {"model": "glass"}})"),
                     "scene.json: materials.g.model: \"glass\" is not one of \"lambertian\", \"phong\"");
    expectParseError(sceneWith(kFloor, "", R"({"lamp": {"emission": [1,1,1]}, "g": {"specular": [0.1,0.1,0.1]}})"),
                     "scene.json: materials.g.specular: is for \"phong\" materials");
    expectParseError(sceneWith(kFloor, "", R"({"lamp": {"emission": [1,1,1]}, "g": {"model": "phong", "reflectance": [0.1,0.1,0.1]}})"),
                     "scene.json: materials.g.reflectance: a phong material takes diffuse and specular");
    expectParseError(sceneWith(kFloor, "", R"({"lamp": {"emission": [1,1,1], "two_sided": 1}})"),
                     "scene.json: materials.lamp.two_sided: expected true or false, got 1");
}

TEST(SceneJson, ObjectReferencesAndNames) {
    expectParseError(sceneWith(R"({"material": "marble", "quad": [[0,0,0],[0,0,1],[1,0,1],[1,0,0]]})"),
                     "scene.json: objects[0].material: unknown material \"marble\" (materials: \"white\", \"lamp\")");
    expectParseError(sceneWith(std::string(kFloor) + ", " + kFloor),
                     "scene.json: objects[1].name: \"floor\" is already the name of objects[0]");
    expectParseError(sceneWith(R"({"quad": [[0,0,0],[0,0,1],[1,0,1],[1,0,0]]})"), "scene.json: objects[0]: needs a \"material\"");
    expectParseError(sceneWith(R"({"material": "lamp"})"), "scene.json: objects[0]: has no geometry");
    expectParseError(sceneWith(R"({"material": "lamp", "quad": [], "box": {}})"),
                     "scene.json: objects[0]: has both \"quad\" and \"box\": give one geometry key");
    expectParseError(sceneWith(R"({"material": "lamp", "box": {"min": [0,0,0], "max": [1,0,1]}})"),
                     "scene.json: objects[0].box.max[1] = 0 is not above min[1] = 0");
    expectParseError(sceneWith(R"({"material": "lamp", "transform": {"scale": [1, 0, 1]}, "quad": [[0,0,0],[0,0,1],[1,0,1],[1,0,0]]})"),
                     "scene.json: objects[0].transform.scale[1] = 0 must be nonzero");
    expectParseError(sceneWith(R"({"name": "stage", "material": "lamp", "usd": "set.usda"})"),
                     "scene.json: objects[0].material: a usd object takes its materials from the stage");
}

TEST(SceneJson, MissingOrInvalidFiles) {
    TempDir dir;
    const fs::path scenePath = dir.path() / "scene.json";
    auto parseHere = [&](const std::string& text) { return [&, text] { parseSceneJson(text, scenePath); }; };
    expectError(parseHere(sceneWith(R"({"material": "lamp", "mesh": "bunny.ply"})")),
                "scene.json: objects[0].mesh: cannot open \"bunny.ply\"");
    fs::create_directory(dir.path() / "meshes.obj");
    expectError(parseHere(sceneWith(R"({"material": "lamp", "mesh": "meshes.obj"})")),
                "scene.json: objects[0].mesh: cannot open \"meshes.obj\": it is a directory, not a file");
    expectError(parseHere(sceneWith(R"({"name": "stage", "usd": "set.usda"})")),
                "scene.json: objects[0].usd: cannot open \"set.usda\"");
    expectError(parseHere(sceneWith(R"({"material": "lamp", "subdivision": {"mesh": "cage.obj", "level": 2}})")),
                "scene.json: objects[0].subdivision.mesh: cannot open \"cage.obj\"");
    // Errors inside the mesh file come after the key path.
    dir.write("bad.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n");
    expectError(parseHere(sceneWith(R"({"material": "lamp", "mesh": "bad.obj"})")),
                "scene.json: objects[0].mesh: " + (dir.path() / "bad.obj").string() + ":4: face vertex index 4 is out of range");

    expectError([&] { loadScene(dir.path() / "absent.json"); }, "absent.json: cannot open (no such file)");
    expectError([&] { loadScene(dir.write("scene.txt", "{}")); }, "scene.txt: unsupported scene format \".txt\"");
    fs::create_directory(dir.path() / "folder.json");
    expectError([&] { loadScene(dir.path() / "folder.json"); }, "folder.json: cannot open (is a directory, not a file)");
}

TEST(SceneJson, DegenerateAndEmptyScenesAreRefused) {
    expectParseError(sceneWith(std::string(kFloor) + R"(, {"name": "line", "material": "white", "quad": [[0,0,0],[1,0,0],[2,0,0],[3,0,0]]})"),
                     "scene.json: objects[1] (line): all its faces are degenerate");
    expectParseError(sceneWith(""), "scene.json: nothing to solve (no surfaces)");
    expectParseError(R"({"format": "dirclust-scene/1"})", "scene.json: nothing to solve (no surfaces)");
}

TEST(SceneJson, CameraIsValidated) {
    expectParseError(sceneWith(kFloor, R"("camera": {"resolution": [1000000, 256]})"),
                     "scene.json: camera.resolution[0] = 1000000 is above 16384");
    expectParseError(sceneWith(kFloor, R"("camera": {"resolution": [256, 0]})"), "scene.json: camera.resolution[1] = 0 is below 1");
    expectParseError(sceneWith(kFloor, R"("camera": {"vfov_deg": 180})"), "scene.json: camera.vfov_deg = 180 is not below 180");
    expectParseError(sceneWith(kFloor, R"("camera": {"eye": [0,0,0], "target": [0,5,0]})"),
                     "scene.json: camera.up: is zero or parallel to the view direction");
}

TEST(SceneJson, SubdivisionIsValidatedBeforeRefinement) {
    // Level 20 is refused before the cage is even looked for.
    expectParseError(sceneWith(R"({"material": "lamp", "subdivision": {"mesh": "nowhere.obj", "level": 20}})"),
                     "scene.json: objects[0].subdivision.level = 20 is above 8");
    expectParseError(sceneWith(R"({"material": "lamp", "subdivision": {"mesh": "cube.obj", "level": 1, "scheme": "doo-sabin"}})"),
                     "scene.json: objects[0].subdivision.scheme: \"doo-sabin\" is not one of \"catmull-clark\", \"loop\", \"bilinear\"");
    expectParseError(sceneWith(R"({"material": "lamp", "subdivision": {"mesh": "cube.obj", "level": 1, "creases": [[0, 99, 1]]}})"),
                     "scene.json: objects[0].subdivision.creases[0][1] = 99 is out of range (the cage has 8 vertices)");
    expectParseError(sceneWith(R"({"material": "lamp", "subdivision": {"mesh": "cube.obj", "level": 1, "creases": [[0, 1, -1]]}})"),
                     "scene.json: objects[0].subdivision.creases[0][2] = -1 is below 0");
    expectParseError(sceneWith(R"({"material": "lamp", "subdivision": {"mesh": "cube.obj", "level": 1, "corners": [[0]]}})"),
                     "scene.json: objects[0].subdivision.corners[0]: expected [v, sharpness], got [0]");
    expectParseError(sceneWith(R"({"material": "lamp", "subdivision": {"mesh": "cube.obj", "level": 1, "boundary": "none"}})"),
                     "scene.json: objects[0].subdivision.boundary: \"none\" is not one of \"edge-only\", \"edge-and-corner\"");
    expectParseError(sceneWith(R"({"material": "lamp", "subdivision": {"mesh": "cube.obj"}})"),
                     "scene.json: objects[0].subdivision: needs a \"level\"");
}

TEST(SceneJson, LightsAreValidated) {
    const std::string pos = R"("position": [0, 1, 0])";
    expectParseError(sceneWith(kFloor, R"("lights": [{"type": "area", )" + pos + "}]"),
                     "scene.json: lights[0].type: \"area\" is not one of \"point\", \"spot\", \"sh\"");
    expectParseError(sceneWith(kFloor, R"("lights": [{"type": "spot", "intensity": [1,1,1], "direction": [0,-1,0], "cone_deg": 190, )" + pos + "}]"),
                     "scene.json: lights[0].cone_deg = 190 is above 180");
    expectParseError(sceneWith(kFloor, R"("lights": [{"type": "spot", "intensity": [1,1,1], "direction": [0,-1,0], "cone_deg": 0, )" + pos + "}]"),
                     "scene.json: lights[0].cone_deg = 0 is not above 0");
    expectParseError(sceneWith(kFloor, R"("lights": [{"type": "spot", "intensity": [1,1,1], "direction": [0,-1,0], "cone_deg": 20, "falloff_deg": 30, )" + pos + "}]"),
                     "scene.json: lights[0].falloff_deg = 30 is above cone_deg = 20");
    expectParseError(sceneWith(kFloor, R"("lights": [{"type": "spot", "intensity": [1,1,1], "direction": [0,0,0], )" + pos + "}]"),
                     "scene.json: lights[0].direction: must be a nonzero, finite direction");
    expectParseError(sceneWith(kFloor, R"("lights": [{"type": "point", "intensity": [1,-1,1], )" + pos + "}]"),
                     "scene.json: lights[0].intensity[1] = -1 is below 0");
    expectParseError(sceneWith(kFloor, R"("lights": [{"type": "point", "intensity": [1,1,1], "cone_deg": 10, )" + pos + "}]"),
                     "scene.json: lights[0].cone_deg: is for \"spot\" lights only");
    expectParseError(sceneWith(kFloor, R"("lights": [{"type": "sh", "coefficients": [[1,1,1],[0,0,0]], )" + pos + "}]"),
                     "scene.json: lights[0].coefficients: 2 coefficients is not a perfect square");
    std::string many = "[1,1,1]";
    for (int i = 1; i < 18 * 18; ++i) many += ",[0,0,0]";
    expectParseError(sceneWith(kFloor, R"("lights": [{"type": "sh", "coefficients": [)" + many + "], " + pos + "}]"),
                     "scene.json: lights[0].coefficients: 324 coefficients are more than the 289 of order 16");
    expectParseError(sceneWith(kFloor, R"("lights": [{"name": "a", "type": "point", "intensity": [1,1,1], )" + pos +
                                           R"(}, {"name": "a", "type": "point", "intensity": [1,1,1], )" + pos + "}]"),
                     "scene.json: lights[1].name: \"a\" is already the name of lights[0]");
    // A light alone is something to solve.
    const Scene lit = parse(R"({"format": "dirclust-scene/1", "lights": [{"type": "point", "intensity": [1,1,1], )" + pos + "}]}");
    EXPECT_EQ(lit.lights.size(), 1u);
    EXPECT_TRUE(lit.warnings.empty());
}

TEST(SceneJson, SolverSettingsAreValidated) {
    expectParseError(sceneWith(kFloor, R"("solver": {"sh_order": 17})"), "scene.json: solver.sh_order = 17 is above 16");
    expectParseError(sceneWith(kFloor, R"("solver": {"epsilon": 0})"), "scene.json: solver.epsilon = 0 is not above 0");
    expectParseError(sceneWith(kFloor, R"("solver": {"rays": 2000})"), "scene.json: solver.rays = 2000 is above 1024");
    expectParseError(sceneWith(kFloor, R"("solver": {"clustering": "octree"})"),
                     "scene.json: solver.clustering: \"octree\" is not one of \"directional\", \"isotropic\", \"none\"");
    expectParseError(sceneWith(kFloor, R"("solver": {"visibility": "none"})"),
                     "scene.json: solver.visibility: \"none\" is not one of \"rays\", \"extinction\", \"isotropic-extinction\"");
    const Scene scene = parse(sceneWith(kFloor, R"("solver": {"sh_order": 2})"));
    EXPECT_EQ(scene.solver.shOrder, 2);
    EXPECT_FALSE(scene.solver.epsilon);
}

}  // namespace
}  // namespace dirclust::io
