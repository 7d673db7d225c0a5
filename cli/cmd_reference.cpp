// dirclust reference SCENE --out DIR: the Monte Carlo reference (DESIGN 4.2, 4.3, 5).
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "commands.h"
#include "dirclust/error.h"
#include "dirclust/io/exr_image.h"
#include "dirclust/io/faces_csv.h"
#include "dirclust/io/output_stage.h"
#include "dirclust/io/scene_io.h"
#include "dirclust/validate/reference.h"

namespace dirclust::cli {

namespace {

struct ReferenceArgs {
    std::string scene;
    std::string out;
    std::string samples = "256";
    std::string seed = "1";
    std::string threads = "0";
    std::string timeBudget = "0";
    bool image = false;
    std::string spp = "64";
};

uint64_t parseCount(const std::string& flag, const std::string& text, uint64_t minimum) {
    const std::string where = "reference: " + flag + " = '" + text + "'";
    if (text.empty() || text.find_first_not_of("0123456789") != std::string::npos)
        throw Error(where + " is not a non-negative integer");
    errno = 0;
    const unsigned long long value = std::strtoull(text.c_str(), nullptr, 10);
    if (errno == ERANGE) throw Error(where + " is out of range");
    if (value < minimum) throw Error(where + " is below " + std::to_string(minimum));
    return value;
}

double parseSeconds(const std::string& flag, const std::string& text) {
    const std::string where = "reference: " + flag + " = '" + text + "'";
    char* end = nullptr;
    const double value = std::strtod(text.c_str(), &end);
    if (text.empty() || end != text.c_str() + text.size())
        throw Error(where + " is not a number of seconds");
    if (!std::isfinite(value) || value < 0) throw Error(where + " is not a finite number >= 0");
    return value;
}

nlohmann::json rgbJson(const Rgb& c) { return nlohmann::json::array({c.r, c.g, c.b}); }

void runReferenceCommand(const ReferenceArgs& args, const Globals& globals) {
    using Clock = std::chrono::steady_clock;
    const Clock::time_point start = Clock::now();
    auto seconds = [](Clock::time_point a, Clock::time_point b) {
        return std::chrono::duration<double>(b - a).count();
    };

    validate::ReferenceOptions options;
    options.samples = parseCount("--samples", args.samples, 2);
    options.seed = parseCount("--seed", args.seed, 0);
    const uint64_t threads = parseCount("--threads", args.threads, 0);
    if (threads > 4096) throw Error("reference: --threads = " + args.threads + " is above 4096");
    options.threads = int(threads);
    options.timeBudgetSeconds = parseSeconds("--time-budget", args.timeBudget);
    options.image = args.image;
    const uint64_t spp = parseCount("--spp", args.spp, 1);
    if (spp > 1000000) throw Error("reference: --spp = " + args.spp + " is above 1000000");
    options.spp = int(spp);

    const Scene scene = io::loadScene(args.scene);
    if (options.image && !scene.camera)
        throw Error(args.scene + ": --image needs a camera in the scene");
    const Clock::time_point loaded = Clock::now();

    io::OutputStage stage(args.out);
    const validate::ReferenceResult result =
        validate::runReference(scene, options, makeProgress(globals));
    const Clock::time_point solved = Clock::now();

    stage.writeText("faces.csv",
                    io::formatFacesCsv(scene, result.radiosity, result.area, &result.stdError));
    if (options.image)
        io::writeExrRgb(stage.path("render.exr"), result.imageWidth, result.imageHeight,
                        result.image, false);

    nlohmann::json report;
    report["scene"] = args.scene;
    report["method"] = "monte-carlo";
    report["samples"] = options.samples;
    report["seed"] = options.seed;
    report["threads"] = options.threads;
    report["time_budget_s"] = options.timeBudgetSeconds;
    report["input"] = {{"polygons", scene.polygonCount()}, {"faces", scene.faceCount()}};
    report["reference"] = {{"max_rel_se", result.maxRelativeStdError},
                           {"samples_per_polygon", result.samplesPerPolygon},
                           {"budget_exhausted", result.budgetExhausted}};
    report["energy"] = {{"emitted", rgbJson(result.emittedPower)}};
    if (options.image)
        report["image"] = {{"file", "render.exr"},
                           {"width", result.imageWidth},
                           {"height", result.imageHeight},
                           {"spp", result.imageSpp}};
    report["objects"] = nlohmann::json::array();
    for (size_t o = 0; o < scene.objects.size(); ++o)
        report["objects"].push_back({{"name", scene.objects[o].name},
                                     {"area", result.objectArea[o]},
                                     {"radiosity", rgbJson(result.objectRadiosity[o])},
                                     {"se", rgbJson(result.objectStdError[o])}});
    report["warnings"] = scene.warnings;
    const Clock::time_point exported = Clock::now();
    report["timing_s"] = {{"load", seconds(start, loaded)},
                          {"solve", seconds(loaded, solved)},
                          {"export", seconds(solved, exported)},
                          {"total", seconds(start, exported)}};
    stage.writeText("report.json", report.dump(2) + "\n");
    stage.commit();
}

}  // namespace

void addReferenceCommand(CLI::App& app, Globals& globals) {
    auto args = std::make_shared<ReferenceArgs>();
    CLI::App* sub = app.add_subcommand(
        "reference", "Monte Carlo reference: N samples per input polygon, with standard errors");
    sub->add_option("scene", args->scene, "Scene file (.json or .usda)")->required();
    sub->add_option("--out", args->out, "Output directory")->required();
    sub->add_option("--samples", args->samples, "Samples per input polygon (>= 2, default 256)")
        ->type_name("N");
    sub->add_option("--seed", args->seed, "Random seed (default 1)")->type_name("S");
    sub->add_option("--threads", args->threads, "Worker threads (0 = all cores, default)")
        ->type_name("N");
    sub->add_option("--time-budget", args->timeBudget,
                    "Stop sampling after this many seconds (0 = no limit)")
        ->type_name("SECONDS");
    sub->add_flag("--image", args->image, "Also write render.exr from the scene camera");
    sub->add_option("--spp", args->spp, "Paths per pixel for --image (default 64)")->type_name("N");
    sub->callback([args, &globals] { runReferenceCommand(*args, globals); });
}

}  // namespace dirclust::cli
