#include "dirclust/io/mesh_export.h"

#include <cstdio>
#include <cstring>
#include <sstream>
#include <stdexcept>

namespace dirclust::io {
namespace {

std::string num(double v) {
    char buffer[40];
    std::snprintf(buffer, sizeof buffer, "%.17g", v == 0 ? 0.0 : v);  // no "-0"
    return buffer;
}

/// Names in OBJ `o`/`g` lines and PLY comments end at the line; blanks would split them.
std::string lineName(const std::string& name) {
    std::string s = name.empty() ? "unnamed" : name;
    for (char& c : s)
        if (c == '\n' || c == '\r' || c == ' ' || c == '\t') c = '_';
    return s;
}

/// The faces a merged export writes: the finest level of a subdivision object (on the
/// limit surface), else the input polygons.
std::vector<std::vector<uint32_t>> exportedFaces(const Object& object) {
    if (object.subdivision && !object.levels.empty()) {
        std::vector<std::vector<uint32_t>> faces;
        for (const Face& f : object.levels.back().faces) faces.emplace_back(f.v.begin(), f.v.begin() + f.count);
        return faces;
    }
    return inputPolygons(object).vertices;
}

bool hasValidUvs(const Object& object) {
    if (object.uvs.empty()) return false;
    for (const Face& f : object.faces)
        for (int k = 0; k < f.count; ++k)
            if (f.uv[k] >= object.uvs.size()) return false;
    return true;
}

void appendLittleEndian(std::string& out, const void* value, size_t size) {
    // PLY binary_little_endian; the hosts this builds on are little-endian, checked below.
    const char* bytes = static_cast<const char*>(value);
    out.append(bytes, size);
}

}  // namespace

ObjectPolygons inputPolygons(const Object& object) {
    const bool withUvs = hasValidUvs(object);
    ObjectPolygons out;
    const std::vector<Face>& faces = object.faces;
    for (size_t i = 0; i < faces.size();) {
        const Face& f = faces[i];
        std::vector<uint32_t> poly(f.v.begin(), f.v.begin() + f.count);
        std::vector<uint32_t> uv(f.uv.begin(), f.uv.begin() + f.count);
        size_t j = i + 1;
        // appendPolygon fans a polygon from its corner 0: (v0, v1, v2), (v0, v2, v3), ...
        if (f.count == 3)
            for (; j < faces.size(); ++j) {
                const Face& g = faces[j];
                if (g.count != 3 || g.polygon != f.polygon || g.v[0] != poly[0] || g.v[1] != poly.back()) break;
                if (withUvs && (g.uv[0] != uv[0] || g.uv[1] != uv.back())) break;
                poly.push_back(g.v[2]);
                uv.push_back(g.uv[2]);
            }
        out.vertices.push_back(std::move(poly));
        if (withUvs) out.uvs.push_back(std::move(uv));
        i = j;
    }
    return out;
}

std::string formatObjectObj(const Object& object) {
    std::ostringstream out;
    out << "# dirclust: object \"" << object.name << "\", world space, scene units\n";
    if (object.subdivision) {
        const SubdivisionSource& s = *object.subdivision;
        out << "# subdivision cage (" << s.scheme << ", level " << s.level << ")\n";
        for (const Vec3& p : s.cagePositions) out << "v " << num(p.x) << " " << num(p.y) << " " << num(p.z) << "\n";
        for (const auto& face : s.cageFaces) {
            out << "f";
            for (uint32_t v : face) out << " " << v + 1;
            out << "\n";
        }
        return out.str();
    }
    const ObjectPolygons polygons = inputPolygons(object);
    // Only the positions the polygons use, in index order: an unused vertex would come back
    // as a vertex of nothing.
    std::vector<uint32_t> newIndex(object.positions.size(), UINT32_MAX);
    for (const auto& poly : polygons.vertices)
        for (uint32_t v : poly) newIndex[v] = 0;
    uint32_t next = 0;
    for (size_t v = 0; v < object.positions.size(); ++v)
        if (newIndex[v] == 0) {
            newIndex[v] = ++next;  // OBJ indices are 1-based
            const Vec3& p = object.positions[v];
            out << "v " << num(p.x) << " " << num(p.y) << " " << num(p.z) << "\n";
        }
    const bool withUvs = !polygons.uvs.empty();
    if (withUvs)
        for (const Vec2& uv : object.uvs) out << "vt " << num(uv.u) << " " << num(uv.v) << "\n";
    for (size_t p = 0; p < polygons.vertices.size(); ++p) {
        out << "f";
        for (size_t k = 0; k < polygons.vertices[p].size(); ++k) {
            out << " " << newIndex[polygons.vertices[p][k]];
            if (withUvs) out << "/" << polygons.uvs[p][k] + 1;
        }
        out << "\n";
    }
    return out.str();
}

std::string formatSceneObj(const Scene& scene) {
    std::ostringstream out;
    out << "# dirclust: " << scene.objects.size() << " objects, world space, unit " << scene.unit << "\n";
    size_t vertexBase = 0, uvBase = 0;
    for (const Object& object : scene.objects) {
        const std::vector<std::vector<uint32_t>> faces = exportedFaces(object);
        if (faces.empty()) continue;
        const std::string name = lineName(object.name);
        out << "o " << name << "\ng " << name << "\n";
        for (const Vec3& p : object.positions) out << "v " << num(p.x) << " " << num(p.y) << " " << num(p.z) << "\n";
        // Refined levels of a subdivision object have no UVs of their own here.
        const ObjectPolygons polygons = object.subdivision ? ObjectPolygons{} : inputPolygons(object);
        const bool withUvs = !polygons.uvs.empty();
        if (withUvs)
            for (const Vec2& uv : object.uvs) out << "vt " << num(uv.u) << " " << num(uv.v) << "\n";
        for (size_t p = 0; p < faces.size(); ++p) {
            out << "f";
            for (size_t k = 0; k < faces[p].size(); ++k) {
                out << " " << vertexBase + faces[p][k] + 1;
                if (withUvs) out << "/" << uvBase + polygons.uvs[p][k] + 1;
            }
            out << "\n";
        }
        vertexBase += object.positions.size();
        if (withUvs) uvBase += object.uvs.size();
    }
    return out.str();
}

std::string formatScenePly(const Scene& scene) {
    static_assert(sizeof(double) == 8 && sizeof(uint32_t) == 4, "PLY types");
    {
        const uint32_t probe = 1;
        unsigned char first = 0;
        std::memcpy(&first, &probe, 1);
        if (first != 1) throw std::logic_error("formatScenePly: big-endian hosts are not supported");
    }
    std::vector<std::vector<std::vector<uint32_t>>> faces;
    size_t vertexCount = 0, faceCount = 0;
    std::ostringstream header;
    header << "ply\nformat binary_little_endian 1.0\ncomment dirclust: world space, unit " << lineName(scene.unit)
           << "\n";
    for (const Object& object : scene.objects) {
        std::vector<std::vector<uint32_t>> objectFaces;
        for (auto& face : exportedFaces(object)) {
            // A PLY list count here is a uchar: polygons with more corners are fanned.
            if (face.size() <= 255) {
                objectFaces.push_back(std::move(face));
                continue;
            }
            for (size_t k = 1; k + 1 < face.size(); ++k) objectFaces.push_back({face[0], face[k], face[k + 1]});
        }
        faces.push_back(std::move(objectFaces));
        if (faces.back().empty()) continue;
        header << "comment object " << lineName(object.name) << " faces " << faceCount << " to "
               << faceCount + faces.back().size() - 1 << "\n";
        vertexCount += object.positions.size();
        faceCount += faces.back().size();
    }
    header << "element vertex " << vertexCount << "\nproperty double x\nproperty double y\nproperty double z\n"
           << "element face " << faceCount << "\nproperty list uchar uint vertex_indices\nend_header\n";
    std::string out = header.str();
    for (size_t o = 0; o < scene.objects.size(); ++o) {
        if (faces[o].empty()) continue;
        for (const Vec3& p : scene.objects[o].positions)
            for (double c : {p.x, p.y, p.z}) appendLittleEndian(out, &c, 8);
    }
    uint32_t base = 0;
    for (size_t o = 0; o < scene.objects.size(); ++o) {
        if (faces[o].empty()) continue;
        for (const auto& face : faces[o]) {
            out.push_back(static_cast<char>(static_cast<unsigned char>(face.size())));
            for (uint32_t v : face) {
                const uint32_t index = base + v;
                appendLittleEndian(out, &index, 4);
            }
        }
        base += uint32_t(scene.objects[o].positions.size());
    }
    return out;
}

}  // namespace dirclust::io
