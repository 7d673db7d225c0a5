// The command line a pipeline scripts: --version, one message for a missing argument or
// command, and report.json naming the build and the command line that made it.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <regex>
#include <string>
#include <vector>

#include "cli/cli_process.h"
#include "dirclust/version.h"

namespace dirclust::clitest {
namespace {

const fs::path kBad = fs::path(DIRCLUST_TEST_DATA_DIR) / "bad";
const std::string kCommands = "solve, render, convert, reference, validate, compare";

/// A commit as the build records it: 12 hex digits ("-dirty" for a changed work tree), or
/// "unknown" when the build had no git checkout.
const std::regex kCommit("[0-9a-f]{12}(-dirty)?|unknown");

TEST(CommandLine, VersionPrintsTheVersionAndCommit) {
    for (const std::vector<std::string>& args : {std::vector<std::string>{"--version"}, {"solve", "--version"}}) {
        const RunResult r = runCli(args, 30);
        ASSERT_EQ(r.exitStatus, 0) << r.describe();
        EXPECT_EQ(r.err, "");
        std::smatch m;
        const std::string line = r.out;
        ASSERT_TRUE(std::regex_match(line, m, std::regex("dirclust ([0-9.]+) \\((.*)\\)\n"))) << line;
        EXPECT_EQ(m[1].str(), DIRCLUST_VERSION);
        EXPECT_TRUE(std::regex_match(m[2].str(), kCommit)) << m[2].str();
    }
}

TEST(CommandLine, MissingArgumentIsOneMessageNamingTheCommand) {
    const RunResult solve = runCli({"solve"}, 30);
    EXPECT_EQ(solve.exitStatus, 1) << solve.describe();
    EXPECT_EQ(solve.out, "");
    EXPECT_EQ(solve.err, "dirclust: solve: scene is required (dirclust solve --help lists the arguments)\n");
    const RunResult noOut = runCli({"solve", (kBad / "good.json").string()}, 30);
    EXPECT_EQ(noOut.exitStatus, 1) << noOut.describe();
    EXPECT_EQ(noOut.err, "dirclust: solve: --out is required (dirclust solve --help lists the arguments)\n");
}

TEST(CommandLine, MissingOrUnknownCommandListsTheCommands) {
    for (const std::vector<std::string>& args : {std::vector<std::string>{}, {"--quiet"}}) {
        const RunResult r = runCli(args, 30);
        EXPECT_EQ(r.exitStatus, 1) << r.describe();
        EXPECT_EQ(r.out, "");
        EXPECT_EQ(r.err, "dirclust: no command given; the commands are " + kCommands + " (dirclust --help)\n");
    }
    const RunResult r = runCli({"solvee", "scene.json"}, 30);
    EXPECT_EQ(r.exitStatus, 1) << r.describe();
    EXPECT_EQ(r.err, "dirclust: solvee is not a command; the commands are " + kCommands + " (dirclust --help)\n");
}

TEST(CommandLine, ReportNamesTheBuildAndTheCommandLine) {
    TempDir tmp;
    const std::vector<std::string> args = {"solve",   (kBad / "good.json").string(), "--out", (tmp / "out").string(),
                                           "--quiet", "--no-exports",                 "--seed", "7"};
    const RunResult r = runCli(args);
    ASSERT_EQ(r.exitStatus, 0) << r.describe();
    const auto report = nlohmann::json::parse(readFile(tmp / "out" / "report.json"));
    ASSERT_TRUE(report.contains("dirclust")) << report.dump(2);
    EXPECT_EQ(report["dirclust"]["version"], DIRCLUST_VERSION);
    const std::string commit = report["dirclust"]["commit"];
    EXPECT_TRUE(std::regex_match(commit, kCommit)) << commit;
    EXPECT_NE(runCli({"--version"}, 30).out.find("(" + commit + ")"), std::string::npos) << "--version and report agree";
    std::vector<std::string> expected = {DIRCLUST_CLI};
    expected.insert(expected.end(), args.begin(), args.end());
    EXPECT_EQ(report["command_line"].get<std::vector<std::string>>(), expected);
    EXPECT_EQ(report["seed"], 7) << "the values in force stay where they were";
}

}  // namespace
}  // namespace dirclust::clitest
