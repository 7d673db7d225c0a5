// Comparison of two solutions (docs/validation.md): `dirclust compare A_DIR B_DIR`, B the reference.
//
// Metric: relative RMS over faces, sqrt(Σ_f A_f |B_f − B_f^ref|² / Σ_f A_f |B_f^ref|²) with
// |·| the Euclidean norm over the three channels and A_f the reference's face area; the same
// per object (restricted to its faces); the largest per-face relative error
// |B_f − B_f^ref| / |B_f^ref| over faces of non-zero area and reference; and, when B has
// standard errors (a Monte Carlo reference), its noise floor
// sqrt(Σ A_f |se_f|² / Σ A_f |B_f^ref|²): the value the metric takes on average for an exact
// A, since E|B − B^ref|² = |B − B^true|² + |se|². Images (render.exr in both) are compared
// by the same relative RMS over pixels, and lightmaps (lightmaps/NAME.exr, B a reference of
// `dirclust reference --lightmaps`) over the texels B covers, weighted by texel area.
//
// Reference noise (docs/compare.md): with a second, independent reference C (same scene,
// other seed), r = m = (B + C)/2 and the noise is measured, not assumed: per element, one
// reference's variance averages σ² = Σ w|B − C|² / (2 Σ w), the mean's is σ²/2, so
//   measured       = sqrt(Σ w|A − m|² / Σ w|m|²)
//   reference noise = sqrt(Σ w|B − C|² / (4 Σ w|m|²))      (the mean's: σ/√2 relative)
//   noise removed  = sqrt(max(0, measured² − reference noise²))
// since E|A − m|² = |A − truth|² + σ²/2 for references independent of A and of each other.
// The noise removed is an estimate of A's error against the truth; it is unbiased in its
// square (up to the max) and its spread falls as 1/sqrt(elements).
//
// Image regions: A's render.exr may carry a channel "region" with per-pixel codes 0 smooth,
// 1 geometric edge, 2 penumbra, 3 emitter; the error is then also given per region, and over
// all pixels but the emitters' and those within 2 px (Euclidean) of one, whose filtering
// differs between renderers.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "dirclust/io/exr_image.h"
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

/// The relative error of A over a set of elements (pixels, texels) of weight w > 0.
struct ErrorEstimate {
    size_t count = 0;  ///< elements with w > 0
    /// sqrt(Σ w|A − B|² / Σ w|B|²), against B alone; 0 when both are zero, NaN when only B
    /// is zero.
    double relativeRms = 0;
    /// With a second reference C, against m = (B + C)/2 (see the header comment).
    std::optional<double> measured;
    std::optional<double> referenceNoise;
    std::optional<double> noiseRemoved;
};

/// The ErrorEstimate of `a` against `b` (and `c`, when not null) over elements of
/// `channels` interleaved values each, with per-element weights `weights` (empty: 1 each;
/// elements of weight <= 0 are left out). Sizes must agree (InternalError otherwise).
ErrorEstimate estimateError(const std::vector<float>& a, const std::vector<float>& b,
                            const std::vector<float>* c, const std::vector<float>& weights,
                            int channels);

enum class RegionCode : uint8_t { Smooth = 0, Edge = 1, Penumbra = 2, Emitter = 3 };

struct RegionComparison {
    std::string name;  ///< all, smooth, edges, penumbrae, emitters, all_but_emitters
    ErrorEstimate error;
};

struct ImageComparison {
    int width = 0, height = 0;
    ErrorEstimate all;
    /// "all" alone when A has no region channel; else all, smooth, edges, penumbrae,
    /// emitters, all_but_emitters.
    std::vector<RegionComparison> regions;
};

/// Compares images (B the reference, C an optional second one); `regionOfA` is A's region
/// channel (width·height codes) or empty. `nameA` etc. name them in messages. Throws
/// dirclust::Error when sizes differ (naming both) or a region code is not 0..3 (naming the
/// pixel and value).
ImageComparison compareImages(const io::ExrRgbImage& a, const std::vector<float>& regionOfA,
                              const io::ExrRgbImage& b, const io::ExrRgbImage* c,
                              const std::string& nameA, const std::string& nameB,
                              const std::string& nameC = "");

struct LightmapObjectComparison {
    std::string name;  ///< the file stem (lightmaps/NAME.exr)
    bool emitter = false;
    ErrorEstimate error;
};

/// Lightmaps of A against reference lightmaps B (and C): every texel with area > 0 in B,
/// weighted by that area.
struct LightmapComparison {
    ErrorEstimate all;
    /// Over the objects B's report.json marks as emitters left out; when it says which.
    std::optional<ErrorEstimate> allButEmitters;
    std::vector<LightmapObjectComparison> objects;  ///< in file name order
    std::vector<std::string> notInReference;  ///< A's lightmaps that B has none for
};

struct CompareResult {
    /// Faces compared (0 when B has no faces.csv: a lightmap or image reference alone).
    size_t faces = 0;
    /// The error metric of docs/format.md; 0 when both are zero everywhere, NaN when only the reference is.
    double relativeRms = 0;
    std::optional<double> referenceNoise;     ///< when B has se columns
    std::vector<ObjectComparison> objects;    ///< in order of first appearance in B
    std::optional<FaceComparison> worstFace;  ///< none when no face has a non-zero reference
    std::optional<double> imageRelativeRms;   ///< when both directories hold render.exr
    int imageWidth = 0, imageHeight = 0;
    std::optional<ImageComparison> image;     ///< with imageRelativeRms
    std::optional<LightmapComparison> lightmaps;  ///< when B holds reference lightmaps
    std::optional<ReportSummary> reportA, reportB;  ///< when report.json exists
};

/// Compares two parsed faces tables, `b` the reference; `nameA`/`nameB` name them in
/// messages. Throws dirclust::Error naming the first row where the face lists differ
/// (object, face index, or area beyond 1e-6 relative), or the first extra row.
CompareResult compareFaces(const io::FacesCsv& a, const io::FacesCsv& b, const std::string& nameA,
                           const std::string& nameB);

/// Compares output directories, `b` the reference and `c` (may be empty) a second,
/// independent one: faces.csv (required in A when B has it; B may lack it when it holds
/// lightmaps or render.exr), report.json, render.exr (when A and B have it; then C must
/// too) and lightmaps (when B's lightmaps/*.exr carry an "area" channel; A and C must then
/// have every one of them, of the same size). Throws dirclust::Error for missing or
/// malformed files (naming them), mismatched face lists, images or lightmaps of different
/// sizes (naming both files), or lightmaps in other colour spaces.
CompareResult compareDirectories(const std::filesystem::path& a, const std::filesystem::path& b,
                                 const std::filesystem::path& c = {});

/// The JSON document `dirclust compare` prints (NaN as null): faces, rel_rms,
/// reference_noise_rel_rms, max_face_rel_error {object, face, rel_error, radiosity,
/// reference}, objects [{name, area, faces, rel_rms}], image {width, height, rel_rms, regions
/// {NAME: {pixels, rel_rms}}}, lightmaps {texels, rel_rms, all_but_emitters, objects [{name,
/// emitter, texels, rel_rms}], not_in_reference}, reports {a, b}: {method, timing_total_s},
/// and the directories as given (c only when given). With C, image, every region and
/// lightmap entry also has rel_rms_measured, reference_noise_rel_rms, rel_rms_noise_removed.
std::string compareJson(const CompareResult& result, const std::string& dirA,
                        const std::string& dirB, const std::string& dirC = "");

}  // namespace dirclust::validate
