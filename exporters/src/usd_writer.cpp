// USD (.usda) output for the subset loadUsdScene reads (docs/usd.md): one /World Xform with
// a Mesh per object, a /World/Looks scope of UsdPreviewSurface materials, and the camera.
// Geometry is written in world space (no transforms), Y up, with the scene's
// metersPerUnit.
// - Polygon objects: the faces of Object::faces, with the triangle fans that appendPolygon
//   made from one input polygon merged back into that polygon (so polygon numbering and
//   faces.csv survive a round trip); subdivisionScheme = "none".
// - Subdivision objects: their cage, scheme, creases (as two-vertex chains), corners and
//   boundary rule, with the level as `dirclust:subdivisionLevel`.
// - Materials: the inverse of the reader's mapping (useSpecularWorkflow = 1,
//   specularColor = k_s, diffuseColor = k_d / (1 - k_s), roughness = (1/(2n+1))^(1/4)).
//   Two-sided materials become doubleSided meshes.
// - Point lights have no counterpart in the subset and are listed in a comment.
// - Extras (a solve's scene.usda): primvars:st1 from the lightmap UVs (fans merged back into
//   polygons only where their corner UVs agree, so a polygon object's faceVertexCounts may
//   split an input polygon; a subdivision cage keeps its faces, and gets no st1 and no
//   lightmap when its level-0 faces' UVs do not fit them), the object's own UVs as
//   primvars:st, per-vertex displayColor, and one lightmap Material per lightmap file
//   (an atlas page is shared) in /World/Lightmaps (see usd.h).
// Float-typed values are written with 9 significant digits (exact for float), matrices with
// 17 (exact for double).
#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>

#include "dirclust/error.h"
#include "dirclust/io/usd_writer.h"
#include "dirclust/io/vertex_radiance.h"

namespace dirclust::io {
namespace {

// %.*g in the C locale (std::to_chars gives exactly that, faster), without "-0".
std::string num(double v, int digits = 9) {
    char buffer[40];
    const auto r = std::to_chars(buffer, buffer + sizeof buffer, v == 0 ? 0.0 : v, std::chars_format::general, digits);
    return std::string(buffer, r.ptr);
}
std::string tuple(const Vec3& v, int digits = 9) {
    return "(" + num(v.x, digits) + ", " + num(v.y, digits) + ", " + num(v.z, digits) + ")";
}
std::string tuple(const Rgb& c) { return "(" + num(c.r) + ", " + num(c.g) + ", " + num(c.b) + ")"; }

/// A valid, unique prim name for `name`.
class Names {
public:
    explicit Names(std::set<std::string> reserved) : m_used(std::move(reserved)) {}
    std::string make(const std::string& name) {
        std::string s;
        for (char c : name) s += (std::isalnum(static_cast<unsigned char>(c)) || c == '_') ? c : '_';
        if (s.empty() || std::isdigit(static_cast<unsigned char>(s[0]))) s = "_" + s;
        std::string candidate = s;
        for (int i = 2; m_used.count(candidate); ++i) candidate = s + "_" + std::to_string(i);
        m_used.insert(candidate);
        return candidate;
    }

private:
    std::set<std::string> m_used;
};

/// Writes `count` items, `perLine` to a line, as a USD array.
template <typename F>
void writeArray(std::ostringstream& out, const std::string& indent, size_t count, size_t perLine,
                F&& item) {
    out << "[";
    for (size_t i = 0; i < count; ++i) {
        if (i) out << ",";
        if (count > perLine && i % perLine == 0) out << "\n" << indent << "    ";
        else if (i) out << " ";
        item(out, i);
    }
    if (count > perLine) out << "\n" << indent;
    out << "]";
}

struct Polygons {
    std::vector<std::vector<uint32_t>> vertices;
    std::vector<std::vector<uint32_t>> uvs;    ///< indices into Object::uvs
    std::vector<std::vector<Vec2>> uvValues;   ///< from UsdObjectExtras::faceUvs
};

bool sameUv(const Vec2& a, const Vec2& b) { return a.u == b.u && a.v == b.v; }

/// Faces back into input polygons: a run of triangles of one polygon that fans from the
/// same first vertex, each starting where the previous ended, is one polygon (when
/// `withUvs` or `faceUvs`, only where the shared corners' UVs agree too).
Polygons polygonsOf(const std::vector<Face>& faces, bool withUvs,
                    const std::vector<std::array<Vec2, 4>>* faceUvs = nullptr) {
    Polygons out;
    for (size_t i = 0; i < faces.size();) {
        const Face& f = faces[i];
        std::vector<uint32_t> poly(f.v.begin(), f.v.begin() + f.count);
        std::vector<uint32_t> uv(f.uv.begin(), f.uv.begin() + f.count);
        std::vector<Vec2> uvValue;
        if (faceUvs) uvValue.assign((*faceUvs)[i].begin(), (*faceUvs)[i].begin() + f.count);
        size_t j = i + 1;
        if (f.count == 3)
            for (; j < faces.size(); ++j) {
                const Face& g = faces[j];
                if (g.count != 3 || g.polygon != f.polygon || g.v[0] != poly[0] || g.v[1] != poly.back())
                    break;
                if (withUvs && (g.uv[0] != uv[0] || g.uv[1] != uv.back())) break;
                if (faceUvs && (!sameUv((*faceUvs)[j][0], uvValue[0]) || !sameUv((*faceUvs)[j][1], uvValue.back())))
                    break;
                poly.push_back(g.v[2]);
                uv.push_back(g.uv[2]);
                if (faceUvs) uvValue.push_back((*faceUvs)[j][2]);
            }
        out.vertices.push_back(std::move(poly));
        out.uvs.push_back(std::move(uv));
        out.uvValues.push_back(std::move(uvValue));
        i = j;
    }
    return out;
}

void writePoints(std::ostringstream& out, const std::string& in, const std::vector<Vec3>& points) {
    Bounds3 box;
    for (const Vec3& p : points) box.extend(p);
    if (!points.empty()) out << in << "float3[] extent = [" << tuple(box.lo) << ", " << tuple(box.hi) << "]\n";
    out << in << "point3f[] points = ";
    writeArray(out, in, points.size(), 4, [&](std::ostringstream& o, size_t i) { o << tuple(points[i]); });
    out << "\n";
}

void writeTopology(std::ostringstream& out, const std::string& in,
                   const std::vector<std::vector<uint32_t>>& polygons) {
    out << in << "int[] faceVertexCounts = ";
    writeArray(out, in, polygons.size(), 24,
               [&](std::ostringstream& o, size_t i) { o << polygons[i].size(); });
    out << "\n" << in << "int[] faceVertexIndices = ";
    std::vector<uint32_t> flat;
    for (const auto& p : polygons) flat.insert(flat.end(), p.begin(), p.end());
    writeArray(out, in, flat.size(), 24, [&](std::ostringstream& o, size_t i) { o << flat[i]; });
    out << "\n";
}

/// primvars:st (faceVarying, indexed) for the given per-corner UV indices, writing only
/// the values they use.
void writeUvs(std::ostringstream& out, const std::string& in, const std::vector<Vec2>& uvs,
              const std::vector<std::vector<uint32_t>>& corners) {
    std::map<uint32_t, uint32_t> compact;
    std::vector<uint32_t> indices, used;
    for (const auto& face : corners)
        for (uint32_t i : face) {
            auto [it, inserted] = compact.emplace(i, uint32_t(used.size()));
            if (inserted) used.push_back(i);
            indices.push_back(it->second);
        }
    out << in << "texCoord2f[] primvars:st = ";
    writeArray(out, in, used.size(), 6, [&](std::ostringstream& o, size_t i) {
        o << "(" << num(uvs[used[i]].u) << ", " << num(uvs[used[i]].v) << ")";
    });
    out << " (\n" << in << "    interpolation = \"faceVarying\"\n" << in << ")\n";
    out << in << "int[] primvars:st:indices = ";
    writeArray(out, in, indices.size(), 24, [&](std::ostringstream& o, size_t i) { o << indices[i]; });
    out << "\n";
}

/// primvars:<name> (faceVarying, indexed) from per-corner UV values; equal values share an index.
void writeUvValues(std::ostringstream& out, const std::string& in, const std::string& name,
                   const std::vector<std::vector<Vec2>>& corners) {
    std::map<std::pair<double, double>, uint32_t> compact;
    std::vector<Vec2> used;
    std::vector<uint32_t> indices;
    for (const auto& face : corners)
        for (const Vec2& uv : face) {
            auto [it, inserted] = compact.emplace(std::make_pair(uv.u, uv.v), uint32_t(used.size()));
            if (inserted) used.push_back(uv);
            indices.push_back(it->second);
        }
    out << in << "texCoord2f[] primvars:" << name << " = ";
    writeArray(out, in, used.size(), 6, [&](std::ostringstream& o, size_t i) {
        o << "(" << num(used[i].u) << ", " << num(used[i].v) << ")";
    });
    out << " (\n" << in << "    interpolation = \"faceVarying\"\n" << in << ")\n";
    out << in << "int[] primvars:" << name << ":indices = ";
    writeArray(out, in, indices.size(), 24, [&](std::ostringstream& o, size_t i) { o << indices[i]; });
    out << "\n";
}

void writeDisplayColors(std::ostringstream& out, const std::string& in, const std::vector<Rgb>& colors,
                        size_t count) {
    out << in << "color3f[] primvars:displayColor = ";
    writeArray(out, in, count, 4, [&](std::ostringstream& o, size_t i) { o << tuple(colors[i]); });
    out << " (\n" << in << "    interpolation = \"vertex\"\n" << in << ")\n";
}

const char* usdScheme(const std::string& scheme) {
    if (scheme == "catmull-clark") return "catmullClark";
    if (scheme == "loop") return "loop";
    return "bilinear";
}

/// Writes the Mesh prim; returns whether it bound the lightmap (`lightmapPath`), which needs
/// primvars:st1 from the extras.
bool writeMesh(std::ostringstream& out, const Object& o, const std::string& primName,
               const Material* material, const std::string& materialPath, const UsdObjectExtras* extra,
               const std::string& lightmapPath) {
    const std::string in = "        ";
    const std::vector<std::array<Vec2, 4>>* extraUvs =
        extra && !extra->faceUvs.empty() ? &extra->faceUvs : nullptr;
    // Polygons and their lightmap UVs first: whether the lightmap can be bound depends on them.
    Polygons polygons;
    bool extraUvsFit = extraUvs != nullptr;
    if (o.subdivision) {
        if (extraUvs) {
            polygons = polygonsOf(o.faces, false, extraUvs);
            extraUvsFit = polygons.vertices == o.subdivision->cageFaces;
        }
    } else {
        polygons = polygonsOf(o.faces, !o.uvs.empty(), extraUvs);
    }
    const bool bindLightmap = extraUvsFit && !lightmapPath.empty();

    out << "\n    def Mesh \"" << primName << "\" (\n"
        << "        prepend apiSchemas = [\"MaterialBindingAPI\"]\n    )\n    {\n";
    out << in << "uniform bool doubleSided = " << (material && material->twoSided ? 1 : 0) << "\n";
    out << in << "uniform token orientation = \"rightHanded\"\n";
    if (bindLightmap) {
        out << in << "rel material:binding = <" << lightmapPath << ">\n";
        if (!materialPath.empty()) out << in << "custom rel dirclust:physicalMaterial = <" << materialPath << ">\n";
    } else if (!materialPath.empty()) {
        out << in << "rel material:binding = <" << materialPath << ">\n";
    }
    if (extraUvs && !extraUvsFit)
        out << in << "# dirclust: the lightmap UVs do not fit the cage faces; no primvars:st1, no lightmap\n";
    const bool withUvs = !o.uvs.empty();
    const size_t pointCount = o.subdivision ? o.subdivision->cagePositions.size() : o.positions.size();
    if (extra && !extra->vertexColors.empty()) writeDisplayColors(out, in, extra->vertexColors, pointCount);
    if (o.subdivision) {
        const SubdivisionSource& s = *o.subdivision;
        writePoints(out, in, s.cagePositions);
        writeTopology(out, in, s.cageFaces);
        out << in << "uniform token subdivisionScheme = \"" << usdScheme(s.scheme) << "\"\n";
        out << in << "uniform token interpolateBoundary = \""
            << (s.boundary == "edge-and-corner" ? "edgeAndCorner" : "edgeOnly") << "\"\n";
        out << in << "uniform token faceVaryingLinearInterpolation = \"all\"\n";
        out << in << "custom uniform int dirclust:subdivisionLevel = " << s.level << "\n";
        if (!s.creases.empty()) {
            out << in << "int[] creaseIndices = ";
            writeArray(out, in, s.creases.size(), 12, [&](std::ostringstream& w, size_t i) {
                w << uint32_t(s.creases[i][0]) << ", " << uint32_t(s.creases[i][1]);
            });
            out << "\n" << in << "int[] creaseLengths = ";
            writeArray(out, in, s.creases.size(), 24, [&](std::ostringstream& w, size_t) { w << 2; });
            out << "\n" << in << "float[] creaseSharpnesses = ";
            writeArray(out, in, s.creases.size(), 12,
                       [&](std::ostringstream& w, size_t i) { w << num(s.creases[i][2]); });
            out << "\n";
        }
        if (!s.corners.empty()) {
            out << in << "int[] cornerIndices = ";
            writeArray(out, in, s.corners.size(), 24,
                       [&](std::ostringstream& w, size_t i) { w << uint32_t(s.corners[i][0]); });
            out << "\n" << in << "float[] cornerSharpnesses = ";
            writeArray(out, in, s.corners.size(), 12,
                       [&](std::ostringstream& w, size_t i) { w << num(s.corners[i][1]); });
            out << "\n";
        }
        if (extraUvs) {
            if (extraUvsFit) writeUvValues(out, in, "st1", polygons.uvValues);
        } else if (withUvs) {
            // The cage corners' UVs are those of the level-0 faces (a fan per n-gon).
            const Polygons roots = polygonsOf(o.faces, true);
            if (roots.vertices.size() == s.cageFaces.size())
                writeUvs(out, in, o.uvs, roots.uvs);
        }
    } else {
        writePoints(out, in, o.positions);
        writeTopology(out, in, polygons.vertices);
        out << in << "uniform token subdivisionScheme = \"none\"\n";
        if (withUvs) writeUvs(out, in, o.uvs, polygons.uvs);
        if (extraUvs) writeUvValues(out, in, "st1", polygons.uvValues);
    }
    out << "    }\n";
    return bindLightmap;
}

/// A per-mesh Material displaying the lightmap: black diffuse, emission from the texture.
void writeLightmapMaterial(std::ostringstream& out, const std::string& primName, const std::string& path,
                           const std::string& file) {
    const std::string in = "                ";
    out << "\n        def Material \"" << primName << "\"\n        {\n"
        << "            token outputs:surface.connect = <" << path << "/PreviewSurface.outputs:surface>\n\n"
        << "            def Shader \"PreviewSurface\"\n            {\n"
        << in << "uniform token info:id = \"UsdPreviewSurface\"\n"
        << in << "int inputs:useSpecularWorkflow = 1\n"
        << in << "color3f inputs:diffuseColor = (0, 0, 0)\n"
        << in << "color3f inputs:specularColor = (0, 0, 0)\n"
        << in << "color3f inputs:emissiveColor.connect = <" << path << "/Lightmap.outputs:rgb>\n"
        << in << "token outputs:surface\n"
        << "            }\n\n"
        << "            def Shader \"Lightmap\"\n            {\n"
        << in << "uniform token info:id = \"UsdUVTexture\"\n"
        << in << "asset inputs:file = @" << file << "@\n"
        << in << "token inputs:sourceColorSpace = \"raw\"\n"
        << in << "float2 inputs:st.connect = <" << path << "/PrimvarSt.outputs:result>\n"
        << in << "token inputs:wrapS = \"clamp\"\n"
        << in << "token inputs:wrapT = \"clamp\"\n"
        << in << "float3 outputs:rgb\n"
        << "            }\n\n"
        << "            def Shader \"PrimvarSt\"\n            {\n"
        << in << "uniform token info:id = \"UsdPrimvarReader_float2\"\n"
        << in << "string inputs:varname = \"st1\"\n"
        << in << "float2 outputs:result\n"
        << "            }\n        }\n";
}

void checkExtras(const Scene& scene, const UsdExtras& extras) {
    if (extras.objects.empty()) return;
    if (extras.objects.size() != scene.objects.size())
        throw Error("writeUsda: extras for " + std::to_string(extras.objects.size()) + " objects, the scene has " +
                    std::to_string(scene.objects.size()));
    for (size_t i = 0; i < scene.objects.size(); ++i) {
        const Object& o = scene.objects[i];
        const UsdObjectExtras& e = extras.objects[i];
        const std::string where = "writeUsda: object \"" + o.name + "\": ";
        if (!e.faceUvs.empty() && e.faceUvs.size() != o.faces.size())
            throw Error(where + std::to_string(e.faceUvs.size()) + " lightmap UV faces for " +
                        std::to_string(o.faces.size()) + " faces");
        if (!e.vertexColors.empty() && e.vertexColors.size() != o.positions.size())
            throw Error(where + std::to_string(e.vertexColors.size()) + " vertex colours for " +
                        std::to_string(o.positions.size()) + " positions");
        if (o.subdivision && e.vertexColors.size() < o.subdivision->cagePositions.size() && !e.vertexColors.empty())
            throw Error(where + "fewer vertex colours than cage vertices");
        if (!e.lightmapFile.empty() && e.faceUvs.empty())
            throw Error(where + "lightmap \"" + e.lightmapFile + "\" without UVs");
        if (e.lightmapFile.find_first_of("@\n\r") != std::string::npos)
            throw Error(where + "lightmap path \"" + e.lightmapFile + "\" cannot be written as a USD asset path");
    }
}

void writeMaterial(std::ostringstream& out, const Material& m, const std::string& primName,
                   const std::string& path) {
    const std::string in = "                ";
    Rgb ks = m.model == BrdfModel::Phong ? m.specular : Rgb(0.0);
    Rgb diffuse;
    for (int i = 0; i < 3; ++i)
        diffuse[i] = ks[i] < 1 ? std::min(1.0, m.diffuse[i] / (1 - ks[i])) : 0.0;
    out << "\n        def Material \"" << primName << "\"\n        {\n"
        << "            token outputs:surface.connect = <" << path
        << "/PreviewSurface.outputs:surface>\n\n"
        << "            def Shader \"PreviewSurface\"\n            {\n"
        << in << "uniform token info:id = \"UsdPreviewSurface\"\n"
        << in << "int inputs:useSpecularWorkflow = 1\n"
        << in << "color3f inputs:diffuseColor = " << tuple(diffuse) << "\n"
        << in << "color3f inputs:specularColor = " << tuple(ks) << "\n";
    if (!ks.isBlack())
        out << in << "float inputs:roughness = " << num(std::pow(1.0 / (2 * m.exponent + 1), 0.25))
            << "\n";
    out << in << "color3f inputs:emissiveColor = " << tuple(m.emission) << "\n"
        << in << "token outputs:surface\n"
        << "            }\n        }\n";
}

void writeCamera(std::ostringstream& out, const Camera& c, const std::string& primName) {
    const Vec3 forward = normalize(c.target - c.eye);
    Vec3 right = normalize(cross(forward, c.up));
    if (!(length(right) > 0)) {
        // up parallel to the view: any perpendicular will do.
        Vec3 t, b;
        orthonormalBasis(forward, t, b);
        right = t;
    }
    const Vec3 up = cross(right, forward);
    const Vec3 back = -forward;
    const double focal = 50;
    const double vAperture = 2 * focal * std::tan(c.vfovDeg * kPi / 360);
    const std::string in = "        ";
    auto row = [](const Vec3& v, double w) {
        return "(" + num(v.x, 17) + ", " + num(v.y, 17) + ", " + num(v.z, 17) + ", " + num(w, 17) + ")";
    };
    out << "\n    def Camera \"" << primName << "\"\n    {\n"
        << in << "matrix4d xformOp:transform = (" << row(right, 0) << ", " << row(up, 0) << ", "
        << row(back, 0) << ", " << row(c.eye, 1) << ")\n"
        << in << "uniform token[] xformOpOrder = [\"xformOp:transform\"]\n"
        << in << "token projection = \"perspective\"\n"
        << in << "float focalLength = " << num(focal) << "\n"
        << in << "float verticalAperture = " << num(vAperture, 17) << "\n"
        << in << "float horizontalAperture = " << num(vAperture * c.width / c.height, 17) << "\n"
        << in << "float focusDistance = " << num(length(c.target - c.eye), 17) << "\n"
        << in << "custom int2 dirclust:resolution = (" << c.width << ", " << c.height << ")\n"
        << "    }\n";
}

}  // namespace

std::string writeUsda(const Scene& scene, const UsdExtras* extras) {
    if (extras) checkExtras(scene, *extras);
    auto extraOf = [&](size_t i) -> const UsdObjectExtras* {
        return extras && !extras->objects.empty() ? &extras->objects[i] : nullptr;
    };
    std::ostringstream out;
    out << "#usda 1.0\n(\n"
        << "    defaultPrim = \"World\"\n"
        << "    doc = \"Written by dirclust (docs/usd.md describes the subset)\"\n"
        << "    metersPerUnit = " << num(scene.metersPerUnit, 17) << "\n"
        << "    upAxis = \"Y\"\n)\n\n";
    if (!scene.lights.empty()) {
        out << "# dirclust: " << scene.lights.size()
            << " point light(s) not written (no lights in the USD subset):";
        for (const Light& l : scene.lights) out << " " << l.name;
        out << "\n\n";
    }
    out << "def Xform \"World\"\n{";

    Names objectNames({"Looks", "Lightmaps", "camera"});
    Names materialNames({});
    std::vector<std::string> materialPaths;
    std::vector<std::string> materialPrims;
    for (const Material& m : scene.materials) {
        materialPrims.push_back(materialNames.make(m.name));
        materialPaths.push_back("/World/Looks/" + materialPrims.back());
    }
    // One lightmap Material per file (an atlas page is shared by the meshes on it), named
    // after the file.
    std::vector<std::pair<std::string, std::string>> lightmapMaterials;  // prim name, file
    std::map<std::string, std::string> lightmapMaterialOf;               // file -> prim name
    Names lightmapNames({});
    for (size_t i = 0; i < scene.objects.size(); ++i) {
        const Object& o = scene.objects[i];
        const bool hasFaces = o.subdivision ? !o.subdivision->cageFaces.empty() : !o.faces.empty();
        if (!hasFaces) {
            out << "\n    # object \"" << o.name << "\" has no faces and is not written\n";
            continue;
        }
        const bool bound = o.material < scene.materials.size();
        const std::string primName = objectNames.make(o.name);
        const UsdObjectExtras* extra = extraOf(i);
        std::string lightmapPrim;
        if (extra && !extra->lightmapFile.empty()) {
            auto it = lightmapMaterialOf.find(extra->lightmapFile);
            lightmapPrim = it != lightmapMaterialOf.end()
                               ? it->second
                               : lightmapNames.make(std::filesystem::path(extra->lightmapFile).stem().string());
        }
        const std::string lightmapPath = lightmapPrim.empty() ? std::string() : "/World/Lightmaps/" + lightmapPrim;
        if (writeMesh(out, o, primName, bound ? &scene.materials[o.material] : nullptr,
                      bound ? materialPaths[o.material] : std::string(), extra, lightmapPath) &&
            lightmapMaterialOf.emplace(extra->lightmapFile, lightmapPrim).second)
            lightmapMaterials.emplace_back(lightmapPrim, extra->lightmapFile);
    }
    if (!scene.materials.empty()) {
        out << "\n    def Scope \"Looks\"\n    {";
        for (size_t i = 0; i < scene.materials.size(); ++i)
            writeMaterial(out, scene.materials[i], materialPrims[i], materialPaths[i]);
        out << "    }\n";
    }
    if (!lightmapMaterials.empty()) {
        out << "\n    def Scope \"Lightmaps\"\n    {";
        for (const auto& [primName, file] : lightmapMaterials)
            writeLightmapMaterial(out, primName, "/World/Lightmaps/" + primName, file);
        out << "    }\n";
    }
    if (scene.camera) writeCamera(out, *scene.camera, "camera");
    out << "}\n";
    return out.str();
}

UsdExtras usdLightmapExtras(const Scene& scene, const Solution& solution, const LightmapOptions& options,
                            std::vector<LightmapBinding> bindings, const RadiosityField* field) {
    UsdExtras extras;
    extras.objects.resize(scene.objects.size());
    std::vector<std::vector<Rgb>> colors = vertexRadiance(scene, solution, options.reconstruct, field);
    bindings.resize(scene.objects.size());
    for (uint32_t o = 0; o < scene.objects.size(); ++o) {
        UsdObjectExtras& e = extras.objects[o];
        e.vertexColors = std::move(colors[o]);
        e.lightmapFile = std::move(bindings[o].file);
        e.faceUvs = std::move(bindings[o].faceUvs);
    }
    return extras;
}

}  // namespace dirclust::io
