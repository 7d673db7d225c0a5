#include "dirclust/io/scene_json_writer.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <map>
#include <set>

#include <nlohmann/json.hpp>

#include "dirclust/error.h"
#include "dirclust/io/lightmap.h"
#include "dirclust/io/mesh_export.h"
#include "dirclust/io/output_stage.h"
#include "dirclust/log.h"

namespace dirclust::io {
namespace {

using Json = nlohmann::ordered_json;  // keeps the order loadScene reads materials in

const std::map<std::string, double>& namedUnits() {
    static const std::map<std::string, double> units = {
        {"m", 1.0}, {"cm", 0.01}, {"mm", 0.001}, {"km", 1000.0}, {"in", 0.0254}, {"ft", 0.3048}};
    return units;
}

Json array(const Vec3& v) { return Json::array({v.x, v.y, v.z}); }
Json array(const Rgb& c) { return Json::array({c.r, c.g, c.b}); }

/// Unique, non-empty names: loadScene refuses empty and repeated ones.
class UniqueNames {
public:
    UniqueNames(const char* what, std::vector<std::string>& warnings) : m_what(what), m_warnings(warnings) {}
    std::string make(const std::string& name, const std::string& fallback) {
        std::string base = name.empty() ? fallback : name;
        std::string candidate = base;
        for (int i = 2; m_used.count(candidate); ++i) candidate = base + "_" + std::to_string(i);
        m_used.insert(candidate);
        if (candidate != name)
            m_warnings.push_back(std::string(m_what) + " \"" + name + "\" is written as \"" + candidate +
                                 "\" (names must be unique and non-empty)");
        return candidate;
    }

private:
    const char* m_what;
    std::vector<std::string>& m_warnings;
    std::set<std::string> m_used;
};

/// A JSON document laid out for people: objects one key a line, arrays of numbers (and of
/// points) on one line.
void layout(const Json& j, int indent, std::string& out) {
    auto flat = [](const Json& a) {
        for (const Json& e : a) {
            if (e.is_object()) return false;
            if (e.is_array())
                for (const Json& x : e)
                    if (x.is_structured()) return false;
        }
        return true;
    };
    const std::string pad(size_t(indent + 2), ' ');
    if (j.is_object() && !j.empty()) {
        out += "{\n";
        size_t i = 0;
        for (const auto& item : j.items()) {
            out += pad + Json(item.key()).dump(-1, ' ', false, Json::error_handler_t::replace) + ": ";
            layout(item.value(), indent + 2, out);
            out += ++i < j.size() ? ",\n" : "\n";
        }
        out += std::string(size_t(indent), ' ') + "}";
    } else if (j.is_array() && !j.empty() && !flat(j)) {
        out += "[\n";
        for (size_t i = 0; i < j.size(); ++i) {
            out += pad;
            layout(j[i], indent + 2, out);
            out += i + 1 < j.size() ? ",\n" : "\n";
        }
        out += std::string(size_t(indent), ' ') + "]";
    } else if (j.is_array()) {
        out += "[";
        for (size_t i = 0; i < j.size(); ++i) {
            if (i) out += ", ";
            layout(j[i], indent, out);
        }
        out += "]";
    } else {
        out += j.dump(-1, ' ', false, Json::error_handler_t::replace);
    }
}

/// The six quads loadScene makes of a `box` (same corners, same order): fronts outward, or
/// inside for a room.
std::vector<std::vector<Vec3>> boxQuads(const Vec3& lo, const Vec3& hi, bool inward) {
    std::vector<std::vector<Vec3>> quads;
    for (int axis = 0; axis < 3; ++axis) {
        const int u = (axis + 1) % 3, v = (axis + 2) % 3;
        for (int side = 0; side < 2; ++side) {
            std::vector<Vec3> quad;
            constexpr int kCorners[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
            for (const auto& corner : kCorners) {
                Vec3 p;
                p[axis] = side ? hi[axis] : lo[axis];
                p[u] = corner[0] ? hi[u] : lo[u];
                p[v] = corner[1] ? hi[v] : lo[v];
                quad.push_back(p);
            }
            if ((side == 0) != inward) std::reverse(quad.begin() + 1, quad.end());
            quads.push_back(std::move(quad));
        }
    }
    return quads;
}

/// A `box` value when the object is exactly what loadScene makes of one.
std::optional<Json> boxOf(const Object& o, const ObjectPolygons& polygons) {
    if (polygons.vertices.size() != 6 || !polygons.uvs.empty() || o.positions.empty()) return std::nullopt;
    std::vector<std::vector<Vec3>> points;
    for (const auto& poly : polygons.vertices) {
        points.emplace_back();
        for (uint32_t v : poly) points.back().push_back(o.positions[v]);
    }
    Vec3 lo = points[0][0], hi = points[0][0];
    for (const auto& quad : points)
        for (const Vec3& p : quad) lo = vmin(lo, p), hi = vmax(hi, p);
    for (bool inward : {false, true})
        if (boxQuads(lo, hi, inward) == points) {
            Json box = {{"min", array(lo)}, {"max", array(hi)}};
            if (inward) box["inward"] = true;
            return box;
        }
    return std::nullopt;
}

Json materialJson(const Material& m, double emissionScale) {
    Json j = Json::object();
    if (m.model == BrdfModel::Phong) {
        j["model"] = "phong";
        j["diffuse"] = array(m.diffuse);
        j["specular"] = array(m.specular);
        j["exponent"] = m.exponent;
    } else {
        j["reflectance"] = array(m.diffuse);
    }
    if (!m.emission.isBlack()) j["emission"] = array(m.emission * emissionScale);
    if (m.twoSided) j["two_sided"] = true;
    return j;
}

Json lightJson(const Light& l, const std::string& name, double lengthScale) {
    Json j = Json::object();
    j["name"] = name;
    switch (l.type) {
    case LightType::Point:
        j["type"] = "point";
        j["position"] = array(l.position * lengthScale);
        j["intensity"] = array(l.intensity);
        break;
    case LightType::Spot:
        j["type"] = "spot";
        j["position"] = array(l.position * lengthScale);
        j["intensity"] = array(l.intensity);
        j["direction"] = array(l.direction);
        j["cone_deg"] = l.coneDeg;
        j["falloff_deg"] = l.falloffDeg;
        break;
    case LightType::ShDistribution: {
        j["type"] = "sh";
        j["position"] = array(l.position * lengthScale);
        Json c = Json::array();
        for (const Rgb& k : l.shCoefficients) c.push_back(array(k));
        j["coefficients"] = std::move(c);
        break;
    }
    }
    return j;
}

}  // namespace

SceneJsonFiles formatSceneJson(const Scene& scene, const std::string& meshFolder) {
    SceneJsonFiles files;
    std::vector<std::string>& warnings = files.warnings;

    // The unit, and the scale that makes it nameable.
    std::string unit = scene.unit;
    double lengthScale = 1;
    const auto named = namedUnits().find(scene.unit);
    if (named == namedUnits().end() || std::abs(named->second - scene.metersPerUnit) > 1e-9 * named->second) {
        if (!(scene.metersPerUnit > 0) || !std::isfinite(scene.metersPerUnit))
            throw Error("scene JSON: metersPerUnit = " + std::to_string(scene.metersPerUnit) + " is not positive");
        unit = "m";
        lengthScale = scene.metersPerUnit;
        warnings.push_back("unit \"" + scene.unit + "\" has no dirclust-scene/1 name: written in metres, lengths × " +
                           Json(lengthScale).dump() + ", emission × " + Json(1 / (lengthScale * lengthScale)).dump());
    }
    const double emissionScale = 1 / (lengthScale * lengthScale);

    Json doc = Json::object();
    doc["format"] = "dirclust-scene/1";
    doc["unit"] = unit;
    if (scene.camera) {
        const Camera& c = *scene.camera;
        doc["camera"] = {{"eye", array(c.eye * lengthScale)},
                         {"target", array(c.target * lengthScale)},
                         {"up", array(c.up)},
                         {"vfov_deg", c.vfovDeg},
                         {"resolution", Json::array({c.width, c.height})}};
    }

    UniqueNames materialNames("material", warnings);
    std::vector<std::string> materialName;
    Json materials = Json::object();
    for (size_t i = 0; i < scene.materials.size(); ++i) {
        materialName.push_back(materialNames.make(scene.materials[i].name, "material" + std::to_string(i)));
        materials[materialName.back()] = materialJson(scene.materials[i], emissionScale);
    }
    std::string defaultMaterial;  // for objects whose material index is out of range
    auto materialOf = [&](const Object& o) -> std::string {
        if (o.material < materialName.size()) return materialName[o.material];
        if (defaultMaterial.empty()) {
            defaultMaterial = materialNames.make("default", "default");
            materials[defaultMaterial] = materialJson(Material{}, 1);
        }
        return defaultMaterial;
    };

    const std::vector<std::string> stems = lightmapFileStems(scene);
    UniqueNames objectNames("object", warnings);
    Json objects = Json::array();
    for (size_t i = 0; i < scene.objects.size(); ++i) {
        Object o = scene.objects[i];
        const bool hasFaces = o.subdivision ? !o.subdivision->cageFaces.empty() : !o.faces.empty();
        if (!hasFaces) {
            warnings.push_back("object \"" + o.name + "\" has no faces and is not written");
            continue;
        }
        if (lengthScale != 1) {
            for (Vec3& p : o.positions) p = p * lengthScale;
            if (o.subdivision)
                for (Vec3& p : o.subdivision->cagePositions) p = p * lengthScale;
        }
        Json j = Json::object();
        j["name"] = objectNames.make(o.name, "object" + std::to_string(i));
        j["material"] = materialOf(o);
        const std::string meshPath = meshFolder + "/" + stems[i] + ".obj";
        if (o.subdivision) {
            const SubdivisionSource& s = *o.subdivision;
            Json sub = Json::object();
            sub["mesh"] = meshPath;
            sub["scheme"] = s.scheme;
            sub["level"] = s.level;
            if (!s.creases.empty()) {
                Json creases = Json::array();
                for (const auto& c : s.creases)
                    creases.push_back(Json::array({uint32_t(c[0]), uint32_t(c[1]), c[2]}));
                sub["creases"] = std::move(creases);
            }
            if (!s.corners.empty()) {
                Json corners = Json::array();
                for (const auto& c : s.corners) corners.push_back(Json::array({uint32_t(c[0]), c[1]}));
                sub["corners"] = std::move(corners);
            }
            sub["boundary"] = s.boundary;
            j["subdivision"] = std::move(sub);
            files.meshes.emplace_back(meshPath, formatObjectObj(o));
        } else {
            const ObjectPolygons polygons = inputPolygons(o);
            if (std::optional<Json> box = boxOf(o, polygons)) {
                j["box"] = std::move(*box);
            } else if (polygons.vertices.size() == 1 && polygons.uvs.empty()) {
                Json points = Json::array();
                for (uint32_t v : polygons.vertices[0]) points.push_back(array(o.positions[v]));
                j[polygons.vertices[0].size() == 4 ? "quad" : "polygon"] = std::move(points);
            } else {
                j["mesh"] = meshPath;
                files.meshes.emplace_back(meshPath, formatObjectObj(o));
            }
        }
        objects.push_back(std::move(j));
    }
    doc["materials"] = std::move(materials);
    doc["objects"] = std::move(objects);

    if (!scene.lights.empty()) {
        UniqueNames lightNames("light", warnings);
        Json lights = Json::array();
        for (size_t i = 0; i < scene.lights.size(); ++i)
            lights.push_back(lightJson(scene.lights[i], lightNames.make(scene.lights[i].name, "light" + std::to_string(i)),
                                       lengthScale));
        doc["lights"] = std::move(lights);
    }

    const SceneSolverSettings& s = scene.solver;
    Json solver = Json::object();
    if (s.clustering) solver["clustering"] = *s.clustering;
    if (s.shOrder) solver["sh_order"] = *s.shOrder;
    if (s.epsilon) solver["epsilon"] = *s.epsilon;
    if (s.visibility) solver["visibility"] = *s.visibility;
    if (s.rays) solver["rays"] = *s.rays;
    if (!solver.empty()) doc["solver"] = std::move(solver);

    layout(doc, 0, files.json);
    files.json += "\n";
    return files;
}

std::string writeSceneJson(const Scene& scene, const std::filesystem::path& outPath) {
    const std::string folder = outPath.stem().string() + "_meshes";
    SceneJsonFiles files = formatSceneJson(scene, folder);
    for (const std::string& w : files.warnings) log(LogLevel::Warning, outPath.string() + ": " + w);
    const std::filesystem::path dir = outPath.has_parent_path() ? outPath.parent_path() : std::filesystem::path(".");
    OutputStage stage(dir);
    for (const auto& [relative, text] : files.meshes) stage.writeText(relative, text);
    stage.writeText(outPath.filename().string(), files.json);
    stage.commit();
    return files.json;
}

}  // namespace dirclust::io
