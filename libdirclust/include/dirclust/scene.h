// The scene model shared by importers, the solver and exporters.
//
// Geometry is in world space (transforms already applied by the importer), right-handed,
// in the scene's length unit. A face's front side is the one its normal
// (v1-v0)x(v2-v0) points to. Radiometry is per channel in the scene's linear working
// space: `emission` is emitted radiance Le (W/(m^2 sr) in scene units), reflectances are
// in [0,1]. The model knows no file format.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "dirclust/vec.h"

namespace dirclust {

enum class BrdfModel : uint8_t {
    Lambertian,  ///< f = diffuse/pi
    Phong,       ///< energy-conserving modified Phong: diffuse/pi + specular (n+2)/(2pi) cos^n(alpha)
};

struct Material {
    std::string name;
    BrdfModel model = BrdfModel::Lambertian;
    Rgb diffuse{0.5, 0.5, 0.5};  ///< reflectance rho (Lambertian) or k_d (Phong), in [0,1]
    Rgb specular{0, 0, 0};       ///< k_s (Phong only); diffuse + specular <= 1 per channel
    double exponent = 0;         ///< Phong exponent n >= 0
    Rgb emission{0, 0, 0};       ///< emitted radiance Le >= 0 (Lambertian emitter)
    bool twoSided = false;       ///< both sides reflect (and emit)

    bool isEmitter() const { return !emission.isBlack(); }
    bool isGlossy() const { return model == BrdfModel::Phong && !specular.isBlack(); }
};

/// A triangle (count 3) or quad (count 4) indexing its object's positions.
struct Face {
    std::array<uint32_t, 4> v{0, 0, 0, 0};
    uint8_t count = 3;
    /// Index of the input polygon this face came from (polygons with more than four
    /// vertices are split into several faces; faces.csv has one row per input polygon).
    uint32_t polygon = 0;
    /// Optional per-corner indices into Object::uvs (lightmap UVs); unused when uvs is empty.
    std::array<uint32_t, 4> uv{0, 0, 0, 0};
};

/// One level of an explicit element hierarchy below an object's faces (subdivision
/// surfaces): faces of level k+1 with the index of their parent in level k (level 0 is
/// Object::faces). Positions index Object::positions.
struct FaceLevel {
    std::vector<Face> faces;
    std::vector<uint32_t> parent;
};

/// Where an object came from, for exporters that write it back (USD, POV-Ray).
struct SubdivisionSource {
    std::string scheme;  ///< "catmull-clark", "loop", "bilinear"
    int level = 0;
    std::vector<Vec3> cagePositions;
    std::vector<std::vector<uint32_t>> cageFaces;
    std::vector<std::array<double, 3>> creases;  ///< v0, v1, sharpness
    std::vector<std::array<double, 2>> corners;  ///< v, sharpness
    std::string boundary = "edge-only";
};

struct Object {
    std::string name;
    uint32_t material = 0;           ///< index into Scene::materials
    std::vector<Vec3> positions;
    std::vector<Vec3> normals;       ///< optional per-position shading normals (limit normals)
    std::vector<Vec2> uvs;           ///< optional lightmap UVs, indexed by Face::uv
    std::vector<Face> faces;         ///< roots of the element trees
    uint32_t polygonCount = 0;       ///< number of input polygons (Face::polygon < polygonCount)
    std::vector<FaceLevel> levels;   ///< optional explicit refinement levels (finest last)
    std::optional<SubdivisionSource> subdivision;
};

enum class LightType : uint8_t { Point, Spot, ShDistribution };

/// A point light: a leaf with no area that only emits (docs/how-it-works.md).
struct Light {
    std::string name;
    LightType type = LightType::Point;
    Vec3 position;
    Rgb intensity{0, 0, 0};  ///< W/sr per channel (Point; Spot on its axis)
    Vec3 direction{0, -1, 0};  ///< Spot axis (unit)
    double coneDeg = 30;       ///< Spot half-angle: zero intensity outside
    double falloffDeg = 5;     ///< width of the smooth edge inside the cone
    /// ShDistribution: SH coefficients per channel of I(w) (real SH, see sh.h), (L+1)^2 each.
    std::vector<Rgb> shCoefficients;
};

struct Camera {
    Vec3 eye{0, 0, 1};
    Vec3 target{0, 0, 0};
    Vec3 up{0, 1, 0};
    double vfovDeg = 40;
    int width = 256;
    int height = 256;
};

/// Solver defaults a scene may carry; command-line flags override them.
struct SceneSolverSettings {
    std::optional<std::string> clustering;
    std::optional<int> shOrder;
    std::optional<double> epsilon;
    std::optional<std::string> visibility;
    std::optional<int> rays;
};

struct Scene {
    std::string path;          ///< file it was read from (for messages)
    std::string unit = "m";
    double metersPerUnit = 1.0;
    std::vector<Material> materials;
    std::vector<Object> objects;
    std::vector<Light> lights;
    std::optional<Camera> camera;
    SceneSolverSettings solver;
    std::vector<std::string> warnings;  ///< counted, non-fatal problems found on import
    uint32_t skippedDegenerateFaces = 0;

    size_t faceCount() const;
    size_t polygonCount() const;
};

/// Area of a face (quads as two triangles v0v1v2 + v0v2v3).
double faceArea(const Object& object, const Face& face);
/// Unit normal of a face (area-weighted for quads), zero for a degenerate face.
Vec3 faceNormal(const Object& object, const Face& face);
/// The box of every object's positions and every light's position (empty for an empty scene).
Bounds3 sceneBounds(const Scene& scene);
Vec3 faceCentroid(const Object& object, const Face& face);

/// Appends a polygon (>= 3 positions already in object.positions, given by index) as
/// faces: triangles and planar-enough quads stay whole, larger polygons are fanned into
/// triangles. Faces of (near-)zero area are skipped and counted; returns how many were
/// skipped. `polygon` is the input-polygon index the faces carry; `uvIndices`, when not
/// null, gives the per-corner indices into object.uvs (same length as `indices`).
uint32_t appendPolygon(Object& object, const std::vector<uint32_t>& indices, uint32_t polygon,
                       const std::vector<uint32_t>* uvIndices = nullptr);

}  // namespace dirclust
