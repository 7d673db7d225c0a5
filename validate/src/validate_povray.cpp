// The POV-Ray cross-check of `validate` (docs/validation.md): scene_physical.pov rendered by POV-Ray's
// own radiosity, and scene.pov (the solution baked into vertex colours), each compared with
// the solver's render and the Monte Carlo reference image over the usable pixels.
//
// The .pov files are written here with the exporter's API (dirclust/io/pov.h, the code
// `solve` uses for its scene.pov and scene_physical.pov) at the comparison size, so that
// --quick can use low radiosity settings; POV-Ray's wall time includes its parsing,
// radiosity pretrace and final render.
#include <filesystem>
#include <fstream>

#include "dirclust/error.h"
#include "dirclust/io/exr_image.h"
#include "dirclust/io/lightmap.h"
#include "dirclust/io/output_stage.h"
#include "dirclust/io/pov.h"
#include "validate_internal.h"

namespace dirclust::validate {

namespace {

void writeText(const std::filesystem::path& file, const std::string& text) {
    std::ofstream out(file, std::ios::binary);
    out << text;
    out.close();
    if (!out) throw Error(file.string() + ": write failed");
}

}  // namespace

void runPovrayCrossCheck(const PovInputs& in, const std::filesystem::path& dir,
                         ValidationData& data) {
    const std::filesystem::path povDir = dir / "povray";
    std::filesystem::create_directories(povDir);
    io::PovOptions options;
    options.width = in.width;
    options.height = in.height;
    if (in.quick) {
        options.radiosityCount = 100;
        options.radiosityPretraceEnd = 0.04;
        options.radiosityErrorBound = 1.0;
    }
    options.validate();
    const std::string antialias = in.quick ? "" : "+A0.0 +AM1 +R2";
    data.povraySettings = "radiosity count " + std::to_string(options.radiosityCount) +
                          ", recursion_limit " + std::to_string(options.radiosityRecursion) +
                          ", error_bound " + formatNumber(options.radiosityErrorBound) +
                          ", pretrace_end " + formatNumber(options.radiosityPretraceEnd) +
                          (antialias.empty() ? ", no antialiasing" : ", " + antialias) + "; " +
                          std::to_string(in.width) + "x" + std::to_string(in.height);

    struct Job {
        const char* name;
        const char* file;
        std::string text;
    };
    std::vector<Job> jobs;
    try {
        jobs.push_back(
            {"physical", "scene_physical.pov", io::povPhysicalScene(*in.scene, options)});
        // scene.pov as solve writes it: textured with atlas pages baked here (gathered at
        // their texels when the solve has a final gather), so POV-Ray's render checks the
        // lightmaps against the solver's render. --quick bakes a tenth of the texels.
        io::LightmapOptions lightmaps;
        lightmaps.targetTexels = in.quick ? 1e5 : 1e6;
        lightmaps.preview = false;
        io::LightmapStats stats;
        std::vector<std::string> files;
        {
            io::OutputStage stage(povDir);
            files = io::writeLightmaps(stage, *in.scene, *in.solution, lightmaps, nullptr, in.gather, &stats);
            stage.commit();
        }
        for (const std::string& f : files) data.files.push_back("povray/" + f);
        const std::vector<io::LightmapBinding> bindings = io::lightmapBindings(*in.scene, lightmaps, files, stats.layout);
        jobs.push_back({"baked", "scene.pov", io::povBakedScene(*in.scene, *in.solution, options, nullptr, &bindings)});
    } catch (const Error& e) {
        data.povrayReason = std::string("not available: the POV-Ray exporter failed: ") + e.what();
        return;
    }
    data.povrayAvailable = true;
    const double limit = data.noiseFactor * data.referenceImageNoise;
    for (const Job& job : jobs) {
        PovRow row;
        row.name = job.name;
        row.file = std::string("povray/") + job.file;
        writeText(povDir / job.file, job.text);
        data.files.push_back(row.file);
        const std::string exr = std::string(job.name) + ".exr";
        std::vector<std::string> argv = {in.executable,
                                         std::string("+I") + job.file,
                                         "+O" + exr,
                                         "+FE",
                                         "+W" + std::to_string(in.width),
                                         "+H" + std::to_string(in.height),
                                         "-D",
                                         "-V",
                                         "-P"};
        if (in.threads > 0) argv.push_back("+WT" + std::to_string(in.threads));
        if (!antialias.empty() && row.name == "physical")
            for (const char* a : {"+A0.0", "+AM1", "+R2"}) argv.push_back(a);
        if (row.name == "baked")  // the solver's render supersamples; so does this
            for (const char* a : {"+A0.0", "+AM1", "+R3"}) argv.push_back(a);
        const std::string logName = std::string(job.name) + ".log";
        const ProcessResult run = runProcess(argv, povDir, povDir / logName);
        data.files.push_back("povray/" + logName);
        row.seconds = run.seconds;
        if (run.exitStatus != 0 || !std::filesystem::exists(povDir / exr)) {
            row.status = "povray failed (exit status " + std::to_string(run.exitStatus) +
                         "; see povray/" + logName + ")";
            data.povray.push_back(row);
            continue;
        }
        io::ExrRgbImage image;
        try {
            image = io::readExrRgb(povDir / exr);
        } catch (const Error& e) {
            row.status = std::string("cannot read POV-Ray's output: ") + e.what();
            data.povray.push_back(row);
            continue;
        }
        if (image.width != in.width || image.height != in.height) {
            row.status = "POV-Ray wrote " + std::to_string(image.width) + "x" +
                         std::to_string(image.height) + " instead of " + std::to_string(in.width) +
                         "x" + std::to_string(in.height);
            data.povray.push_back(row);
            continue;
        }
        data.files.push_back("povray/" + exr);
        row.ran = true;
        row.status = "ok";
        row.relativeRmsVsReference = maskedRelativeRms(image.rgb, *in.referenceImage, *in.usable);
        row.relativeRmsVsSolver = maskedRelativeRms(image.rgb, *in.solverImage, *in.usable);
        row.resolvable = *row.relativeRmsVsReference >= limit;
        row.image = "images/povray_" + row.name + ".png";
        writePng(dir / row.image, in.width, in.height, toneMap(image.rgb, in.displayScale));
        data.files.push_back(row.image);
        data.images.push_back({row.name == "physical" ? "POV-Ray radiosity (scene_physical.pov)"
                                                      : "POV-Ray, solution baked (scene.pov)",
                               row.image});
        log(LogLevel::Info, "validate: POV-Ray " + row.name + ": error " +
                                formatNumber(*row.relativeRmsVsReference) +
                                " against the reference, " +
                                formatNumber(*row.relativeRmsVsSolver) + " against the solver, " +
                                formatNumber(row.seconds) + " s");
        data.povray.push_back(row);
    }
}

}  // namespace dirclust::validate
