// faces.csv (docs/format.md): one row per input polygon with its area-averaged radiosity,
// written by `solve` and `reference` and read by `compare`.
//
// Columns: object,face,area,r,g,b[,se_r,se_g,se_b]. `object` is the object name (quoted
// with "" when it holds a comma, a quote or a line break; quotes doubled), `face` the input
// polygon index, `area` in squared scene units, r,g,b the radiosity B in W/m² (scene
// units), se_* the standard errors of a Monte Carlo estimate. Numbers are printed with
// "%.9g", so the text is deterministic and round-trips to about 1e-9 relative.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "dirclust/scene.h"

namespace dirclust::io {

/// Formats faces.csv for `scene`. radiosity[o][p] and area[o][p] per object o and input
/// polygon p < Object::polygonCount; `stdError`, when not null, adds the se columns and has
/// the same shape. Throws InternalError when a shape does not match the scene.
std::string formatFacesCsv(const Scene& scene, const std::vector<std::vector<Rgb>>& radiosity,
                           const std::vector<std::vector<double>>& area,
                           const std::vector<std::vector<Rgb>>* stdError);

struct FacesCsvRow {
    std::string object;
    uint32_t face = 0;
    double area = 0;
    Rgb radiosity;
    Rgb stdError;     ///< zero when the file has no se columns
    size_t line = 0;  ///< 1-based line in the file (for messages)
};

struct FacesCsv {
    bool hasStdError = false;
    std::vector<FacesCsvRow> rows;  ///< in file order
};

/// Parses faces.csv text; `name` names it in messages. Throws dirclust::Error naming the
/// file, the line, the column and the value for an unknown header, a wrong column count,
/// a malformed, negative (area) or non-finite number.
FacesCsv parseFacesCsv(const std::string& text, const std::string& name);
/// Reads and parses a faces.csv file; throws dirclust::Error when it cannot be read.
FacesCsv readFacesCsv(const std::filesystem::path& path);

}  // namespace dirclust::io
