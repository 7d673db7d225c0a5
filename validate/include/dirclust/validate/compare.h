// Comparison of two solutions (DESIGN 5): `dirclust compare A_DIR B_DIR`, B the reference.
//
// Metric: relative RMS over faces, sqrt(Σ_f A_f |B_f − B_f^ref|² / Σ_f A_f |B_f^ref|²) with
// |·| the Euclidean norm over the three channels and A_f the reference's face area; the same
// per object (restricted to its faces); the largest per-face relative error
// |B_f − B_f^ref| / |B_f^ref| over faces of non-zero area and reference; and, when B has
// standard errors (a Monte Carlo reference), its noise floor
// sqrt(Σ A_f |se_f|² / Σ A_f |B_f^ref|²): the value the metric takes on average for an exact
// A, since E|B − B^ref|² = |B − B^true|² + |se|². Images (render.exr in both) are compared
// by the same relative RMS over pixels.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "dirclust/io/faces_csv.h"

namespace dirclust::validate {

struct ObjectComparison {
    std::string name;
    double area = 0;
    size_t faces = 0;
    double relativeRms = 0;  ///< NaN when the object's reference is zero and A differs
};

struct FaceComparison {
    std::string object;
    uint32_t face = 0;
    double relativeError = 0;
    Rgb radiosity;           ///< A's
    Rgb referenceRadiosity;  ///< B's
};

/// A solution's report.json, as far as the comparison quotes it.
struct ReportSummary {
    std::string method;                  ///< "method", else "clustering", else empty
    std::optional<double> totalSeconds;  ///< timing_s.total
};

struct CompareResult {
    size_t faces = 0;
    /// The DESIGN 5 metric; 0 when both are zero everywhere, NaN when only the reference is.
    double relativeRms = 0;
    std::optional<double> referenceNoise;     ///< when B has se columns
    std::vector<ObjectComparison> objects;    ///< in order of first appearance in B
    std::optional<FaceComparison> worstFace;  ///< none when no face has a non-zero reference
    std::optional<double> imageRelativeRms;   ///< when both directories hold render.exr
    int imageWidth = 0, imageHeight = 0;
    std::optional<ReportSummary> reportA, reportB;  ///< when report.json exists
};

/// Compares two parsed faces tables, `b` the reference; `nameA`/`nameB` name them in
/// messages. Throws dirclust::Error naming the first row where the face lists differ
/// (object, face index, or area beyond 1e-6 relative), or the first extra row.
CompareResult compareFaces(const io::FacesCsv& a, const io::FacesCsv& b, const std::string& nameA,
                           const std::string& nameB);

/// Compares output directories: faces.csv (required), report.json and render.exr (when both
/// exist). Throws dirclust::Error for missing or malformed files (naming them), mismatched
/// face lists, or images of different sizes.
CompareResult compareDirectories(const std::filesystem::path& a, const std::filesystem::path& b);

/// The JSON document `dirclust compare` prints (NaN as null): faces, rel_rms,
/// reference_noise_rel_rms, max_face_rel_error {object, face, rel_error, radiosity,
/// reference}, objects [{name, area, faces, rel_rms}], image {width, height, rel_rms},
/// reports {a, b}: {method, timing_total_s}, and the two directories as given.
std::string compareJson(const CompareResult& result, const std::string& dirA,
                        const std::string& dirB);

}  // namespace dirclust::validate
