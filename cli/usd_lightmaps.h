// scene.usda with lightmaps (exporters issue item 3): the bridge between the exporters
// (lightmap UVs and file names, vertex radiance) and the importers' writeUsda, which do not
// depend on each other. Header-only so that the tests exercise the very code solve runs.
#pragma once

#include <algorithm>
#include <string>
#include <vector>

#include "dirclust/io/lightmap.h"
#include "dirclust/io/usd.h"
#include "dirclust/io/vertex_radiance.h"
#include "dirclust/scene.h"
#include "dirclust/solution.h"

namespace dirclust::cli {

/// What writeUsda needs to bind lightmaps: every object whose lightmap is among
/// `lightmapFiles` (relative paths as writeLightmaps returns them, "lightmaps/NAME.exr";
/// the .usda is written beside the lightmaps folder) gets that file and the UVs the bake
/// used (lightmapUvs with the same `options`); every object gets per-vertex displayColor,
/// B/π in the working space (the lightmap texels are in options.colorSpace).
/// Throws dirclust::Error as lightmapUvs does. `field`, when given, must be the
/// RadiosityField of this scene and solution with options.reconstruct.
inline io::UsdExtras usdLightmapExtras(const Scene& scene, const Solution& solution,
                                       const io::LightmapOptions& options,
                                       const std::vector<std::string>& lightmapFiles,
                                       const RadiosityField* field = nullptr) {
    io::UsdExtras extras;
    extras.objects.resize(scene.objects.size());
    const std::vector<std::string> stems = io::lightmapFileStems(scene);
    std::vector<std::vector<Rgb>> colors = io::vertexRadiance(scene, solution, options.reconstruct, field);
    for (uint32_t o = 0; o < scene.objects.size(); ++o) {
        io::UsdObjectExtras& e = extras.objects[o];
        e.vertexColors = std::move(colors[o]);
        const std::string file = "lightmaps/" + stems[o] + ".exr";
        if (std::find(lightmapFiles.begin(), lightmapFiles.end(), file) == lightmapFiles.end()) continue;
        e.lightmapFile = file;
        e.faceUvs = io::lightmapUvs(scene, o, options).faceUv;
    }
    return extras;
}

}  // namespace dirclust::cli
