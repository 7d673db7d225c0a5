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
// Float-typed values are written with 9 significant digits (exact for float), matrices with
// 17 (exact for double).
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <sstream>

#include "dirclust/io/usd.h"

namespace dirclust::io {
namespace {

std::string num(double v, int digits = 9) {
    char buffer[40];
    std::snprintf(buffer, sizeof buffer, "%.*g", digits, v == 0 ? 0.0 : v);  // no "-0"
    return buffer;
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
    std::vector<std::vector<uint32_t>> uvs;
};

/// Faces back into input polygons: a run of triangles of one polygon that fans from the
/// same first vertex, each starting where the previous ended, is one polygon.
Polygons polygonsOf(const std::vector<Face>& faces, bool withUvs) {
    Polygons out;
    for (size_t i = 0; i < faces.size();) {
        const Face& f = faces[i];
        std::vector<uint32_t> poly(f.v.begin(), f.v.begin() + f.count);
        std::vector<uint32_t> uv(f.uv.begin(), f.uv.begin() + f.count);
        size_t j = i + 1;
        if (f.count == 3)
            for (; j < faces.size(); ++j) {
                const Face& g = faces[j];
                if (g.count != 3 || g.polygon != f.polygon || g.v[0] != poly[0] || g.v[1] != poly.back())
                    break;
                if (withUvs && (g.uv[0] != uv[0] || g.uv[1] != uv.back())) break;
                poly.push_back(g.v[2]);
                uv.push_back(g.uv[2]);
            }
        out.vertices.push_back(std::move(poly));
        out.uvs.push_back(std::move(uv));
        i = j;
    }
    return out;
}

void writePoints(std::ostringstream& out, const std::string& in, const std::vector<Vec3>& points) {
    Vec3 lo{HUGE_VAL, HUGE_VAL, HUGE_VAL}, hi{-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
    for (const Vec3& p : points) lo = vmin(lo, p), hi = vmax(hi, p);
    if (!points.empty()) out << in << "float3[] extent = [" << tuple(lo) << ", " << tuple(hi) << "]\n";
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

const char* usdScheme(const std::string& scheme) {
    if (scheme == "catmull-clark") return "catmullClark";
    if (scheme == "loop") return "loop";
    return "bilinear";
}

void writeMesh(std::ostringstream& out, const Object& o, const std::string& primName,
               const Material* material, const std::string& materialPath) {
    const std::string in = "        ";
    out << "\n    def Mesh \"" << primName << "\" (\n"
        << "        prepend apiSchemas = [\"MaterialBindingAPI\"]\n    )\n    {\n";
    out << in << "uniform bool doubleSided = " << (material && material->twoSided ? 1 : 0) << "\n";
    out << in << "uniform token orientation = \"rightHanded\"\n";
    if (!materialPath.empty()) out << in << "rel material:binding = <" << materialPath << ">\n";
    const bool withUvs = !o.uvs.empty();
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
        if (withUvs) {
            // The cage corners' UVs are those of the level-0 faces (a fan per n-gon).
            const Polygons roots = polygonsOf(o.faces, true);
            if (roots.vertices.size() == s.cageFaces.size())
                writeUvs(out, in, o.uvs, roots.uvs);
        }
    } else {
        const Polygons polygons = polygonsOf(o.faces, withUvs);
        writePoints(out, in, o.positions);
        writeTopology(out, in, polygons.vertices);
        out << in << "uniform token subdivisionScheme = \"none\"\n";
        if (withUvs) writeUvs(out, in, o.uvs, polygons.uvs);
    }
    out << "    }\n";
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

std::string writeUsda(const Scene& scene) {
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

    Names objectNames({"Looks", "camera"});
    Names materialNames({});
    std::vector<std::string> materialPaths;
    std::vector<std::string> materialPrims;
    for (const Material& m : scene.materials) {
        materialPrims.push_back(materialNames.make(m.name));
        materialPaths.push_back("/World/Looks/" + materialPrims.back());
    }
    for (const Object& o : scene.objects) {
        const bool hasFaces = o.subdivision ? !o.subdivision->cageFaces.empty() : !o.faces.empty();
        if (!hasFaces) {
            out << "\n    # object \"" << o.name << "\" has no faces and is not written\n";
            continue;
        }
        const bool bound = o.material < scene.materials.size();
        writeMesh(out, o, objectNames.make(o.name), bound ? &scene.materials[o.material] : nullptr,
                  bound ? materialPaths[o.material] : std::string());
    }
    if (!scene.materials.empty()) {
        out << "\n    def Scope \"Looks\"\n    {";
        for (size_t i = 0; i < scene.materials.size(); ++i)
            writeMaterial(out, scene.materials[i], materialPrims[i], materialPaths[i]);
        out << "    }\n";
    }
    if (scene.camera) writeCamera(out, *scene.camera, "camera");
    out << "}\n";
    return out.str();
}

}  // namespace dirclust::io
