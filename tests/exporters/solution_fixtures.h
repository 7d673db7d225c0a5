// Hand-built scenes and solutions for the exporter and rendering tests: leaves with a known
// radiosity function, so that reconstruction, lightmaps and renders can be checked exactly.
#pragma once

#include <algorithm>
#include <array>
#include <functional>
#include <string>
#include <vector>

#include "dirclust/scene.h"
#include "dirclust/solution.h"

namespace dirclust::test {

using RadiosityFunction = std::function<Rgb(const Vec3&)>;

inline uint32_t addMaterial(Scene& scene, const std::string& name, Rgb reflectance,
                            Rgb emission = {}, bool twoSided = false) {
    Material m;
    m.name = name;
    m.diffuse = reflectance;
    m.emission = emission;
    m.twoSided = twoSided;
    scene.materials.push_back(m);
    return uint32_t(scene.materials.size() - 1);
}

/// Appends an object made of quads (each given by 4 corners, counter-clockwise from the
/// front); corners shared between quads are shared positions.
inline uint32_t addQuads(Scene& scene, const std::string& name, uint32_t material,
                         const std::vector<std::array<Vec3, 4>>& quads) {
    Object o;
    o.name = name;
    o.material = material;
    for (const auto& q : quads) {
        std::vector<uint32_t> idx;
        for (const Vec3& p : q) {
            auto it = std::find(o.positions.begin(), o.positions.end(), p);
            if (it == o.positions.end()) {
                o.positions.push_back(p);
                idx.push_back(uint32_t(o.positions.size() - 1));
            } else {
                idx.push_back(uint32_t(it - o.positions.begin()));
            }
        }
        appendPolygon(o, idx, o.polygonCount++);
    }
    scene.objects.push_back(o);
    return uint32_t(scene.objects.size() - 1);
}

/// A parameter rectangle [u0,u1]×[v0,v1] of a quad root face.
struct ParamRect {
    double u0, v0, u1, v1;
};

inline std::vector<ParamRect> uniformGrid(int n) {
    std::vector<ParamRect> r;
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i)
            r.push_back({double(i) / n, double(j) / n, double(i + 1) / n, double(j + 1) / n});
    return r;
}

/// 2×2 with the lower-left quarter split again 2×2 and its top-right quarter once more:
/// T-junctions of two levels.
inline std::vector<ParamRect> tJunctionGrid() {
    std::vector<ParamRect> r = {{0.5, 0, 1, 0.5}, {0.5, 0.5, 1, 1}, {0, 0.5, 0.5, 1}};
    r.push_back({0, 0, 0.25, 0.25});
    r.push_back({0.25, 0, 0.5, 0.25});
    r.push_back({0, 0.25, 0.25, 0.5});
    for (int j = 0; j < 2; ++j)
        for (int i = 0; i < 2; ++i)
            r.push_back({0.25 + i * 0.125, 0.25 + j * 0.125, 0.375 + i * 0.125, 0.375 + j * 0.125});
    return r;
}

inline Vec3 bilinear(const std::array<Vec3, 4>& c, double u, double v) {
    return c[0] * ((1 - u) * (1 - v)) + c[1] * (u * (1 - v)) + c[2] * (u * v) + c[3] * ((1 - u) * v);
}

/// Adds leaves of root quad `face` of `object`; each leaf's radiosity is B at its centroid
/// (the exact mean for a B linear in position).
inline void addLeaves(Solution& s, const Scene& scene, uint32_t object, uint32_t face,
                      const std::vector<ParamRect>& rects, const RadiosityFunction& b) {
    const Object& o = scene.objects[object];
    const Face& f = o.faces[face];
    std::array<Vec3, 4> root;
    for (int k = 0; k < 4; ++k) root[k] = o.positions[f.v[k]];
    for (const ParamRect& r : rects) {
        SolutionElement e;
        e.object = object;
        e.face = face;
        e.count = 4;
        e.param = {Vec2{r.u0, r.v0}, Vec2{r.u1, r.v0}, Vec2{r.u1, r.v1}, Vec2{r.u0, r.v1}};
        for (int k = 0; k < 4; ++k) e.corners[k] = bilinear(root, e.param[k].u, e.param[k].v);
        const Vec3 a = cross(e.corners[1] - e.corners[0], e.corners[2] - e.corners[0]) * 0.5 +
                       cross(e.corners[2] - e.corners[0], e.corners[3] - e.corners[0]) * 0.5;
        e.area = length(a);
        e.normal = normalize(a);
        e.radiosity = b((e.corners[0] + e.corners[1] + e.corners[2] + e.corners[3]) * 0.25);
        s.elements.push_back(e);
    }
}

/// Sorts leaves by object and face and fills faceElementBegin, polygonRadiosity, polygonArea.
inline void finish(Solution& s, const Scene& scene) {
    std::stable_sort(s.elements.begin(), s.elements.end(), [](const SolutionElement& a, const SolutionElement& b) {
        return a.object != b.object ? a.object < b.object : a.face < b.face;
    });
    s.faceElementBegin.assign(scene.objects.size(), {});
    s.polygonRadiosity.assign(scene.objects.size(), {});
    s.polygonArea.assign(scene.objects.size(), {});
    for (size_t o = 0; o < scene.objects.size(); ++o) {
        const Object& obj = scene.objects[o];
        s.faceElementBegin[o].assign(obj.faces.size() + 1, 0);
        s.polygonRadiosity[o].assign(obj.polygonCount, Rgb{});
        s.polygonArea[o].assign(obj.polygonCount, 0.0);
    }
    std::vector<std::vector<uint32_t>> counts(scene.objects.size());
    for (size_t o = 0; o < scene.objects.size(); ++o) counts[o].assign(scene.objects[o].faces.size(), 0);
    for (uint32_t i = 0; i < s.elements.size(); ++i) {
        const SolutionElement& e = s.elements[i];
        ++counts[e.object][e.face];
        const uint32_t poly = scene.objects[e.object].faces[e.face].polygon;
        s.polygonRadiosity[e.object][poly] += e.radiosity * e.area;
        s.polygonArea[e.object][poly] += e.area;
    }
    uint32_t begin = 0;
    for (size_t o = 0; o < scene.objects.size(); ++o)
        for (size_t f = 0; f <= scene.objects[o].faces.size(); ++f) {
            s.faceElementBegin[o][f] = begin;
            if (f < scene.objects[o].faces.size()) begin += counts[o][f];
        }
    for (size_t o = 0; o < scene.objects.size(); ++o)
        for (size_t p = 0; p < s.polygonArea[o].size(); ++p)
            if (s.polygonArea[o][p] > 0) s.polygonRadiosity[o][p] = s.polygonRadiosity[o][p] / s.polygonArea[o][p];
}

/// Area-averaged B of an object.
inline Rgb objectMeanRadiosity(const Solution& s, uint32_t object) {
    Rgb sum;
    double area = 0;
    for (const SolutionElement& e : s.elements)
        if (e.object == object) {
            sum += e.radiosity * e.area;
            area += e.area;
        }
    return area > 0 ? sum / area : Rgb{};
}

/// A room [0,2]×[0,2]×[0,4] seen from inside (faces pointing inward), as 5 objects
/// (floor, ceiling, back, left, right; the front z = d is open behind the camera) plus a
/// square lamp facing down just below the ceiling. Leaves: 4×4 per face, the floor with T-junctions.
/// Radiosity: smooth functions of position, different per wall (so mirroring would show).
struct RoomScene {
    Scene scene;
    Solution solution;
};

inline RoomScene makeRoom() {
    RoomScene r;
    Scene& sc = r.scene;
    sc.path = "room (test)";
    const uint32_t white = addMaterial(sc, "white", {0.7, 0.7, 0.7});
    const uint32_t red = addMaterial(sc, "red", {0.6, 0.1, 0.1});
    const uint32_t green = addMaterial(sc, "green", {0.1, 0.6, 0.1});
    const uint32_t lamp = addMaterial(sc, "lamp", {0.0, 0.0, 0.0}, {5, 5, 5});
    const double W = 2, H = 2, D = 4;
    const uint32_t floor = addQuads(sc, "floor", white, {{Vec3{0, 0, 0}, Vec3{0, 0, D}, Vec3{W, 0, D}, Vec3{W, 0, 0}}});
    const uint32_t ceiling = addQuads(sc, "ceiling", white, {{Vec3{0, H, 0}, Vec3{W, H, 0}, Vec3{W, H, D}, Vec3{0, H, D}}});
    const uint32_t back = addQuads(sc, "back", white, {{Vec3{0, 0, 0}, Vec3{W, 0, 0}, Vec3{W, H, 0}, Vec3{0, H, 0}}});
    const uint32_t left = addQuads(sc, "left wall", red, {{Vec3{0, 0, 0}, Vec3{0, H, 0}, Vec3{0, H, D}, Vec3{0, 0, D}}});
    const uint32_t right = addQuads(sc, "right/wall", green, {{Vec3{W, 0, 0}, Vec3{W, 0, D}, Vec3{W, H, D}, Vec3{W, H, 0}}});
    const uint32_t light = addQuads(sc, "lamp", lamp, {{Vec3{0.7, H - 0.01, 1.2}, Vec3{1.3, H - 0.01, 1.2}, Vec3{1.3, H - 0.01, 1.8}, Vec3{0.7, H - 0.01, 1.8}}});
    Camera cam;
    cam.eye = {1, 1, 3.9};
    cam.target = {1, 1.1, 0};
    cam.up = {0, 1, 0};
    cam.vfovDeg = 55;
    cam.width = cam.height = 64;
    sc.camera = cam;
    auto smooth = [](double base, double gx, double gy, double gz) {
        return [=](const Vec3& p) {
            const double v = base + gx * p.x + gy * p.y + gz * p.z + 0.3 * std::sin(1.3 * p.x + 0.7 * p.z);
            return Rgb{v, 0.8 * v + 0.1, 0.6 * v + 0.2};
        };
    };
    addLeaves(r.solution, sc, floor, 0, tJunctionGrid(), smooth(1.5, 0.2, 0, 0.3));
    addLeaves(r.solution, sc, ceiling, 0, uniformGrid(4), smooth(0.8, 0.1, 0, -0.1));
    addLeaves(r.solution, sc, back, 0, uniformGrid(4), smooth(1.0, 0.3, 0.2, 0));
    addLeaves(r.solution, sc, left, 0, uniformGrid(4), [](const Vec3& p) {
        return Rgb{1.2 + 0.2 * p.y, 0.2 + 0.05 * p.z, 0.2};
    });
    addLeaves(r.solution, sc, right, 0, uniformGrid(4), [](const Vec3& p) {
        return Rgb{0.2, 1.0 + 0.3 * p.z, 0.25 + 0.1 * p.y};
    });
    addLeaves(r.solution, sc, light, 0, uniformGrid(1), [](const Vec3&) { return Rgb{5 * kPi, 5 * kPi, 5 * kPi}; });
    finish(r.solution, sc);
    return r;
}

}  // namespace dirclust::test
