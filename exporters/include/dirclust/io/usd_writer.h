// Writing scenes as USD text (.usda): the subset the reader (dirclust/io/usd.h) reads, and
// what a solve adds to scene.usda (lightmaps, displayColor). See docs/usd.md, docs/convert.md.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "dirclust/io/lightmap.h"
#include "dirclust/reconstruct.h"
#include "dirclust/scene.h"
#include "dirclust/solution.h"

namespace dirclust::io {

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

/// Writes the scene as .usda text (docs/convert.md). With `extras`, an object with a
/// lightmap binds the Material of its lightmap file, /World/Lightmaps/<file stem> (one per
/// file: the meshes of one atlas page share it; a UsdPreviewSurface whose emissiveColor is a
/// UsdUVTexture of the lightmap, sourceColorSpace "raw", st from a UsdPrimvarReader_float2
/// reading `st1`; diffuse black, so the solution is displayed as is), and keeps the
/// physical material as `custom rel dirclust:physicalMaterial`.
/// loadUsdScene does not read such a file back (it refuses texture connections).
/// Throws dirclust::Error when extras and the scene disagree in size (naming the object).
std::string writeUsda(const Scene& scene, const UsdExtras* extras = nullptr);

/// What writeUsda needs to bind lightmaps: every object with a lightmap among `bindings`
/// (lightmapBindings of the files writeLightmaps wrote; the .usda is written beside the
/// lightmaps folder) gets that file and its UVs; every object gets per-vertex displayColor,
/// B/π in the working space (the lightmap texels are in options.colorSpace). `field`, when
/// given, must be the RadiosityField of this scene and solution with options.reconstruct.
UsdExtras usdLightmapExtras(const Scene& scene, const Solution& solution, const LightmapOptions& options,
                            std::vector<LightmapBinding> bindings, const RadiosityField* field = nullptr);

}  // namespace dirclust::io
