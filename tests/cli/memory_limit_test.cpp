// --max-memory through the binary: refinement stops before the process
// exceeds the limit, says so in the report and on stderr, and still returns a valid
// solution; a limit below what the unrefined scene needs is refused with exit status 1.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <string>

#include "cli/cli_process.h"

namespace dirclust::clitest {
namespace {

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kAddressSanitizer = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr bool kAddressSanitizer = true;
#else
constexpr bool kAddressSanitizer = false;
#endif
#else
constexpr bool kAddressSanitizer = false;
#endif

const fs::path kCubes = fs::path(DIRCLUST_SOURCE_DIR) / "examples" / "cubes" / "scene.json";

nlohmann::json solveReport(const fs::path& out, const std::vector<std::string>& extra, RunResult* result = nullptr) {
    std::vector<std::string> args{"solve", kCubes.string(), "--out", out.string(), "--no-exports", "--quiet"};
    args.insert(args.end(), extra.begin(), extra.end());
    const RunResult r = runCli(args, 300);
    if (result) *result = r;
    EXPECT_EQ(r.exitStatus, 0) << r.describe();
    return nlohmann::json::parse(readFile(out / "report.json"));
}

TEST(MemoryLimit, StopsRefinementBelowTheLimitWithAValidSolution) {
    TempDir tmp;
    const auto free = solveReport(tmp / "free", {});
    ASSERT_FALSE(free["limits"]["memory_limited"].get<bool>());
    const double peakFree = free["memory_bytes"]["peak_rss"].get<double>();
    const uint64_t linksFree = free["hierarchy"]["links"].get<uint64_t>();

    // Three quarters of what the unlimited run peaked at: refinement must stop early, and
    // the whole process (scene, Embree, hierarchy, outputs) must stay under the limit.
    const uint64_t limit = uint64_t(0.75 * peakFree);
    RunResult r;
    const auto capped = solveReport(tmp / "capped", {"--max-memory", std::to_string(limit)}, &r);
    EXPECT_TRUE(capped["limits"]["memory_limited"].get<bool>()) << capped["limits"].dump();
    EXPECT_EQ(capped["stop_reason"], "memory limit");
    EXPECT_EQ(capped["limits"]["max_memory_bytes"].get<uint64_t>(), limit);
    // Under AddressSanitizer the process's RSS also holds ASan's shadow memory, redzones and
    // its 256 MB free quarantine, none of which the limit can account for.
    if (!kAddressSanitizer) {
        EXPECT_LE(capped["memory_bytes"]["peak_rss"].get<double>(), double(limit)) << capped["memory_bytes"].dump();
    }
    EXPECT_LT(capped["hierarchy"]["links"].get<uint64_t>(), linksFree);
    EXPECT_NE(r.err.find("memory limit"), std::string::npos) << r.describe();

    // A coarser hierarchy, but a converged, energy-conserving solution: absorbed plus
    // escaped equals emitted to round-off (the balance is a sum over ~1e4 leaves, 1e-12).
    EXPECT_TRUE(capped["converged"].get<bool>());
    EXPECT_LT(capped["energy"]["balance_rel"].get<double>(), 1e-12);
    for (const auto& o : capped["objects"])
        for (const auto& b : o["radiosity"]) EXPECT_TRUE(std::isfinite(b.get<double>()) && b.get<double>() >= 0) << o.dump();
}

TEST(MemoryLimit, TooSmallForTheSceneIsRefused) {
    TempDir tmp;
    const fs::path out = tmp / "out";
    const RunResult r = runCli({"solve", kCubes.string(), "--out", out.string(), "--quiet", "--max-memory", "1000000"}, 120);
    EXPECT_EQ(r.exitStatus, 1) << r.describe();
    EXPECT_NE(r.err.find("--max-memory: 1000000 bytes"), std::string::npos) << r.describe();
    std::error_code ec;
    EXPECT_FALSE(fs::exists(out / "report.json", ec)) << "a refused run writes nothing";
}

}  // namespace
}  // namespace dirclust::clitest
