// Rendering a solution from a camera with Embree primary rays (`dirclust render`).
//
// Camera: pinhole at `eye` looking at `target`; `vfovDeg` is the full vertical field of
// view; pixel (0,0) is the top-left; right = normalize(cross(forward, up)), so the image is
// the view a right-handed observer sees (not mirrored). Radiance per pixel (linear, scene
// working space, W/(m² sr)): diffuse leaves show the smooth reconstruction B(x)/π
// (reconstruct.h); glossy leaves show elementRadiance toward the eye, modulated by the
// smooth spatial variation of their exitance (B(x)/B_element); the back side of a
// one-sided surface is black; rays that miss are 0. Each pixel averages a stratified,
// deterministically jittered n×n set of samples.
#pragma once

#include <cstdint>
#include <vector>

#include "dirclust/reconstruct.h"
#include "dirclust/scene.h"
#include "dirclust/solution.h"

namespace dirclust {

class FinalGather;

/// What a pixel shows, as render.exr's "region" channel codes it.
enum class PixelRegion : uint8_t {
    Smooth = 0,    ///< one surface, fully lit or fully shadowed
    Edge = 1,      ///< its samples saw different faces (edges, silhouettes)
    Penumbra = 2,  ///< a shadow boundary: an emitter partly hidden from some sample
    Emitter = 3,   ///< some sample saw the front of an emitter
};

/// A linear RGB float image, rows top to bottom.
struct Image {
    int width = 0;
    int height = 0;
    std::vector<float> rgb;            ///< width × height × 3
    /// 1 where some sample of the pixel saw the front of an emitter (for comparisons that
    /// exclude emitter pixels, docs/validation.md); empty when not computed.
    std::vector<uint8_t> emitterMask;
    /// What each pixel shows (PixelRegion), for errors split by region; empty when not computed.
    std::vector<uint8_t> region;
    Rgb at(int x, int y) const {
        const size_t i = (size_t(y) * size_t(width) + size_t(x)) * 3;
        return {rgb[i], rgb[i + 1], rgb[i + 2]};
    }
};

struct RenderOptions {
    /// n: samples per pixel are n×n stratified, jittered; 1..16.
    int samplesPerAxis = 2;
    /// Pixels on an edge (their samples, or a neighbour's first sample, hit other faces) or
    /// in a penumbra (with a gather: an emitter partly hidden from a sample of theirs or of
    /// a neighbour) are integrated again with edgeSamplesPerAxis² samples (twice as many per
    /// axis, at most 16, next to an emitter, whose edges have the most contrast).
    bool adaptive = true;
    int edgeSamplesPerAxis = 4;  ///< 1..16
    /// When set, pixels show the final gather at each sample (its field() elsewhere: on
    /// emitters); the pixel's budget is shared by its samples. Must be built on the same
    /// scene and solution.
    const FinalGather* gather = nullptr;
    uint64_t seed = 1;  ///< jitter seed (results are deterministic for a seed)
    ReconstructOptions reconstruct;
};

/// Renders `solution` of `scene` seen from `camera` at width × height (1..16384 each).
/// Uses all TBB worker threads; the result does not depend on their number.
/// Throws dirclust::Error on invalid sizes, InternalError if Embree fails.
Image renderSolution(const Scene& scene, const Solution& solution, const Camera& camera,
                     int width, int height, const RenderOptions& options = {});

/// The primary-ray direction through image point (x, y) in pixels (x right, y down,
/// (0,0) the top-left corner of the image), unit, world space.
Vec3 cameraRayDirection(const Camera& camera, int width, int height, double x, double y);

}  // namespace dirclust
