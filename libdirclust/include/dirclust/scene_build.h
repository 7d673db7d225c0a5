// Building scenes in code: materials, quads split into grids, boxes, and the area-averaged
// radiosity of a named object in a solution. For programs that make their scenes without a
// file (examples/embed), the stability cases of `dirclust validate` (scenes with closed-form
// answers), and the tests.
#pragma once

#include <cmath>
#include <cstdint>
#include <string>

#include "dirclust/error.h"
#include "dirclust/scene.h"
#include "dirclust/solution.h"

namespace dirclust {

/// Appends a diffuse material (emitted radiance `emission`); an empty name becomes "m<index>".
inline uint32_t addMaterial(Scene& scene, const std::string& name, Rgb reflectance, Rgb emission = Rgb()) {
    Material m;
    m.name = name.empty() ? "m" + std::to_string(scene.materials.size()) : name;
    m.diffuse = reflectance;
    m.emission = emission;
    scene.materials.push_back(m);
    return uint32_t(scene.materials.size() - 1);
}

/// The quad p0 p1 p2 p3 (front side by the right-hand rule) as one object of n×n input
/// polygons. Throws InternalError if a polygon is degenerate (a mistake in the caller).
inline void addQuad(Scene& scene, const std::string& name, uint32_t material, Vec3 p0, Vec3 p1, Vec3 p2,
                    Vec3 p3, int n = 1) {
    Object o;
    o.name = name;
    o.material = material;
    for (int j = 0; j <= n; ++j)
        for (int i = 0; i <= n; ++i) {
            const double u = double(i) / n, v = double(j) / n;
            const Vec3 a = p0 + (p1 - p0) * u, b = p3 + (p2 - p3) * u;
            o.positions.push_back(a + (b - a) * v);
        }
    uint32_t polygon = 0;
    const uint32_t row = uint32_t(n) + 1;
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const uint32_t k = uint32_t(j) * row + uint32_t(i);
            if (appendPolygon(o, {k, k + 1, k + row + 1, k + row}, polygon) != 0)
                throw InternalError("addQuad: degenerate polygon in " + name);
            ++polygon;
        }
    o.polygonCount = polygon;
    scene.objects.push_back(o);
}

/// An axis-aligned box as six objects NAME_0..NAME_5 (−z, +z, −y, +y, −x, +x), fronts
/// outward; `inward` turns them in (a room).
inline void addBox(Scene& scene, const std::string& name, uint32_t material, Vec3 lo, Vec3 hi, bool inward,
                   int n = 1) {
    const Vec3 c[8] = {{lo.x, lo.y, lo.z}, {hi.x, lo.y, lo.z}, {hi.x, hi.y, lo.z}, {lo.x, hi.y, lo.z},
                       {lo.x, lo.y, hi.z}, {hi.x, lo.y, hi.z}, {hi.x, hi.y, hi.z}, {lo.x, hi.y, hi.z}};
    const int q[6][4] = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4}, {3, 7, 6, 2}, {0, 4, 7, 3}, {1, 2, 6, 5}};
    for (int f = 0; f < 6; ++f) {
        Vec3 p[4];
        for (int k = 0; k < 4; ++k) p[k] = c[q[f][inward ? 3 - k : k]];
        addQuad(scene, name + "_" + std::to_string(f), material, p[0], p[1], p[2], p[3], n);
    }
}

/// A faceted ball: `rings` × `segments` quads between latitudes and longitudes, each one
/// object NAME_i_j, outward, the polar caps left open (so its normals are all different).
inline void addFacetedBall(Scene& scene, const std::string& name, uint32_t material, Vec3 centre, double radius,
                           int rings, int segments) {
    auto at = [&](int i, int j) {
        const double theta = kPi * i / rings, phi = 2 * kPi * j / segments;
        return centre + Vec3{std::sin(theta) * std::cos(phi), std::cos(theta), std::sin(theta) * std::sin(phi)} * radius;
    };
    for (int i = 1; i < rings - 1; ++i)
        for (int j = 0; j < segments; ++j)
            addQuad(scene, name + "_" + std::to_string(i) + "_" + std::to_string(j), material, at(i, j), at(i, j + 1),
                    at(i + 1, j + 1), at(i + 1, j));
}

/// Index of the object called `name`; throws InternalError if there is none.
inline size_t objectIndex(const Scene& scene, const std::string& name) {
    for (size_t o = 0; o < scene.objects.size(); ++o)
        if (scene.objects[o].name == name) return o;
    throw InternalError("no object " + name);
}

/// Area-averaged radiosity of the object called `name`.
inline Rgb objectRadiosity(const Scene& scene, const Solution& solution, const std::string& name) {
    const size_t o = objectIndex(scene, name);
    double area = 0;
    Rgb sum;
    for (size_t p = 0; p < solution.polygonRadiosity[o].size(); ++p) {
        sum += solution.polygonRadiosity[o][p] * solution.polygonArea[o][p];
        area += solution.polygonArea[o][p];
    }
    return area > 0 ? sum / area : Rgb();
}

}  // namespace dirclust
