#include "dirclust/embree_scene.h"

#include <algorithm>

#include "dirclust/error.h"

namespace dirclust {

EmbreeScene::EmbreeScene(const char* config, std::string who, const std::function<void(RTCDevice)>& setupDevice)
    : m_who(std::move(who)) {
    m_device = rtcNewDevice(config);
    if (!m_device)
        throw InternalError(m_who + ": cannot create the Embree device (error " +
                            std::to_string(int(rtcGetDeviceError(nullptr))) + ")");
    if (setupDevice) setupDevice(m_device);
    m_scene = rtcNewScene(m_device);
    if (!m_scene) {
        release();
        throw InternalError(m_who + ": cannot create the Embree scene");
    }
}

EmbreeScene::~EmbreeScene() { release(); }

void EmbreeScene::release() {
    if (m_scene) rtcReleaseScene(m_scene);
    if (m_device) rtcReleaseDevice(m_device);
    m_scene = nullptr;
    m_device = nullptr;
}

unsigned EmbreeScene::addTriangles(const float* vertices, size_t vertexCount, const uint32_t* indices,
                                   size_t triangleCount, const std::function<void(RTCGeometry)>& prepare) {
    RTCGeometry g = rtcNewGeometry(m_device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* vb = static_cast<float*>(
        rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), vertexCount));
    auto* ib = static_cast<uint32_t*>(
        rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(uint32_t), triangleCount));
    if (!vb || !ib) {
        rtcReleaseGeometry(g);
        throw InternalError(m_who + ": Embree cannot allocate " + std::to_string(triangleCount) + " triangles");
    }
    std::copy(vertices, vertices + 3 * vertexCount, vb);
    std::copy(indices, indices + 3 * triangleCount, ib);
    if (prepare) prepare(g);
    rtcCommitGeometry(g);
    const unsigned id = rtcAttachGeometry(m_scene, g);
    rtcReleaseGeometry(g);
    return id;
}

void EmbreeScene::commit() {
    rtcCommitScene(m_scene);
    const RTCError error = rtcGetDeviceError(m_device);
    if (error != RTC_ERROR_NONE)
        throw InternalError(m_who + ": Embree failed to build the scene (error " + std::to_string(int(error)) + ")");
}

}  // namespace dirclust
