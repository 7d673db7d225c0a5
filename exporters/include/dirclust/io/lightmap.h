// Colour-managed OpenEXR lightmaps with sRGB PNG previews and optional L1 SH directional
// channels. By default every object's charts are packed into a few shared atlas pages
// (DIR/lightmaps/atlasN.exr, atlas.h); LightmapLayout::PerObject writes one lightmap per
// object instead (DIR/lightmaps/NAME.exr). See docs/lightmaps.md.
//
// Texel values: outgoing radiance B/π (W/(m² sr) in scene units) at the texel's surface
// point, final-gathered there (final_gather.h) or read from the smooth reconstruction
// (reconstruct.h), converted from the working
// space (scene-linear Rec.709) to `colorSpace` through OpenColorIO.
//
// UVs: the object's own (Object::uvs / Face::uv) when present, else generated: faces are
// grouped into charts of edge-connected coplanar faces (normals within 1e-3 rad, same
// plane), each chart is projected on its plane, charts are shelf-packed with `padding`
// empty texels around each, at `texelsPerUnit` or at the largest density that fits
// `maxSize`. A texel belongs to a face when its centre is inside the face's UV triangle,
// or (edge texels) when its square overlaps the face: then it is sampled at the nearest
// point of that face, so a sample never lies on another chart's surface (no leaks).
// Empty texels are then filled by `dilation` rounds of neighbour averaging, so bilinear
// filtering at chart borders never reads empty texels.
//
// Directional channels (`directionalSh1`): the L1 real SH coefficients of the incident
// radiance L_i(ω) at the texel, ω the unit world direction from the surface toward where
// the light comes from, basis of sh.h (orthonormal, no Condon–Shortley phase):
//   Y00 = 1/(2√π), Y1-1 = √(3/(4π))·y, Y10 = √(3/(4π))·z, Y11 = √(3/(4π))·x,
//   c_lm = ∫ L_i(ω) Y_lm(ω) dω            (units: W/(m² sr)·sr = W/m²)
// so a uniform environment of radiance L gives c00 = 2√π·L = 3.5449·L and c1m = 0, and a
// distant source of perpendicular irradiance E⊥ from direction d gives c00 = E⊥/(2√π) and
// c1m = √(3/(4π))·E⊥·d_m. Irradiance on a normal n: E(n) ≈ π·c00·Y00 + (2π/3)·Σ c1m·Y1m(n).
// Channels: layers "sh.Y00", "sh.Y1m1", "sh.Y10", "sh.Y11", each with R, G, B, in the
// output colour space (the colour transform is linear, so it applies per coefficient).
#pragma once

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "dirclust/final_gather.h"
#include "dirclust/reconstruct.h"
#include "dirclust/scene.h"
#include "dirclust/solution.h"

namespace dirclust::io {

class OutputStage;

enum class LightmapLayout {
    Atlas,      ///< shared pages of atlasSize² at one texel density (atlas.h)
    PerObject,  ///< one lightmap per object, at most maxSize² each
};

struct LightmapOptions {
    LightmapLayout layout = LightmapLayout::Atlas;
    /// Texel density in texels per scene length unit; 0 = automatic: with the atlas, about
    /// targetTexels texels of charts over the whole scene; per object, the largest density
    /// that fits maxSize (generated UVs) or maxSize × maxSize (input UVs). >= 0.
    double texelsPerUnit = 0;
    int maxSize = 512;   ///< per-object layout: largest lightmap width/height, 8..16384
    int atlasSize = 1024;         ///< atlas page side, a power of two in 64..16384
    double targetTexels = 1e6;    ///< atlas: chart texels of the automatic density, >= 1000
    /// Per object: empty texels around each generated chart. Atlas: texels between two
    /// neighbouring charts, each chart keeping half of them (rounded up) as its border. 1..64
    int padding = 2;
    int dilation = 4;    ///< fill rounds past the charts, >= padding recommended, 0..256
    std::string colorSpace = "lin_rec709";    ///< output space (name in the OCIO config)
    std::string workingSpace = "lin_rec709";  ///< the solution's space in the config
    bool halfFloat = true;                    ///< 16-bit half channels; false = 32-bit float
    bool directionalSh1 = false;              ///< add the sh.* channels (needs incidentSh1)
    bool preview = true;                      ///< write NAME.png through the display transform
    std::string previewDisplay = "sRGB";
    std::string previewView = "Standard";
    /// OCIO config file; empty = $OCIO when set, else the shipped exporters/ocio/config.ocio.
    std::string ocioConfig;
    ReconstructOptions reconstruct;

    /// Throws dirclust::Error naming the first invalid field and its value.
    void validate() const;
};

/// Per-face-corner lightmap UVs of one object, in [0,1]² with v up (u right, v = 0 at the
/// bottom row of the image), as `primvars:st` / OBJ `vt` expect.
struct LightmapUvs {
    int width = 0, height = 0;               ///< atlas size in texels
    std::vector<std::array<Vec2, 4>> faceUv;  ///< per Object::faces entry, corners 0..count-1
    bool fromInput = false;                   ///< the object's own UVs were used
    int charts = 0;                           ///< generated charts (1 for input UVs)
    /// Set when the object has UVs that could not be used (outside [0,1]², no area, or
    /// overlapping), saying why; charts were generated instead.
    std::string warning;
};

/// UVs an object's lightmap uses: its own when they lie in [0,1]² without overlapping, else
/// generated (LightmapUvs::warning says why); deterministic for given options.
/// The USD writer binds `lightmaps/<lightmapFileStem>.exr` with these as primvars:st.
/// Throws dirclust::Error when the atlas would exceed 16384 texels.
LightmapUvs lightmapUvs(const Scene& scene, uint32_t object, const LightmapOptions& options);

/// File stems for each object's lightmap (sanitised: [A-Za-z0-9_.-], others become '_';
/// empty or colliding names get "_<index>"), in Scene::objects order.
std::vector<std::string> lightmapFileStems(const Scene& scene);

enum class TexelState : uint8_t { Empty = 0, Dilated = 1, Edge = 2, Covered = 3 };

/// A baked lightmap in the working space, before colour conversion.
struct Lightmap {
    int width = 0, height = 0;
    std::vector<float> radiance;   ///< width × height × 3, B/π, rows top to bottom
    std::vector<float> sh1;        ///< width × height × 12 (Y00 RGB, Y1-1 RGB, Y10 RGB, Y11 RGB)
    /// Surface area inside each texel's square (exact coverage of the UV triangles times
    /// their stretch; 0 outside the charts), scene units². Sums to the object's area.
    std::vector<float> texelArea;
    std::vector<TexelState> state;
    LightmapUvs uvs;
};

/// Where each texel of an object's lightmap is sampled: the points bakeLightmap evaluates
/// (and the Monte Carlo reference of lightmaps traces). Texels are rows top to bottom.
struct LightmapTexels {
    static constexpr uint32_t kNoFace = UINT32_MAX;
    int width = 0, height = 0;
    LightmapUvs uvs;
    /// The Object::faces entry the texel samples, kNoFace when no face reaches it. A texel
    /// whose centre is inside a face's UV triangle samples that face there; an edge texel
    /// samples the nearest point of the nearest face (see the header comment).
    std::vector<uint32_t> face;
    std::vector<Vec3> point;        ///< world point on `face` (unset for kNoFace)
    std::vector<float> area;        ///< as Lightmap::texelArea
    std::vector<TexelState> state;  ///< Covered, Edge, or Empty (kNoFace); never Dilated
};

/// The texel samples of object `object` (UVs as lightmapUvs). Deterministic for given
/// options. Throws dirclust::Error as lightmapUvs does.
LightmapTexels lightmapTexels(const Scene& scene, uint32_t object, const LightmapOptions& options);
/// The texel samples of object `object` laid out by `uvs` (from lightmapUvs or an atlas).
LightmapTexels lightmapTexels(const Scene& scene, uint32_t object, const LightmapUvs& uvs);

/// The smooth field of Solution::incidentSh1 (12 values per leaf, not clamped).
/// Throws dirclust::Error when the solution has no incidentSh1 for its elements.
ElementField makeIncidentSh1Field(const Scene& scene, const Solution& solution,
                                  const ReconstructOptions& options = {});

/// Bakes object `object`; `sh1Field` (from makeIncidentSh1Field) fills Lightmap::sh1 when
/// not null. With `gather`, each texel is the final gather at its sample point (keyed by
/// object and texel, so deterministic), and `field` must be gather->field(); without it the
/// texel reads `field`. `gatherTexels` > 0: texels beyond that many get a proportionally
/// smaller share of the gather's budget each (at least 1/64). `uvs`, when given, is the
/// layout to bake (an atlas entry's); else lightmapUvs(scene, object, options). Throws
/// dirclust::Error for bad options or UVs. Uses TBB over rows.
Lightmap bakeLightmap(const Scene& scene, const RadiosityField& field,
                      const ElementField* sh1Field, uint32_t object,
                      const LightmapOptions& options, const FinalGather* gather = nullptr,
                      double gatherTexels = 0, const LightmapUvs* uvs = nullptr);

/// The colour conversion of lightmaps: an OCIO processor from the working space to the
/// output space, and the display transform for previews.
class LightmapColor {
public:
    /// Loads the config (see LightmapOptions::ocioConfig) and builds the processors.
    /// Throws dirclust::Error naming the config and the space when a space is missing or
    /// the output space is not linear (lightmaps hold scene-linear radiance).
    explicit LightmapColor(const LightmapOptions& options);
    ~LightmapColor();
    LightmapColor(const LightmapColor&) = delete;
    LightmapColor& operator=(const LightmapColor&) = delete;
    /// In place, interleaved RGB.
    void toOutput(float* rgb, size_t pixels) const;
    /// Working-space RGB to 8-bit display values (clamped).
    void toDisplay8(const float* rgb, size_t pixels, uint8_t* out) const;
    /// CIE xy of the output space's red, green, blue primaries and white point.
    const std::array<float, 8>& chromaticities() const { return m_chromaticities; }
    /// Path (or "$OCIO=..."/"shipped") of the config, for messages and reports.
    const std::string& configName() const { return m_configName; }

private:
    struct Impl;
    Impl* m_impl = nullptr;
    std::array<float, 8> m_chromaticities{};
    std::string m_configName;
};

/// Known chromaticities (rx, ry, gx, gy, bx, by, wx, wy) of a colour space name
/// (lin_rec709/srgb, acescg, aces2065-1, lin_p3d65, lin_rec2020, lin_xyz_d65); nullopt else.
std::optional<std::array<float, 8>> knownChromaticities(const std::string& colorSpace);

/// One named channel of an EXR file.
struct ExrChannel {
    std::string name;
    std::vector<float> values;  ///< width × height, rows top to bottom
};

/// Writes a scanline EXR (ZIP compression) with the given channels, half or float, and the
/// chromaticities attribute when given. Throws dirclust::Error naming the file.
void writeExrChannels(const std::filesystem::path& file, int width, int height,
                      const std::vector<ExrChannel>& channels, bool halfFloat,
                      const std::optional<std::array<float, 8>>& chromaticities);

/// Writes an 8-bit RGB PNG (stored, i.e. uncompressed, deflate blocks; zlib only computes
/// the checksums).
void writePngRgb8(const std::filesystem::path& file, int width, int height,
                  const std::vector<uint8_t>& rgb);

/// Where each object's lightmap lies in the shared atlas pages.
///
/// Layout: every object with faces gets its own charts (lightmapUvs at its density) packed
/// into one rectangle, width × height texels, which sits at (x, y) (texels, rows top to
/// bottom) in page `page`; rectangles do not overlap, and the padding of each chart lies
/// inside its object's rectangle, so filtering never mixes objects. All objects share one
/// density but those whose rectangle would not fit a page, which get the largest density
/// that fits (with a warning). Pages are atlasSize wide and high but the last, whose width
/// and height are what it holds rounded up to a multiple of 4.
/// An object-local UV (u, v) (LightmapUvs, v up) is (u·scale.u + offset.u,
/// v·scale.v + offset.v) on its page, the convention of engines' lightmap scale-offset.
struct AtlasEntry {
    int page = -1;                 ///< -1: no lightmap (the object has no faces)
    int x = 0, y = 0;              ///< top-left texel of the rectangle in the page
    double texelsPerUnit = 0;      ///< the object's density (below the atlas's when lowered)
    bool lowered = false;          ///< the density was lowered to fit a page
    Vec2 scale, offset;            ///< local UV to page UV
    LightmapUvs uvs;               ///< the object's local layout (width × height texels)
};
struct AtlasPage {
    int width = 0, height = 0;
    std::string file;              ///< "lightmaps/atlasN.exr"
};
struct AtlasLayout {
    double texelsPerUnit = 0;      ///< the atlas density (resolved when automatic)
    std::vector<AtlasPage> pages;
    std::vector<AtlasEntry> objects;     ///< per Scene::objects entry
    std::vector<std::string> warnings;   ///< lowered densities, by object
    /// Page UVs of an object's faces (per Object::faces entry, corners 0..count-1).
    std::vector<std::array<Vec2, 4>> pageUvs(uint32_t object) const;
};

/// The atlas layout of a scene (options.layout is not read). Deterministic: the same scene
/// and options give the same layout, whatever the thread count. Throws dirclust::Error
/// for bad options, UVs, or an object that fits no page even at 1/64 of the density.
AtlasLayout layoutAtlas(const Scene& scene, const LightmapOptions& options);

/// lightmaps/atlas.json as read back (the fields tools need; docs/format.md has them all).
struct AtlasManifest {
    struct Page {
        std::string file;  ///< relative to the output directory
        int width = 0, height = 0;
    };
    struct Object {
        std::string name;
        uint32_t index = 0;  ///< Scene::objects entry
        int page = 0, x = 0, y = 0, width = 0, height = 0;
    };
    std::vector<Page> pages;
    std::vector<Object> objects;
};

/// Reads a manifest. Throws dirclust::Error naming the file, the key and the value when it
/// is not one (wrong format, missing or mistyped keys, rectangles outside their page).
AtlasManifest readAtlasManifest(const std::filesystem::path& file);
/// The same from the manifest's text; `name` is what messages call it.
AtlasManifest parseAtlasManifest(const std::string& text, const std::string& name);

/// An object's lightmap as the exports bind it (scene.usda, scene.pov).
struct LightmapBinding {
    std::string file;   ///< relative to the output directory ("lightmaps/atlas0.exr"); empty: none
    std::vector<std::array<Vec2, 4>> faceUvs;  ///< per Object::faces entry, UVs into `file`, v up
};

/// Per Scene::objects entry: the file holding its lightmap among `files` (as writeLightmaps
/// returned them) and its UVs there: its page and page UVs when `atlas` has pages (the
/// LightmapStats::layout of that call), else lightmaps/NAME.exr with lightmapUvs(options).
std::vector<LightmapBinding> lightmapBindings(const Scene& scene, const LightmapOptions& options,
                                              const std::vector<std::string>& files,
                                              const AtlasLayout& atlas);

/// What writeLightmaps did.
struct LightmapStats {
    double bakeSeconds = 0;   ///< texel values (the final gather, when there is one)
    double writeSeconds = 0;  ///< colour conversion and encoding
    size_t files = 0;         ///< EXR files (pages or objects)
    size_t charts = 0;        ///< charts over all objects
    size_t texels = 0;        ///< texels with a sample point (covered or on a chart's edge)
    size_t fileTexels = 0;    ///< width × height summed over the EXR files
    /// The atlas (LightmapLayout::Atlas): layout.pages empty otherwise.
    AtlasLayout layout;
};

/// Writes the lightmaps through `stage`, and returns the relative paths written.
/// - Atlas (default): lightmaps/atlasN.exr (+ atlasN.png) per page, then
///   lightmaps/atlas.json, the manifest (docs/format.md): pages, and per object its page,
///   rectangle, UV scale and offset, density, charts and texels.
/// - PerObject: lightmaps/NAME.exr (+ NAME.png) for every object with leaves, in
///   Scene::objects order, EXR then PNG.
/// Objects are baked in parallel (TBB) and pages or objects written in parallel; every
/// texel depends only on its own object, so the files are byte-identical whatever the
/// thread count. On failure, throws the error of the first failing object in object order.
/// `field`, when given, must be the RadiosityField of this scene and solution with
/// options.reconstruct (exports share one). With `gather`, texels are final-gathered
/// (bakeLightmap) and `field` is ignored. `stats`, when given, receives what was written
/// and the wall time of baking and of writing, apart.
std::vector<std::string> writeLightmaps(const OutputStage& stage, const Scene& scene,
                                        const Solution& solution, const LightmapOptions& options,
                                        const RadiosityField* field = nullptr,
                                        const FinalGather* gather = nullptr,
                                        LightmapStats* stats = nullptr);

}  // namespace dirclust::io
