// dirclust compare A_DIR B_DIR [--reference2 C_DIR]: errors of solution A against B (the
// reference), as JSON on stdout (docs/validation.md); C, a second independent reference, lets the
// reference's noise be measured and taken out (docs/compare.md).
#include <iostream>
#include <memory>
#include <string>

#include "commands.h"
#include "dirclust/validate/compare.h"

namespace dirclust::cli {

void addCompareCommand(CLI::App& app, Globals&) {
    struct Dirs {
        std::string first, second, third;
    };
    auto dirs = std::make_shared<Dirs>();
    CLI::App* sub = app.add_subcommand(
        "compare", "Relative RMS error of solution A_DIR against reference B_DIR (JSON on stdout)");
    sub->add_option("a_dir", dirs->first, "Output directory of the solution to assess")->required();
    sub->add_option("b_dir", dirs->second, "Output directory of the reference")->required();
    sub->add_option("--reference2", dirs->third,
                    "A second, independent reference (same scene, other seed): adds the "
                    "reference noise and the error with it removed")
        ->type_name("C_DIR");
    sub->callback([dirs] {
        const validate::CompareResult result =
            validate::compareDirectories(dirs->first, dirs->second, dirs->third);
        std::cout << validate::compareJson(result, dirs->first, dirs->second, dirs->third)
                  << std::flush;
    });
}

}  // namespace dirclust::cli
