// The result of a solve, as exporters and renderers consume it: the leaf elements of every
// element tree with their radiosity, per-polygon averages, and the directional data of
// glossy elements. A Solution owns its data and refers to its Scene only by index.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "dirclust/scene.h"

namespace dirclust {

/// A leaf of an element tree.
struct SolutionElement {
    uint32_t object = 0;  ///< index into Scene::objects
    uint32_t face = 0;    ///< root face index in Object::faces
    uint8_t count = 3;    ///< 3 (triangle) or 4 (quad) corners
    std::array<Vec3, 4> corners{};
    /// Corners in the root face's parameter space: for a quad root, bilinear (s,t) in
    /// [0,1]^2 with corner k of the root at (0,0),(1,0),(1,1),(0,1); for a triangle root,
    /// barycentric (b1,b2) of root corners 1 and 2. For explicit (subdivision) hierarchies
    /// the parameters are those of the finest-level face inside its level-0 root.
    std::array<Vec2, 4> param{};
    Vec3 normal;
    double area = 0;
    Rgb radiosity;    ///< B, W/m^2 (diffuse part; glossy elements: the hemispherical mean exitance)
    Rgb irradiance;   ///< E, incident power per unit area
    int32_t glossy = -1;  ///< index into Solution::glossy, or -1 for a diffuse element
};

/// Outgoing radiant intensity of a glossy element as real SH (see sh.h) of order `order`,
/// (order+1)^2 coefficients per channel, in world directions.
struct GlossyIntensity {
    int order = 0;
    std::vector<Rgb> coefficients;
};

struct Solution {
    std::vector<SolutionElement> elements;  ///< grouped by object, then root face
    /// elements of root face f of object o: [faceElementBegin[o][f], faceElementBegin[o][f+1])
    std::vector<std::vector<uint32_t>> faceElementBegin;
    /// area-averaged radiosity per object and input polygon (faces.csv rows)
    std::vector<std::vector<Rgb>> polygonRadiosity;
    std::vector<std::vector<double>> polygonArea;
    std::vector<GlossyIntensity> glossy;
    /// L1 SH (4 coefficients per channel: Y00, Y1-1, Y10, Y11 of sh.h) of the incident
    /// radiance at each element, from the solver's directional data (directional lightmaps).
    std::vector<std::array<Rgb, 4>> incidentSh1;
};

/// Outgoing radiance of a leaf toward direction `toViewer` (unit, world): B/pi for a
/// diffuse element, I(w)/(A T_n(w)) (clamped at 0) for a glossy one; zero behind a
/// one-sided surface.
Rgb elementRadiance(const Solution& solution, const SolutionElement& element,
                    const Vec3& toViewer);

}  // namespace dirclust
