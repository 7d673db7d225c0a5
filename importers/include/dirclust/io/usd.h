// USD (.usda text) reading and writing for the subset DESIGN 4.1 and the importers issue
// list. There is no USD library in Debian; this is a strict reader: anything outside the
// subset is an error naming the prim path and the construct.
#pragma once

#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include "dirclust/scene.h"

namespace dirclust::io {

/// Reads a whole stage as a scene (meshes, materials, camera, upAxis, metersPerUnit).
Scene loadUsdScene(const std::filesystem::path& path);

/// Appends a stage's meshes and materials to `scene` (a `{"usd": ...}` object), with
/// `worldFromStage` applied (row-major 4x4, identity when null); object names are
/// prefixed with `prefix` + "/".
void appendUsdStage(Scene& scene, const std::filesystem::path& path, const std::string& prefix,
                    const double* worldFromStage);

/// What a solve adds to one object's Mesh in scene.usda (docs/convert.md, "scene.usda with lightmaps").
struct UsdObjectExtras {
    /// The lightmap as `inputs:file` names it, relative to the .usda file
    /// ("lightmaps/floor.exr"). Empty: no lightmap (the mesh binds its physical material).
    std::string lightmapFile;
    /// Per-face-corner lightmap UVs in [0,1]² with v up, one entry per Object::faces entry
    /// (corners 0..count-1), written as `primvars:st1` (faceVarying; the object's own UVs
    /// stay `primvars:st`). Needed when lightmapFile is set; may be given without it.
    std::vector<std::array<Vec2, 4>> faceUvs;
    /// One colour per Object::positions entry (linear, unbounded), written as
    /// `primvars:displayColor` with vertex interpolation; a subdivision object writes the
    /// first cage-size entries (its cage vertices' limit points). Empty: none.
    std::vector<Rgb> vertexColors;
};

/// Per Scene::objects entry (or empty: nothing added).
struct UsdExtras {
    std::vector<UsdObjectExtras> objects;
};

/// Writes the scene as .usda text (DESIGN 4.3 scene.usda). With `extras`, an object with a
/// lightmap binds the Material of its lightmap file, /World/Lightmaps/<file stem> (one per
/// file: the meshes of one atlas page share it; a UsdPreviewSurface whose emissiveColor is a
/// UsdUVTexture of the lightmap, sourceColorSpace "raw", st from a UsdPrimvarReader_float2
/// reading `st1`; diffuse black, so the solution is displayed as is), and keeps the
/// physical material as `custom rel dirclust:physicalMaterial`.
/// loadUsdScene does not read such a file back (it refuses texture connections).
/// Throws dirclust::Error when extras and the scene disagree in size (naming the object).
std::string writeUsda(const Scene& scene, const UsdExtras* extras = nullptr);

}  // namespace dirclust::io
