// dirclust: hierarchical radiosity with directional clustering (Sillion, Drettakis and
// Soler 1995). Exit status: 0 success, 1 user error (one message on stderr), 2 internal.
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <iostream>
#include <string>

#include "commands.h"
#include "dirclust/error.h"
#include "dirclust/io/output_stage.h"
#include "dirclust/version.h"

namespace {
volatile std::sig_atomic_t g_interrupted = 0;
extern "C" void onSignal(int) { g_interrupted = 1; }
}  // namespace

namespace dirclust::cli {

bool interrupted() { return g_interrupted != 0; }

namespace {

/// The one message for a command line that CLI11 refused: a missing argument names its
/// command; a missing or unknown command lists the commands; the rest is CLI11's own.
std::string commandLineError(const CLI::App& app, const CLI::ParseError& e, int argc, char** argv) {
    const std::vector<CLI::App*> chosen = app.get_subcommands();
    if (!chosen.empty()) {
        const std::string name = chosen.front()->get_name();
        if (e.get_name() == "RequiredError")
            return name + ": " + e.what() + " (dirclust " + name + " --help lists the arguments)";
        return e.what();
    }
    std::string commands;
    for (const CLI::App* sub : app.get_subcommands(std::function<bool(const CLI::App*)>()))
        commands += (commands.empty() ? "" : ", ") + sub->get_name();
    for (int i = 1; i < argc; ++i)
        if (argv[i][0] != '-')
            return std::string(argv[i]) + " is not a command; the commands are " + commands + " (dirclust --help)";
    if (e.get_name() == "RequiredError") return "no command given; the commands are " + commands + " (dirclust --help)";
    return e.what();
}

}  // namespace

ProgressCallback makeProgress(const Globals& globals) {
    const bool quiet = globals.quiet;
    const bool tty = ::isatty(2) != 0;
    auto lastStage = std::make_shared<std::string>();
    auto lastTenth = std::make_shared<int>(-1);
    return [=](const std::string& stage, double fraction) {
        if (g_interrupted) return false;
        if (quiet) return true;
        const int tenth = int(fraction * 10.0 + 1e-9);
        if (tty) {
            const int width = 30;
            const int filled = int(fraction * width + 0.5);
            std::fprintf(stderr, "\r%-10s [%s%s] %3d%%", stage.c_str(),
                         std::string(size_t(std::max(0, filled)), '#').c_str(),
                         std::string(size_t(std::max(0, width - filled)), '.').c_str(),
                         int(fraction * 100 + 0.5));
            if (fraction >= 1.0) std::fprintf(stderr, "\n");
            std::fflush(stderr);
        } else if (stage != *lastStage || tenth != *lastTenth) {
            std::fprintf(stderr, "%s: %d%%\n", stage.c_str(), tenth * 10);
        }
        *lastStage = stage;
        *lastTenth = tenth;
        return true;
    };
}

}  // namespace dirclust::cli

int main(int argc, char** argv) {
    using namespace dirclust;
    std::signal(SIGINT, onSignal);
    std::signal(SIGTERM, onSignal);

    CLI::App app{"dirclust: global illumination by hierarchical radiosity with directional "
                 "clustering"};
    app.require_subcommand(1);
    app.fallthrough();  // --quiet is accepted after the subcommand too
    app.set_version_flag("--version", std::string("dirclust ") + DIRCLUST_VERSION + " (" + cli::buildCommit() + ")",
                         "Print the version and the commit it was built from, then exit");
    cli::Globals globals;
    globals.commandLine.assign(argv, argv + argc);
    app.add_flag("--quiet,-q", globals.quiet, "No progress output");
    cli::addSolveCommand(app, globals);
    cli::addRenderCommand(app, globals);
    cli::addConvertCommand(app, globals);
    cli::addReferenceCommand(app, globals);
    cli::addValidateCommand(app, globals);
    cli::addCompareCommand(app, globals);

    setLogSink([&](LogLevel level, const std::string& message) {
        if (level == LogLevel::Debug) return;
        if (globals.quiet && level == LogLevel::Info) return;
        const char* prefix = level == LogLevel::Warning ? "warning: "
                             : level == LogLevel::Error ? "error: " : "";
        std::cerr << prefix << message << "\n";
    });

    try {
        app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForVersion& e) {
        return app.exit(e);
    } catch (const CLI::ParseError& e) {
        std::cerr << "dirclust: " << cli::commandLineError(app, e, argc, argv) << "\n";
        return 1;
    } catch (const Cancelled&) {
        io::removeActiveStages();
        std::cerr << "dirclust: interrupted; the output directory was left as it was\n";
        return 1;
    } catch (const Error& e) {
        std::cerr << "dirclust: " << e.what() << "\n";
        return 1;
    } catch (const std::exception& e) {
        std::cerr << "dirclust: internal error: " << e.what() << "\n";
        return 2;
    }
    if (g_interrupted) {
        std::cerr << "dirclust: interrupted\n";
        return 1;
    }
    return 0;
}
