// Placeholder: registers the subcommand so scripts get a clear message until it lands.
#include "commands.h"
#include "dirclust/error.h"

namespace dirclust::cli {

void addRenderCommand(CLI::App& app, Globals&) {
    CLI::App* sub = app.add_subcommand("render", "(not available yet)");
    sub->allow_extras();
    sub->callback([] { throw Error("dirclust render: not available in this build yet"); });
}

}  // namespace dirclust::cli
