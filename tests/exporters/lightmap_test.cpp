#include "dirclust/io/lightmap.h"

#include <OpenColorIO/OpenColorIO.h>
#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfStandardAttributes.h>
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>

#include "dirclust/error.h"
#include "dirclust/io/output_stage.h"
#include "dirclust/sh.h"
#include "solution_fixtures.h"

namespace OCIO = OCIO_NAMESPACE;
namespace fs = std::filesystem;

namespace dirclust {
namespace {

struct ExrRead {
    int width = 0, height = 0;
    std::map<std::string, Imf::PixelType> types;
    std::map<std::string, std::vector<float>> channels;
    bool hasChromaticities = false;
    Imf::Chromaticities chromaticities;
};

ExrRead readExr(const fs::path& file) {
    Imf::InputFile in(file.c_str());
    ExrRead r;
    const auto dw = in.header().dataWindow();
    r.width = dw.max.x - dw.min.x + 1;
    r.height = dw.max.y - dw.min.y + 1;
    r.hasChromaticities = Imf::hasChromaticities(in.header());
    if (r.hasChromaticities) r.chromaticities = Imf::chromaticities(in.header());
    Imf::FrameBuffer fb;
    for (auto it = in.header().channels().begin(); it != in.header().channels().end(); ++it) {
        r.types[it.name()] = it.channel().type;
        auto& v = r.channels[it.name()];
        v.resize(size_t(r.width) * size_t(r.height));
        fb.insert(it.name(), Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(v.data()), sizeof(float),
                                        sizeof(float) * size_t(r.width)));
    }
    in.setFrameBuffer(fb);
    in.readPixels(dw.min.y, dw.max.y);
    return r;
}

// Writes the lightmaps of a scene into a fresh directory and returns it.
fs::path writeAll(const Scene& scene, const Solution& solution, const io::LightmapOptions& options,
                  const std::string& tag) {
    const fs::path dir = fs::temp_directory_path() / ("dirclust_lightmap_test_" + tag);
    fs::remove_all(dir);
    io::OutputStage stage(dir);
    io::writeLightmaps(stage, scene, solution, options);
    stage.commit();
    return dir;
}

TEST(Lightmap, TexelAreaWeightedMeanMatchesObjectRadiance) {
    const test::RoomScene room = test::makeRoom();
    const RadiosityField field(room.scene, room.solution);
    io::LightmapOptions options;
    options.layout = io::LightmapLayout::PerObject;
    options.maxSize = 128;
    for (uint32_t o = 0; o < room.scene.objects.size(); ++o) {
        const io::Lightmap lm = io::bakeLightmap(room.scene, field, nullptr, o, options);
        Rgb sum;
        double area = 0;
        for (size_t i = 0; i < lm.texelArea.size(); ++i) {
            for (int c = 0; c < 3; ++c) sum[c] += lm.texelArea[i] * lm.radiance[i * 3 + size_t(c)];
            area += lm.texelArea[i];
        }
        const Rgb want = test::objectMeanRadiosity(room.solution, o) * kInvPi;
        const Rgb got = sum / area;
        for (int c = 0; c < 3; ++c)
            EXPECT_NEAR(got[c], want[c], 0.02 * want[c]) << room.scene.objects[o].name << " channel " << c;
        EXPECT_NEAR(area, room.solution.polygonArea[o][0], 1e-5 * room.solution.polygonArea[o][0]);  // exact coverage
    }
}

TEST(Lightmap, DilationFillsThePaddingAndNoTexelIsNegativeOrNaN) {
    Scene scene;
    const uint32_t m = test::addMaterial(scene, "white", {0.5, 0.5, 0.5});
    // A box's six faces: six charts.
    const Vec3 a{0, 0, 0}, b{1, 0.5, 2};
    const uint32_t box = test::addQuads(scene, "box", m,
        {{Vec3{a.x, a.y, a.z}, Vec3{a.x, b.y, a.z}, Vec3{b.x, b.y, a.z}, Vec3{b.x, a.y, a.z}},
         {Vec3{a.x, a.y, b.z}, Vec3{b.x, a.y, b.z}, Vec3{b.x, b.y, b.z}, Vec3{a.x, b.y, b.z}},
         {Vec3{a.x, a.y, a.z}, Vec3{b.x, a.y, a.z}, Vec3{b.x, a.y, b.z}, Vec3{a.x, a.y, b.z}},
         {Vec3{a.x, b.y, a.z}, Vec3{a.x, b.y, b.z}, Vec3{b.x, b.y, b.z}, Vec3{b.x, b.y, a.z}},
         {Vec3{a.x, a.y, a.z}, Vec3{a.x, a.y, b.z}, Vec3{a.x, b.y, b.z}, Vec3{a.x, b.y, a.z}},
         {Vec3{b.x, a.y, a.z}, Vec3{b.x, b.y, a.z}, Vec3{b.x, b.y, b.z}, Vec3{b.x, a.y, b.z}}});
    Solution s;
    for (uint32_t f = 0; f < 6; ++f)
        test::addLeaves(s, scene, box, f, test::uniformGrid(3), [f](const Vec3& p) {
            return Rgb{0.2 + f + p.x, 0.01 * f, std::max(0.0, 1 - p.z)};
        });
    test::finish(s, scene);
    const RadiosityField field(scene, s);
    io::LightmapOptions options;
    options.layout = io::LightmapLayout::PerObject;
    options.texelsPerUnit = 20;
    options.padding = 3;
    options.dilation = 3;
    const io::Lightmap lm = io::bakeLightmap(scene, field, nullptr, box, options);
    int covered = 0;
    for (int y = 0; y < lm.height; ++y)
        for (int x = 0; x < lm.width; ++x) {
            const size_t i = size_t(y) * size_t(lm.width) + size_t(x);
            for (int c = 0; c < 3; ++c) {
                ASSERT_TRUE(std::isfinite(lm.radiance[i * 3 + size_t(c)])) << x << "," << y;
                ASSERT_GE(lm.radiance[i * 3 + size_t(c)], 0.0f) << x << "," << y;
            }
            if (lm.state[i] == io::TexelState::Covered) ++covered;
            if (lm.state[i] != io::TexelState::Empty) continue;
            // An empty texel must be farther than `padding` from every chart texel.
            for (int dy = -options.padding; dy <= options.padding; ++dy)
                for (int dx = -options.padding; dx <= options.padding; ++dx) {
                    const int xx = x + dx, yy = y + dy;
                    if (xx < 0 || yy < 0 || xx >= lm.width || yy >= lm.height) continue;
                    const auto st = lm.state[size_t(yy) * size_t(lm.width) + size_t(xx)];
                    ASSERT_FALSE(st == io::TexelState::Covered || st == io::TexelState::Edge)
                        << "empty texel " << x << "," << y << " within the padding of " << xx << "," << yy;
                }
        }
    EXPECT_GT(covered, int(0.9 * 20 * 20 * (2 * 0.5 + 2 * 2 + 2 * 1)));
}

// lightmapTexels is what bakeLightmap samples: same layout, areas and states; every
// sampled texel's point lies on its face, and the bake's value there is the field's at that
// point; texels outside every face's reach have no face.
TEST(Lightmap, TexelSamplesAreWhatTheBakeEvaluates) {
    const test::RoomScene room = test::makeRoom();
    const RadiosityField field(room.scene, room.solution);
    io::LightmapOptions options;
    options.layout = io::LightmapLayout::PerObject;
    options.maxSize = 64;
    for (uint32_t o = 0; o < room.scene.objects.size(); ++o) {
        const Object& obj = room.scene.objects[o];
        const io::LightmapTexels texels = io::lightmapTexels(room.scene, o, options);
        const io::Lightmap lm = io::bakeLightmap(room.scene, field, nullptr, o, options);
        ASSERT_EQ(texels.width, lm.width);
        ASSERT_EQ(texels.height, lm.height);
        const size_t count = size_t(lm.width) * size_t(lm.height);
        ASSERT_EQ(texels.face.size(), count);
        ASSERT_EQ(texels.point.size(), count);
        ASSERT_EQ(texels.area, lm.texelArea);
        size_t sampled = 0;
        for (size_t i = 0; i < count; ++i) {
            const io::TexelState state = texels.state[i];
            EXPECT_NE(state, io::TexelState::Dilated);
            if (lm.state[i] != io::TexelState::Dilated) {
                EXPECT_EQ(state, lm.state[i]) << i;
            }
            if (texels.face[i] == io::LightmapTexels::kNoFace) {
                EXPECT_EQ(state, io::TexelState::Empty) << i;
                EXPECT_EQ(texels.area[i], 0.0f) << i;
                continue;
            }
            ++sampled;
            ASSERT_LT(texels.face[i], obj.faces.size());
            EXPECT_NE(state, io::TexelState::Empty) << i;
            const Face& face = obj.faces[texels.face[i]];
            const Vec3 n = faceNormal(obj, face);
            EXPECT_NEAR(dot(texels.point[i] - obj.positions[face.v[0]], n), 0.0, 1e-9) << i;
            const Rgb b = field.radiosityAt(o, texels.face[i],
                                            rootParamFromWorld(obj, face, texels.point[i])) *
                          kInvPi;
            for (int c = 0; c < 3; ++c)
                EXPECT_EQ(lm.radiance[i * 3 + size_t(c)], float(b[c])) << i << " channel " << c;
        }
        EXPECT_GT(sampled, count / 2) << obj.name;
    }
    EXPECT_THROW(io::lightmapTexels(room.scene, uint32_t(room.scene.objects.size()), options),
                 std::out_of_range);
}

TEST(Lightmap, NoLightLeaksAcrossCharts) {
    Scene scene;
    const uint32_t m = test::addMaterial(scene, "white", {0.5, 0.5, 0.5});
    const uint32_t l = test::addQuads(scene, "L", m,
                                      {{Vec3{0, 0, 0}, Vec3{0, 0, 1}, Vec3{1, 0, 1}, Vec3{1, 0, 0}},
                                       {Vec3{0, 0, 0}, Vec3{1, 0, 0}, Vec3{1, 1, 0}, Vec3{0, 1, 0}}});
    Solution s;
    test::addLeaves(s, scene, l, 0, test::uniformGrid(2), [](const Vec3&) { return Rgb{1, 1, 1}; });
    test::addLeaves(s, scene, l, 1, test::uniformGrid(2), [](const Vec3&) { return Rgb{5, 5, 5}; });
    test::finish(s, scene);
    const RadiosityField field(scene, s);
    io::LightmapOptions options;
    options.layout = io::LightmapLayout::PerObject;
    options.maxSize = 64;
    const io::Lightmap lm = io::bakeLightmap(scene, field, nullptr, l, options);
    for (size_t i = 0; i < lm.state.size(); ++i) {
        const float v = lm.radiance[i * 3];
        if (lm.state[i] == io::TexelState::Covered || lm.state[i] == io::TexelState::Edge) {
            ASSERT_TRUE(std::abs(v - 1 / kPi) < 1e-6 || std::abs(v - 5 / kPi) < 1e-6) << i << " " << v;
        } else if (lm.state[i] == io::TexelState::Dilated) {
            ASSERT_TRUE(v >= 1 / kPi - 1e-6 && v <= 5 / kPi + 1e-6);
        }
    }
}

TEST(Lightmap, ExrAttributesChannelsAndPreview) {
    const test::RoomScene room = test::makeRoom();
    io::LightmapOptions options;
    options.layout = io::LightmapLayout::PerObject;
    options.maxSize = 32;
    const fs::path half = writeAll(room.scene, room.solution, options, "half");
    const auto stems = io::lightmapFileStems(room.scene);
    EXPECT_EQ(stems[3], "left_wall");
    EXPECT_EQ(stems[4], "right_wall");
    for (const std::string& stem : stems) {
        const ExrRead r = readExr(half / "lightmaps" / (stem + ".exr"));
        ASSERT_EQ(r.channels.size(), 3u) << stem;
        for (const auto& [name, type] : r.types) EXPECT_EQ(type, Imf::HALF) << name;
        ASSERT_TRUE(r.hasChromaticities);
        EXPECT_FLOAT_EQ(r.chromaticities.red.x, 0.64f);
        EXPECT_FLOAT_EQ(r.chromaticities.white.y, 0.3290f);
        std::ifstream png(half / "lightmaps" / (stem + ".png"), std::ios::binary);
        char sig[8];
        png.read(sig, 8);
        ASSERT_TRUE(png) << stem << ".png";
        EXPECT_EQ(std::string(sig + 1, 3), "PNG");
    }
    options.halfFloat = false;
    options.colorSpace = "acescg";
    options.preview = false;
    const fs::path acescg = writeAll(room.scene, room.solution, options, "acescg_float");
    const ExrRead r = readExr(acescg / "lightmaps" / "floor.exr");
    for (const auto& [name, type] : r.types) EXPECT_EQ(type, Imf::FLOAT) << name;
    EXPECT_FLOAT_EQ(r.chromaticities.red.x, 0.713f);
    EXPECT_FLOAT_EQ(r.chromaticities.white.x, 0.32168f);
    EXPECT_FALSE(fs::exists(acescg / "lightmaps" / "floor.png"));
    fs::remove_all(half);
    fs::remove_all(acescg);
}

// ACEScg output converted back to linear Rec.709 with OCIO matches the Rec.709 output.
// Float: 1e-5 relative. Half: each stored value has relative rounding error <= 2^-11, and
// the AP1 -> Rec.709 matrix has row sums of |coefficients| <= 2.41 (the ACEScg values of a
// texel are at most its max component times 1), so the error is bounded by
// (2.41 + 1)·2^-11 ≈ 1.7e-3 of the texel's largest component; typical (RMS) error is below 1e-3.
TEST(Lightmap, AcescgConvertsBackToRec709) {
    const test::RoomScene room = test::makeRoom();
    io::LightmapOptions options;
    options.layout = io::LightmapLayout::PerObject;
    options.maxSize = 32;
    options.preview = false;
    options.halfFloat = false;
    const fs::path ref = writeAll(room.scene, room.solution, options, "rec709");
    options.colorSpace = "acescg";
    const fs::path f32 = writeAll(room.scene, room.solution, options, "acescg32");
    options.halfFloat = true;
    const fs::path f16 = writeAll(room.scene, room.solution, options, "acescg16");
    auto config = OCIO::Config::CreateFromFile(DIRCLUST_SOURCE_DIR "/exporters/ocio/config.ocio");
    auto back = config->getProcessor("acescg", "lin_rec709")->getDefaultCPUProcessor();
    for (const fs::path& dir : {f32, f16}) {
        const bool isHalf = dir == f16;
        double sq = 0, norm = 0;
        for (const std::string& stem : io::lightmapFileStems(room.scene)) {
            const ExrRead a = readExr(ref / "lightmaps" / (stem + ".exr"));
            const ExrRead b = readExr(dir / "lightmaps" / (stem + ".exr"));
            ASSERT_EQ(a.width, b.width);
            for (size_t i = 0; i < a.channels.at("R").size(); ++i) {
                float v[3] = {b.channels.at("R")[i], b.channels.at("G")[i], b.channels.at("B")[i]};
                back->applyRGB(v);
                const float w[3] = {a.channels.at("R")[i], a.channels.at("G")[i], a.channels.at("B")[i]};
                const float big = std::max(w[0], std::max(w[1], w[2]));
                for (int c = 0; c < 3; ++c) {
                    const double bound = isHalf ? 3.41 * std::ldexp(1.0, -11) * big : 1e-5 * big + 1e-7;
                    ASSERT_LE(std::abs(v[c] - w[c]), bound + 1e-7) << stem << " texel " << i << " channel " << c;
                    sq += double(v[c] - w[c]) * (v[c] - w[c]);
                    norm += double(w[c]) * w[c];
                }
            }
        }
        EXPECT_LT(std::sqrt(sq / norm), isHalf ? 1e-3 : 1e-6);
    }
    fs::remove_all(ref);
    fs::remove_all(f32);
    fs::remove_all(f16);
}

// A quad lit by (a) one distant source of perpendicular irradiance E from direction d and
// (b) a uniform environment of radiance L; the sh channels must follow docs/lightmaps.md.
TEST(Lightmap, DirectionalSh1Normalisation) {
    Scene scene;
    const uint32_t m = test::addMaterial(scene, "white", {0.5, 0.5, 0.5});
    const uint32_t q = test::addQuads(scene, "q", m, {{Vec3{0, 0, 0}, Vec3{1, 0, 0}, Vec3{1, 1, 0}, Vec3{0, 1, 0}}});
    Solution s;
    test::addLeaves(s, scene, q, 0, test::uniformGrid(2), [](const Vec3&) { return Rgb{1, 1, 1}; });
    test::finish(s, scene);
    const Vec3 d = normalize(Vec3{1, 2, 3});
    const double E = 2.0, L = 0.7;
    const double y00 = 0.5 / std::sqrt(kPi), y1 = std::sqrt(3 / (4 * kPi));
    // The documented constants are those of sh.h.
    double y[4];
    shEvaluate(1, d, y);
    EXPECT_NEAR(y[0], y00, 1e-12);
    EXPECT_NEAR(y[1], y1 * d.y, 1e-12);
    EXPECT_NEAR(y[2], y1 * d.z, 1e-12);
    EXPECT_NEAR(y[3], y1 * d.x, 1e-12);
    io::LightmapOptions options;
    options.layout = io::LightmapLayout::PerObject;
    options.maxSize = 16;
    options.halfFloat = false;
    options.preview = false;
    options.directionalSh1 = true;
    for (int kase = 0; kase < 2; ++kase) {
        Solution sol = s;
        sol.incidentSh1.resize(sol.elements.size());
        for (auto& sh : sol.incidentSh1) {
            if (kase == 0)
                for (int k = 0; k < 4; ++k) sh[size_t(k)] = Rgb(E * y[k]);  // distant source
            else
                sh = {Rgb(2 * std::sqrt(kPi) * L), Rgb(0), Rgb(0), Rgb(0)};  // uniform environment
        }
        const fs::path dir = writeAll(scene, sol, options, "sh" + std::to_string(kase));
        const ExrRead r = readExr(dir / "lightmaps" / "q.exr");
        EXPECT_EQ(r.channels.size(), 15u);
        const size_t i = size_t(r.height / 2) * size_t(r.width) + size_t(r.width / 2);
        const double c00 = r.channels.at("sh.Y00.G")[i];
        const double c1m1 = r.channels.at("sh.Y1m1.G")[i];
        const double c10 = r.channels.at("sh.Y10.G")[i];
        const double c11 = r.channels.at("sh.Y11.G")[i];
        auto irradiance = [&](const Vec3& n) {
            return kPi * c00 * y00 + (2 * kPi / 3) * y1 * (c1m1 * n.y + c10 * n.z + c11 * n.x);
        };
        if (kase == 0) {
            EXPECT_NEAR(c00, E / (2 * std::sqrt(kPi)), 1e-6);
            EXPECT_NEAR(c11, y1 * E * d.x, 1e-6);
            EXPECT_NEAR(c1m1, y1 * E * d.y, 1e-6);
            EXPECT_NEAR(c10, y1 * E * d.z, 1e-6);
            // L1 irradiance of a distant source: E·(1/4 + n·d/2) (0.75 E facing it).
            EXPECT_NEAR(irradiance(d), 0.75 * E, 1e-6);
            EXPECT_NEAR(irradiance(-d), -0.25 * E, 1e-6);
        } else {
            EXPECT_NEAR(c00, 3.5449077 * L, 1e-6);
            EXPECT_NEAR(irradiance({0, 0, 1}), kPi * L, 1e-6);  // exact for a uniform field
            EXPECT_NEAR(c10, 0, 1e-9);
        }
        fs::remove_all(dir);
    }
}

TEST(Lightmap, UsesInputUvs) {
    Scene scene;
    const uint32_t m = test::addMaterial(scene, "white", {0.5, 0.5, 0.5});
    const uint32_t q = test::addQuads(scene, "q", m, {{Vec3{0, 0, 0}, Vec3{2, 0, 0}, Vec3{2, 2, 0}, Vec3{0, 2, 0}}});
    Object& o = scene.objects[q];
    o.uvs = {{0.1, 0.1}, {0.9, 0.1}, {0.9, 0.9}, {0.1, 0.9}};
    o.faces[0].uv = {0, 1, 2, 3};
    Solution s;
    test::addLeaves(s, scene, q, 0, test::uniformGrid(4), [](const Vec3& p) { return Rgb{1 + p.x, 1, 1}; });
    test::finish(s, scene);
    io::LightmapOptions options;
    options.layout = io::LightmapLayout::PerObject;
    options.texelsPerUnit = 10;
    const io::LightmapUvs uvs = io::lightmapUvs(scene, q, options);
    EXPECT_TRUE(uvs.fromInput);
    EXPECT_EQ(uvs.width, 25);  // 10 texels/unit × 2 units over 0.8 of the texture
    const RadiosityField field(scene, s);
    const io::Lightmap lm = io::bakeLightmap(scene, field, nullptr, q, options);
    // u = 0.1 is x = 0; B rises with x, and v is up: the left column is darkest.
    const int row = lm.height / 2;
    EXPECT_LT(lm.radiance[(size_t(row) * size_t(lm.width) + 4) * 3], lm.radiance[(size_t(row) * size_t(lm.width) + 20) * 3]);
    o.faces[0].uv = {0, 1, 2, 7};
    try {
        io::lightmapUvs(scene, q, options);
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("UV index 7"), std::string::npos) << e.what();
    }
}

void expectLightmapError(const io::LightmapOptions& options, const Solution& s, const Scene& scene,
                         const std::string& needle) {
    const fs::path dir = fs::temp_directory_path() / "dirclust_lightmap_test_err";
    try {
        io::OutputStage stage(dir);
        io::writeLightmaps(stage, scene, s, options);
        FAIL() << "no error, expected " << needle;
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
    fs::remove_all(dir);
}

TEST(Lightmap, ErrorsNameTheProblem) {
    const test::RoomScene room = test::makeRoom();
    io::LightmapOptions options;
    options.layout = io::LightmapLayout::PerObject;
    options.colorSpace = "no_such_space";
    expectLightmapError(options, room.solution, room.scene, "no colour space \"no_such_space\"");
    options.colorSpace = "srgb_display";
    expectLightmapError(options, room.solution, room.scene, "not scene-linear");
    options.colorSpace = "lin_rec709";
    options.directionalSh1 = true;
    expectLightmapError(options, room.solution, room.scene, "directional sh1");
    options.directionalSh1 = false;
    options.maxSize = 4;
    expectLightmapError(options, room.solution, room.scene, "lightmap_size = 4");
    options.maxSize = 64;
    ::setenv("OCIO", "/nonexistent/config.ocio", 1);
    expectLightmapError(options, room.solution, room.scene, "$OCIO=/nonexistent/config.ocio");
    ::unsetenv("OCIO");
}

std::string fileBytes(const fs::path& file) {
    std::ifstream in(file, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// Objects are baked and written in parallel: the files must not depend on the thread count,
// and a failure must name the first failing object whatever the scheduling.
TEST(Lightmap, FilesAreByteIdenticalAcrossThreadCountsAndErrorsComeInObjectOrder) {
    const test::RoomScene room = test::makeRoom();
    io::LightmapOptions options;
    options.layout = io::LightmapLayout::PerObject;
    options.maxSize = 48;
    options.directionalSh1 = false;
    fs::path one, all;
    {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
        one = writeAll(room.scene, room.solution, options, "threads1");
    }
    {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 4);
        all = writeAll(room.scene, room.solution, options, "threads4");
    }
    size_t files = 0;
    for (const std::string& stem : io::lightmapFileStems(room.scene))
        for (const char* ext : {".exr", ".png"}) {
            const std::string a = fileBytes(one / "lightmaps" / (stem + ext));
            ASSERT_FALSE(a.empty()) << stem << ext;
            EXPECT_EQ(a, fileBytes(all / "lightmaps" / (stem + ext))) << stem << ext;
            ++files;
        }
    EXPECT_EQ(files, 2 * room.scene.objects.size());
    fs::remove_all(one);
    fs::remove_all(all);

    // Every object's atlas is too large: the first object's error is the one reported.
    options.texelsPerUnit = 1e7;
    for (int run = 0; run < 4; ++run) {
        const fs::path dir = fs::temp_directory_path() / "dirclust_lightmap_test_order";
        fs::remove_all(dir);
        try {
            io::OutputStage stage(dir);
            io::writeLightmaps(stage, room.scene, room.solution, options);
            FAIL() << "no error";
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find("lightmap of " + room.scene.objects[0].name + ":"),
                      std::string::npos) << e.what();
        }
        fs::remove_all(dir);
    }
}

}  // namespace
}  // namespace dirclust
