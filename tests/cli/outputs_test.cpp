// What a solve leaves in its output directory when it replaces an earlier solve's outputs.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "cli/cli_process.h"

namespace dirclust::clitest {
namespace {

const fs::path kExamples = fs::path(DIRCLUST_SOURCE_DIR) / "examples";

// A per-object solve, then an atlas solve into the same directory: the per-object
// lightmaps go (they would not match the new scene.usda or atlas.json), a file of the
// user's in lightmaps/ stays; and a solve with --lightmaps none leaves no lightmap behind.
TEST(Outputs, ASolveReplacesTheLightmapsOfAnEarlierSolve) {
    const TempDir dir("outputs");
    const std::string scene = (kExamples / "simple" / "scene.json").string();
    const fs::path out = dir / "out";
    RunResult r = runCli({"-q", "solve", scene, "--out", out.string(), "--lightmaps", "per-object", "--final-gather", "off",
                          "--lightmap-size", "32"});
    ASSERT_EQ(r.exitStatus, 0) << r.describe();
    size_t perObject = 0;
    for (const auto& e : fs::directory_iterator(out / "lightmaps")) perObject += e.path().extension() == ".exr";
    ASSERT_GE(perObject, 2u);
    writeFile(out / "lightmaps" / "notes.txt", "mine");

    r = runCli({"-q", "solve", scene, "--out", out.string(), "--final-gather", "off", "--texel-density", "8"});
    ASSERT_EQ(r.exitStatus, 0) << r.describe();
    std::vector<std::string> files;
    for (const auto& e : fs::directory_iterator(out / "lightmaps")) files.push_back(e.path().filename().string());
    std::sort(files.begin(), files.end());
    EXPECT_EQ(files, (std::vector<std::string>{"atlas.json", "atlas0.exr", "atlas0.png", "notes.txt"}));
    EXPECT_EQ(readFile(out / "lightmaps" / "notes.txt"), "mine");

    r = runCli({"-q", "solve", scene, "--out", out.string(), "--final-gather", "off", "--lightmaps", "none"});
    ASSERT_EQ(r.exitStatus, 0) << r.describe();
    files.clear();
    for (const auto& e : fs::directory_iterator(out / "lightmaps")) files.push_back(e.path().filename().string());
    EXPECT_EQ(files, (std::vector<std::string>{"notes.txt"}));
    EXPECT_EQ(readFile(out / "scene.usda").find("lightmaps/"), std::string::npos);
}

}  // namespace
}  // namespace dirclust::clitest
