// `dirclust validate` (docs/validation.md): accuracy against run time on one scene, and the stiff and
// extreme stability cases.
//
// Scene validation (runValidation) measures, on one scene:
//  - the solver over a sweep of ε and SH orders (directional), plus isotropic clustering and
//    (scenes below 500 polygons) no clustering: time, solver memory, links, iterations and
//    the relative RMS face error (compare.h) against a high-sample Monte Carlo reference;
//  - the Monte Carlo reference's own error against time: independent runs at increasing
//    samples per polygon, each measured against the same high-sample reference;
//  - with a camera: the same in images (masked relative RMS, see maskedRelativeRms), and the
//    POV-Ray cross-check (scene_physical.pov with POV-Ray's radiosity, scene.pov baked);
//  - the equal-error speed-up and the equal-time error ratio between the solver and the
//    Monte Carlo reference (and POV-Ray in the image metric).
// A measured error is "resolvable" only when it is at least `noiseFactor` times the
// reference's own relative noise; smaller errors are reported as upper bounds.
//
// Stability (runStability): scenes generated in code, each with its expected result and
// tolerance (see validate_stability.cpp for the derivations).
//
// Units: times in seconds of wall clock, memory in bytes, errors relative (1 = 100%).
// Nothing here prints: progress goes through the callback (stage, fraction), one-line
// results through dirclust::log at Info level.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "dirclust/log.h"

namespace dirclust::validate {

// ------------------------------------------------------------------------------------------
// Stability cases

struct StabilityOptions {
    /// Reduced sizes (fewer polygons, fewer emitter decades, fewer Phong exponents) for ctest.
    bool quick = false;
    int threads = 0;  ///< solver worker threads, 0 = all cores
    /// When not empty, every solve's scene is written here as dirclust-scene/1 JSON (with one
    /// OBJ per object; point lights kept) named after its case, to rerun a failure with
    /// `dirclust solve`; the scene's `solver` block holds the case's clustering, order and ε.
    std::filesystem::path sceneDirectory;
    /// Run only the cases with these names (stabilityCaseNames()); empty = all.
    std::vector<std::string> only;
};

struct StabilityCase {
    std::string name;         ///< e.g. "furnace-rho-0.999"
    std::string description;  ///< the scene, in a sentence
    std::string expected;     ///< the expected result and where it comes from
    double tolerance = 0;     ///< bound on worstDeviation (same units as it)
    /// Largest deviation from the expected result over the checked quantities (relative
    /// unless `deviationUnit` says otherwise); NaN when a quantity was not finite.
    double worstDeviation = 0;
    std::string deviationUnit = "relative";
    std::string worstWhere;   ///< which quantity deviated most
    bool finite = true;       ///< every radiosity, irradiance and energy term finite
    bool nonNegative = true;  ///< no negative radiosity; escaped power >= -1e-9 emitted
    double balanceRel = 0;    ///< |emitted − absorbed − escaped| / emitted of the worst solve
    int iterations = 0;       ///< gather sweeps, summed over the case's solves
    uint64_t links = 0;       ///< summed over the case's solves
    double seconds = 0;       ///< wall time of the case's solves
    bool converged = true;    ///< every solve reported convergence
    std::vector<std::string> notes;   ///< e.g. "diffuse fallback"
    std::vector<std::string> scenes;  ///< scene files written (StabilityOptions::sceneDirectory)
    bool passed = false;
};

/// The case names, in the order runStability runs them.
std::vector<std::string> stabilityCaseNames();

/// Runs the cases (all, or StabilityOptions::only) in a fixed order. Throws Cancelled when
/// `progress` returns false, dirclust::Error for an unknown name in `only`; never throws for
/// a failing case (it is reported as failed, a solver exception included).
std::vector<StabilityCase> runStability(const StabilityOptions& options,
                                        const ProgressCallback& progress = {});

/// JSON array of the cases (NaN as null): name, description, expected, tolerance,
/// worst_deviation, deviation_unit, worst_where, finite, non_negative, balance_rel,
/// iterations, links, seconds, converged, notes, scenes, passed.
std::string stabilityJson(const std::vector<StabilityCase>& cases);

// ------------------------------------------------------------------------------------------
// Curves and ratios

/// A point of an error-against-time curve.
struct CurvePoint {
    double seconds = 0;
    double error = 0;
};

/// Interpolates log(y) against log(x) along `points` (sorted internally by x), where the
/// curve is given as (x, y) = (t, e) or (e, t). Outside the range it extrapolates with the
/// least-squares slope of all points (needs >= 2 points with positive coordinates) and
/// sets `extrapolated`. Returns nullopt when fewer than 2 usable points exist.
std::optional<double> interpolateLogLog(std::vector<std::pair<double, double>> points, double x,
                                        bool* extrapolated = nullptr);

struct EqualErrorRatio {
    /// Time the other method needs to reach the solver's error, over the solver's time.
    std::optional<double> speedup;
    std::optional<double> otherSeconds;  ///< that time
    bool speedupExtrapolated = false;
    /// The other method's error at the solver's time, over the solver's error.
    std::optional<double> equalTimeErrorRatio;
    std::optional<double> otherError;  ///< that error
    bool errorExtrapolated = false;
};

/// Compares the solver point `solver` with the curve `other` (e.g. the Monte Carlo
/// reference's error against time), interpolating `other` log-log.
EqualErrorRatio equalErrorRatio(const CurvePoint& solver, const std::vector<CurvePoint>& other);

// ------------------------------------------------------------------------------------------
// Images

/// Pixels a comparison may use (docs/validation.md): those that show no emitter and lie more than
/// `radius` pixels (Chebyshev distance) from one. `emitterMask` has width·height entries,
/// non-zero where a pixel shows an emitter. Returns 1 for usable pixels.
std::vector<uint8_t> usablePixels(const std::vector<uint8_t>& emitterMask, int width, int height,
                                  int radius = 2);

/// sqrt(Σ_usable Σ_ch (a − b)² / Σ_usable Σ_ch b²) over interleaved RGB images of the same
/// size, b the reference; 0 when both vanish, NaN when only b does. Throws InternalError
/// when the sizes differ.
double maskedRelativeRms(const std::vector<float>& a, const std::vector<float>& b,
                         const std::vector<uint8_t>& usable);

/// Standard base64 (RFC 4648, with padding).
std::string base64(const std::string& bytes);

// ------------------------------------------------------------------------------------------
// Scene validation

struct ValidateOptions {
    std::filesystem::path scene;  ///< scene file (.json or .usda)
    /// Fewer ε values and orders, smaller references, images at 64×64 and low POV-Ray
    /// radiosity settings: a run of seconds to a minute on small scenes.
    bool quick = false;
    /// Samples per polygon of the high-sample reference; 0 = automatic (65536, quick 16384,
    /// capped at 2^24 (quick 2^22) paths in total and raised to 4× the largest curve run).
    uint64_t referenceSamples = 0;
    /// ε values swept; empty = 1e-1, 3e-2, 1e-2, 3e-3, 1e-3, 3e-4, 1e-4 (quick: 1e-1, 1e-2,
    /// 1e-3). The scene's default ε is always added.
    std::vector<double> epsilons;
    /// SH orders swept with directional clustering; empty = 0, 2, 4 (quick: 0, 2). The
    /// scene's default order is always added.
    std::vector<int> shOrders;
    /// Samples per polygon of the Monte Carlo curve; empty = 16, 64, 256, 1024, 4096 (quick:
    /// 16, 64, 256, 1024), dropping those above a quarter of the reference's samples.
    std::vector<uint64_t> curveSamples;
    /// Paths per pixel of each of the two reference images (seeds 1 and 2, averaged);
    /// 0 = 512 (quick 256).
    int imageSpp = 0;
    /// Image size; 0 = the camera's resolution (quick: 64×64).
    int imageWidth = 0, imageHeight = 0;
    bool images = true;  ///< image comparisons and POV-Ray (need a camera)
    bool povray = true;  ///< run POV-Ray when it is on PATH
    /// Time budget of each solver run (0 = none; default 120 s, quick 20 s when < 0).
    double runTimeBudgetSeconds = -1;
    /// Runs shorter than this are repeated (up to 3 times) and the fastest time kept.
    double repeatBelowSeconds = 1.0;
    double noiseFactor = 3;  ///< an error below noiseFactor × reference noise is unresolved
    int threads = 0;         ///< worker threads for solver and reference, 0 = all cores
    std::string povrayExecutable = "povray";
    std::string gnuplotExecutable = "gnuplot";
    /// Also sweep the other gather mode (stored incoming light vs immediate push, docs/how-it-works.md)
    /// with directional clustering at the default order.
    bool gatherModes = true;
    /// Also run the stability cases and include them in the report.
    bool stability = false;
    /// Solver rows include the final gather (final_gather.h), as `solve` does by default:
    /// their faces are the gathered leaf means and their images gathered per pixel sample.
    bool finalGather = true;
    int gatherSamples = 64;  ///< FinalGatherOptions::samples
};

struct ValidationOutcome {
    std::string json;             ///< the text of validation.json
    bool stabilityRun = false;    ///< ValidateOptions::stability was set
    bool stabilityPassed = true;  ///< every stability case passed (true when not run)
};

/// Runs the validation and writes into `outDir` (through a staging folder, so a failed run
/// leaves it as it was): validation.json, sweep.csv, reference_convergence.csv,
/// image_convergence.csv (with a camera), plots/*.png (and their gnuplot scripts and data),
/// images/*.png, povray/ (scenes, images, logs), reference/ (faces.csv and report.json of
/// the high-sample reference), stability.json (with `stability`) and report.html.
/// Throws dirclust::Error for a missing or invalid scene (naming the file) or invalid
/// options; Cancelled when progress returns false. A missing povray or gnuplot is not an
/// error: the report says what was not available.
ValidationOutcome runValidation(const ValidateOptions& options, const std::filesystem::path& outDir,
                                const ProgressCallback& progress = {});

/// Runs only the stability cases and writes stability.json, validation.json (with the
/// stability section only) and report.html into `outDir`.
ValidationOutcome runStabilityReport(const StabilityOptions& options,
                                     const std::filesystem::path& outDir,
                                     const ProgressCallback& progress = {});

}  // namespace dirclust::validate
