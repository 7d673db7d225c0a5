#include "dirclust/visibility.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <memory>
#include <string>

#include "dirclust/embree_scene.h"
#include "dirclust/error.h"

namespace dirclust {

struct Visibility::Impl {
    mutable std::atomic<uint64_t> rays{0};
    std::atomic<int64_t> bytes{0};  ///< what Embree holds (its memory monitor)
    std::unique_ptr<EmbreeScene> embree;  ///< last: released first, while `bytes` still counts
};

namespace {
bool embreeMemoryMonitor(void* user, ssize_t bytes, bool /*post*/) {
    static_cast<std::atomic<int64_t>*>(user)->fetch_add(int64_t(bytes));
    return true;
}
}  // namespace

namespace {
void addFaces(const Object& object, const std::vector<Face>& faces, std::vector<float>& vertices,
              std::vector<uint32_t>& indices, const Vec3& origin, double scale) {
    const uint32_t base = uint32_t(vertices.size() / 3);
    for (const Vec3& world : object.positions) {
        // The same 2^-40 snapping as the solver's local frame (Hierarchy::toLocal).
        const Vec3 q = (world - origin) / scale;
        constexpr double grid = 1099511627776.0;
        const Vec3 p{std::nearbyint(q.x * grid) / grid, std::nearbyint(q.y * grid) / grid, std::nearbyint(q.z * grid) / grid};
        vertices.push_back(float(p.x));
        vertices.push_back(float(p.y));
        vertices.push_back(float(p.z));
    }
    for (const Face& f : faces) {
        indices.insert(indices.end(), {base + f.v[0], base + f.v[1], base + f.v[2]});
        if (f.count == 4) indices.insert(indices.end(), {base + f.v[0], base + f.v[2], base + f.v[3]});
    }
}
}  // namespace

Visibility::Visibility(const Scene& scene, const Vec3& origin, double scale) : m_impl(std::make_unique<Impl>()) {
    m_impl->embree = std::make_unique<EmbreeScene>("threads=0", "visibility", [&](RTCDevice device) {
        rtcSetDeviceMemoryMonitorFunction(device, embreeMemoryMonitor, &m_impl->bytes);
    });
    // Group 0: objects without explicit levels; groups 1..31: subdivision objects by index
    // mod 31, each its own geometry with mask bit 1 << group.
    std::vector<std::vector<float>> vertices(32);
    std::vector<std::vector<uint32_t>> indices(32);
    for (uint32_t i = 0; i < scene.objects.size(); ++i) {
        const Object& o = scene.objects[i];
        const int group = o.levels.empty() ? 0 : 1 + int(i % 31);
        addFaces(o, o.levels.empty() ? o.faces : o.levels.back().faces, vertices[size_t(group)], indices[size_t(group)],
                 origin, scale);
    }
    // MEDIUM (Embree's default) builds 5x faster than HIGH (spatial splits) and traverses as
    // fast on our scenes: bench/kernels_bench.cpp, BM_EmbreeBuild / BM_EmbreeOccluded.
    rtcSetSceneBuildQuality(m_impl->embree->scene(), RTC_BUILD_QUALITY_MEDIUM);
    for (int group = 0; group < 32; ++group) {
        const auto& vs = vertices[size_t(group)];
        const auto& is = indices[size_t(group)];
        if (is.empty()) continue;
        m_impl->embree->addTriangles(vs.data(), vs.size() / 3, is.data(), is.size() / 3,
                                     [&](RTCGeometry g) { rtcSetGeometryMask(g, 1u << group); });
    }
    m_impl->embree->commit();
}

Visibility::~Visibility() = default;

void Visibility::occluded(const Segment* segments, size_t count, uint8_t* occluded) const {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    context.flags = RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
    size_t i = 0;
    for (; i + 16 <= count; i += 16) {
        alignas(64) RTCRay16 r;
        alignas(64) int valid[16];
        for (int k = 0; k < 16; ++k) {
            const Segment& s = segments[i + size_t(k)];
            valid[k] = -1;
            r.org_x[k] = float(s.origin.x); r.org_y[k] = float(s.origin.y); r.org_z[k] = float(s.origin.z);
            r.dir_x[k] = float(s.direction.x); r.dir_y[k] = float(s.direction.y); r.dir_z[k] = float(s.direction.z);
            r.tnear[k] = s.tNear; r.tfar[k] = s.tFar;
            r.time[k] = 0; r.mask[k] = s.mask; r.id[k] = 0; r.flags[k] = 0;
        }
        rtcOccluded16(valid, m_impl->embree->scene(), &context, &r);
        for (int k = 0; k < 16; ++k) occluded[i + size_t(k)] = r.tfar[k] < 0 ? 1 : 0;
    }
    // The rest (a link at the default 4 rays sends 4): packets of 4 or 8 with the unused
    // lanes invalid. Single rays reach ~70% of the packet throughput on `cubes`
    // (bench/kernels_bench.cpp, Visibility against the Embree ceiling).
    while (i < count) {
        const size_t rest = std::min<size_t>(count - i, 8);
        alignas(32) RTCRay8 r;
        alignas(32) int valid[8];
        for (size_t k = 0; k < 8; ++k) {
            valid[k] = k < rest ? -1 : 0;
            const Segment& s = segments[i + std::min(k, rest - 1)];
            r.org_x[k] = float(s.origin.x); r.org_y[k] = float(s.origin.y); r.org_z[k] = float(s.origin.z);
            r.dir_x[k] = float(s.direction.x); r.dir_y[k] = float(s.direction.y); r.dir_z[k] = float(s.direction.z);
            r.tnear[k] = s.tNear; r.tfar[k] = s.tFar;
            r.time[k] = 0; r.mask[k] = s.mask; r.id[k] = 0; r.flags[k] = 0;
        }
        if (rest <= 4) {
            alignas(16) RTCRay4 r4;
            alignas(16) int valid4[4];
            for (int k = 0; k < 4; ++k) {
                valid4[k] = valid[k];
                r4.org_x[k] = r.org_x[k]; r4.org_y[k] = r.org_y[k]; r4.org_z[k] = r.org_z[k];
                r4.dir_x[k] = r.dir_x[k]; r4.dir_y[k] = r.dir_y[k]; r4.dir_z[k] = r.dir_z[k];
                r4.tnear[k] = r.tnear[k]; r4.tfar[k] = r.tfar[k];
                r4.time[k] = 0; r4.mask[k] = r.mask[k]; r4.id[k] = 0; r4.flags[k] = 0;
            }
            rtcOccluded4(valid4, m_impl->embree->scene(), &context, &r4);
            for (size_t k = 0; k < rest; ++k) occluded[i + k] = r4.tfar[k] < 0 ? 1 : 0;
        } else {
            rtcOccluded8(valid, m_impl->embree->scene(), &context, &r);
            for (size_t k = 0; k < rest; ++k) occluded[i + k] = r.tfar[k] < 0 ? 1 : 0;
        }
        i += rest;
    }
    m_impl->rays += count;
}

bool Visibility::intersect(const Vec3& origin, const Vec3& direction, double tFar, double* tHit) const {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    RTCRayHit rh;
    rh.ray.org_x = float(origin.x); rh.ray.org_y = float(origin.y); rh.ray.org_z = float(origin.z);
    rh.ray.dir_x = float(direction.x); rh.ray.dir_y = float(direction.y); rh.ray.dir_z = float(direction.z);
    rh.ray.tnear = 0; rh.ray.tfar = float(tFar); rh.ray.time = 0; rh.ray.mask = 0xFFFFFFFF;
    rh.ray.id = 0; rh.ray.flags = 0;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(m_impl->embree->scene(), &context, &rh);
    ++m_impl->rays;
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;
    if (tHit) *tHit = rh.ray.tfar;
    return true;
}

uint64_t Visibility::raysCast() const { return m_impl->rays.load(); }

uint64_t Visibility::bytes() const { return uint64_t(std::max<int64_t>(0, m_impl->bytes.load())); }

uint32_t Visibility::maskExcluding(const Scene& scene, uint32_t object) {
    if (object >= scene.objects.size() || scene.objects[object].levels.empty()) return 0xFFFFFFFFu;
    return ~(1u << (1 + object % 31));
}

}  // namespace dirclust
