// Rays against the surfaces of a solved scene, with hits that name the leaf element they
// landed on (leaves tile their root faces; for subdivision objects they are the finest,
// flat, geometry). Shared by the renderer and the final gather, so both see the same
// surfaces. Internal to the library.
//
// Sides: a one-sided leaf is hit from either side (its back is black, and blocks). The two
// sides of a two-sided face are leaves of their own at the same place, with opposite
// normals; a first-hit query sees only the side that faces the ray (an intersection filter
// drops the other), so the side hit is the side lit. Occlusion queries see both. (Objects
// with leaves for one side only, as solutions built by hand may have, are hit either way.)
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "dirclust/reconstruct.h"
#include "dirclust/scene.h"
#include "dirclust/solution.h"

namespace dirclust {
class EmbreeScene;
}

namespace dirclust::detail {

/// Where a ray landed.
struct SurfaceHit {
    uint32_t object = 0;
    uint32_t element = 0;  ///< leaf index in Solution::elements
    double t = 0;          ///< distance in units of |direction|
};

class SurfaceRays {
public:
    /// Triangles are built in coordinates centred on the scene's bounds (float precision
    /// for scenes far from the origin); rays are given and hits returned in world space.
    /// Throws InternalError when Embree fails.
    SurfaceRays(const Scene& scene, const Solution& solution);
    ~SurfaceRays();
    SurfaceRays(const SurfaceRays&) = delete;
    SurfaceRays& operator=(const SurfaceRays&) = delete;

    /// First hit along origin + t·direction for t in (tNear, tFar); false on a miss.
    bool intersect(const Vec3& origin, const Vec3& direction, double tNear, double tFar,
                   SurfaceHit& hit) const;
    /// True when something blocks origin + t·direction for t in (tNear, tFar).
    bool occluded(const Vec3& origin, const Vec3& direction, double tNear, double tFar) const;
    /// Diagonal of the scene's bounds (world units), for ray offsets.
    double extent() const { return m_extent; }

    struct Geometry {
        uint32_t object = 0;
        std::vector<uint32_t> prims;  ///< per triangle: its leaf
        std::vector<Vec3> normals;    ///< per triangle: its leaf's normal (two-sided objects)
    };

private:
    std::unique_ptr<EmbreeScene> m_embree;
    std::vector<Geometry> m_geometries;
    Vec3 m_centre;
    double m_extent = 1;
};

}  // namespace dirclust::detail
