#include "commands.h"
#include "dirclust/error.h"

namespace dirclust::cli {

void addSolveCommand(CLI::App& app, Globals&) {
    CLI::App* sub = app.add_subcommand("solve", "(not available yet)");
    sub->allow_extras();
    sub->callback([] { throw Error("dirclust solve: not available in this build yet"); });
}

}  // namespace dirclust::cli
