// Scene-wide lightmap atlases (lightmap.h: layoutAtlas, writeLightmaps with
// LightmapLayout::Atlas, readAtlasManifest).
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "dirclust/error.h"
#include "dirclust/io/exr_image.h"
#include "dirclust/io/lightmap.h"
#include "dirclust/io/output_stage.h"
#include "solution_fixtures.h"

namespace fs = std::filesystem;

namespace dirclust {
namespace {

// A floor and `n` boxes of different sizes (boxes i = 0..n-1 with sides 0.05..0.5): many
// objects of many rectangle sizes.
Scene manyBoxes(int n) {
    Scene scene;
    scene.path = "boxes (test)";
    const uint32_t m = test::addMaterial(scene, "white", {0.5, 0.5, 0.5});
    test::addQuads(scene, "floor", m, {{Vec3{0, 0, 0}, Vec3{0, 0, 8}, Vec3{8, 0, 8}, Vec3{8, 0, 0}}});
    for (int i = 0; i < n; ++i) {
        const double s = 0.05 + 0.45 * std::fmod(0.618034 * i, 1.0), h = 0.05 + 0.3 * std::fmod(0.414214 * i, 1.0);
        const Vec3 a{0.5 + (i % 10) * 0.7, 0, 0.5 + (i / 10) * 0.7}, b{a.x + s, h, a.z + s};
        test::addQuads(scene, "box" + std::to_string(i), m,
                       {{Vec3{a.x, a.y, a.z}, Vec3{a.x, b.y, a.z}, Vec3{b.x, b.y, a.z}, Vec3{b.x, a.y, a.z}},
                        {Vec3{a.x, a.y, b.z}, Vec3{b.x, a.y, b.z}, Vec3{b.x, b.y, b.z}, Vec3{a.x, b.y, b.z}},
                        {Vec3{a.x, b.y, a.z}, Vec3{a.x, b.y, b.z}, Vec3{b.x, b.y, b.z}, Vec3{b.x, b.y, a.z}},
                        {Vec3{a.x, a.y, a.z}, Vec3{a.x, a.y, b.z}, Vec3{a.x, b.y, b.z}, Vec3{a.x, b.y, a.z}},
                        {Vec3{b.x, a.y, a.z}, Vec3{b.x, b.y, a.z}, Vec3{b.x, b.y, b.z}, Vec3{b.x, a.y, b.z}}});
    }
    return scene;
}

bool sameLayout(const io::AtlasLayout& a, const io::AtlasLayout& b) {
    if (a.texelsPerUnit != b.texelsPerUnit || a.pages.size() != b.pages.size() || a.objects.size() != b.objects.size())
        return false;
    for (size_t p = 0; p < a.pages.size(); ++p)
        if (a.pages[p].width != b.pages[p].width || a.pages[p].height != b.pages[p].height) return false;
    for (size_t o = 0; o < a.objects.size(); ++o) {
        const io::AtlasEntry &x = a.objects[o], &y = b.objects[o];
        if (x.page != y.page || x.x != y.x || x.y != y.y || x.uvs.width != y.uvs.width ||
            x.uvs.height != y.uvs.height || x.texelsPerUnit != y.texelsPerUnit)
            return false;
        for (size_t f = 0; f < x.uvs.faceUv.size(); ++f)
            for (int k = 0; k < 4; ++k)
                if (x.uvs.faceUv[f][size_t(k)].u != y.uvs.faceUv[f][size_t(k)].u ||
                    x.uvs.faceUv[f][size_t(k)].v != y.uvs.faceUv[f][size_t(k)].v)
                    return false;
    }
    return true;
}

fs::path freshDir(const std::string& tag) {
    const fs::path dir = fs::temp_directory_path() / ("dirclust_atlas_test_" + tag);
    fs::remove_all(dir);
    return dir;
}

TEST(Atlas, RectanglesAreDisjointInsideTheirPagesAndTheLayoutIsDeterministic) {
    const Scene scene = manyBoxes(120);
    io::LightmapOptions options;
    options.atlasSize = 256;
    options.targetTexels = 150000;
    const io::AtlasLayout layout = io::layoutAtlas(scene, options);
    ASSERT_GE(layout.pages.size(), 2u) << "the test needs several pages";
    for (size_t p = 0; p + 1 < layout.pages.size(); ++p) {
        EXPECT_EQ(layout.pages[p].width, 256);
        EXPECT_EQ(layout.pages[p].height, 256);
    }
    // The last page is trimmed to what it holds, in multiples of 4.
    const io::AtlasPage& last = layout.pages.back();
    EXPECT_EQ(last.width % 4, 0);
    EXPECT_EQ(last.height % 4, 0);
    int usedWidth = 0, usedHeight = 0;
    for (const io::AtlasEntry& e : layout.objects)
        if (e.page == int(layout.pages.size() - 1)) {
            usedWidth = std::max(usedWidth, e.x + e.uvs.width);
            usedHeight = std::max(usedHeight, e.y + e.uvs.height);
        }
    EXPECT_EQ(last.width, std::max(8, (usedWidth + 3) / 4 * 4));
    EXPECT_EQ(last.height, std::max(8, (usedHeight + 3) / 4 * 4));
    for (size_t o = 0; o < scene.objects.size(); ++o) {
        const io::AtlasEntry& e = layout.objects[o];
        ASSERT_GE(e.page, 0) << scene.objects[o].name;
        const io::AtlasPage& page = layout.pages[size_t(e.page)];
        EXPECT_GE(e.x, 0);
        EXPECT_GE(e.y, 0);
        EXPECT_LE(e.x + e.uvs.width, page.width) << scene.objects[o].name;
        EXPECT_LE(e.y + e.uvs.height, page.height) << scene.objects[o].name;
        for (size_t q = 0; q < o; ++q) {
            const io::AtlasEntry& f = layout.objects[q];
            if (f.page != e.page) continue;
            const bool apart = e.x + e.uvs.width <= f.x || f.x + f.uvs.width <= e.x || e.y + e.uvs.height <= f.y ||
                               f.y + f.uvs.height <= e.y;
            EXPECT_TRUE(apart) << scene.objects[o].name << " overlaps " << scene.objects[q].name;
        }
        // Page UVs are the local UVs through the scale-offset, inside the rectangle.
        const auto uv = layout.pageUvs(uint32_t(o));
        for (size_t fi = 0; fi < uv.size(); ++fi)
            for (int k = 0; k < scene.objects[o].faces[fi].count; ++k) {
                const Vec2 t = uv[fi][size_t(k)];
                EXPECT_GE(t.u * page.width, e.x - 1e-9);
                EXPECT_LE(t.u * page.width, e.x + e.uvs.width + 1e-9);
                EXPECT_GE((1 - t.v) * page.height, e.y - 1e-9);
                EXPECT_LE((1 - t.v) * page.height, e.y + e.uvs.height + 1e-9);
            }
    }
    EXPECT_TRUE(sameLayout(layout, io::layoutAtlas(scene, options)));
    {
        tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
        EXPECT_TRUE(sameLayout(layout, io::layoutAtlas(scene, options))) << "the layout depends on the threads";
    }
    // The resolved density, given back explicitly, gives the same layout (reference --lightmaps
    // relies on this: report.json records the resolved density).
    io::LightmapOptions explicitDensity = options;
    explicitDensity.texelsPerUnit = layout.texelsPerUnit;
    EXPECT_TRUE(sameLayout(layout, io::layoutAtlas(scene, explicitDensity)));
}

// Padding: two charts are `padding` texels apart, each keeping half as its own border,
// so texels sampled by different objects are at least padding + 1 apart (Chebyshev
// distance), and a bilinear lookup inside one chart never reads another object's texel.
TEST(Atlas, TexelsOfDifferentObjectsKeepThePaddingBetweenThem) {
    const Scene scene = manyBoxes(60);
    io::LightmapOptions options;
    options.atlasSize = 256;
    options.targetTexels = 60000;
    for (int padding : {2, 4}) {
        options.padding = padding;
        const io::AtlasLayout layout = io::layoutAtlas(scene, options);
        std::vector<std::vector<int>> owner(layout.pages.size());
        for (size_t p = 0; p < layout.pages.size(); ++p)
            owner[p].assign(size_t(layout.pages[p].width) * size_t(layout.pages[p].height), -1);
        for (uint32_t o = 0; o < scene.objects.size(); ++o) {
            const io::AtlasEntry& e = layout.objects[o];
            const io::LightmapTexels t = io::lightmapTexels(scene, o, e.uvs);
            for (int y = 0; y < t.height; ++y)
                for (int x = 0; x < t.width; ++x)
                    if (t.face[size_t(y) * size_t(t.width) + size_t(x)] != io::LightmapTexels::kNoFace)
                        owner[size_t(e.page)][size_t(e.y + y) * size_t(layout.pages[size_t(e.page)].width) +
                                              size_t(e.x + x)] = int(o);
        }
        size_t checked = 0;
        for (size_t p = 0; p < layout.pages.size(); ++p) {
            const int W = layout.pages[p].width, H = layout.pages[p].height;
            for (int y = 0; y < H; ++y)
                for (int x = 0; x < W; ++x) {
                    const int a = owner[p][size_t(y) * size_t(W) + size_t(x)];
                    if (a < 0) continue;
                    ++checked;
                    for (int dy = -padding; dy <= padding; ++dy)
                        for (int dx = -padding; dx <= padding; ++dx) {
                            const int xx = x + dx, yy = y + dy;
                            if (xx < 0 || yy < 0 || xx >= W || yy >= H) continue;
                            const int b = owner[p][size_t(yy) * size_t(W) + size_t(xx)];
                            ASSERT_TRUE(b < 0 || b == a) << "padding " << padding << ": objects " << a << " and " << b
                                                         << " at (" << x << "," << y << ") and (" << xx << "," << yy << ")";
                        }
                }
        }
        EXPECT_GT(checked, 50000u);
    }
}

// The automatic density gives every unit of area s² texels with s = sqrt(target / area), so
// the texels with a sample point are at least the target (a chart's texels cover it) and at
// most Σ over charts of (w·s + 2)(h·s + 2) (each rectangular chart w × h touches at most
// ⌈w·s⌉ + 1 ≤ w·s + 2 columns and as many rows).
TEST(Atlas, TheAutomaticDensityGivesTheTargetTexelCount) {
    const test::RoomScene room = test::makeRoom();
    io::LightmapOptions options;
    options.targetTexels = 40000;
    const io::AtlasLayout layout = io::layoutAtlas(room.scene, options);
    double area = 0;
    for (const Object& o : room.scene.objects)
        for (const Face& f : o.faces) area += faceArea(o, f);
    const double s = std::sqrt(options.targetTexels / area);
    EXPECT_DOUBLE_EQ(layout.texelsPerUnit, s);
    size_t texels = 0;
    double bound = 0;
    for (uint32_t o = 0; o < room.scene.objects.size(); ++o) {
        const io::LightmapTexels t = io::lightmapTexels(room.scene, o, layout.objects[o].uvs);
        for (uint32_t f : t.face) texels += f != io::LightmapTexels::kNoFace ? 1 : 0;
        const Object& obj = room.scene.objects[o];
        const Face& face = obj.faces[0];  // each room object is one rectangle
        const double w = length(obj.positions[face.v[1]] - obj.positions[face.v[0]]);
        const double h = length(obj.positions[face.v[2]] - obj.positions[face.v[1]]);
        bound += (w * s + 2) * (h * s + 2);
    }
    EXPECT_GE(double(texels), options.targetTexels);
    EXPECT_LE(double(texels), bound);
}

TEST(Atlas, AnObjectTooLargeForAPageGetsALowerDensityAndAWarning) {
    Scene scene;
    scene.path = "large (test)";
    const uint32_t m = test::addMaterial(scene, "white", {0.5, 0.5, 0.5});
    test::addQuads(scene, "field", m, {{Vec3{0, 0, 0}, Vec3{0, 0, 10}, Vec3{10, 0, 10}, Vec3{10, 0, 0}}});
    test::addQuads(scene, "tile", m, {{Vec3{0, 1, 0}, Vec3{0, 1, 1}, Vec3{1, 1, 1}, Vec3{1, 1, 0}}});
    io::LightmapOptions options;
    options.atlasSize = 128;
    options.texelsPerUnit = 40;  // the field would be 400 texels wide
    const io::AtlasLayout layout = io::layoutAtlas(scene, options);
    const io::AtlasEntry &field = layout.objects[0], &tile = layout.objects[1];
    EXPECT_TRUE(field.lowered);
    EXPECT_LT(field.texelsPerUnit, 40 * 128.0 / 400);
    EXPECT_LE(field.uvs.width, 128);
    EXPECT_LE(field.uvs.height, 128);
    EXPECT_FALSE(tile.lowered);
    EXPECT_EQ(tile.texelsPerUnit, 40);
    ASSERT_EQ(layout.warnings.size(), 1u);
    EXPECT_NE(layout.warnings[0].find("'field'"), std::string::npos) << layout.warnings[0];
}

// What the pages hold: each object's rectangle, texel-area weighted, averages the object's
// B/π within 2% (the bake's own test tolerance: the smooth reconstruction preserves face
// means exactly, the texel sampling at points is second order in the texel size), the
// texel areas sum to the object's area, and the manifest says where each object lies.
TEST(Atlas, PagesHoldEachObjectsRadianceWhereTheManifestSays) {
    const test::RoomScene room = test::makeRoom();
    io::LightmapOptions options;
    options.targetTexels = 60000;
    options.halfFloat = false;
    options.preview = false;
    const fs::path dir = freshDir("pages");
    io::LightmapStats stats;
    {
        io::OutputStage stage(dir);
        const auto files = io::writeLightmaps(stage, room.scene, room.solution, options, nullptr, nullptr, &stats);
        stage.commit();
        ASSERT_EQ(files.back(), "lightmaps/atlas.json");
    }
    const io::AtlasManifest manifest = io::readAtlasManifest(dir / "lightmaps" / "atlas.json");
    ASSERT_EQ(manifest.pages.size(), stats.layout.pages.size());
    ASSERT_EQ(manifest.objects.size(), room.scene.objects.size());
    EXPECT_EQ(stats.charts, room.scene.objects.size());
    size_t fileTexels = 0;
    for (const io::AtlasPage& p : stats.layout.pages) fileTexels += size_t(p.width) * size_t(p.height);
    EXPECT_EQ(stats.fileTexels, fileTexels);
    for (const io::AtlasManifest::Object& m : manifest.objects) {
        const io::AtlasEntry& e = stats.layout.objects.at(m.index);
        EXPECT_EQ(m.name, room.scene.objects[m.index].name);
        EXPECT_EQ(m.page, e.page);
        EXPECT_EQ(m.x, e.x);
        EXPECT_EQ(m.y, e.y);
        EXPECT_EQ(m.width, e.uvs.width);
        EXPECT_EQ(m.height, e.uvs.height);
        const io::ExrRgbImage page = io::readExrRgb(dir / manifest.pages[size_t(m.page)].file);
        const io::LightmapTexels texels = io::lightmapTexels(room.scene, m.index, e.uvs);
        Rgb sum;
        double area = 0;
        for (int y = 0; y < m.height; ++y)
            for (int x = 0; x < m.width; ++x) {
                const float a = texels.area[size_t(y) * size_t(m.width) + size_t(x)];
                const size_t i = (size_t(m.y + y) * size_t(page.width) + size_t(m.x + x)) * 3;
                for (int c = 0; c < 3; ++c) sum[c] += a * page.rgb[i + size_t(c)];
                area += a;
            }
        const Rgb want = test::objectMeanRadiosity(room.solution, m.index) * kInvPi;
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(sum[c] / area, want[c], 0.02 * want[c]) << m.name << " channel " << c;
        EXPECT_NEAR(area, room.solution.polygonArea[m.index][0], 1e-5 * room.solution.polygonArea[m.index][0]);
    }
    fs::remove_all(dir);
}

TEST(Atlas, PagesAreByteIdenticalAcrossThreadCounts) {
    const Scene scene = manyBoxes(40);
    Solution solution;
    for (uint32_t o = 0; o < scene.objects.size(); ++o)
        for (uint32_t f = 0; f < scene.objects[o].faces.size(); ++f)
            test::addLeaves(solution, scene, o, f, test::uniformGrid(2),
                            [o, f](const Vec3& p) { return Rgb{0.1 * o + p.x, 0.2 * f + p.y, 0.3 + p.z}; });
    test::finish(solution, scene);
    io::LightmapOptions options;
    options.atlasSize = 128;
    options.targetTexels = 60000;
    auto bytes = [&](const std::string& tag, int threads) {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, size_t(threads));
        const fs::path dir = freshDir(tag);
        io::OutputStage stage(dir);
        const auto files = io::writeLightmaps(stage, scene, solution, options);
        stage.commit();
        std::vector<std::string> contents;
        for (const std::string& f : files) {
            std::ifstream in(dir / f, std::ios::binary);
            contents.emplace_back(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
        }
        fs::remove_all(dir);
        return std::make_pair(files, contents);
    };
    const auto one = bytes("threads1", 1), two = bytes("threads2", 2);
    ASSERT_GE(one.first.size(), 5u) << "pages, previews and the manifest";
    EXPECT_EQ(one.first, two.first);
    for (size_t i = 0; i < one.second.size(); ++i) EXPECT_TRUE(one.second[i] == two.second[i]) << one.first[i];
}

TEST(Atlas, BadManifestsAreErrorsNamingTheKey) {
    const fs::path dir = freshDir("manifest");
    fs::create_directories(dir);
    auto error = [&](const std::string& text) {
        std::ofstream(dir / "atlas.json") << text;
        try {
            io::readAtlasManifest(dir / "atlas.json");
        } catch (const Error& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    const std::string page = R"({"file": "lightmaps/atlas0.exr", "width": 64, "height": 64})";
    const std::string object = R"({"name": "a", "index": 0, "page": 0, "x": 0, "y": 0, "width": 8, "height": 8})";
    EXPECT_NE(error("[").find("not JSON"), std::string::npos);
    EXPECT_NE(error(R"({"format": "other"})").find("format = \"other\""), std::string::npos);
    EXPECT_NE(error(R"({"format": "dirclust-atlas/1", "pages": [{"file": "x", "width": -1, "height": 4}], "objects": []})")
                  .find("pages[0].width = -1"),
              std::string::npos);
    EXPECT_NE(error(R"({"format": "dirclust-atlas/1", "pages": [)" + page + R"(], "objects": [{"name": "a", "index": 0, "page": 3, "x": 0, "y": 0, "width": 8, "height": 8}]})")
                  .find("objects[0].page = 3"),
              std::string::npos);
    EXPECT_NE(error(R"({"format": "dirclust-atlas/1", "pages": [)" + page + R"(], "objects": [{"name": "a", "index": 0, "page": 0, "x": 60, "y": 0, "width": 8, "height": 8}]})")
                  .find("reaches outside its page"),
              std::string::npos);
    EXPECT_EQ(error(R"({"format": "dirclust-atlas/1", "pages": [)" + page + R"(], "objects": [)" + object + "]}"),
              "no error");
    fs::remove_all(dir);
}

// The fuzz target's seed corpus and any saved finding (tests/data/fuzz-regressions/
// fuzz_atlas_manifest-*) replay as fuzz/fuzz_atlas_manifest.cpp runs them: read, or refused
// with a dirclust::Error; a read manifest's rectangles lie inside their pages.
TEST(Atlas, ManifestFuzzCorpusReplays) {
    std::vector<fs::path> inputs;
    for (const fs::path& dir : {fs::path(DIRCLUST_SOURCE_DIR) / "fuzz/corpus/fuzz_atlas_manifest",
                               fs::path(DIRCLUST_TEST_DATA_DIR) / "fuzz-regressions"})
        if (fs::is_directory(dir))
            for (const auto& e : fs::directory_iterator(dir))
                if (e.path().parent_path().filename() != "fuzz-regressions" ||
                    e.path().filename().string().rfind("fuzz_atlas_manifest-", 0) == 0)
                    inputs.push_back(e.path());
    ASSERT_GE(inputs.size(), 2u);
    for (const fs::path& input : inputs) {
        std::ifstream in(input, std::ios::binary);
        const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        try {
            const io::AtlasManifest m = io::parseAtlasManifest(text, input.filename().string());
            for (const auto& o : m.objects) {
                ASSERT_LT(size_t(o.page), m.pages.size()) << input;
                EXPECT_LE(o.x + o.width, m.pages[size_t(o.page)].width) << input;
                EXPECT_LE(o.y + o.height, m.pages[size_t(o.page)].height) << input;
            }
        } catch (const Error&) {
        }
    }
}

// Authored UVs serve as the lightmap layout when they lie in [0,1]² without overlapping;
// UVs that overlap (a mirrored half mapped onto the other) are replaced by generated charts,
// with a warning naming the object.
TEST(Atlas, AuthoredUvsAreUsedOnlyWhenTheyDoNotOverlap) {
    Scene scene;
    scene.path = "uvs (test)";
    const uint32_t m = test::addMaterial(scene, "white", {0.5, 0.5, 0.5});
    for (int overlap = 0; overlap < 2; ++overlap) {
        Object o;
        o.name = overlap ? "mirrored" : "unwrapped";
        o.material = m;
        o.positions = {{0, overlap * 2.0, 0}, {1, overlap * 2.0, 0}, {2, overlap * 2.0, 0},
                       {0, overlap * 2.0, 1}, {1, overlap * 2.0, 1}, {2, overlap * 2.0, 1}};
        // Two unit quads side by side; unwrapped: u 0..0.5 and 0.5..1; mirrored: both 0..1.
        o.uvs = overlap ? std::vector<Vec2>{{0, 0}, {1, 0}, {0, 0}, {0, 1}, {1, 1}, {0, 1}}
                        : std::vector<Vec2>{{0, 0}, {0.5, 0}, {1, 0}, {0, 1}, {0.5, 1}, {1, 1}};
        for (int q = 0; q < 2; ++q) {
            Face f;
            f.count = 4;
            const uint32_t idx[4] = {uint32_t(q), uint32_t(q + 3), uint32_t(q + 4), uint32_t(q + 1)};
            for (int k = 0; k < 4; ++k) f.v[k] = f.uv[k] = idx[k];
            o.faces.push_back(f);
        }
        scene.objects.push_back(o);
    }
    io::LightmapOptions options;
    options.targetTexels = 4000;
    const io::AtlasLayout layout = io::layoutAtlas(scene, options);
    EXPECT_TRUE(layout.objects[0].uvs.fromInput);
    EXPECT_TRUE(layout.objects[0].uvs.warning.empty()) << layout.objects[0].uvs.warning;
    EXPECT_FALSE(layout.objects[1].uvs.fromInput);
    EXPECT_NE(layout.objects[1].uvs.warning.find("'mirrored'"), std::string::npos);
    EXPECT_NE(layout.objects[1].uvs.warning.find("overlap"), std::string::npos) << layout.objects[1].uvs.warning;
    ASSERT_EQ(layout.warnings.size(), 1u);
}

}  // namespace
}  // namespace dirclust
