// Placeholder: registers the subcommand so scripts get a clear message until it lands.
#include "commands.h"
#include "dirclust/error.h"

namespace dirclust::cli {

void addConvertCommand(CLI::App& app, Globals&) {
    CLI::App* sub = app.add_subcommand("convert", "(not available yet)");
    sub->allow_extras();
    sub->callback([] { throw Error("dirclust convert: not available in this build yet"); });
}

}  // namespace dirclust::cli
