// Placeholder: registers the subcommand so scripts get a clear message until it lands.
#include "commands.h"
#include "dirclust/error.h"

namespace dirclust::cli {

void addValidateCommand(CLI::App& app, Globals&) {
    CLI::App* sub = app.add_subcommand("validate", "(not available yet)");
    sub->allow_extras();
    sub->callback([] { throw Error("dirclust validate: not available in this build yet"); });
}

}  // namespace dirclust::cli
