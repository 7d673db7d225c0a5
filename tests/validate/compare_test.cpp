// compare on hand-computed inputs.
#include "dirclust/validate/compare.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <unistd.h>

#include "dirclust/error.h"
#include "dirclust/io/exr_image.h"
#include "dirclust/io/lightmap.h"
#include "support/temp_dir.h"

using namespace dirclust;
namespace fs = std::filesystem;

namespace {

// Reference B: |B_ref|² per face = 3, 4, 0; areas 1, 2, 1.
const char* const kReference =
    "object,face,area,r,g,b,se_r,se_g,se_b\n"
    "wall,0,1,1,1,1,0.1,0,0\n"
    "wall,1,2,2,0,0,0,0,0\n"
    "\"a,b\",0,1,0,0,0,0,0,0\n";
// A: differences (0,0,1), (−1,0,0), 0, so Σ A|ΔB|² = 1·1 + 2·1 = 3 and Σ A|B_ref|² = 3 + 8 = 11.
const char* const kSolution =
    "object,face,area,r,g,b\n"
    "wall,0,1,1,1,2\n"
    "wall,1,2,1,0,0\n"
    "\"a,b\",0,1,0,0,0\n";

io::FacesCsv parse(const std::string& text, const char* name) {
    return io::parseFacesCsv(text, name);
}

std::string compareError(const std::string& a, const std::string& b) {
    try {
        validate::compareFaces(parse(a, "A"), parse(b, "B"), "A", "B");
    } catch (const Error& e) {
        return e.what();
    }
    return "no error";
}

using test::TempDir;

}  // namespace

TEST(Compare, KnownNumbers) {
    const validate::CompareResult r =
        validate::compareFaces(parse(kSolution, "A"), parse(kReference, "B"), "A", "B");
    EXPECT_EQ(r.faces, 3u);
    EXPECT_NEAR(r.relativeRms, std::sqrt(3.0 / 11.0), 1e-15);
    ASSERT_TRUE(r.referenceNoise.has_value());
    EXPECT_NEAR(*r.referenceNoise, std::sqrt(0.01 / 11.0), 1e-15);
    ASSERT_EQ(r.objects.size(), 2u);
    EXPECT_EQ(r.objects[0].name, "wall");
    EXPECT_DOUBLE_EQ(r.objects[0].area, 3.0);
    EXPECT_EQ(r.objects[0].faces, 2u);
    EXPECT_NEAR(r.objects[0].relativeRms, std::sqrt(3.0 / 11.0), 1e-15);
    EXPECT_EQ(r.objects[1].name, "a,b");
    EXPECT_EQ(r.objects[1].relativeRms, 0.0);  // both zero
    ASSERT_TRUE(r.worstFace.has_value());
    EXPECT_EQ(r.worstFace->object, "wall");
    EXPECT_EQ(r.worstFace->face, 0u);
    EXPECT_NEAR(r.worstFace->relativeError, 1 / std::sqrt(3.0), 1e-15);  // vs 1/2 for face 1

    // Against itself: zero error; without se columns in B: no noise floor.
    const validate::CompareResult self =
        validate::compareFaces(parse(kSolution, "A"), parse(kSolution, "A"), "A", "A");
    EXPECT_EQ(self.relativeRms, 0.0);
    EXPECT_FALSE(self.referenceNoise.has_value());
}

TEST(Compare, ZeroReferenceWithErrorIsNaN) {
    const validate::CompareResult r =
        validate::compareFaces(parse("object,face,area,r,g,b\nq,0,1,1,0,0\n", "A"),
                               parse("object,face,area,r,g,b\nq,0,1,0,0,0\n", "B"), "A", "B");
    EXPECT_TRUE(std::isnan(r.relativeRms));
    EXPECT_FALSE(r.worstFace.has_value());
    const nlohmann::json doc = nlohmann::json::parse(validate::compareJson(r, "a", "b"));
    EXPECT_TRUE(doc["rel_rms"].is_null());
}

TEST(Compare, MismatchedFaceListsNameTheRow) {
    const std::string header = "object,face,area,r,g,b\n";
    EXPECT_NE(
        compareError(header + "w,0,1,1,1,1\nw,1,1,1,1,1\n", header + "w,0,1,1,1,1\nw,2,1,1,1,1\n")
            .find("face lists differ at row 2: A line 3 (w, face 1) vs B line 3 (w, face 2)"),
        std::string::npos);
    EXPECT_NE(compareError(header + "w,0,1,1,1,1\n", header + "v,0,1,1,1,1\n")
                  .find("row 1: A line 2 (w, face 0) vs B line 2 (v, face 0)"),
              std::string::npos);
    EXPECT_NE(compareError(header + "w,0,1,1,1,1\n", header + "w,0,1.5,1,1,1\n").find("has area"),
              std::string::npos);
    EXPECT_NE(compareError(header + "w,0,1,1,1,1\n", header + "w,0,1,1,1,1\nw,1,1,1,1,1\n")
                  .find("row 2: B line 3 (w, face 1) has no counterpart in A (1 vs 2 rows)"),
              std::string::npos);
}

TEST(Compare, Directories) {
    const TempDir a("a"), b("b");
    a.write("faces.csv", kSolution);
    b.write("faces.csv", kReference);
    a.write("report.json", R"({"clustering": "directional", "timing_s": {"total": 1.5}})");
    b.write("report.json", R"({"method": "monte-carlo", "timing_s": {"total": 20}})");
    // Images: pixel differences (0,0,0), (1,1,1); Σ|ΔL|² = 3, Σ|L_ref|² = 6.
    io::writeExrRgb(a.path() / "render.exr", 2, 1, {1, 1, 1, 2, 2, 2}, false);
    io::writeExrRgb(b.path() / "render.exr", 2, 1, {1, 1, 1, 1, 1, 1}, true);
    const validate::CompareResult r = validate::compareDirectories(a.path(), b.path());
    EXPECT_NEAR(r.relativeRms, std::sqrt(3.0 / 11.0), 1e-15);
    ASSERT_TRUE(r.imageRelativeRms.has_value());
    EXPECT_NEAR(*r.imageRelativeRms, std::sqrt(0.5), 1e-12);
    ASSERT_TRUE(r.reportA && r.reportB);
    EXPECT_EQ(r.reportA->method, "directional");
    EXPECT_EQ(r.reportB->method, "monte-carlo");
    EXPECT_DOUBLE_EQ(*r.reportB->totalSeconds, 20.0);

    const nlohmann::json doc = nlohmann::json::parse(validate::compareJson(r, "A_DIR", "B_DIR"));
    EXPECT_NEAR(doc["rel_rms"].get<double>(), std::sqrt(3.0 / 11.0), 1e-15);
    EXPECT_EQ(doc["faces"], 3);
    EXPECT_EQ(doc["b"], "B_DIR");
    EXPECT_EQ(doc["max_face_rel_error"]["object"], "wall");
    EXPECT_EQ(doc["objects"][1]["name"], "a,b");
    EXPECT_NEAR(doc["image"]["rel_rms"].get<double>(), std::sqrt(0.5), 1e-12);
    EXPECT_EQ(doc["reports"]["a"]["timing_total_s"], 1.5);

    io::writeExrRgb(b.path() / "render.exr", 1, 2, {1, 1, 1, 1, 1, 1}, false);
    EXPECT_THROW(validate::compareDirectories(a.path(), b.path()), Error);
    fs::remove(b.path() / "render.exr");
    EXPECT_FALSE(validate::compareDirectories(a.path(), b.path()).imageRelativeRms.has_value());
    b.write("report.json", "{not json");
    try {
        validate::compareDirectories(a.path(), b.path());
        FAIL() << "expected an error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("report.json: not valid JSON"), std::string::npos)
            << e.what();
    }
    fs::remove(b.path() / "faces.csv");
    try {
        validate::compareDirectories(a.path(), b.path());
        FAIL() << "expected an error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("faces.csv: cannot read"), std::string::npos)
            << e.what();
    }
}

// ---------------------------------------------------------------------------------------
// Noise removal, regions and lightmaps (docs/compare.md).

namespace {

io::ExrRgbImage image(int width, int height, std::vector<float> rgb) {
    io::ExrRgbImage i;
    i.width = width;
    i.height = height;
    i.rgb = std::move(rgb);
    return i;
}

std::string errorOf(const std::function<void()>& f) {
    try {
        f();
    } catch (const Error& e) {
        return e.what();
    }
    return "no error";
}

// Writes an EXR with channels R, G, B (from interleaved rgb) and the extra named ones.
void writeChannels(const fs::path& file, int width, int height, const std::vector<float>& rgb,
                   const std::vector<std::pair<std::string, std::vector<float>>>& extra = {},
                   bool halfFloat = false, const std::string& colorSpace = "lin_rec709") {
    std::vector<io::ExrChannel> channels;
    const char* names[3] = {"R", "G", "B"};
    const size_t n = size_t(width) * size_t(height);
    for (int c = 0; c < 3; ++c) {
        io::ExrChannel ch{names[c], std::vector<float>(n)};
        for (size_t i = 0; i < n; ++i) ch.values[i] = rgb[3 * i + size_t(c)];
        channels.push_back(ch);
    }
    for (const auto& [name, values] : extra) channels.push_back({name, values});
    fs::create_directories(file.parent_path());
    io::writeExrChannels(file, width, height, channels, halfFloat,
                         io::knownChromaticities(colorSpace));
}

}  // namespace

// a = truth·(1 + β), two references = truth + independent Gaussian noise of deviation σ per
// value. Against their mean m, E|a − m|² = β²|t|² + 3σ²/2 per pixel, and the estimate of
// that noise from the references' difference is unbiased, so the noise removed recovers β.
// Its spread, from the n pixels: with R = Σ|m|² ≈ T = Σ|t|², the estimate of nr²·R is
// Σ|βt|² − 2Σ βt·ē + Σ e1·e2 (ē the mean's noise), of variance 2σ²β²T + 3nσ⁴, so
// sd(nr) ≈ sqrt(2σ²β²T + 3nσ⁴) / (2βT); the test allows 5 sd. R also holds the noise
// (E R = T + 3nσ²/2), which scales nr by sqrt(T/R): that is in the expected value.
TEST(Compare, NoiseRemovalRecoversAKnownError) {
    const int width = 256, height = 256;
    const size_t n = size_t(width) * size_t(height);
    const double beta = 0.02, sigma = 0.05;
    std::mt19937_64 random(12345);
    std::normal_distribution<double> noise(0.0, sigma);
    std::vector<float> a(3 * n), b(3 * n), c(3 * n);
    double truth = 0;
    for (size_t i = 0; i < n; ++i)
        for (int k = 0; k < 3; ++k) {
            const double t = 0.5 + 0.5 * double(i % size_t(width)) / width + 0.1 * k;
            truth += t * t;
            a[3 * i + size_t(k)] = float(t * (1 + beta));
            b[3 * i + size_t(k)] = float(t + noise(random));
            c[3 * i + size_t(k)] = float(t + noise(random));
        }
    const io::ExrRgbImage second = image(width, height, c);
    const validate::ImageComparison r = validate::compareImages(
        image(width, height, a), {}, image(width, height, b), &second, "A", "B", "C");
    const validate::ErrorEstimate& e = r.all;
    ASSERT_TRUE(e.measured && e.referenceNoise && e.noiseRemoved);
    EXPECT_EQ(e.count, n);
    const double meanNoise = 1.5 * double(n) * sigma * sigma;  // E Σ|m − t|²
    const double reference = truth + meanNoise;                 // E Σ|m|²
    const double sd = std::sqrt(2 * sigma * sigma * beta * beta * truth +
                                3 * double(n) * std::pow(sigma, 4)) /
                      (2 * beta * truth);
    EXPECT_LT(5 * sd, 0.1 * beta);  // the check is sharp
    EXPECT_NEAR(*e.noiseRemoved, beta * std::sqrt(truth / reference), 5 * sd);
    // The noise itself and the measured error, each within 1% of what it should be.
    EXPECT_NEAR(*e.referenceNoise, std::sqrt(meanNoise / reference), 0.01 * *e.referenceNoise);
    EXPECT_NEAR(*e.measured, std::sqrt((beta * beta * truth + meanNoise) / reference),
                0.01 * *e.measured);
    EXPECT_GT(*e.measured, 2 * beta);  // without the removal, the noise would dominate
    EXPECT_NEAR(*e.measured * *e.measured,
                *e.noiseRemoved * *e.noiseRemoved + *e.referenceNoise * *e.referenceNoise, 1e-12);
    // Against B alone (the metric without C): its whole noise, 3σ² per pixel, remains.
    EXPECT_NEAR(e.relativeRms,
                std::sqrt((beta * beta * truth + 2 * meanNoise) / (truth + 2 * meanNoise)),
                0.01 * e.relativeRms);
    // An exact A: the noise removed is ~0 (its square is clamped at 0 when negative).
    const validate::ErrorEstimate exact = validate::estimateError(
        std::vector<float>(a.size(), 0.0f), std::vector<float>(a.size(), 0.0f), &c, {}, 3);
    EXPECT_EQ(exact.relativeRms, 0.0);
    EXPECT_EQ(*exact.noiseRemoved, 0.0);
}

// Region codes: 3 at pixel (0,0), 1 on the bottom row, 2 at (5,0) and (5,1), 0 elsewhere;
// B = 1 everywhere. all_but_emitters leaves out (0,0) and the 5 pixels within 2 px of it.
TEST(Compare, RegionsSplitTheImageError) {
    const int w = 6, h = 4;
    std::vector<float> code(size_t(w * h), 0.0f), a(size_t(3 * w * h), 1.0f);
    auto set = [&](int x, int y, float c, float value) {
        code[size_t(y * w + x)] = c;
        for (int k = 0; k < 3; ++k) a[size_t(3 * (y * w + x) + k)] = value;
    };
    set(0, 0, 3, 3.0f);                               // emitter: error 2
    for (int x = 0; x < w; ++x) set(x, 3, 1, 1.5f);   // edges: error 0.5
    set(5, 0, 2, 0.5f);                               // penumbrae: error 0.5
    set(5, 1, 2, 0.5f);
    set(1, 0, 0, 2.0f);                               // smooth, next to the emitter: error 1
    const io::ExrRgbImage b = image(w, h, std::vector<float>(size_t(3 * w * h), 1.0f));
    const validate::ImageComparison r =
        validate::compareImages(image(w, h, a), code, b, nullptr, "A", "B");
    std::map<std::string, validate::ErrorEstimate> regions;
    for (const auto& region : r.regions) regions[region.name] = region.error;
    ASSERT_EQ(r.regions.size(), 6u);
    EXPECT_EQ(r.regions[0].name, "all");
    EXPECT_EQ(regions["all"].count, 24u);
    EXPECT_NEAR(regions["all"].relativeRms, std::sqrt(21.0 / 72.0), 1e-12);
    EXPECT_EQ(regions["smooth"].count, 15u);
    EXPECT_NEAR(regions["smooth"].relativeRms, std::sqrt(3.0 / 45.0), 1e-12);
    EXPECT_EQ(regions["edges"].count, 6u);
    EXPECT_NEAR(regions["edges"].relativeRms, 0.5, 1e-12);
    EXPECT_EQ(regions["penumbrae"].count, 2u);
    EXPECT_NEAR(regions["penumbrae"].relativeRms, 0.5, 1e-12);
    EXPECT_EQ(regions["emitters"].count, 1u);
    EXPECT_NEAR(regions["emitters"].relativeRms, 2.0, 1e-12);
    EXPECT_EQ(regions["all_but_emitters"].count, 18u);
    EXPECT_NEAR(regions["all_but_emitters"].relativeRms, 1.0 / 3.0, 1e-12);
    EXPECT_FALSE(regions["all"].measured.has_value());  // no second reference

    // Without a region channel, only "all".
    EXPECT_EQ(validate::compareImages(image(w, h, a), {}, b, nullptr, "A", "B").regions.size(), 1u);
    // A code that is none of 0..3 names the pixel and the value.
    code[size_t(2 * w + 4)] = 7;
    EXPECT_NE(errorOf([&] {
                  validate::compareImages(image(w, h, a), code, b, nullptr, "A.exr", "B");
              }).find("A.exr: channel 'region' has value 7 at pixel (4, 2)"),
              std::string::npos);
}

TEST(Compare, MismatchedImageSizesNameBothFiles) {
    const io::ExrRgbImage a = image(2, 1, {1, 1, 1, 1, 1, 1}), c = image(1, 2, {1, 1, 1, 1, 1, 1});
    EXPECT_EQ(errorOf([&] { validate::compareImages(a, {}, c, nullptr, "a.exr", "b.exr"); }),
              "a.exr is 2x1 but b.exr is 1x2");
    EXPECT_EQ(errorOf([&] { validate::compareImages(a, {}, a, &c, "a.exr", "b.exr", "c.exr"); }),
              "c.exr is 1x2 but b.exr is 2x1");
}

// Directories with render.exr (A with a region channel) and a second reference: the JSON
// keys of docs/compare.md; the region channel is read when present and optional.
TEST(Compare, DirectoriesWithASecondReference) {
    const TempDir a("ra"), b("rb"), c("rc");
    for (const TempDir* d : {&a, &b, &c}) d->write("faces.csv", kReference);
    a.write("faces.csv", kSolution);
    // A: (1, 2); B: (1, 1); C: (1, 3) per pixel, grey. m = (1, 2): A is exact against it.
    writeChannels(a.path() / "render.exr", 2, 1, {1, 1, 1, 2, 2, 2}, {{"region", {0, 2}}});
    io::writeExrRgb(b.path() / "render.exr", 2, 1, {1, 1, 1, 1, 1, 1}, false);
    io::writeExrRgb(c.path() / "render.exr", 2, 1, {1, 1, 1, 3, 3, 3}, false);
    EXPECT_EQ(io::readExrChannel(a.path() / "render.exr", "region"), (std::vector<float>{0, 2}));
    EXPECT_TRUE(io::readExrChannel(b.path() / "render.exr", "region").empty());

    const validate::CompareResult r = validate::compareDirectories(a.path(), b.path(), c.path());
    const nlohmann::json doc = nlohmann::json::parse(validate::compareJson(r, "A", "B", "C"));
    EXPECT_EQ(doc["c"], "C");
    EXPECT_NEAR(doc["rel_rms"].get<double>(), std::sqrt(3.0 / 11.0), 1e-15);  // faces: vs B
    const nlohmann::json& image = doc["image"];
    EXPECT_NEAR(image["rel_rms"].get<double>(), std::sqrt(0.5), 1e-12);  // vs B, as without C
    EXPECT_EQ(image["rel_rms_measured"], 0.0);
    // Σ|B − C|²/4 = 3, Σ|m|² = 15.
    EXPECT_NEAR(image["reference_noise_rel_rms"].get<double>(), std::sqrt(0.2), 1e-12);
    EXPECT_EQ(image["rel_rms_noise_removed"], 0.0);
    for (const char* name : {"all", "smooth", "edges", "penumbrae", "emitters", "all_but_emitters"})
        ASSERT_TRUE(image["regions"].contains(name)) << name;
    EXPECT_EQ(image["regions"]["penumbrae"]["pixels"], 1);
    EXPECT_NEAR(image["regions"]["penumbrae"]["rel_rms"].get<double>(), 1.0, 1e-12);  // 2 vs 1
    EXPECT_NEAR(image["regions"]["penumbrae"]["reference_noise_rel_rms"].get<double>(),
                std::sqrt(3.0 / 12.0), 1e-12);
    EXPECT_EQ(image["regions"]["edges"]["pixels"], 0);
    EXPECT_TRUE(image["regions"]["edges"]["rel_rms"].is_null());
    EXPECT_TRUE(doc["lightmaps"].is_null());

    // Without C: today's keys, no noise keys; without a region channel: only "all".
    writeChannels(a.path() / "render.exr", 2, 1, {1, 1, 1, 2, 2, 2});
    const nlohmann::json one = nlohmann::json::parse(
        validate::compareJson(validate::compareDirectories(a.path(), b.path()), "A", "B"));
    EXPECT_FALSE(one.contains("c"));
    EXPECT_FALSE(one["image"].contains("rel_rms_measured"));
    EXPECT_EQ(one["image"]["regions"].size(), 1u);
    EXPECT_NEAR(one["image"]["regions"]["all"]["rel_rms"].get<double>(), std::sqrt(0.5), 1e-12);

    // C must have what B has, of the same size.
    fs::remove(c.path() / "render.exr");
    EXPECT_NE(errorOf([&] { validate::compareDirectories(a.path(), b.path(), c.path()); })
                  .find((c.path() / "render.exr").string() + ": missing"),
              std::string::npos);
    io::writeExrRgb(c.path() / "render.exr", 1, 1, {1, 1, 1}, false);
    EXPECT_NE(errorOf([&] { validate::compareDirectories(a.path(), b.path(), c.path()); })
                  .find((c.path() / "render.exr").string() + " is 1x1 but " +
                        (b.path() / "render.exr").string() + " is 2x1"),
              std::string::npos);
    EXPECT_NE(errorOf([&] { validate::compareDirectories(a.path(), b.path(), a.path() / "nowhere"); })
                  .find("nowhere: not a directory"),
              std::string::npos);
}

// Lightmaps against a reference's (R, G, B and "area"): texels of area 0 are left out, the
// others weigh by their area; emitters are told by the reference's report.json.
TEST(Compare, Lightmaps) {
    const TempDir a("la"), b("lb"), c("lc");
    a.write("faces.csv", kSolution);  // B has none: faces are not compared
    // wall: B = 1, areas 1, 2, 0, 1; A differs by 1 on the area-2 texel and by 4 on the empty one.
    writeChannels(a.path() / "lightmaps/wall.exr", 2, 2, {1, 1, 1, 2, 2, 2, 5, 5, 5, 1, 1, 1}, {},
                  true);
    writeChannels(b.path() / "lightmaps/wall.exr", 2, 2, std::vector<float>(12, 1.0f),
                  {{"area", {1, 2, 0, 1}}});
    // lamp: exact, B = 10 on one texel of area 1.
    writeChannels(a.path() / "lightmaps/lamp.exr", 1, 1, {10, 10, 10});
    writeChannels(b.path() / "lightmaps/lamp.exr", 1, 1, {10, 10, 10}, {{"area", {1}}});
    writeChannels(a.path() / "lightmaps/extra.exr", 1, 1, {1, 1, 1});
    b.write("report.json", R"({"method": "reference-lightmaps", "objects": [
        {"name": "wall", "file": "lightmaps/wall.exr", "emitter": false},
        {"name": "lamp", "file": "lightmaps/lamp.exr", "emitter": true}]})");
    for (const char* name : {"wall.exr", "lamp.exr"})
        fs::copy_file(b.path() / "lightmaps" / name, (fs::create_directories(c.path() / "lightmaps"),
                                                    c.path() / "lightmaps" / name));
    // C: the wall's area-2 texel is 1.5 instead of 1, so m = 1.25 there.
    writeChannels(c.path() / "lightmaps/wall.exr", 2, 2, {1, 1, 1, 1.5, 1.5, 1.5, 1, 1, 1, 1, 1, 1},
                  {{"area", {1, 2, 0, 1}}});

    const validate::CompareResult r = validate::compareDirectories(a.path(), b.path());
    EXPECT_EQ(r.faces, 0u);
    ASSERT_TRUE(r.lightmaps.has_value());
    const validate::LightmapComparison& lm = *r.lightmaps;
    EXPECT_EQ(lm.all.count, 4u);
    EXPECT_NEAR(lm.all.relativeRms, std::sqrt(6.0 / 312.0), 1e-7);
    ASSERT_TRUE(lm.allButEmitters.has_value());
    EXPECT_NEAR(lm.allButEmitters->relativeRms, std::sqrt(0.5), 1e-7);
    ASSERT_EQ(lm.objects.size(), 2u);
    EXPECT_EQ(lm.objects[0].name, "lamp");  // file name order
    EXPECT_TRUE(lm.objects[0].emitter);
    EXPECT_EQ(lm.objects[0].error.relativeRms, 0.0);
    EXPECT_EQ(lm.objects[1].error.count, 3u);
    EXPECT_EQ(lm.notInReference, std::vector<std::string>{"extra"});
    const nlohmann::json doc = nlohmann::json::parse(validate::compareJson(r, "A", "B"));
    EXPECT_EQ(doc["faces"], 0);
    EXPECT_TRUE(doc["rel_rms"].is_null());
    EXPECT_TRUE(doc["image"].is_null());
    EXPECT_EQ(doc["lightmaps"]["texels"], 4);
    EXPECT_FALSE(doc["lightmaps"].contains("rel_rms_noise_removed"));
    EXPECT_EQ(doc["lightmaps"]["objects"][1]["name"], "wall");
    EXPECT_EQ(doc["lightmaps"]["not_in_reference"][0], "extra");

    // With C: m = 1.25 on the area-2 texel; Σ w|A − m|² = 2·3·0.75², Σ w|B − C|²/4 =
    // 2·3·0.25/4, Σ w|m|² = 3·(1 + 2·1.5625 + 1) + 300.
    const validate::CompareResult r2 = validate::compareDirectories(a.path(), b.path(), c.path());
    const validate::ErrorEstimate& e = r2.lightmaps->all;
    const double reference = 3 * (1 + 2 * 1.5625 + 1) + 300;
    EXPECT_NEAR(*e.measured, std::sqrt(6 * 0.5625 / reference), 1e-7);
    EXPECT_NEAR(*e.referenceNoise, std::sqrt(6 * 0.0625 / reference), 1e-7);
    EXPECT_NEAR(*e.noiseRemoved, std::sqrt(6 * (0.5625 - 0.0625) / reference), 1e-7);
    const nlohmann::json doc2 = nlohmann::json::parse(validate::compareJson(r2, "A", "B", "C"));
    for (const char* key :
         {"rel_rms_measured", "reference_noise_rel_rms", "rel_rms_noise_removed"}) {
        EXPECT_TRUE(doc2["lightmaps"][key].is_number()) << key;
        EXPECT_TRUE(doc2["lightmaps"]["all_but_emitters"][key].is_number()) << key;
        EXPECT_TRUE(doc2["lightmaps"]["objects"][0][key].is_number()) << key;
    }

    // Sizes must match: the error names both files.
    writeChannels(a.path() / "lightmaps/wall.exr", 4, 1, std::vector<float>(12, 1.0f));
    EXPECT_NE(errorOf([&] { validate::compareDirectories(a.path(), b.path()); })
                  .find((a.path() / "lightmaps/wall.exr").string() + " is 4x1 but " +
                        (b.path() / "lightmaps/wall.exr").string() + " is 2x2"),
              std::string::npos);
    // Other colour spaces are refused.
    writeChannels(a.path() / "lightmaps/wall.exr", 2, 2, std::vector<float>(12, 1.0f), {}, true,
                  "acescg");
    EXPECT_NE(errorOf([&] { validate::compareDirectories(a.path(), b.path()); })
                  .find("different colour spaces"),
              std::string::npos);
    // Every reference lightmap must be in A.
    fs::remove(a.path() / "lightmaps/wall.exr");
    EXPECT_NE(errorOf([&] { validate::compareDirectories(a.path(), b.path()); })
                  .find((a.path() / "lightmaps/wall.exr").string() + " does not exist"),
              std::string::npos);
    // B's lightmaps without texel areas (a solve's) are not a lightmap reference: no block.
    writeChannels(b.path() / "lightmaps/wall.exr", 2, 2, std::vector<float>(12, 1.0f));
    writeChannels(b.path() / "lightmaps/lamp.exr", 1, 1, {10, 10, 10});
    b.write("faces.csv", kReference);
    EXPECT_FALSE(validate::compareDirectories(a.path(), b.path()).lightmaps.has_value());
}
