// Writing a Scene as a dirclust-scene/1 file (docs/format.md), so that loadScene reads back the
// same scene: geometry (points within float precision: mesh files are read in single
// precision), materials, lights, camera, solver defaults and the unit.
//
// What is written:
// - Geometry is in world space (the scene model keeps no transforms), so no `transform`.
// - An object of one polygon without UVs: inline `quad` (4 corners) or `polygon`.
// - Other polygon objects: `"mesh": "<stem>_meshes/<file>.obj"`, their input polygons
//   (appendPolygon's fans merged back, so polygon numbering and faces.csv rows survive)
//   with their UVs as `vt` (mesh_export.h, formatObjectObj).
// - Subdivision objects: `"subdivision"` with their cage OBJ and scheme, level, creases,
//   corners and boundary rule (without UVs: loadScene reads cages without them).
// - Materials as `reflectance` (Lambertian) or `model: phong` with diffuse, specular and
//   exponent; `emission` when non-zero; `two_sided` when set.
// - Point, spot and SH lights; the camera; the solver defaults that are set.
// Names that loadScene would refuse (empty, duplicates) are made unique (`name_2`); mesh
// file names are lightmapFileStems' sanitised names. Objects without faces are left out.
// A unit that dirclust-scene/1 cannot name (a USD stage's metersPerUnit = 0.5 gives
// "0.5 m") is written as "m": lengths are scaled by metersPerUnit and emitted radiance
// (W/(unit² sr)) by 1/metersPerUnit², which keeps the scene physically the same; point
// light intensities (W/sr) do not change. Each such change is listed in `warnings`.
#pragma once

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "dirclust/scene.h"

namespace dirclust::io {

struct SceneJsonFiles {
    std::string json;  ///< the scene file's text
    /// The mesh files it references: (path relative to the scene file's directory, OBJ text).
    std::vector<std::pair<std::string, std::string>> meshes;
    std::vector<std::string> warnings;  ///< renamed objects, dropped objects, unit changes
};

/// The scene file and its mesh files as text; mesh paths are "<meshFolder>/<file>.obj".
SceneJsonFiles formatSceneJson(const Scene& scene, const std::string& meshFolder);

/// Writes `outPath` and its mesh files "<stem>_meshes/*.obj" beside it, all or nothing (a
/// staging folder in outPath's directory, moved into place when every file is written);
/// logs the warnings (LogLevel::Warning). Returns the scene file's text. Throws
/// dirclust::Error naming the file that cannot be written.
std::string writeSceneJson(const Scene& scene, const std::filesystem::path& outPath);

}  // namespace dirclust::io
