// Interrupted and time-limited solves through the dirclust binary:
// SIGINT or SIGTERM in the middle of a solve gives exit status 1, says so, and leaves the
// output directory exactly as it was (no partial file, no staging folder); --time-budget
// returns a complete, valid solution in about the budget.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>

#include "cli/cli_process.h"

namespace dirclust::clitest {
namespace {

/// A room with a 30x30-tessellated floor, a crate and a lamp at a fine epsilon: about 4 s
/// of refinement on one core, and next to nothing to load or build, so that time spent
/// is refinement and solve (what the budget governs) and a signal at 0.3 s lands mid-solve.
void writeSlowScene(const fs::path& dir) {
    const int n = 30;
    std::ostringstream obj;
    for (int i = 0; i <= n; ++i)
        for (int j = 0; j <= n; ++j) obj << "v " << 5.0 * j / n << " 0.001 " << 5.0 * i / n << "\n";
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            const int a = i * (n + 1) + j + 1;  // counter-clockwise seen from above: faces +y
            obj << "f " << a << " " << a + n + 1 << " " << a + n + 2 << " " << a + 1 << "\n";
        }
    writeFile(dir / "floor.obj", obj.str());
    writeFile(dir / "scene.json", R"({
  "format": "dirclust-scene/1",
  "materials": {"wall": {"reflectance": [0.7, 0.7, 0.7]}, "lamp": {"emission": [10, 10, 10]}},
  "objects": [
    {"name": "floor", "material": "wall", "mesh": "floor.obj"},
    {"name": "room", "material": "wall", "box": {"min": [0, 0, 0], "max": [5, 3, 5], "inward": true}},
    {"name": "crate", "material": "wall", "box": {"min": [1, 0, 1.5], "max": [2, 1.2, 2.5]}},
    {"name": "lamp", "material": "lamp", "quad": [[2, 2.99, 2], [3, 2.99, 2], [3, 2.99, 3], [2, 2.99, 3]]}
  ],
  "solver": {"epsilon": 1e-5}
}
)");
}

size_t countLines(const std::string& text) {
    size_t n = 0;
    for (char c : text) n += c == '\n';
    return n;
}

void expectInterruptLeavesOutputAsItWas(int sig, bool outputExistedBefore) {
    TempDir tmp("interrupt");
    writeSlowScene(tmp.path());
    const fs::path out = tmp / "out";
    if (outputExistedBefore) {
        fs::create_directories(out / "lightmaps");
        writeFile(out / "report.json", "{\"from\": \"an earlier run\"}\n");
        writeFile(out / "faces.csv", "object,face,area,r,g,b\nold,0,1,1,1,1\n");
        writeFile(out / "lightmaps" / "old.exr", "not really an EXR");
    }
    const auto before = snapshot(out);

    // Not --quiet: the progress lines on stderr (plain lines, not a terminal) show when the
    // refinement has started; the signal comes 0.3 s into it.
    CliProcess p({"solve", (tmp / "scene.json").string(), "--out", out.string(), "--threads", "1"}, tmp.path());
    ASSERT_TRUE(p.waitForStderr("refine", 60)) << "no refinement progress: " << p.wait(1).describe();
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    ASSERT_TRUE(p.running()) << "the solve ended before the signal: make the scene slower";
    p.sendSignal(sig);
    const RunResult r = p.wait(60);
    EXPECT_FALSE(r.timedOut) << "no exit 60 s after the signal\n" << r.describe();
    EXPECT_EQ(r.signal, 0) << "died of the signal instead of handling it\n" << r.describe();
    EXPECT_EQ(r.exitStatus, 1) << r.describe();
    EXPECT_NE(r.err.find("interrupted"), std::string::npos) << r.describe();
    EXPECT_EQ(r.err.find("solved "), std::string::npos) << "it finished instead: " << r.describe();
    EXPECT_LT(r.seconds, 30.0) << "the signal should stop the solve promptly\n" << r.describe();

    const auto after = snapshot(out);
    if (outputExistedBefore)
        EXPECT_EQ(snapshotDifference(before, after), "");
    else
        for (const auto& [name, content] : after) ADD_FAILURE() << "interrupted run left " << name;
    for (const auto& [name, content] : after)
        EXPECT_EQ(name.find(".dirclust-tmp"), std::string::npos) << "staging folder left: " << name;
}

TEST(Interrupt, SigintLeavesAnExistingOutputDirectoryAsItWas) { expectInterruptLeavesOutputAsItWas(SIGINT, true); }

TEST(Interrupt, SigtermLeavesAnExistingOutputDirectoryAsItWas) { expectInterruptLeavesOutputAsItWas(SIGTERM, true); }

TEST(Interrupt, SigintIntoAFreshOutputDirectoryLeavesNoFiles) { expectInterruptLeavesOutputAsItWas(SIGINT, false); }

TEST(Interrupt, TimeBudgetReturnsAValidCompleteSolution) {
    TempDir tmp("budget");
    writeSlowScene(tmp.path());
    const fs::path out = tmp / "out";
    const double budget = 0.5;
    const RunResult r = runCli({"solve", (tmp / "scene.json").string(), "--out", out.string(), "--quiet", "--threads",
                                "1", "--time-budget", "0.5"},
                               120);
    ASSERT_EQ(r.exitStatus, 0) << r.describe();
    const auto report = nlohmann::json::parse(readFile(out / "report.json"));
    // The budget governs refinement and solve (the final gather and the exports come after
    // and are timed apart); loading and building this scene take well under a second.
    // Machines are noisy: 5x the budget plus a second of overhead.
    EXPECT_LT(report["timing_s"]["solver_total"].get<double>() + report["timing_s"]["load"].get<double>(),
              5 * budget + 1.0)
        << report["timing_s"].dump();

    EXPECT_EQ(report["limits"]["time_budget_s"], budget);
    EXPECT_EQ(report["limits"]["time_budget_exhausted"], true) << report["limits"].dump();
    EXPECT_LT(report["timing_s"]["refine"].get<double>() + report["timing_s"]["solve"].get<double>(), 5 * budget)
        << report["timing_s"].dump();
    EXPECT_TRUE(std::isfinite(report["residual"].get<double>()));
    const size_t polygons = report["input"]["polygons"];
    EXPECT_EQ(polygons, 30u * 30u + 6u + 6u + 1u);

    // faces.csv complete: a header and one finite, non-negative row per input polygon.
    const std::string csv = readFile(out / "faces.csv");
    ASSERT_EQ(countLines(csv), polygons + 1) << csv.substr(0, 200);
    std::istringstream in(csv);
    std::string line;
    std::getline(in, line);
    EXPECT_EQ(line, "object,face,area,r,g,b");
    double lit = 0;
    for (size_t row = 1; std::getline(in, line); ++row) {
        std::istringstream cells(line);
        std::string cell;
        for (int c = 0; c < 6; ++c) {
            ASSERT_TRUE(std::getline(cells, cell, ',')) << "row " << row << ": " << line;
            if (c >= 2) {
                const double v = std::stod(cell);
                ASSERT_TRUE(std::isfinite(v) && v >= 0) << "row " << row << ": " << line;
                if (c >= 3) lit += v;
            }
        }
    }
    EXPECT_GT(lit, 0) << "a budget-limited solution still carries the direct light";
    for (const auto& [name, content] : snapshot(out))
        EXPECT_EQ(name.find(".dirclust-tmp"), std::string::npos) << "staging folder left: " << name;
}

}  // namespace
}  // namespace dirclust::clitest
