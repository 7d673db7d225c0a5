#include "dirclust/render.h"

#include <embree3/rtcore.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <cmath>
#include <limits>
#include <string>

#include "dirclust/error.h"

namespace dirclust {

namespace {

// What a triangle of the Embree scene stands for.
struct PrimRef {
    uint32_t index;  ///< root face (face mode) or leaf element (element mode)
};

struct GeometryInfo {
    uint32_t object = 0;
    bool elementMode = false;  ///< objects with explicit levels render their leaves
    std::vector<PrimRef> prims;
};

uint64_t mix(uint64_t x) {
    x += 0x9e3779b97f4a7c15ULL;
    x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
    x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
    return x ^ (x >> 31);
}
double uniform01(uint64_t h) { return double(h >> 11) * (1.0 / 9007199254740992.0); }

class EmbreeScene {
public:
    EmbreeScene(const Scene& scene, const Solution& solution) {
        m_device = rtcNewDevice("threads=1");  // traversal only; TBB drives parallelism
        if (!m_device) throw InternalError("render: rtcNewDevice failed");
        m_scene = rtcNewScene(m_device);
        std::vector<std::vector<uint32_t>> objectElements(scene.objects.size());
        for (uint32_t i = 0; i < solution.elements.size(); ++i)
            objectElements[solution.elements[i].object].push_back(i);
        for (uint32_t o = 0; o < scene.objects.size(); ++o) {
            const Object& obj = scene.objects[o];
            GeometryInfo info;
            info.object = o;
            info.elementMode = !obj.levels.empty();
            std::vector<float> verts;
            std::vector<uint32_t> tris;
            auto addTri = [&](uint32_t a, uint32_t b, uint32_t c, uint32_t index) {
                tris.insert(tris.end(), {a, b, c});
                info.prims.push_back({index});
            };
            if (info.elementMode) {
                for (uint32_t i : objectElements[o]) {
                    const SolutionElement& e = solution.elements[i];
                    const uint32_t base = uint32_t(verts.size() / 3);
                    for (int k = 0; k < e.count; ++k)
                        verts.insert(verts.end(), {float(e.corners[k].x), float(e.corners[k].y),
                                                   float(e.corners[k].z)});
                    addTri(base, base + 1, base + 2, i);
                    if (e.count == 4) addTri(base, base + 2, base + 3, i);
                }
            } else {
                for (const Vec3& p : obj.positions)
                    verts.insert(verts.end(), {float(p.x), float(p.y), float(p.z)});
                for (uint32_t f = 0; f < obj.faces.size(); ++f) {
                    const Face& face = obj.faces[f];
                    addTri(face.v[0], face.v[1], face.v[2], f);
                    if (face.count == 4) addTri(face.v[0], face.v[2], face.v[3], f);
                }
            }
            if (tris.empty()) continue;
            RTCGeometry g = rtcNewGeometry(m_device, RTC_GEOMETRY_TYPE_TRIANGLE);
            float* vb = static_cast<float*>(rtcSetNewGeometryBuffer(
                g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                verts.size() / 3));
            std::copy(verts.begin(), verts.end(), vb);
            uint32_t* ib = static_cast<uint32_t*>(rtcSetNewGeometryBuffer(
                g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(uint32_t),
                tris.size() / 3));
            std::copy(tris.begin(), tris.end(), ib);
            rtcCommitGeometry(g);
            const unsigned id = rtcAttachGeometry(m_scene, g);
            rtcReleaseGeometry(g);
            if (m_geometries.size() <= id) m_geometries.resize(id + 1);
            m_geometries[id] = std::move(info);
        }
        rtcCommitScene(m_scene);
        if (rtcGetDeviceError(m_device) != RTC_ERROR_NONE) {
            release();
            throw InternalError("render: Embree scene build failed");
        }
    }
    ~EmbreeScene() { release(); }
    EmbreeScene(const EmbreeScene&) = delete;
    EmbreeScene& operator=(const EmbreeScene&) = delete;

    /// Returns false on a miss; else geometry info, primitive and distance.
    bool intersect(const Vec3& org, const Vec3& dir, const GeometryInfo*& info, uint32_t& prim,
                   double& t) const {
        RTCIntersectContext context;
        rtcInitIntersectContext(&context);
        RTCRayHit rh;
        rh.ray.org_x = float(org.x);
        rh.ray.org_y = float(org.y);
        rh.ray.org_z = float(org.z);
        rh.ray.dir_x = float(dir.x);
        rh.ray.dir_y = float(dir.y);
        rh.ray.dir_z = float(dir.z);
        rh.ray.tnear = 0.0f;
        rh.ray.tfar = std::numeric_limits<float>::infinity();
        rh.ray.mask = 0xFFFFFFFFu;
        rh.ray.flags = 0;
        rh.ray.time = 0;
        rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
        rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
        rtcIntersect1(m_scene, &context, &rh);
        if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;
        info = &m_geometries[rh.hit.geomID];
        prim = info->prims[rh.hit.primID].index;
        t = rh.ray.tfar;
        return true;
    }

private:
    void release() {
        if (m_scene) rtcReleaseScene(m_scene);
        if (m_device) rtcReleaseDevice(m_device);
        m_scene = nullptr;
        m_device = nullptr;
    }
    RTCDevice m_device = nullptr;
    RTCScene m_scene = nullptr;
    std::vector<GeometryInfo> m_geometries;
};

}  // namespace

namespace {

/// The camera's frame and image-plane scale, computed once per image.
struct CameraFrame {
    Vec3 forward, right, up;
    double sx, sy;  // image-plane half extents per pixel coordinate
    int width, height;
    CameraFrame(const Camera& camera, int w, int h) : width(w), height(h) {
        forward = normalize(camera.target - camera.eye);
        right = normalize(cross(forward, camera.up));
        up = cross(right, forward);
        const double tanHalf = std::tan(camera.vfovDeg * kPi / 360.0);
        sx = tanHalf * double(w) / double(h);
        sy = tanHalf;
    }
    Vec3 direction(double x, double y) const {
        return normalize(forward + right * ((2.0 * x / width - 1.0) * sx) + up * ((1.0 - 2.0 * y / height) * sy));
    }
};

}  // namespace

Vec3 cameraRayDirection(const Camera& camera, int width, int height, double x, double y) {
    return CameraFrame(camera, width, height).direction(x, y);
}

Image renderSolution(const Scene& scene, const Solution& solution, const Camera& camera,
                     int width, int height, const RenderOptions& options) {
    if (width < 1 || height < 1 || width > 16384 || height > 16384)
        throw Error("render: image size " + std::to_string(width) + "x" +
                    std::to_string(height) + " is outside 1..16384");
    if (options.samplesPerAxis < 1 || options.samplesPerAxis > 16)
        throw Error("render: samplesPerAxis = " + std::to_string(options.samplesPerAxis) +
                    " is outside 1..16");
    if (!(camera.vfovDeg > 0 && camera.vfovDeg < 180))
        throw Error("render: camera vfov_deg = " + std::to_string(camera.vfovDeg) +
                    " is outside (0, 180)");
    const Vec3 forward = camera.target - camera.eye;
    if (!(lengthSquared(forward) > 0) || !(lengthSquared(cross(forward, camera.up)) > 0))
        throw Error("render: camera eye, target and up do not define a view");

    const RadiosityField field(scene, solution, options.reconstruct);
    const EmbreeScene rtc(scene, solution);

    Image image;
    image.width = width;
    image.height = height;
    image.rgb.assign(size_t(width) * size_t(height) * 3, 0.0f);
    image.emitterMask.assign(size_t(width) * size_t(height), 0);
    const int n = options.samplesPerAxis;
    const CameraFrame frame(camera, width, height);

    // `surface` receives which input face the ray hit (all ones for none), so that pixels
    // straddling an edge can be told apart.
    auto shade = [&](const Vec3& dir, bool& emitter, uint64_t& surface) -> Rgb {
        const GeometryInfo* info = nullptr;
        uint32_t prim = 0;
        double t = 0;
        surface = ~uint64_t(0);
        if (!rtc.intersect(camera.eye, dir, info, prim, t)) return {};
        const Object& obj = scene.objects[info->object];
        const Material& mat = scene.materials[obj.material];
        const Vec3 hit = camera.eye + dir * t;
        ElementLocation loc;
        Vec3 normal;
        if (info->elementMode) {
            loc.element = prim;
            loc.local = field.field().localFromWorld(prim, hit);
            normal = solution.elements[prim].normal;
        } else {
            const Face& face = obj.faces[prim];
            normal = faceNormal(obj, face);
            if (!field.field().locate(info->object, prim, rootParamFromWorld(obj, face, hit), loc))
                return {};
        }
        const Vec3 toViewer = -dir;
        if (dot(normal, toViewer) <= 0 && !mat.twoSided) return {};
        if (mat.isEmitter()) emitter = true;
        const SolutionElement& e = solution.elements[loc.element];
        surface = (uint64_t(e.object) << 32) | e.face;
        const Rgb b = field.radiosityAtElement(loc.element, loc.local);
        if (e.glossy < 0) return b * kInvPi;
        Rgb l = elementRadiance(solution, e, toViewer);
        for (int c = 0; c < 3; ++c)
            if (e.radiosity[c] > 0) l[c] *= b[c] / e.radiosity[c];
        return l;
    };

    tbb::parallel_for(tbb::blocked_range<int>(0, height), [&](const tbb::blocked_range<int>& rows) {
        for (int y = rows.begin(); y < rows.end(); ++y)
            for (int x = 0; x < width; ++x) {
                bool emitter = false;
                const uint64_t pixelKey =
                    mix(options.seed ^ mix((uint64_t(y) << 32) | uint64_t(uint32_t(x))));
                // m×m stratified, jittered samples; `first` numbers them apart from another set.
                auto samplePixel = [&](int m, uint64_t first, bool& edge) {
                    Rgb sum;
                    uint64_t seen = 0;
                    edge = false;
                    for (int sy = 0; sy < m; ++sy)
                        for (int sx = 0; sx < m; ++sx) {
                            const uint64_t h = mix(pixelKey + first + uint64_t(sy * m + sx));
                            const double jx = (sx + uniform01(h)) / m;
                            const double jy = (sy + uniform01(mix(h))) / m;
                            uint64_t surface = 0;
                            sum += shade(frame.direction(x + jx, y + jy), emitter, surface);
                            if (sy == 0 && sx == 0) seen = surface;
                            else edge |= surface != seen;
                        }
                    return sum / double(m * m);
                };
                bool edge = false;
                Rgb sum = samplePixel(n, 0, edge);
                // Within one face the solution is smooth; a pixel whose samples hit different
                // faces straddles an edge, where n×n samples alias: resample it at 2n×2n.
                // Every sample is uniform over the pixel, so both sets are averaged together.
                if (edge && options.adaptive) {
                    const int m = std::min(2 * n, 16);
                    const Rgb more = samplePixel(m, uint64_t(n) * uint64_t(n), edge);
                    sum = (sum * double(n * n) + more * double(m * m)) / double(n * n + m * m);
                }
                const size_t i = size_t(y) * size_t(width) + size_t(x);
                image.rgb[i * 3 + 0] = float(sum.r);
                image.rgb[i * 3 + 1] = float(sum.g);
                image.rgb[i * 3 + 2] = float(sum.b);
                image.emitterMask[i] = emitter ? 1 : 0;
            }
    });
    return image;
}

}  // namespace dirclust
