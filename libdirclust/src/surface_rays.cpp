#include "surface_rays.h"

#include "dirclust/embree_scene.h"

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
    m_embree = std::make_unique<EmbreeScene>("threads=1", "surface rays");  // traversal only; TBB drives parallelism
    rtcSetSceneFlags(m_embree->scene(), RTC_SCENE_FLAG_ROBUST);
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
        const unsigned id = m_embree->addTriangles(verts.data(), verts.size() / 3, tris.data(), tris.size() / 3,
                                                   [&](RTCGeometry g) {
                                                       if (!twoSided) return;
                                                       // resolved by geometry id in the filter
                                                       rtcSetGeometryUserData(g, &m_geometries);
                                                       rtcSetGeometryIntersectFilterFunction(g, frontSideOnly);
                                                   });
        if (m_geometries.size() <= id) m_geometries.resize(id + 1);
        m_geometries[id] = std::move(info);
    }
    m_embree->commit();
}

SurfaceRays::~SurfaceRays() = default;

bool SurfaceRays::intersect(const Vec3& origin, const Vec3& direction, double tNear, double tFar,
                            SurfaceHit& hit) const {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    RTCRayHit rh;
    rh.ray = EmbreeScene::ray(origin - m_centre, direction, tNear, tFar);
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(m_embree->scene(), &context, &rh);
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
    RTCRay ray = EmbreeScene::ray(origin - m_centre, direction, tNear, tFar);
    rtcOccluded1(m_embree->scene(), &context, &ray);
    return ray.tfar < 0;
}

}  // namespace dirclust::detail
