// compare on hand-computed inputs.
#include "dirclust/validate/compare.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <unistd.h>

#include "dirclust/error.h"
#include "dirclust/io/exr_image.h"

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

struct TempDir {
    fs::path path;
    explicit TempDir(const std::string& name)
        : path(fs::temp_directory_path() /
               ("dirclust_compare_" + name + "_" + std::to_string(::getpid()))) {
        fs::remove_all(path);
        fs::create_directories(path);
    }
    ~TempDir() { fs::remove_all(path); }
    void write(const std::string& file, const std::string& text) const {
        std::ofstream(path / file, std::ios::binary) << text;
    }
};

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
    io::writeExrRgb(a.path / "render.exr", 2, 1, {1, 1, 1, 2, 2, 2}, false);
    io::writeExrRgb(b.path / "render.exr", 2, 1, {1, 1, 1, 1, 1, 1}, true);
    const validate::CompareResult r = validate::compareDirectories(a.path, b.path);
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

    io::writeExrRgb(b.path / "render.exr", 1, 2, {1, 1, 1, 1, 1, 1}, false);
    EXPECT_THROW(validate::compareDirectories(a.path, b.path), Error);
    fs::remove(b.path / "render.exr");
    EXPECT_FALSE(validate::compareDirectories(a.path, b.path).imageRelativeRms.has_value());
    b.write("report.json", "{not json");
    try {
        validate::compareDirectories(a.path, b.path);
        FAIL() << "expected an error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("report.json: not valid JSON"), std::string::npos)
            << e.what();
    }
    fs::remove(b.path / "faces.csv");
    try {
        validate::compareDirectories(a.path, b.path);
        FAIL() << "expected an error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("faces.csv: cannot read"), std::string::npos)
            << e.what();
    }
}
