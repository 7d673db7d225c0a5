// Helpers shared by the validate_*.cpp sources (not installed).
#pragma once

#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "dirclust/final_gather.h"
#include "dirclust/io/faces_csv.h"
#include "dirclust/scene.h"
#include "dirclust/solution.h"
#include "dirclust/validate/validate.h"

namespace dirclust::validate {

/// "%.4g", or "nan"/"inf".
std::string formatNumber(double value);
/// "a, b, c" with formatNumber.
std::string joinNumbers(const std::vector<double>& values);
/// A finite number, or null.
nlohmann::ordered_json jsonNumber(double value);
nlohmann::ordered_json jsonNumber(const std::optional<double>& value);

nlohmann::ordered_json stabilityJsonValue(const std::vector<StabilityCase>& cases);

/// The faces table `formatFacesCsv` would write for these per-object, per-polygon values,
/// without the round trip through text.
io::FacesCsv facesTable(const Scene& scene, const std::vector<std::vector<Rgb>>& radiosity,
                        const std::vector<std::vector<double>>& area,
                        const std::vector<std::vector<Rgb>>* stdError);

// ------------------------------------------------------------------------------------------
// External programs

/// Full path of `name` found on PATH (or `name` itself when it contains a '/' and is
/// executable); empty when not found.
std::string findExecutable(const std::string& name);

struct ProcessResult {
    int exitStatus = -1;  ///< exit code, or 128 + signal
    double seconds = 0;   ///< wall time
};

/// Runs `argv` (argv[0] a path) in `workingDirectory` with stdin from /dev/null and stdout
/// and stderr appended to `logFile`; waits for it. Throws dirclust::Error when it cannot be
/// started, naming the program.
ProcessResult runProcess(const std::vector<std::string>& argv,
                         const std::filesystem::path& workingDirectory,
                         const std::filesystem::path& logFile);

// ------------------------------------------------------------------------------------------
// Images

/// A scale for display: 0.8 / the 99th percentile of luminance over `usable` pixels (all
/// pixels when usable is empty); 1 when that is 0.
double displayScale(const std::vector<float>& rgb, const std::vector<uint8_t>& usable);

/// 8-bit sRGB-encoded pixels of linear `rgb` × scale (clamped), for a PNG.
std::vector<uint8_t> toneMap(const std::vector<float>& rgb, double scale);

/// Writes 8-bit RGB pixels as a PNG (io::writePngRgb8).
void writePng(const std::filesystem::path& file, int width, int height,
              const std::vector<uint8_t>& rgb);

/// 8-bit RGB images of width × height placed left to right with `gap` grey columns between
/// them; `outWidth` receives the total width.
std::vector<uint8_t> sideBySide(const std::vector<std::vector<uint8_t>>& images, int width,
                                int height, int gap, int& outWidth);

std::string readFileBytes(const std::filesystem::path& file);

// ------------------------------------------------------------------------------------------
// What a validation run measured (validate_run.cpp fills it, validate_report.cpp writes it)

struct SweepRow {
    std::string clustering;  ///< directional, isotropic, none
    int shOrder = 0;
    std::string gather;         ///< immediate-push or stored
    bool defaultGather = true;  ///< the scene's default gather mode
    double epsilon = 0;
    bool isDefault = false;  ///< the scene's default settings (the speed-up's solver point)
    bool skipped = false;    ///< not run (a coarser ε of the same mode exhausted the budget)
    double seconds = 0;      ///< Solver construction + solve, fastest of `repeats`
    int repeats = 0;
    uint64_t links = 0, clusterLinks = 0, elements = 0, solverBytes = 0;
    int iterations = 0;
    double residual = 0, errorEstimate = 0;
    bool converged = false, budgetExhausted = false;
    double relativeRms = 0;
    double maxFaceRelativeError = 0;
    bool resolvable = false;
    /// Against the reference image (usable pixels), its noise taken out (measured² − noise²).
    std::optional<double> imageRelativeRms;
    std::optional<double> imageRelativeRmsMeasured;  ///< before the noise is taken out
    std::optional<double> imageSeconds;      ///< seconds + the render's time
    bool imageResolvable = false;
};

struct CurveRow {
    uint64_t samples = 0;  ///< per polygon (faces) or per pixel (images)
    uint64_t seed = 0;
    double seconds = 0;
    int repeats = 0;
    double relativeRms = 0;
    std::optional<double> ownNoise;  ///< the run's own relative noise from its standard errors
    bool resolvable = false;
};

struct PovRow {
    std::string name;  ///< "physical" (POV-Ray radiosity) or "baked" (the solution)
    std::string file;  ///< the .pov file, relative to the output directory
    bool ran = false;
    std::string status;  ///< "ok" or why not
    double seconds = 0;
    std::optional<double> relativeRmsVsReference, relativeRmsVsSolver;
    bool resolvable = false;  ///< against the reference image
    std::string image;        ///< PNG, relative
};

struct ValidationData {
    std::string scenePath;
    bool quick = false;
    size_t polygons = 0, faces = 0, objects = 0, lights = 0;
    std::vector<double> epsilons;
    std::vector<int> shOrders;
    std::vector<std::string> modes;
    double noiseFactor = 3;
    double runTimeBudget = 0;
    int threads = 0;
    uint64_t peakRssBytes = 0;  ///< of the whole validation process

    uint64_t referenceSamples = 0, referenceSeed = 1;
    double referenceSeconds = 0;
    double referenceNoise = 0;  ///< relative RMS noise of the reference faces
    double referenceMaxRelSe = 0;

    std::vector<SweepRow> sweep;
    std::vector<CurveRow> curve;

    bool imagesAvailable = false;
    std::string imagesReason;  ///< why not, when not
    int width = 0, height = 0;
    size_t usablePixels = 0;
    int referenceSpp = 0;  ///< per image; two images (seeds 1, 2) are averaged
    double referenceImageSeconds = 0;
    double referenceImageNoise = 0;
    std::vector<CurveRow> imageCurve;

    bool povrayAvailable = false;
    std::string povrayReason;
    std::string povrayExecutable;
    std::string povraySettings;
    std::vector<PovRow> povray;

    std::vector<StabilityCase> stability;
    bool stabilityRun = false;

    std::vector<std::string> notes;
    std::vector<std::pair<std::string, std::string>> images;  ///< (caption, PNG relative path)
    std::vector<std::pair<std::string, std::string>> plots;   ///< (caption, PNG relative path)
    std::vector<std::string> files;                           ///< every file written, relative
};

/// Index of the default row in data.sweep, or -1.
int defaultRow(const ValidationData& data);

/// Writes the CSVs, plots, validation.json and report.html into `dir` (a staging folder)
/// and returns validation.json's text.
std::string writeValidationReport(ValidationData& data, const std::filesystem::path& dir,
                                  const std::string& gnuplotExecutable);

/// POV-Ray cross-check (validate_povray.cpp): writes povray/scene.pov and
/// povray/scene_physical.pov for the solution, renders them and fills data.povray.
struct PovInputs {
    const Scene* scene = nullptr;
    const Solution* solution = nullptr;
    int width = 0, height = 0;
    bool quick = false;
    int threads = 0;
    const std::vector<uint8_t>* usable = nullptr;
    const std::vector<float>* referenceImage = nullptr;
    const std::vector<float>* solverImage = nullptr;
    /// The solve's final gather, when it has one: the lightmaps scene.pov reads are gathered
    /// at their texels like the solver's image at its pixels.
    const FinalGather* gather = nullptr;
    double displayScale = 1;
    std::string executable;
};
void runPovrayCrossCheck(const PovInputs& inputs, const std::filesystem::path& dir,
                         ValidationData& data);

}  // namespace dirclust::validate
