// Subcommands of the dirclust command. Each add*Command registers one subcommand on the
// app; its callback does the work and throws dirclust::Error on user error (exit 1).
#pragma once

#include <CLI/CLI.hpp>

#include <string>
#include <vector>

#include "dirclust/log.h"

namespace dirclust::cli {

struct Globals {
    bool quiet = false;
    std::vector<std::string> commandLine;  ///< argv as given, the program name first
};

/// The git commit this build was made from, "-dirty" appended when tracked files differed
/// from it, or "unknown" without git (generated at build time, cmake/build_commit.cmake).
const char* buildCommit();

/// Progress reporter for stderr: a bar on a terminal, plain lines otherwise, nothing when
/// quiet. Also stops the run when SIGINT/SIGTERM arrived.
ProgressCallback makeProgress(const Globals& globals);
/// True once SIGINT or SIGTERM was received.
bool interrupted();

void addSolveCommand(CLI::App& app, Globals& globals);
void addRenderCommand(CLI::App& app, Globals& globals);
void addConvertCommand(CLI::App& app, Globals& globals);
void addReferenceCommand(CLI::App& app, Globals& globals);
void addValidateCommand(CLI::App& app, Globals& globals);
void addCompareCommand(CLI::App& app, Globals& globals);

}  // namespace dirclust::cli
