// Determinism through the dirclust binary: faces.csv, and the lightmaps
// when the solve writes them, are byte-identical across --threads 1/2/4 and across
// repeated runs with the same flags.
#include <gtest/gtest.h>

#include <map>
#include <string>
#include <vector>

#include "cli/cli_process.h"

namespace dirclust::clitest {
namespace {

const fs::path kExamples = fs::path(DIRCLUST_SOURCE_DIR) / "examples";

/// The outputs that must not depend on scheduling: faces.csv, lightmaps/*.exr and
/// render.exr (the last two when the solve writes them).
std::map<std::string, std::string> deterministicOutputs(const fs::path& out) {
    std::map<std::string, std::string> files;
    files["faces.csv"] = readFile(out / "faces.csv");
    std::error_code ec;
    if (fs::exists(out / "render.exr", ec)) files["render.exr"] = readFile(out / "render.exr");
    if (fs::is_directory(out / "lightmaps", ec))
        for (const auto& entry : fs::directory_iterator(out / "lightmaps"))
            if (entry.path().extension() == ".exr")
                files["lightmaps/" + entry.path().filename().string()] = readFile(entry.path());
    return files;
}

/// The first differing line of two texts, for a failure message that helps.
std::string firstDifference(const std::string& a, const std::string& b) {
    size_t line = 1, start = 0;
    for (size_t i = 0; i < std::min(a.size(), b.size()); ++i) {
        if (a[i] != b[i]) {
            const size_t endA = a.find('\n', i), endB = b.find('\n', i);
            return "line " + std::to_string(line) + ":\n  " + a.substr(start, endA - start) + "\n  " +
                   b.substr(start, endB - start);
        }
        if (a[i] == '\n') {
            ++line;
            start = i + 1;
        }
    }
    return "one is a prefix of the other (" + std::to_string(a.size()) + " vs " + std::to_string(b.size()) + " bytes)";
}

struct Run {
    std::string label;
    std::vector<std::string> extra;
};
const std::vector<Run> kRuns{{"threads 1", {"--threads", "1"}},
                             {"threads 2", {"--threads", "2"}},
                             {"threads 4", {"--threads", "4"}},
                             {"threads 4, again", {"--threads", "4"}}};

/// Solves `scene` once per entry of `runs` and checks that the outputs are the same bytes.
/// `expectLightmaps`: the flags ask for exports, so lightmaps must be there to compare.
void expectSameOutputs(const fs::path& scene, const std::vector<std::string>& flags, bool expectLightmaps,
                       const std::vector<Run>& runs = kRuns) {
    TempDir tmp("determinism");
    std::map<std::string, std::string> reference;
    std::string referenceLabel;
    for (size_t i = 0; i < runs.size(); ++i) {
        const fs::path out = tmp / ("out" + std::to_string(i));
        std::vector<std::string> args{"solve", scene.string(), "--out", out.string(), "--quiet"};
        args.insert(args.end(), flags.begin(), flags.end());
        args.insert(args.end(), runs[i].extra.begin(), runs[i].extra.end());
        const RunResult r = runCli(args);
        ASSERT_EQ(r.exitStatus, 0) << runs[i].label << "\n" << r.describe();
        const auto outputs = deterministicOutputs(out);
        ASSERT_FALSE(outputs.at("faces.csv").empty()) << runs[i].label;
        if (expectLightmaps) {
            ASSERT_GT(outputs.size(), 1u) << "no lightmaps written in " << out;
        }
        if (i == 0) {
            reference = outputs;
            referenceLabel = runs[i].label;
            continue;
        }
        ASSERT_EQ(outputs.size(), reference.size()) << runs[i].label << " wrote other lightmaps than " << referenceLabel;
        for (const auto& [name, bytes] : reference) {
            ASSERT_TRUE(outputs.count(name)) << runs[i].label << " has no " << name;
            EXPECT_TRUE(outputs.at(name) == bytes)
                << name << " differs between " << referenceLabel << " and " << runs[i].label << ": "
                << (name == "faces.csv" ? firstDifference(bytes, outputs.at(name)) : std::string("(binary)"));
        }
    }
}

// 811 objects: gathering their million lightmap texels takes about 15 s a run here, so
// this one compares faces.csv only; the Cornell box below compares the atlas pages and the
// render too (the atlas's own determinism with many objects: Atlas.PagesAreByteIdentical...).
TEST(Determinism, CubesFacesAreByteIdenticalAcrossThreadsAndRuns) {
    expectSameOutputs(kExamples / "cubes" / "scene.json", {"--epsilon", "1e-2", "--no-exports"}, false,
                      {{"threads 1", {"--threads", "1"}},
                       {"threads 2", {"--threads", "2"}},
                       {"threads 4", {"--threads", "4"}},
                       {"threads 4, again", {"--threads", "4"}},
                       {"threads 1, again", {"--threads", "1"}}});
}

TEST(Determinism, CornellBoxFacesAndLightmapsAreByteIdenticalAcrossThreadsAndRuns) {
    expectSameOutputs(kExamples / "cornell-box" / "scene.json", {}, true);
}

}  // namespace
}  // namespace dirclust::clitest
