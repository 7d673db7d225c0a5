#include "dirclust/validate/reference.h"

#include <embree3/rtcore.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <string>

#include "dirclust/brdf.h"
#include "dirclust/embree_scene.h"
#include "dirclust/error.h"
#include "dirclust/hash.h"
#include "dirclust/light.h"

namespace dirclust::validate {

namespace {

// ---------------------------------------------------------------------------------------
// Random numbers: counter-based streams. Every (polygon, sample) or (pixel, sample) gets
// its own SplitMix64 stream, keyed by hashing its identity, so results depend on nothing
// but the seed (not on threads, scheduling or the time budget's round boundaries).

using detail::mix64;

uint64_t streamKey(uint64_t seed, uint64_t domain, uint64_t a, uint64_t b, uint64_t c) {
    uint64_t h = detail::splitmix64(seed);
    h = mix64(h ^ (domain * 0xD6E8FEB86659FD93ull));
    h = mix64(h ^ (a + 0x632BE59BD9B4E019ull));
    h = mix64(h ^ (b + 0x8CB92BA72F3D8DD7ull));
    return mix64(h ^ (c + 0x2545F4914F6CDD1Dull));
}

/// A stream started at its key; uniform() gives numbers in [0,1) with 53 random bits.
using Rng = detail::SplitMix64;

constexpr uint64_t kDomainPolygon = 1;
constexpr uint64_t kDomainPixel = 2;
constexpr uint64_t kDomainTexel = 3;

// ---------------------------------------------------------------------------------------
// Geometry: every face as triangles (quads split v0v1v2 + v0v2v3, as faceArea does), in
// coordinates centred on the scene bounds so that Embree's float arithmetic keeps the
// precision of a scene placed far from the origin.

struct Triangle {
    Vec3 p0, e1, e2;  // centred coordinates
    Vec3 normal;      // geometric, unit
    double area = 0;
    uint32_t object = 0;
    uint32_t material = 0;
    int32_t emitter = -1;  // index into Geometry::emitterTriangles, or -1
};

struct Emitter {
    uint32_t triangle = 0;
    double probability = 0;  // of being picked for next-event estimation
};

struct Geometry {
    Vec3 centre;
    double epsilon = 0;  // ray offset off surfaces
    std::vector<Triangle> triangles;
    std::vector<Emitter> emitters;
    std::vector<double> emitterCdf;  // inclusive, last = 1
    // Per flattened polygon: its triangles and their inclusive area cdf.
    std::vector<std::vector<uint32_t>> polygonTriangles;
    std::vector<std::vector<double>> polygonCdf;
    std::vector<double> polygonArea;
    // Per object, per face of surfaceFaces(object) (and one past the last): the first of its
    // triangles, which are contiguous in `triangles` (zero-area halves are left out).
    std::vector<std::vector<uint32_t>> faceTriangleBegin;
};

Vec3 pointOn(const Triangle& t, double u1, double u2) {
    const double su = std::sqrt(u1);  // uniform by area
    return t.p0 + t.e1 * (su * (1 - u2)) + t.e2 * (su * u2);
}

size_t pickFromCdf(const std::vector<double>& cdf, double u) {
    const size_t i = size_t(std::upper_bound(cdf.begin(), cdf.end(), u) - cdf.begin());
    return std::min(i, cdf.size() - 1);
}

class RayScene {
public:
    explicit RayScene(const Geometry& geometry) : m_embree(nullptr, "reference") {
        rtcSetSceneFlags(m_embree.scene(), RTC_SCENE_FLAG_ROBUST);
        const size_t count = geometry.triangles.size();
        if (count > 0) {
            std::vector<float> vertices(9 * count);
            std::vector<uint32_t> indices(3 * count);
            for (size_t i = 0; i < count; ++i) {
                const Triangle& t = geometry.triangles[i];
                const Vec3 corners[3] = {t.p0, t.p0 + t.e1, t.p0 + t.e2};
                for (int k = 0; k < 3; ++k)
                    for (int c = 0; c < 3; ++c) vertices[9 * i + 3 * size_t(k) + size_t(c)] = float(corners[k][c]);
                for (int k = 0; k < 3; ++k) indices[3 * i + size_t(k)] = uint32_t(3 * i + size_t(k));
            }
            m_embree.addTriangles(vertices.data(), 3 * count, indices.data(), count);
        }
        m_embree.commit();
    }

    /// Nearest hit along org + t·dir (dir unit), t in (0, inf): triangle index and
    /// barycentrics of corners 1 and 2.
    bool intersect(const Vec3& org, const Vec3& dir, uint32_t& triangle, double& b1,
                   double& b2) const {
        RTCIntersectContext context;
        rtcInitIntersectContext(&context);
        RTCRayHit rayHit;
        rayHit.ray = EmbreeScene::ray(org, dir, 0.0, std::numeric_limits<double>::infinity());
        rayHit.hit.geomID = RTC_INVALID_GEOMETRY_ID;
        rayHit.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
        rtcIntersect1(m_embree.scene(), &context, &rayHit);
        if (rayHit.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;
        triangle = rayHit.hit.primID;
        b1 = rayHit.hit.u;
        b2 = rayHit.hit.v;
        return true;
    }

    bool occluded(const Vec3& org, const Vec3& dir, double distance) const {
        RTCIntersectContext context;
        rtcInitIntersectContext(&context);
        RTCRay ray = EmbreeScene::ray(org, dir, 0.0, float(distance));
        rtcOccluded1(m_embree.scene(), &context, &ray);
        return ray.tfar < 0;
    }

private:
    EmbreeScene m_embree;
};

/// The faces that are the object's surface: the finest level of an explicit hierarchy (a
/// subdivision surface's limit mesh; its level 0 is the cage, off the surface), else the
/// object's faces.
const std::vector<Face>& surfaceFaces(const Object& object) {
    return object.levels.empty() ? object.faces : object.levels.back().faces;
}

/// The input polygon (a level-0 face's) that face `f` of surfaceFaces(object) refines.
uint32_t inputPolygon(const Object& object, size_t f) {
    if (object.levels.empty()) return object.faces[f].polygon;
    for (size_t level = object.levels.size(); level-- > 0;) f = object.levels[level].parent[f];
    return object.faces[f].polygon;
}

Geometry buildGeometry(const Scene& scene) {
    Geometry g;
    Bounds3 box;
    for (const Object& object : scene.objects)
        for (const Face& face : surfaceFaces(object))
            for (int k = 0; k < face.count; ++k) box.extend(object.positions[face.v[k]]);
    const Vec3 lo = box.empty() ? Vec3{} : box.lo, hi = box.empty() ? Vec3{} : box.hi;
    g.centre = (lo + hi) * 0.5;
    // Offsets of 1e-5 of the half-diagonal stay ~100 float ulps above Embree's rounding of
    // centred coordinates, and far below any feature a radiosity scene resolves.
    g.epsilon = 1e-5 * std::max(0.5 * length(hi - lo), 1e-30);

    size_t flatPolygons = 0;
    for (const Object& object : scene.objects) flatPolygons += object.polygonCount;
    g.polygonTriangles.resize(flatPolygons);
    g.polygonCdf.resize(flatPolygons);
    g.polygonArea.assign(flatPolygons, 0.0);

    std::vector<double> emitterWeight;
    size_t polygonBase = 0;
    g.faceTriangleBegin.resize(scene.objects.size());
    for (size_t o = 0; o < scene.objects.size(); ++o) {
        const Object& object = scene.objects[o];
        DC_CHECK_LT(object.material, scene.materials.size());
        const Material& material = scene.materials[object.material];
        const std::vector<Face>& faces = surfaceFaces(object);
        for (size_t f = 0; f < faces.size(); ++f) {
            g.faceTriangleBegin[o].push_back(uint32_t(g.triangles.size()));
            const Face& face = faces[f];
            const uint32_t polygon = inputPolygon(object, f);
            DC_CHECK_LT(polygon, object.polygonCount);
            const int triangles = face.count == 4 ? 2 : 1;
            for (int k = 0; k < triangles; ++k) {
                const Vec3 a = object.positions[face.v[0]] - g.centre;
                const Vec3 b = object.positions[face.v[size_t(1 + k)]] - g.centre;
                const Vec3 c = object.positions[face.v[size_t(2 + k)]] - g.centre;
                Triangle t;
                t.p0 = a;
                t.e1 = b - a;
                t.e2 = c - a;
                const Vec3 areaVector = cross(t.e1, t.e2);
                t.area = 0.5 * length(areaVector);
                if (!(t.area > 0)) continue;
                t.normal = normalize(areaVector);
                t.object = uint32_t(o);
                t.material = object.material;
                const uint32_t index = uint32_t(g.triangles.size());
                const double power = material.emission.sum() * t.area * (material.twoSided ? 2 : 1);
                if (material.isEmitter() && power > 0) {
                    t.emitter = int32_t(g.emitters.size());
                    g.emitters.push_back({index, 0});
                    emitterWeight.push_back(power);
                }
                const size_t flat = polygonBase + polygon;
                g.polygonTriangles[flat].push_back(index);
                g.polygonArea[flat] += t.area;
                g.polygonCdf[flat].push_back(g.polygonArea[flat]);
                g.triangles.push_back(t);
            }
        }
        g.faceTriangleBegin[o].push_back(uint32_t(g.triangles.size()));
        polygonBase += object.polygonCount;
    }
    for (size_t p = 0; p < flatPolygons; ++p)
        for (double& c : g.polygonCdf[p]) c /= g.polygonArea[p];
    double total = 0;
    for (double w : emitterWeight) total += w;
    double running = 0;
    for (size_t k = 0; k < g.emitters.size(); ++k) {
        g.emitters[k].probability = emitterWeight[k] / total;
        running += emitterWeight[k];
        g.emitterCdf.push_back(k + 1 == g.emitters.size() ? 1.0 : running / total);
    }
    return g;
}

// ---------------------------------------------------------------------------------------
// The path tracer.

class Tracer {
public:
    Tracer(const Scene& scene, const Geometry& geometry, const RayScene& rays,
           std::vector<Light> lights)
        : m_scene(scene), m_g(geometry), m_rays(rays), m_lights(std::move(lights)) {
        for (Light& light : m_lights) light.position = light.position - geometry.centre;
    }

    const Geometry& geometry() const { return m_g; }
    const Material& material(const Triangle& t) const { return m_scene.materials[t.material]; }

    /// Radiance emitted from a point of `t` toward `w` (unit, pointing away from it).
    Rgb emitted(const Triangle& t, const Vec3& w) const {
        const Material& m = material(t);
        const double c = dot(t.normal, w);
        return (c > 0 || (c < 0 && m.twoSided)) ? m.emission : Rgb{};
    }

    /// Reflected radiance L_r(x, wo) at point x of triangle `start`, by a path with
    /// next-event estimation (emitter triangles and point lights) and BRDF-sampled
    /// continuation, combined with the power heuristic. Russian roulette after two bounces
    /// divides by the survival probability, so the estimate stays unbiased; the path has no
    /// fixed depth limit (roulette ends it with probability 1). Survival is the throughput's
    /// largest channel, which renormalises it to 1, so the variance stays finite at any
    /// reflectance < 1; the cap 0.999 only ends paths in a lossless (ρ = 1) enclosure.
    Rgb reflectedRadiance(uint32_t start, Vec3 x, Vec3 wo, Rng& rng) const {
        Rgb radiance, throughput{1, 1, 1};
        uint32_t current = start;
        for (int depth = 0;; ++depth) {
            const Triangle& t = m_g.triangles[current];
            const Material& m = material(t);
            const Vec3 side = reflectingSide(m, t.normal, wo);
            if (side == Vec3{0, 0, 0}) break;
            const Vec3 origin = x + side * m_g.epsilon;

            radiance += throughput * directLight(t, m, x, origin, side, wo, rng);

            const double uLobe = rng.uniform(), u1 = rng.uniform(), u2 = rng.uniform();
            const BrdfSample s = sampleBrdf(m, t.normal, wo, uLobe, u1, u2);
            if (!(s.pdf > 0) || s.weight.isBlack()) break;
            throughput = throughput * s.weight;
            if (depth >= 2) {
                const double survive = std::min(0.999, throughput.maxComponent());
                if (!(rng.uniform() < survive)) break;
                throughput *= 1 / survive;
            }
            uint32_t hit;
            double b1, b2;
            if (!m_rays.intersect(origin, s.wi, hit, b1, b2)) break;
            const Triangle& h = m_g.triangles[hit];
            const Vec3 y = h.p0 + h.e1 * b1 + h.e2 * b2;
            const double cosAtHit = dot(h.normal, -s.wi);
            const Material& hm = material(h);
            if (!(cosAtHit > 0) && !(cosAtHit < 0 && hm.twoSided)) break;  // black back side
            if (h.emitter >= 0) {
                const double lightPdf = emitterPdf(h, lengthSquared(y - x), std::abs(cosAtHit));
                radiance += throughput * hm.emission * powerHeuristic(s.pdf, lightPdf);
            }
            current = hit;
            x = y;
            wo = -s.wi;
        }
        return radiance;
    }

private:
    // Solid-angle pdf with which next-event estimation picks a point of emitter triangle h
    // seen at squared distance dist2 under cosine cosAtLight.
    double emitterPdf(const Triangle& h, double dist2, double cosAtLight) const {
        return m_g.emitters[size_t(h.emitter)].probability / h.area * dist2 / cosAtLight;
    }
    static double powerHeuristic(double a, double b) {
        const double a2 = a * a, b2 = b * b;
        return a2 + b2 > 0 ? a2 / (a2 + b2) : 0;
    }

    Rgb directLight(const Triangle& t, const Material& m, const Vec3& x, const Vec3& origin,
                    const Vec3& side, const Vec3& wo, Rng& rng) const {
        Rgb radiance;
        if (!m_g.emitters.empty()) {
            // Always draw the numbers, so that the stream does not depend on what is hit.
            const double uPick = rng.uniform(), u1 = rng.uniform(), u2 = rng.uniform();
            const Emitter& e = m_g.emitters[pickFromCdf(m_g.emitterCdf, uPick)];
            const Triangle& l = m_g.triangles[e.triangle];
            const Vec3 y = pointOn(l, u1, u2);
            const Vec3 d = y - x;
            const double dist2 = lengthSquared(d);
            const Vec3 wi = d / std::sqrt(dist2);
            const double cosHere = dot(side, wi);
            const double cosThere = dot(l.normal, -wi);
            const Rgb le = emitted(l, -wi);
            if (cosHere > 0 && dist2 > 0 && !le.isBlack()) {
                const Rgb f = brdfEval(m, t.normal, wi, wo);
                if (!f.isBlack()) {
                    const Vec3 target = y + (cosThere > 0 ? l.normal : -l.normal) * m_g.epsilon;
                    const Vec3 toTarget = target - origin;
                    const double distance = length(toTarget);
                    if (distance > 0 && !m_rays.occluded(origin, toTarget / distance, distance)) {
                        const double lightPdf = emitterPdf(l, dist2, std::abs(cosThere));
                        const double weight =
                            powerHeuristic(lightPdf, brdfPdf(m, t.normal, wo, wi));
                        radiance += f * le * (cosHere * weight / lightPdf);
                    }
                }
            }
        }
        for (const Light& light : m_lights) {
            const Vec3 d = light.position - x;
            const double dist2 = lengthSquared(d);
            if (!(dist2 > 0)) continue;
            const Vec3 wi = d / std::sqrt(dist2);
            const double cosHere = dot(side, wi);
            if (!(cosHere > 0)) continue;
            const Rgb intensity = lightIntensity(light, -wi);
            if (intensity.isBlack()) continue;
            const Rgb f = brdfEval(m, t.normal, wi, wo);
            if (f.isBlack()) continue;
            const Vec3 toLight = light.position - origin;
            const double distance = length(toLight);
            if (m_rays.occluded(origin, toLight / distance, distance)) continue;
            radiance += f * intensity * (cosHere / dist2);
        }
        return radiance;
    }

    const Scene& m_scene;
    const Geometry& m_g;
    const RayScene& m_rays;
    std::vector<Light> m_lights;
};

// Running mean and sum of squared deviations (Welford), mergeable in a fixed order (Chan).
struct Moments {
    uint64_t count = 0;
    Rgb mean, m2;
    void add(const Rgb& x) {
        ++count;
        const Rgb delta = x - mean;
        mean += delta / double(count);
        m2 += delta * (x - mean);
    }
    void merge(const Moments& o) {
        if (o.count == 0) return;
        if (count == 0) {
            *this = o;
            return;
        }
        const double n = double(count + o.count);
        const Rgb delta = o.mean - mean;
        mean += delta * (double(o.count) / n);
        m2 += o.m2 + delta * delta * (double(count) * double(o.count) / n);
        count += o.count;
    }
};

/// One sample of the exitance M(x) at point x of triangle `index` (centred coordinates; see
/// the header for what B is). For a glossy surface M(x) = ∫ L_o(x, ω) cos θ dω: drawing ω
/// with pdf cos θ/π makes π·L_o(x, ω) an unbiased estimate of M(x), and L_o = Le + L_r is
/// itself estimated by the path tracer with the BRDF at x evaluated for that ω. For a
/// diffuse surface L_r does not depend on ω and this is π·Le + ρ·E(x). A two-sided surface
/// picks either side with probability 1/2, so the estimate is the mean of its sides'.
Rgb exitanceAtPoint(const Tracer& tracer, uint32_t index, const Vec3& x, Rng& rng) {
    const Triangle& t = tracer.geometry().triangles[index];
    const double uSide = rng.uniform(), v1 = rng.uniform(), v2 = rng.uniform();
    const Vec3 side = tracer.material(t).twoSided && uSide < 0.5 ? -t.normal : t.normal;
    const Vec3 wo = sampleCosineHemisphere(side, v1, v2);
    return (tracer.emitted(t, wo) + tracer.reflectedRadiance(index, x, wo, rng)) * kPi;
}

/// One sample of the exitance of flattened polygon `flat`: a point uniform by area.
Rgb exitanceSample(const Tracer& tracer, size_t flat, Rng& rng) {
    const Geometry& g = tracer.geometry();
    const double uTriangle = rng.uniform(), u1 = rng.uniform(), u2 = rng.uniform();
    const uint32_t index = g.polygonTriangles[flat][pickFromCdf(g.polygonCdf[flat], uTriangle)];
    return exitanceAtPoint(tracer, index, pointOn(g.triangles[index], u1, u2), rng);
}

/// The point of triangle `t` nearest to `p` (both in the same coordinates): the interior
/// projection when it falls inside, else the nearest point of the nearest edge or corner
/// (regions of the triangle's Voronoi diagram, tested corner, edge, interior).
Vec3 closestPointOnTriangle(const Triangle& t, const Vec3& p) {
    const Vec3 a = t.p0, b = t.p0 + t.e1, c = t.p0 + t.e2;
    const Vec3 ab = t.e1, ac = t.e2;
    const double d1 = dot(ab, p - a), d2 = dot(ac, p - a);
    if (d1 <= 0 && d2 <= 0) return a;
    const double d3 = dot(ab, p - b), d4 = dot(ac, p - b);
    if (d3 >= 0 && d4 <= d3) return b;
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + ab * (d1 / (d1 - d3));
    const double d5 = dot(ab, p - c), d6 = dot(ac, p - c);
    if (d6 >= 0 && d5 <= d6) return c;
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + ac * (d2 / (d2 - d6));
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0)
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    const double inv = 1 / (va + vb + vc);
    return a + ab * (vb * inv) + ac * (vc * inv);
}

struct CameraFrame {
    Vec3 eye, forward, right, up;
    double tanHalfY = 0, tanHalfX = 0;
};

CameraFrame cameraFrame(const Scene& scene, const Vec3& centre) {
    const std::string where = scene.path.empty() ? "scene" : scene.path;
    if (!scene.camera) throw Error(where + ": the reference image needs a camera");
    const Camera& c = *scene.camera;
    CameraFrame f;
    f.eye = c.eye - centre;
    f.forward = normalize(c.target - c.eye);
    f.right = normalize(cross(f.forward, c.up));
    if (length(f.forward) == 0) throw Error(where + ": camera eye and target coincide");
    if (length(f.right) == 0) throw Error(where + ": camera up is parallel to the view direction");
    if (!(c.vfovDeg > 0 && c.vfovDeg < 180))
        throw Error(where + ": camera vfov_deg = " + std::to_string(c.vfovDeg) +
                    " is not in (0, 180)");
    if (c.width < 1 || c.height < 1)
        throw Error(where + ": camera resolution " + std::to_string(c.width) + "x" +
                    std::to_string(c.height) + " is empty");
    f.up = cross(f.right, f.forward);
    f.tanHalfY = std::tan(0.5 * c.vfovDeg * kPi / 180);
    f.tanHalfX = f.tanHalfY * double(c.width) / double(c.height);
    return f;
}

/// Radiance seen along a primary ray: emission plus the path-traced reflection.
Rgb primaryRadiance(const Tracer& tracer, const RayScene& rays, const Vec3& eye, const Vec3& dir,
                    Rng& rng) {
    uint32_t hit;
    double b1, b2;
    if (!rays.intersect(eye, dir, hit, b1, b2)) return {};
    const Triangle& h = tracer.geometry().triangles[hit];
    const Vec3 y = h.p0 + h.e1 * b1 + h.e2 * b2;
    return tracer.emitted(h, -dir) + tracer.reflectedRadiance(hit, y, -dir, rng);
}

// Sizes of sampling rounds: they start at one unit (a block of samples, or one sample per
// pixel) and double, up to a sixteenth of the work (for progress reports), and never plan
// more than the remaining time budget allows at the speed measured so far. Round sizes
// depend on timing, results do not (see the blocks above).
class RoundPlanner {
public:
    RoundPlanner(uint64_t total, double budgetSeconds)
        : m_total(total),
          m_cap(std::max<uint64_t>(1, (total + 15) / 16)),
          m_budget(budgetSeconds) {}
    uint64_t next(uint64_t done) const { return std::min(m_size, m_total - done); }
    /// Records a finished round of `units` taking `seconds`, with `elapsed` seconds since start.
    void finished(uint64_t units, double seconds, double elapsed) {
        m_size = std::min(2 * m_size, m_cap);
        if (m_budget > 0 && units > 0 && seconds > 0) {
            const double perUnit = seconds / double(units);
            const double affordable = std::max(0.0, m_budget - elapsed) / perUnit;
            m_size = std::max<uint64_t>(
                1, std::min<uint64_t>(m_size, uint64_t(std::min(affordable, 1e18))));
        }
    }

private:
    uint64_t m_total, m_cap;
    double m_budget;
    uint64_t m_size = 1;
};

void validateOptions(const ReferenceOptions& o) {
    if (o.samples < 2)
        throw Error("reference: samples = " + std::to_string(o.samples) +
                    " is below 2 (a standard error needs two samples)");
    if (o.threads < 0)
        throw Error("reference: threads = " + std::to_string(o.threads) + " is negative");
    if (!(o.timeBudgetSeconds >= 0) || !std::isfinite(o.timeBudgetSeconds))
        throw Error("reference: time budget = " + std::to_string(o.timeBudgetSeconds) +
                    " s is not a finite number >= 0");
    if (o.image && o.spp < 1)
        throw Error("reference: spp = " + std::to_string(o.spp) + " is below 1");
}

void validateLights(const Scene& scene) {
    for (const Light& light : scene.lights) {
        if (light.type == LightType::ShDistribution) lightShOrder(light);  // throws if malformed
        if (light.type == LightType::Spot && length(light.direction) == 0)
            throw Error("light '" + light.name + "': spot direction is the zero vector");
    }
}

}  // namespace

ReferenceResult runReference(const Scene& scene, const ReferenceOptions& options,
                             const ProgressCallback& progress) {
    using Clock = std::chrono::steady_clock;
    const Clock::time_point start = Clock::now();
    validateOptions(options);
    validateLights(scene);
    const Geometry geometry = buildGeometry(scene);
    std::optional<CameraFrame> camera;
    if (options.image) camera = cameraFrame(scene, geometry.centre);

    auto report = [&](const char* stage, double fraction) {
        if (progress && !progress(stage, fraction)) throw Cancelled();
    };
    auto elapsed = [&](Clock::time_point since) {
        return std::chrono::duration<double>(Clock::now() - since).count();
    };
    auto overBudget = [&] {
        return options.timeBudgetSeconds > 0 && elapsed(start) > options.timeBudgetSeconds;
    };

    ReferenceResult result;
    tbb::task_arena arena(options.threads > 0 ? options.threads : tbb::task_arena::automatic);
    arena.execute([&] {
        const RayScene rays(geometry);
        const Tracer tracer(scene, geometry, rays, scene.lights);

        // Flattened polygon index → (object, polygon).
        std::vector<std::pair<uint32_t, uint32_t>> polygonOf;
        for (size_t o = 0; o < scene.objects.size(); ++o)
            for (uint32_t p = 0; p < scene.objects[o].polygonCount; ++p)
                polygonOf.emplace_back(uint32_t(o), p);
        std::vector<size_t> active;  // polygons with area
        for (size_t i = 0; i < polygonOf.size(); ++i)
            if (!geometry.polygonTriangles[i].empty()) active.push_back(i);

        // Samples are grouped in fixed blocks; a round covers a fixed range of blocks of
        // every polygon, and blocks are merged in index order, so the sums never depend on
        // which thread ran what.
        constexpr uint64_t kBlock = 32;
        const uint64_t blocks = (options.samples + kBlock - 1) / kBlock;
        RoundPlanner blockRounds(blocks, options.timeBudgetSeconds);
        std::vector<Moments> moments(polygonOf.size());
        uint64_t blocksDone = 0;
        report("reference", 0);
        while (blocksDone < blocks) {
            const uint64_t roundBlocks = blockRounds.next(blocksDone);
            const Clock::time_point roundStart = Clock::now();
            std::vector<Moments> partial(active.size() * roundBlocks);
            tbb::parallel_for(
                tbb::blocked_range<size_t>(0, partial.size(), 1),
                [&](const tbb::blocked_range<size_t>& range) {
                    for (size_t task = range.begin(); task != range.end(); ++task) {
                        const size_t flat = active[task / roundBlocks];
                        const uint64_t block = blocksDone + task % roundBlocks;
                        const uint64_t end = std::min(options.samples, (block + 1) * kBlock);
                        Moments& m = partial[task];
                        for (uint64_t i = block * kBlock; i < end; ++i) {
                            Rng rng(streamKey(options.seed, kDomainPolygon, polygonOf[flat].first,
                                              polygonOf[flat].second, i));
                            m.add(exitanceSample(tracer, flat, rng));
                        }
                    }
                });
            for (size_t a = 0; a < active.size(); ++a)
                for (uint64_t b = 0; b < roundBlocks; ++b)
                    moments[active[a]].merge(partial[a * roundBlocks + b]);
            blocksDone += roundBlocks;
            blockRounds.finished(roundBlocks, elapsed(roundStart), elapsed(start));
            report("reference", double(blocksDone) / double(blocks));
            if (blocksDone < blocks && overBudget()) {
                result.budgetExhausted = true;
                break;
            }
        }
        result.samplesPerPolygon = std::min(options.samples, blocksDone * kBlock);

        // Per polygon and per object results.
        const size_t objects = scene.objects.size();
        result.radiosity.resize(objects);
        result.stdError.resize(objects);
        result.area.resize(objects);
        result.objectArea.assign(objects, 0.0);
        result.objectRadiosity.assign(objects, Rgb{});
        result.objectStdError.assign(objects, Rgb{});
        std::vector<Rgb> objectVariance(objects);
        for (size_t o = 0; o < objects; ++o) {
            result.radiosity[o].assign(scene.objects[o].polygonCount, Rgb{});
            result.stdError[o].assign(scene.objects[o].polygonCount, Rgb{});
            result.area[o].assign(scene.objects[o].polygonCount, 0.0);
        }
        for (size_t flat = 0; flat < polygonOf.size(); ++flat) {
            const auto [o, p] = polygonOf[flat];
            const Moments& m = moments[flat];
            const double area = geometry.polygonArea[flat];
            result.area[o][p] = area;
            if (m.count < 2) continue;
            Rgb se;
            for (int c = 0; c < 3; ++c)
                se[c] = std::sqrt(std::max(0.0, m.m2[c]) / double(m.count - 1) / double(m.count));
            result.radiosity[o][p] = m.mean;
            result.stdError[o][p] = se;
            result.objectArea[o] += area;
            result.objectRadiosity[o] += m.mean * area;
            objectVariance[o] += se * se * (area * area);
            for (int c = 0; c < 3; ++c)
                if (m.mean[c] > 0)
                    result.maxRelativeStdError =
                        std::max(result.maxRelativeStdError, se[c] / m.mean[c]);
        }
        for (size_t o = 0; o < objects; ++o) {
            const double area = result.objectArea[o];
            if (!(area > 0)) continue;
            result.objectRadiosity[o] = result.objectRadiosity[o] / area;
            for (int c = 0; c < 3; ++c)
                result.objectStdError[o][c] = std::sqrt(objectVariance[o][c]) / area;
        }

        for (const Emitter& e : geometry.emitters) {
            const Triangle& t = geometry.triangles[e.triangle];
            const Material& m = scene.materials[t.material];
            result.emittedPower += m.emission * (kPi * t.area * (m.twoSided ? 2 : 1));
        }
        for (const Light& light : scene.lights) result.emittedPower += lightPower(light);

        if (!camera) return;
        const int width = scene.camera->width, height = scene.camera->height;
        const size_t pixels = size_t(width) * size_t(height);
        std::vector<Rgb> sums(pixels);
        RoundPlanner sppRounds(uint64_t(options.spp), options.timeBudgetSeconds);
        int sppDone = 0;
        report("image", 0);
        while (sppDone < options.spp) {
            const int roundSpp = int(sppRounds.next(uint64_t(sppDone)));
            const Clock::time_point roundStart = Clock::now();
            tbb::parallel_for(
                tbb::blocked_range<size_t>(0, size_t(height), 1),
                [&](const tbb::blocked_range<size_t>& rows) {
                    for (size_t row = rows.begin(); row != rows.end(); ++row)
                        for (size_t col = 0; col < size_t(width); ++col) {
                            const size_t pixel = row * size_t(width) + col;
                            for (int s = sppDone; s < sppDone + roundSpp; ++s) {
                                Rng rng(
                                    streamKey(options.seed, kDomainPixel, pixel, uint64_t(s), 0));
                                const double px = (double(col) + rng.uniform()) / width;
                                const double py = (double(row) + rng.uniform()) / height;
                                const Vec3 dir =
                                    normalize(camera->forward +
                                              camera->right * ((2 * px - 1) * camera->tanHalfX) +
                                              camera->up * ((1 - 2 * py) * camera->tanHalfY));
                                sums[pixel] += primaryRadiance(tracer, rays, camera->eye, dir, rng);
                            }
                        }
                });
            sppDone += roundSpp;
            sppRounds.finished(uint64_t(roundSpp), elapsed(roundStart), elapsed(start));
            report("image", double(sppDone) / double(options.spp));
            if (sppDone < options.spp && overBudget()) {
                result.budgetExhausted = true;
                break;
            }
        }
        result.imageWidth = width;
        result.imageHeight = height;
        result.imageSpp = sppDone;
        result.image.resize(pixels * 3);
        for (size_t i = 0; i < pixels; ++i)
            for (int c = 0; c < 3; ++c)
                result.image[3 * i + size_t(c)] = float(sums[i][c] / sppDone);
    });
    return result;
}

LightmapReferenceResult runLightmapReference(const Scene& scene,
                                             const io::LightmapOptions& lightmaps,
                                             const LightmapReferenceOptions& options,
                                             const ProgressCallback& progress) {
    if (options.samplesPerTexel < 2)
        throw Error("reference: samples per texel = " + std::to_string(options.samplesPerTexel) +
                    " is below 2 (a standard error needs two samples)");
    if (options.threads < 0)
        throw Error("reference: threads = " + std::to_string(options.threads) + " is negative");
    lightmaps.validate();
    validateLights(scene);
    const Geometry geometry = buildGeometry(scene);
    auto report = [&](double fraction) {
        if (progress && !progress("reference lightmaps", fraction)) throw Cancelled();
    };

    // Texel sample points, and the reference triangle each is traced on (centred
    // coordinates): the triangle of the sampled face nearest to the point (the point lies
    // on one of them, up to rounding), or for an object with levels the nearest of the
    // finest-level triangles below the sampled root face.
    struct Task {
        uint32_t lightmap = 0;
        uint32_t texel = 0;
        uint32_t triangle = 0;
        Vec3 point;
    };
    LightmapReferenceResult result;
    std::vector<Task> tasks;
    // The atlas gives every object its texels at the atlas's density (lowered where it did
    // not fit a page), the per-object layout its own.
    std::optional<io::AtlasLayout> atlas;
    if (lightmaps.layout == io::LightmapLayout::Atlas) atlas = io::layoutAtlas(scene, lightmaps);
    for (uint32_t o = 0; o < scene.objects.size(); ++o) {
        const Object& object = scene.objects[o];
        if (object.faces.empty()) continue;
        if (atlas && atlas->objects[o].page < 0) continue;
        const io::LightmapTexels texels = atlas ? io::lightmapTexels(scene, o, atlas->objects[o].uvs)
                                                : io::lightmapTexels(scene, o, lightmaps);
        ReferenceLightmap lm;
        lm.object = o;
        lm.width = texels.width;
        lm.height = texels.height;
        const size_t count = size_t(texels.width) * size_t(texels.height);
        lm.radiance.assign(count * 3, 0.0f);
        lm.stdError.assign(count * 3, 0.0f);
        lm.area = texels.area;
        lm.finestLevel = !object.levels.empty();
        lm.emitter = scene.materials.at(object.material).isEmitter();
        // Root face -> the surface faces (of surfaceFaces) that refine it.
        std::vector<std::vector<uint32_t>> surfaceOfRoot(object.faces.size());
        const std::vector<Face>& surface = surfaceFaces(object);
        for (uint32_t f = 0; f < surface.size(); ++f) {
            uint32_t root = f;
            for (size_t level = object.levels.size(); level-- > 0;)
                root = object.levels[level].parent[root];
            surfaceOfRoot.at(root).push_back(f);
        }
        const std::vector<uint32_t>& begin = geometry.faceTriangleBegin[o];
        for (uint32_t i = 0; i < count; ++i) {
            const uint32_t face = texels.face[i];
            if (face == io::LightmapTexels::kNoFace) continue;
            const Vec3 p = texels.point[i] - geometry.centre;
            double best = std::numeric_limits<double>::infinity();
            Task task{uint32_t(result.lightmaps.size()), i, 0, p};
            for (uint32_t f : surfaceOfRoot[face])
                for (uint32_t t = begin[f]; t < begin[f + 1]; ++t) {
                    const Vec3 q = closestPointOnTriangle(geometry.triangles[t], p);
                    const double d = lengthSquared(q - p);
                    if (d < best) {
                        best = d;
                        task.triangle = t;
                        task.point = q;
                    }
                }
            if (!(best < std::numeric_limits<double>::infinity())) continue;  // no area
            tasks.push_back(task);
            ++lm.texels;
        }
        result.texels += lm.texels;
        result.lightmaps.push_back(std::move(lm));
    }

    tbb::task_arena arena(options.threads > 0 ? options.threads : tbb::task_arena::automatic);
    arena.execute([&] {
        const RayScene rays(geometry);
        const Tracer tracer(scene, geometry, rays, scene.lights);
        // Every texel's estimate depends on its own stream only, so the texels run in any
        // order; they go in slices of a sixty-fourth for progress and cancellation.
        const size_t slice = std::max<size_t>(1, (tasks.size() + 63) / 64);
        report(0);
        for (size_t first = 0; first < tasks.size(); first += slice) {
            const size_t last = std::min(tasks.size(), first + slice);
            tbb::parallel_for(
                tbb::blocked_range<size_t>(first, last, 16),
                [&](const tbb::blocked_range<size_t>& range) {
                    for (size_t k = range.begin(); k != range.end(); ++k) {
                        const Task& task = tasks[k];
                        ReferenceLightmap& lm = result.lightmaps[task.lightmap];
                        Moments m;
                        for (uint64_t s = 0; s < options.samplesPerTexel; ++s) {
                            Rng rng(
                                streamKey(options.seed, kDomainTexel, lm.object, task.texel, s));
                            m.add(exitanceAtPoint(tracer, task.triangle, task.point, rng));
                        }
                        const double n = double(m.count);
                        for (int c = 0; c < 3; ++c) {
                            const size_t at = size_t(task.texel) * 3 + size_t(c);
                            lm.radiance[at] = float(m.mean[c] * kInvPi);
                            lm.stdError[at] =
                                float(std::sqrt(std::max(0.0, m.m2[c]) / (n - 1) / n) * kInvPi);
                        }
                    }
                });
            report(double(last) / double(tasks.size()));
        }
    });

    auto ratio = [](double noise, double signal) {
        return signal > 0 ? std::sqrt(noise / signal) : 0.0;
    };
    double noise = 0, signal = 0, noiseOthers = 0, signalOthers = 0;
    for (ReferenceLightmap& lm : result.lightmaps) {
        double n = 0, s = 0;
        for (size_t i = 0; i < lm.area.size(); ++i)
            for (int c = 0; c < 3; ++c) {
                const double b = lm.radiance[3 * i + size_t(c)];
                const double se = lm.stdError[3 * i + size_t(c)];
                n += double(lm.area[i]) * se * se;
                s += double(lm.area[i]) * b * b;
            }
        lm.noiseRelativeRms = ratio(n, s);
        noise += n;
        signal += s;
        if (!lm.emitter) {
            noiseOthers += n;
            signalOthers += s;
        }
    }
    result.noiseRelativeRms = ratio(noise, signal);
    result.noiseRelativeRmsAllButEmitters = ratio(noiseOthers, signalOthers);
    return result;
}

}  // namespace dirclust::validate
