// The exported forms a solve writes beside report.json and faces.csv (DESIGN 4.3).
#pragma once

#include <string>
#include <vector>

#include "commands.h"
#include "dirclust/io/output_stage.h"
#include "dirclust/scene.h"
#include "dirclust/solution.h"

namespace dirclust::cli {

struct ExportSummary {
    std::vector<std::string> files;  ///< relative paths written
};

ExportSummary writeSolveOutputs(const io::OutputStage& stage, const std::string& scenePath, const Scene& scene,
                                const Solution& solution, const Globals& globals);

}  // namespace dirclust::cli
