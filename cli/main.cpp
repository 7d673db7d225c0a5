// dirclust: hierarchical radiosity with directional clustering (Sillion, Drettakis and
// Soler 1995). Exit status: 0 success, 1 user error (one message on stderr), 2 internal.
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <iostream>

#include "commands.h"
#include "dirclust/error.h"
#include "dirclust/io/output_stage.h"

namespace {
volatile std::sig_atomic_t g_interrupted = 0;
extern "C" void onSignal(int) { g_interrupted = 1; }
}  // namespace

namespace dirclust::cli {

bool interrupted() { return g_interrupted != 0; }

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
    cli::Globals globals;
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
    } catch (const CLI::ParseError& e) {
        std::cerr << "dirclust: " << e.what() << "\n";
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
