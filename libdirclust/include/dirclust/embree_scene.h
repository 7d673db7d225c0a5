// One Embree device with one scene of triangle meshes, owned together: what the solver's
// visibility (visibility.h), the final gather's surface rays and the Monte Carlo reference
// (validate) each trace against. Including this header needs Embree 3's headers.
#pragma once

#include <embree3/rtcore.h>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>

#include "dirclust/vec.h"

namespace dirclust {

class EmbreeScene {
public:
    /// Creates the device (`config`: Embree's device configuration string, or null) and an
    /// empty scene. `who` names the user in error messages ("surface rays", "reference");
    /// `setupDevice`, when given, runs on the device before the scene exists (a memory
    /// monitor then sees every allocation). Throws dirclust::InternalError when Embree
    /// cannot create them.
    EmbreeScene(const char* config, std::string who, const std::function<void(RTCDevice)>& setupDevice = {});
    ~EmbreeScene();
    EmbreeScene(const EmbreeScene&) = delete;
    EmbreeScene& operator=(const EmbreeScene&) = delete;

    RTCDevice device() const { return m_device; }
    RTCScene scene() const { return m_scene; }

    /// Adds a triangle mesh (3 floats per vertex, 3 indices per triangle) and returns its
    /// geometry id. `prepare`, when given, sets the geometry's options (mask, filter, user
    /// data) before it is committed. Throws dirclust::InternalError when Embree cannot
    /// allocate the buffers.
    unsigned addTriangles(const float* vertices, size_t vertexCount, const uint32_t* indices, size_t triangleCount,
                          const std::function<void(RTCGeometry)>& prepare = {});

    /// Commits (builds) the scene. Throws dirclust::InternalError on a device error.
    void commit();

    /// A ray org + t·dir, t in (tNear, tFar) (infinite tFar stays infinite), all rays'
    /// mask, no time, no flags.
    static RTCRay ray(const Vec3& org, const Vec3& dir, double tNear, double tFar) {
        RTCRay r;
        r.org_x = float(org.x);
        r.org_y = float(org.y);
        r.org_z = float(org.z);
        r.dir_x = float(dir.x);
        r.dir_y = float(dir.y);
        r.dir_z = float(dir.z);
        r.tnear = float(tNear);
        r.tfar = float(tFar);
        r.time = 0.0f;
        r.mask = 0xFFFFFFFFu;
        r.id = 0;
        r.flags = 0;
        return r;
    }

private:
    void release();
    RTCDevice m_device = nullptr;
    RTCScene m_scene = nullptr;
    std::string m_who;
};

}  // namespace dirclust
