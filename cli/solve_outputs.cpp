#include "solve_outputs.h"

namespace dirclust::cli {

ExportSummary writeSolveOutputs(const io::OutputStage&, const std::string&, const Scene&, const Solution&,
                                const Globals&) {
    ExportSummary s;
    s.files = {"report.json", "faces.csv"};
    return s;
}

}  // namespace dirclust::cli
