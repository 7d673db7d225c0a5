#include "surface_rays.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <limits>

#include "dirclust/error.h"

namespace dirclust::detail {

namespace {
// Intersection filter of two-sided objects: a leaf is hit only from the side its normal
// faces (the other side is the other leaf at the same place).
void frontSideOnly(const RTCFilterFunctionNArguments* args) {
    const auto* geometries = static_cast<const std::vector<SurfaceRays::Geometry>*>(args->geometryUserPtr);
    for (unsigned i = 0; i < args->N; ++i) {
        if (args->valid[i] != -1) continue;
        const unsigned geom = RTCHitN_geomID(args->hit, args->N, i);
        const unsigned prim = RTCHitN_primID(args->hit, args->N, i);
        const Vec3& n = (*geometries)[geom].normals[prim];
        const double facing = n.x * RTCRayN_dir_x(args->ray, args->N, i) + n.y * RTCRayN_dir_y(args->ray, args->N, i) +
                              n.z * RTCRayN_dir_z(args->ray, args->N, i);
        if (facing > 0) args->valid[i] = 0;
    }
}
}  // namespace

SurfaceRays::SurfaceRays(const Scene& scene, const Solution& solution) {
    Bounds3 box;
    for (const Object& o : scene.objects)
        for (const Vec3& p : o.positions) box.extend(p);
    if (!box.empty()) {
        m_centre = box.centre();
        m_extent = std::max(box.diagonal(), 1e-300);
    }
    m_device = rtcNewDevice("threads=1");  // traversal only; TBB drives parallelism
    if (!m_device) throw InternalError("surface rays: rtcNewDevice failed");
    m_scene = rtcNewScene(m_device);
    rtcSetSceneFlags(m_scene, RTC_SCENE_FLAG_ROBUST);
    std::vector<std::vector<uint32_t>> objectElements(scene.objects.size());
    for (uint32_t i = 0; i < solution.elements.size(); ++i)
        objectElements.at(solution.elements[i].object).push_back(i);
    for (uint32_t o = 0; o < scene.objects.size(); ++o) {
        // Two-sided with leaves for both sides (as the solver makes them): each side is hit
        // from the side it faces. A solution built with one leaf per place is hit either way.
        bool twoSided = false;
        if (scene.materials.at(scene.objects[o].material).twoSided) {
            const Object& obj = scene.objects[o];
            for (uint32_t i : objectElements[o]) {
                const SolutionElement& e = solution.elements[i];
                if (e.face < obj.faces.size() && dot(e.normal, faceNormal(obj, obj.faces[e.face])) < 0) twoSided = true;
            }
        }
        Geometry info;
        info.object = o;
        std::vector<float> verts;
        std::vector<uint32_t> tris;
        auto addVertex = [&](const Vec3& p) {
            const Vec3 q = p - m_centre;
            verts.insert(verts.end(), {float(q.x), float(q.y), float(q.z)});
        };
        for (uint32_t i : objectElements[o]) {
            const SolutionElement& e = solution.elements[i];
            const uint32_t base = uint32_t(verts.size() / 3);
            for (int k = 0; k < e.count; ++k) addVertex(e.corners[size_t(k)]);
            for (int k = 1; k + 1 < e.count; ++k) {
                tris.insert(tris.end(), {base, base + uint32_t(k), base + uint32_t(k) + 1});
                info.prims.push_back(i);
                if (twoSided) info.normals.push_back(e.normal);
            }
        }
        if (tris.empty()) continue;
        RTCGeometry g = rtcNewGeometry(m_device, RTC_GEOMETRY_TYPE_TRIANGLE);
        auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                               3 * sizeof(float), verts.size() / 3));
        auto* ib = static_cast<uint32_t*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                                  3 * sizeof(uint32_t), tris.size() / 3));
        if (!vb || !ib) {
            rtcReleaseGeometry(g);
            release();
            throw InternalError("surface rays: Embree cannot allocate " + std::to_string(tris.size() / 3) +
                                " triangles");
        }
        std::copy(verts.begin(), verts.end(), vb);
        std::copy(tris.begin(), tris.end(), ib);
        if (twoSided) {
            rtcSetGeometryUserData(g, &m_geometries);  // resolved by geometry id in the filter
            rtcSetGeometryIntersectFilterFunction(g, frontSideOnly);
        }
        rtcCommitGeometry(g);
        const unsigned id = rtcAttachGeometry(m_scene, g);
        rtcReleaseGeometry(g);
        if (m_geometries.size() <= id) m_geometries.resize(id + 1);
        m_geometries[id] = std::move(info);
    }
    rtcCommitScene(m_scene);
    if (rtcGetDeviceError(m_device) != RTC_ERROR_NONE) {
        release();
        throw InternalError("surface rays: Embree scene build failed");
    }
}

SurfaceRays::~SurfaceRays() { release(); }

void SurfaceRays::release() {
    if (m_scene) rtcReleaseScene(m_scene);
    if (m_device) rtcReleaseDevice(m_device);
    m_scene = nullptr;
    m_device = nullptr;
}

namespace {
void setRay(RTCRay& ray, const Vec3& org, const Vec3& dir, double tNear, double tFar) {
    ray.org_x = float(org.x);
    ray.org_y = float(org.y);
    ray.org_z = float(org.z);
    ray.dir_x = float(dir.x);
    ray.dir_y = float(dir.y);
    ray.dir_z = float(dir.z);
    ray.tnear = float(tNear);
    ray.tfar = std::isinf(tFar) ? std::numeric_limits<float>::infinity() : float(tFar);
    ray.mask = 0xFFFFFFFFu;
    ray.flags = 0;
    ray.time = 0;
}
}  // namespace

bool SurfaceRays::intersect(const Vec3& origin, const Vec3& direction, double tNear, double tFar,
                            SurfaceHit& hit) const {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    RTCRayHit rh;
    setRay(rh.ray, origin - m_centre, direction, tNear, tFar);
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(m_scene, &context, &rh);
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;
    const Geometry& g = m_geometries[rh.hit.geomID];
    hit.object = g.object;
    hit.element = g.prims[rh.hit.primID];
    hit.t = rh.ray.tfar;
    return true;
}

bool SurfaceRays::occluded(const Vec3& origin, const Vec3& direction, double tNear, double tFar) const {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    RTCRay ray;
    setRay(ray, origin - m_centre, direction, tNear, tFar);
    rtcOccluded1(m_scene, &context, &ray);
    return ray.tfar < 0;
}

}  // namespace dirclust::detail
