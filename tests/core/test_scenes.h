// Scenes built in code for the core tests (no importer involved).
#pragma once

#include <string>

#include "dirclust/scene.h"

namespace dirclust::test {

inline uint32_t addMaterial(Scene& scene, const std::string& name, Rgb reflectance, Rgb emission = Rgb()) {
    Material m;
    m.name = name;
    m.diffuse = reflectance;
    m.emission = emission;
    scene.materials.push_back(m);
    return uint32_t(scene.materials.size() - 1);
}

/// A quad p0..p3 (front side by the right-hand rule), split into an n×n grid of faces.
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
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const uint32_t k = uint32_t(j * (n + 1) + i);
            appendPolygon(o, {k, k + 1, k + uint32_t(n) + 2, k + uint32_t(n) + 1}, polygon++);
        }
    o.polygonCount = polygon;
    scene.objects.push_back(o);
}

/// An axis-aligned box; inward = a room (fronts face the inside).
inline void addBox(Scene& scene, const std::string& name, uint32_t material, Vec3 lo, Vec3 hi, bool inward,
                   int n = 1) {
    const Vec3 c[8] = {{lo.x, lo.y, lo.z}, {hi.x, lo.y, lo.z}, {hi.x, hi.y, lo.z}, {lo.x, hi.y, lo.z},
                       {lo.x, lo.y, hi.z}, {hi.x, lo.y, hi.z}, {hi.x, hi.y, hi.z}, {lo.x, hi.y, hi.z}};
    // Outward-facing quads (counter-clockwise seen from outside).
    const int q[6][4] = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4}, {3, 7, 6, 2}, {0, 4, 7, 3}, {1, 2, 6, 5}};
    for (int f = 0; f < 6; ++f) {
        Vec3 p[4];
        for (int k = 0; k < 4; ++k) p[k] = c[q[f][inward ? 3 - k : k]];
        addQuad(scene, name + "_" + std::to_string(f), material, p[0], p[1], p[2], p[3], n);
    }
}

}  // namespace dirclust::test
