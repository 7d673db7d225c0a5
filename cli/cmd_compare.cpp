// dirclust compare A_DIR B_DIR: errors of solution A against B (the reference), as JSON
// on stdout (DESIGN 5).
#include <iostream>
#include <memory>
#include <string>

#include "commands.h"
#include "dirclust/validate/compare.h"

namespace dirclust::cli {

void addCompareCommand(CLI::App& app, Globals&) {
    auto dirs = std::make_shared<std::pair<std::string, std::string>>();
    CLI::App* sub = app.add_subcommand(
        "compare", "Relative RMS error of solution A_DIR against reference B_DIR (JSON on stdout)");
    sub->add_option("a_dir", dirs->first, "Output directory of the solution to assess")->required();
    sub->add_option("b_dir", dirs->second, "Output directory of the reference")->required();
    sub->callback([dirs] {
        const validate::CompareResult result =
            validate::compareDirectories(dirs->first, dirs->second);
        std::cout << validate::compareJson(result, dirs->first, dirs->second) << std::flush;
    });
}

}  // namespace dirclust::cli
