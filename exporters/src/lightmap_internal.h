// Lightmap internals shared by the per-object layout (lightmap.cpp) and the atlas (atlas.cpp).
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "dirclust/io/lightmap.h"

namespace dirclust::io::detail {

/// lightmapUvs at `texelsPerUnit` (> 0, or 0 for the per-object automatic size); with
/// maxSide > 0, nullopt when the layout would be wider or higher than maxSide texels.
std::optional<LightmapUvs> lightmapUvsFitting(const Scene& scene, uint32_t object,
                                              const LightmapOptions& options, double texelsPerUnit,
                                              int maxSide);

/// Converts and writes a baked lightmap (object or page) as lightmaps/<stem>.exr and, when
/// options.preview, lightmaps/<stem>.png; returns the relative paths, EXR first.
std::vector<std::string> writeLightmapFiles(const OutputStage& stage, const Lightmap& lm, bool sh1,
                                            const LightmapColor& color, const std::string& stem,
                                            const LightmapOptions& options);

/// Runs job(k) for k in [begin, end) in parallel (TBB, each job isolated) and rethrows the
/// error of the first failing k, whatever the scheduling; jobs after a known failure are
/// skipped.
void forEachInOrder(size_t begin, size_t end, const std::function<void(size_t)>& job);

/// Each object's share of the final gather's texel budget (all zero without a gather).
std::vector<double> gatherTexelBudgets(const Scene& scene, const FinalGather* gather);

/// Texels with a sample point (covered or on a chart's edge).
size_t sampledTexels(const Lightmap& lm);

/// writeLightmaps for LightmapLayout::Atlas.
std::vector<std::string> writeAtlasLightmaps(const OutputStage& stage, const Scene& scene,
                                             const LightmapOptions& options, const RadiosityField& field,
                                             const ElementField* sh1Field, const FinalGather* gather,
                                             const LightmapColor& color, LightmapStats& stats);

}  // namespace dirclust::io::detail
