// POV-Ray 3.7 scenes: `scene.pov` (the solution baked into its lightmaps, or per-vertex
// colours, displayed as is) and `scene_physical.pov` (the same geometry and materials for POV-Ray's own
// radiosity). See docs/povray.md for the conventions and the reference render command.
//
// Coordinates: POV-Ray is left-handed; every point (x, y, z) is written as (x, y, -z), so
// the image is not mirrored. Triangles keep their corner order: POV-Ray applies
// `interior_texture` on the side that (v1-v0)×(v2-v0), computed in its own coordinates,
// points to, and after the mirror that is the back of our face (checked by a render test). Radiometry: a POV-Ray colour is radiance in the scene's linear
// working space (render with +FE for linear EXR; assumed_gamma 1.0).
//  - scene.pov with lightmaps: each lightmapped object as mesh2 of its faces with uv_vectors,
//    textured `uv_mapping pigment { image_map { exr "lightmaps/..." interpolate 2 } }` with
//    `finish { emission 1 diffuse 0 ambient 0 }` (the texels are B/π in --color-space).
//  - scene.pov otherwise: every leaf element (split into `subdivision`² pieces) as mesh2 triangles
//    whose vertices carry the reconstructed radiance B/π in `texture_list`, with
//    `finish { emission 1 diffuse 0 ambient 0 }`; one-sided surfaces get a black
//    `interior_texture` (the back of a one-sided surface renders black, as in
//    renderSolution); no lights, no radiosity.
//  - scene_physical.pov: root faces; diffuse finishes with pigment = reflectance; an emitter
//    of radiance Le gets pigment P = max(ρ, 1e-3) per channel and `emission Le/P`, so that
//    POV-Ray's emission (multiplied by the pigment) is exactly Le; the reflection of an
//    emitter with ρ < 1e-3 is overestimated by at most 1e-3·E/π. Point lights of intensity
//    I (W/sr) become light_source with colour I/(2π D²), fade_distance D, fade_power 2, so
//    POV-Ray's attenuation 2/(1+(d/D)²) times its Lambert term (no 1/π) equals
//    I·cosθ/(π d²)·(1 + D²/d²)⁻¹ (D = 1e-4 × scene extent: relative error below 1e-8 at
//    the scene's scale). Spots: radius = cone − falloff, falloff = cone (POV-Ray's own edge
//    shape). SH-distribution lights: isotropic point light with the mean intensity.
//    Phong materials: pigment k_d, `phong k_s(n+2)/2 phong_size n` (highlights of lights
//    only; POV-Ray's radiosity gathers diffuse light only) — an approximation.
#pragma once

#include <string>

#include "dirclust/io/lightmap.h"
#include "dirclust/reconstruct.h"
#include "dirclust/scene.h"
#include "dirclust/solution.h"

namespace dirclust::io {

class OutputStage;

struct PovOptions {
    /// Each leaf is split into subdivision² pieces whose corners sample the smooth
    /// reconstruction (POV-Ray interpolates vertex colours linearly). 1..8.
    int subdivision = 2;
    /// Image size for the camera's aspect ratio; 0 = the scene camera's resolution.
    int width = 0, height = 0;
    ReconstructOptions reconstruct;
    /// radiosity {} settings of scene_physical.pov (reference quality by default).
    int radiosityCount = 400;
    int radiosityRecursion = 3;
    double radiosityErrorBound = 0.35;
    double radiosityPretraceEnd = 0.004;

    void validate() const;  ///< throws dirclust::Error naming the field
};

/// Camera used when the scene has none: looking at the scene's bounding-box centre from +z
/// (world), far enough to see the whole box, vfov 40°.
Camera defaultCamera(const Scene& scene);

/// The text of scene.pov. `field`, when given, must be the RadiosityField of this scene and
/// solution with options.reconstruct (exports share one instead of each building it).
/// `lightmaps`, when given (per Scene::objects entry, lightmapBindings), textures each
/// object that has one with its lightmap (uv_mapping image_map, bilinear) instead of vertex
/// colours; subdivision surfaces keep vertex colours.
std::string povBakedScene(const Scene& scene, const Solution& solution, const PovOptions& options = {},
                          const RadiosityField* field = nullptr,
                          const std::vector<LightmapBinding>* lightmaps = nullptr);
/// The text of scene_physical.pov.
std::string povPhysicalScene(const Scene& scene, const PovOptions& options = {});

/// Writes scene.pov and scene_physical.pov through `stage` (`field` as for povBakedScene).
void writePovScenes(const OutputStage& stage, const Scene& scene, const Solution& solution,
                    const PovOptions& options = {}, const RadiosityField* field = nullptr,
                    const std::vector<LightmapBinding>* lightmaps = nullptr);

}  // namespace dirclust::io
