// Monte Carlo reference (docs/validation.md): unbiased path tracing of a Scene with the BRDFs of
// brdf.h, giving the area-averaged radiosity of every input polygon with its standard
// error, and optionally a linear radiance image from the scene camera.
//
// What is estimated, per input polygon P of area A:  B_P = (1/A) ∫_P M(x) dA, where M(x)
// is the radiant exitance leaving x, M(x) = ∫ L_o(x, ω) |n·ω| dω over the side(s) that
// reflect or emit. For a diffuse surface M = π·Le + ρ·E(x). A two-sided polygon has two
// sides; its B is the mean of the two sides' exitances (each side counted with area A).
//
// Conventions: emitters are Lambertian with radiance Le on the front side (both sides when
// two_sided); back sides of one-sided surfaces are black and opaque; rays that leave the
// scene carry nothing back. Point lights: lightIntensity of light.h, irradiance
// I(ω)·cosθ/r².
#pragma once

#include <cstdint>
#include <vector>

#include "dirclust/io/lightmap.h"
#include "dirclust/log.h"
#include "dirclust/scene.h"

namespace dirclust::validate {

struct ReferenceOptions {
    /// Samples (paths) per input polygon, whatever its area; >= 2 (a standard error needs
    /// two). Each polygon's standard error falls as 1/sqrt(samples).
    uint64_t samples = 256;
    /// Seeds every random stream: polygon p of object o, sample i draws from a stream keyed
    /// by (seed, o, p, i), so results depend on the seed only, never on the thread count.
    uint64_t seed = 1;
    /// Worker threads; 0 uses every available core.
    int threads = 0;
    /// When > 0, sampling proceeds in rounds (a fixed slice of every polygon's samples per
    /// round) and stops after the round during which this many seconds of wall time were
    /// exceeded; the estimates are then those of fewer samples, still unbiased and with
    /// their standard errors. At least one round always runs.
    double timeBudgetSeconds = 0;
    /// Also render Scene::camera (throws dirclust::Error when the scene has none).
    bool image = false;
    /// Paths per pixel for the image, >= 1.
    int spp = 64;
};

struct ReferenceResult {
    /// Per object, per input polygon (Object::polygonCount): mean radiosity B (W/m² in
    /// scene units), its standard error (sample standard deviation / sqrt(N)), and the
    /// polygon area. Polygons with no faces have area 0 and B = se = 0.
    std::vector<std::vector<Rgb>> radiosity;
    std::vector<std::vector<Rgb>> stdError;
    std::vector<std::vector<double>> area;
    /// Samples per polygon actually taken (== samples unless the time budget stopped it).
    uint64_t samplesPerPolygon = 0;
    bool budgetExhausted = false;

    /// Per object: area, area-weighted mean radiosity, and its standard error
    /// sqrt(Σ (A_p se_p)²)/A (polygon estimates are independent).
    std::vector<double> objectArea;
    std::vector<Rgb> objectRadiosity;
    std::vector<Rgb> objectStdError;

    /// Largest se/B over polygons of non-zero area and channels with B > 0 (0 if none).
    double maxRelativeStdError = 0;

    /// Total power emitted by surfaces (π·Le·A per emitting side) and point lights, W.
    /// Absorbed and escaped power are not estimated (a one-sided surface lit from behind
    /// absorbs power that no per-polygon exitance estimate sees).
    Rgb emittedPower;

    /// The image when requested: linear radiance L (W/(m² sr)) along each primary ray,
    /// interleaved RGB, row 0 at the top; `imageSpp` paths per pixel (fewer than spp when
    /// the time budget ran out).
    int imageWidth = 0;
    int imageHeight = 0;
    int imageSpp = 0;
    std::vector<float> image;
};

/// Runs the reference. Thread-safe for distinct calls; uses a TBB arena of
/// `options.threads`. `progress` (may be empty) is called from the calling thread with
/// stage "reference" (then "image") and the completed fraction; returning false stops the
/// run with dirclust::Cancelled. Throws dirclust::Error for invalid options (naming the
/// option and value), a missing camera for `image`, or a light the reference cannot
/// evaluate; InternalError when the ray-tracing device fails.
ReferenceResult runReference(const Scene& scene, const ReferenceOptions& options,
                             const ProgressCallback& progress = {});

// ---------------------------------------------------------------------------------------
// Reference lightmaps: the exitance B at the sample point of every texel of every object's
// lightmap, the points io::lightmapTexels gives (those the solve's bake evaluates), so that
// a solve's lightmaps compare texel by texel. Per texel, B = M(x) as above (π·Le + ρ·E(x)
// for a diffuse surface; the mean of the two sides for a two-sided one), estimated from
// samplesPerTexel paths at that very point (no jitter over the texel's square).
//
// Objects with explicit levels (subdivision surfaces): their lightmap texels lie on the
// root faces (the cage, off the surface) while the reference traces the finest level, so a
// texel's point is mapped to the nearest point of the finest-level triangles that refine
// its root face.

struct LightmapReferenceOptions {
    /// Paths per texel, >= 2 (a standard error needs two). At 256 the Cornell box's 830 000
    /// texels take about 3 CPU-minutes and leave 4-9% relative noise per wall (one reference;
    /// figures in docs/compare.md). Noise falls as 1/sqrt(samples).
    uint64_t samplesPerTexel = 256;
    /// Texel t of object o, sample i draws from a stream keyed by (seed, o, t, i).
    uint64_t seed = 1;
    /// Worker threads; 0 uses every available core.
    int threads = 0;
};

struct ReferenceLightmap {
    uint32_t object = 0;
    int width = 0, height = 0;
    /// B/π (W/(m² sr), the unit of the solve's lightmaps) per texel, interleaved RGB, rows
    /// top to bottom; 0 for texels no face reaches. Working space, no colour conversion.
    std::vector<float> radiance;
    /// Standard error of `radiance` (sample standard deviation / sqrt(N)), same layout.
    std::vector<float> stdError;
    /// Surface area inside each texel's square (io::LightmapTexels::area; 0 outside).
    std::vector<float> area;
    size_t texels = 0;           ///< texels traced (those with a sample point)
    bool finestLevel = false;    ///< points were mapped onto the finest level
    bool emitter = false;        ///< the object's material emits
    /// This lightmap's own noise, sqrt(Σ area |se|² / Σ area |B|²) over its texels.
    double noiseRelativeRms = 0;
};

struct LightmapReferenceResult {
    /// One per object with faces, in Scene::objects order.
    std::vector<ReferenceLightmap> lightmaps;
    size_t texels = 0;  ///< texels traced, all objects
    /// The reference's own noise: sqrt(Σ area |se|² / Σ area |B|²) over every texel, the
    /// relative RMS an exact lightmap would show against it on average; and the same over
    /// the objects that do not emit (emitters' π·Le, exact, outweighs the rest).
    double noiseRelativeRms = 0;
    double noiseRelativeRmsAllButEmitters = 0;
};

/// Runs the lightmap reference with the lightmap layout of `lightmaps` (its texelsPerUnit,
/// maxSize and padding decide the UVs; nothing else of it is used). Deterministic: results
/// depend on the seed only, not on threads. `progress` as for runReference, stage
/// "reference lightmaps". Throws dirclust::Error for invalid options or lightmap layouts
/// (naming them) and a light the reference cannot evaluate.
LightmapReferenceResult runLightmapReference(const Scene& scene,
                                             const io::LightmapOptions& lightmaps,
                                             const LightmapReferenceOptions& options,
                                             const ProgressCallback& progress = {});

}  // namespace dirclust::validate
