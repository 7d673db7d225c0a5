// Ray visibility between points, behind one small interface (Embree 3 is the engine).
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "dirclust/scene.h"

namespace dirclust {

/// A segment to test: from `origin` along `direction` (not normalised) for t in
/// (tNear, tFar), in units of |direction|.
struct Segment {
    Vec3 origin;
    Vec3 direction;
    float tNear = 0;
    float tFar = 1;
    /// Geometry groups tested (Visibility::maskExcluding): surfaces of a subdivision
    /// object are flat elements lying off its limit surface until refined, so a segment
    /// ending on one must not be blocked by that object's own (finest-level) triangles.
    uint32_t mask = 0xFFFFFFFFu;
};

class Visibility {
public:
    /// Builds an occlusion structure over every face of the scene (the finest explicit
    /// level for objects that have one). Throws dirclust::Error if Embree fails.
    /// Positions are mapped to (p − origin)/scale, the frame in which segments are given.
    explicit Visibility(const Scene& scene, const Vec3& origin = {}, double scale = 1.0);
    ~Visibility();
    Visibility(const Visibility&) = delete;
    Visibility& operator=(const Visibility&) = delete;

    /// occluded[i] = 1 when something blocks segments[i]. Thread-safe; batches of 16 go
    /// through rtcOccluded16.
    void occluded(const Segment* segments, size_t count, uint8_t* occluded) const;
    /// First hit along a ray (for probes): returns false on a miss.
    bool intersect(const Vec3& origin, const Vec3& direction, double tFar, double* tHit) const;

    uint64_t raysCast() const;
    /// Bytes Embree holds for the scene (its acceleration structure and buffers).
    uint64_t bytes() const;

    /// The mask that ignores object `object`'s own triangles when it has an explicit
    /// (subdivision) hierarchy; other objects keep blocking. Objects with hierarchies share
    /// 31 mask bits (index mod 31), so beyond 31 of them some also ignore each other.
    static uint32_t maskExcluding(const Scene& scene, uint32_t object);

private:
    struct Impl;
    std::unique_ptr<Impl> m_impl;
};

}  // namespace dirclust
