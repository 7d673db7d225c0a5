// scene.usda with lightmaps (exporters issue item 3): the bridge between the exporters
// (lightmap UVs and file names, vertex radiance) and the importers' writeUsda, which do not
// depend on each other. Header-only so that the tests exercise the very code solve runs.
#pragma once

#include <string>
#include <vector>

#include "dirclust/io/lightmap.h"
#include "dirclust/io/usd.h"
#include "dirclust/io/vertex_radiance.h"
#include "dirclust/scene.h"
#include "dirclust/solution.h"

namespace dirclust::cli {

/// What writeUsda needs to bind lightmaps: every object with a lightmap among `bindings`
/// (io::lightmapBindings of the files writeLightmaps wrote; the .usda is written beside the
/// lightmaps folder) gets that file and its UVs; every object gets per-vertex displayColor,
/// B/π in the working space (the lightmap texels are in options.colorSpace). `field`, when
/// given, must be the RadiosityField of this scene and solution with options.reconstruct.
inline io::UsdExtras usdLightmapExtras(const Scene& scene, const Solution& solution,
                                       const io::LightmapOptions& options,
                                       std::vector<io::LightmapBinding> bindings,
                                       const RadiosityField* field = nullptr) {
    io::UsdExtras extras;
    extras.objects.resize(scene.objects.size());
    std::vector<std::vector<Rgb>> colors = io::vertexRadiance(scene, solution, options.reconstruct, field);
    bindings.resize(scene.objects.size());
    for (uint32_t o = 0; o < scene.objects.size(); ++o) {
        io::UsdObjectExtras& e = extras.objects[o];
        e.vertexColors = std::move(colors[o]);
        e.lightmapFile = std::move(bindings[o].file);
        e.faceUvs = std::move(bindings[o].faceUvs);
    }
    return extras;
}

}  // namespace dirclust::cli
