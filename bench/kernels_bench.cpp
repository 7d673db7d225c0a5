// Google Benchmark kernels of the solver: SH evaluation, cluster P(ω) and I(ω),
// link evaluation by kind, push–pull per element, and the ray-throughput ceiling of Embree 3
// against the solver's own Visibility on the same segments.
//
// Every rate is reported as items/s (SetItemsProcessed): directions, evaluations, links,
// elements or rays per second, single-threaded unless the name says `threads:N`.
// Fixtures are built once, on first use, from examples/cubes/scene.json (5884 polygons);
// DIRCLUST_BENCH_SCENE=path overrides the scene.
//
// The solver's internals are driven through detail::Impl (solver_impl.h); buildImpl() runs
// the solver's own build and refinement schedule.
#include <benchmark/benchmark.h>
#include <embree3/rtcore.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "dirclust/io/scene_io.h"
#include "dirclust/light.h"
#include "dirclust/sh.h"
#include "dirclust/solver.h"
#include "dirclust/visibility.h"
#include "refine/schedule.h"
#include "solver_impl.h"

namespace {

using namespace dirclust;
using namespace dirclust::detail;

/// A uniformly random direction from the solver's generator (the same ones in every run).
Vec3 randomDirection(Rng& rng) {
    const double z = 1 - 2 * rng.uniform(), phi = 2 * kPi * rng.uniform();
    const double r = std::sqrt(std::max(0.0, 1 - z * z));
    return {r * std::cos(phi), r * std::sin(phi), z};
}

const std::vector<Vec3>& randomDirections() {
    static const std::vector<Vec3> directions = [] {
        Rng rng(12345);
        std::vector<Vec3> d(4096);
        for (Vec3& w : d) w = randomDirection(rng);
        return d;
    }();
    return directions;
}

const Scene& benchScene() {
    static const Scene scene = [] {
        const char* override = std::getenv("DIRCLUST_BENCH_SCENE");
        return io::loadScene(override && *override ? std::string(override)
                                                   : std::string(DIRCLUST_SOURCE_DIR) + "/examples/cubes/scene.json");
    }();
    return scene;
}

/// The scene's own solver settings, as `dirclust solve` applies them, with the cluster SH
/// order given (-1: the scene's).
SolverOptions sceneOptions(const Scene& scene, int shOrder) {
    SolverOptions opt;
    applySceneSettings(scene.solver, opt);
    if (shOrder >= 0) opt.shOrder = shOrder;
    opt.validate();
    return opt;
}

/// Solver::solve up to a refined, swept state: Impl::build (frame, elements, clusters and
/// their SH pools, emitted power, Embree, closure probes, cluster intensities), then with
/// `refine` the solver's refinement schedule (refine/schedule.h) with four gather–push–pull
/// sweeps after every pass (no extrapolation, no convergence test).
std::unique_ptr<Impl> buildImpl(const Scene& scene, const SolverOptions& options, bool refine) {
    auto impl = std::make_unique<Impl>(scene, options);
    Impl& d = *impl;
    d.start = 0;  // the schedule checks elapsed() only against a deadline, and none is given
    d.build();
    if (!refine) return impl;
    d.refinement.initialLinks(d.links);
    runRefinementSchedule(d, 0, [&](const SchedulePass&) {
        for (int sweep = 0; sweep < 4; ++sweep) {
            d.sweeps.gather(false);
            d.sweeps.pushPull(false);
        }
        return true;
    });
    return impl;
}

/// Built hierarchy (no links) at a cluster SH order; built once per order.
Impl& builtImpl(int shOrder) {
    static std::map<int, std::unique_ptr<Impl>> cache;
    auto& slot = cache[shOrder];
    if (!slot) slot = buildImpl(benchScene(), sceneOptions(benchScene(), shOrder), false);
    return *slot;
}

/// Refined and swept at the scene's settings; built once.
Impl& refinedImpl() {
    static std::unique_ptr<Impl> impl = buildImpl(benchScene(), sceneOptions(benchScene(), -1), true);
    return *impl;
}

// ---------------------------------------------------------------- SH basis evaluation

template <typename Real>
void BM_ShEvaluate(benchmark::State& state) {
    const int order = int(state.range(0));
    const std::vector<Vec3>& directions = randomDirections();
    std::vector<Real> y(size_t(shCount(order)));
    size_t i = 0;
    for (auto _ : state) {
        shEvaluate(order, directions[i++ & 4095], y.data());
        benchmark::DoNotOptimize(y.data());
        benchmark::ClobberMemory();
    }
    state.SetItemsProcessed(int64_t(state.iterations()));
    state.counters["coefficients"] = double(shCount(order));
}
BENCHMARK_TEMPLATE(BM_ShEvaluate, double)->ArgName("order")->Arg(2)->Arg(4)->Arg(8)->Arg(16);
BENCHMARK_TEMPLATE(BM_ShEvaluate, float)->ArgName("order")->Arg(2)->Arg(4)->Arg(8)->Arg(16);

/// Adding a tangent-sphere function max(0, n·ω) to an SH vector (a diffuse element's
/// contribution to its cluster's P(ω) and I(ω)).
void BM_ShAddTangentSphere(benchmark::State& state) {
    const int order = int(state.range(0));
    const std::vector<Vec3>& directions = randomDirections();
    std::vector<double> coefficients(size_t(shCount(order)), 0.0);
    size_t i = 0;
    for (auto _ : state) {
        shAddTangentSphere(order, directions[i++ & 4095], 0.5, coefficients.data());
        benchmark::DoNotOptimize(coefficients.data());
        benchmark::ClobberMemory();
    }
    state.SetItemsProcessed(int64_t(state.iterations()));
}
BENCHMARK(BM_ShAddTangentSphere)->ArgName("order")->Arg(2)->Arg(4)->Arg(8)->Arg(16);

// ---------------------------------------------------------------- cluster P(ω), I(ω)

/// Hierarchy::projectedArea and Hierarchy::intensity on every cluster of the scene in turn,
/// at random directions; items = evaluations.
void BM_ClusterProjectedArea(benchmark::State& state) {
    Impl& d = builtImpl(int(state.range(0)));
    const std::vector<Vec3>& directions = randomDirections();
    const uint32_t clusterCount = uint32_t(d.h.clusters.size());
    uint32_t c = 0;
    size_t i = 0;
    for (auto _ : state) {
        benchmark::DoNotOptimize(d.h.projectedArea(makeRef(NodeKind::Cluster, c), directions[i++ & 4095]));
        if (++c == clusterCount) c = 0;
    }
    state.SetItemsProcessed(int64_t(state.iterations()));
    state.counters["clusters"] = double(clusterCount);
}
BENCHMARK(BM_ClusterProjectedArea)->ArgName("order")->Arg(2)->Arg(4)->Arg(8)->Arg(16);

void BM_ClusterIntensity(benchmark::State& state) {
    Impl& d = builtImpl(int(state.range(0)));
    const bool unit = state.range(1) != 0;
    const std::vector<Vec3>& directions = randomDirections();
    const uint32_t clusterCount = uint32_t(d.h.clusters.size());
    uint32_t c = 0;
    size_t i = 0;
    for (auto _ : state) {
        benchmark::DoNotOptimize(d.h.intensity(makeRef(NodeKind::Cluster, c), directions[i++ & 4095], unit));
        if (++c == clusterCount) c = 0;
    }
    state.SetItemsProcessed(int64_t(state.iterations()));
}
BENCHMARK(BM_ClusterIntensity)->ArgNames({"order", "unit"})->ArgsProduct({{2, 4, 8, 16}, {0}});

// ---------------------------------------------------------------- link evaluation

enum LinkClass : int { AllLinks = 0, ExactLinks, ClusterLinks, LightLinks, ElementIntensityLinks };

const char* linkClassName(int k) {
    switch (k) {
        case AllLinks: return "all";
        case ExactLinks: return "exact element-element";
        case ClusterLinks: return "cluster (either end)";
        case LightLinks: return "from a point light";
        case ElementIntensityLinks: return "element-element intensity (glossy)";
    }
    return "?";
}

bool inClass(const Link& l, int k) {
    const bool light = refKind(l.source) == NodeKind::Light;
    const bool cluster = refKind(l.source) == NodeKind::Cluster || refKind(l.receiver) == NodeKind::Cluster;
    switch (k) {
        case AllLinks: return true;
        case ExactLinks: return l.kind == LinkKind::Exact;
        case ClusterLinks: return !light && cluster;
        case LightLinks: return light;
        case ElementIntensityLinks: return !light && !cluster && l.kind == LinkKind::Intensity;
    }
    return false;
}

/// LinkEvaluator::evaluate (form factor or kernel at jittered sample pairs, and their visibility
/// rays) on links of the refined scene, one link per iteration; items = links. At most 20000
/// links per class, spread evenly over the class.
void BM_EvaluateLink(benchmark::State& state) {
    Impl& d = refinedImpl();
    const int linkClass = int(state.range(0));
    std::vector<Link> all;
    for (const Link& l : d.links)
        if (l.source != l.receiver && inClass(l, linkClass)) all.push_back(l);
    if (all.empty()) {
        state.SkipWithError((std::string("the scene has no links ") + linkClassName(linkClass)).c_str());
        return;
    }
    std::vector<Link> pool;
    const size_t stride = std::max<size_t>(1, all.size() / 20000);
    for (size_t k = 0; k < all.size(); k += stride) pool.push_back(all[k]);
    const uint64_t rays0 = d.visibility->raysCast();
    size_t i = 0;
    for (auto _ : state) {
        Link link = pool[i];
        link.evaluated = Link::Evaluated::No;
        d.evaluator().evaluate(link);
        benchmark::DoNotOptimize(link.transfer);
        if (++i == pool.size()) i = 0;
    }
    state.SetItemsProcessed(int64_t(state.iterations()));
    state.SetLabel(linkClassName(linkClass));
    state.counters["links_in_class"] = double(all.size());
    state.counters["rays_per_link"] = state.iterations() > 0 ? double(d.visibility->raysCast() - rays0) / double(state.iterations()) : 0;
    state.counters["rays_per_second"] = benchmark::Counter(double(d.visibility->raysCast() - rays0), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_EvaluateLink)
    ->ArgName("kind")
    ->Arg(AllLinks)
    ->Arg(ExactLinks)
    ->Arg(ClusterLinks)
    ->Arg(LightLinks)
    ->Arg(ElementIntensityLinks);

// ---------------------------------------------------------------- push–pull

/// One Sweeps::pushPull sweep (push to the leaves, leaf radiosity, pull through elements and
/// clusters) on the refined scene; items = leaf elements. `threads:0` = all hardware threads.
/// Rates use wall-clock time here (the sweep is a TBB loop), CPU time everywhere else.
void BM_PushPull(benchmark::State& state) {
    Impl& d = refinedImpl();
    const int threads = int(state.range(0));
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism,
                              threads > 0 ? size_t(threads) : size_t(std::max(1u, std::thread::hardware_concurrency())));
    for (auto _ : state) {
        d.sweeps.pushPull(false);
        benchmark::ClobberMemory();
    }
    state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(d.h.leaves.size()));
    state.counters["leaves"] = double(d.h.leaves.size());
    state.counters["elements"] = double(d.h.elements.size());
    state.counters["links"] = double(d.links.size());
}
BENCHMARK(BM_PushPull)->ArgName("threads")->Arg(1)->Arg(0)->UseRealTime()->Unit(benchmark::kMillisecond);

// ---------------------------------------------------------------- ray ceiling

/// The scene's triangles in the normalised frame the solver traces in (as Visibility maps
/// them: (p − origin)/scale with origin and scale the bounds' corner and diagonal), and
/// incoherent random segments between area-sampled points on two different triangles.
struct RayFixture {
    Vec3 origin;
    double scale = 1;
    std::vector<float> vertices;      // xyz
    std::vector<uint32_t> triangles;  // 3 per triangle
    std::vector<Segment> segments;
};

const RayFixture& rayFixture() {
    static const RayFixture fixture = [] {
        const Scene& scene = benchScene();
        RayFixture f;
        // The solver's own normalised frame (Hierarchy::toLocal).
        const Impl& frame = builtImpl(2);
        f.origin = frame.h.worldOrigin;
        f.scale = frame.h.worldScale;
        for (const Object& o : scene.objects) {
            const uint32_t base = uint32_t(f.vertices.size() / 3);
            for (const Vec3& p : o.positions) {
                const Vec3 q = (p - f.origin) / f.scale;
                f.vertices.insert(f.vertices.end(), {float(q.x), float(q.y), float(q.z)});
            }
            for (const Face& face : o.levels.empty() ? o.faces : o.levels.back().faces) {
                f.triangles.insert(f.triangles.end(), {base + face.v[0], base + face.v[1], base + face.v[2]});
                if (face.count == 4) f.triangles.insert(f.triangles.end(), {base + face.v[0], base + face.v[2], base + face.v[3]});
            }
        }
        auto vertex = [&](uint32_t i) { return Vec3{f.vertices[3 * i], f.vertices[3 * i + 1], f.vertices[3 * i + 2]}; };
        const size_t triangleCount = f.triangles.size() / 3;
        std::vector<double> areaPrefix(triangleCount + 1, 0.0);
        for (size_t t = 0; t < triangleCount; ++t) {
            const Vec3 a = vertex(f.triangles[3 * t]), b = vertex(f.triangles[3 * t + 1]), c = vertex(f.triangles[3 * t + 2]);
            areaPrefix[t + 1] = areaPrefix[t] + 0.5 * length(cross(b - a, c - a));
        }
        Rng rng(777);
        auto samplePoint = [&](size_t& triangle) {
            const double u = rng.uniform() * areaPrefix.back();
            triangle = size_t(std::upper_bound(areaPrefix.begin(), areaPrefix.end(), u) - areaPrefix.begin()) - 1;
            triangle = std::min(triangle, triangleCount - 1);
            const double s = std::sqrt(rng.uniform()), v = rng.uniform();
            const Vec3 a = vertex(f.triangles[3 * triangle]), b = vertex(f.triangles[3 * triangle + 1]),
                       c = vertex(f.triangles[3 * triangle + 2]);
            return a * (1 - s) + b * (s * (1 - v)) + c * (s * v);
        };
        constexpr size_t kSegments = 1 << 16;
        f.segments.reserve(kSegments);
        while (f.segments.size() < kSegments) {
            size_t ta = 0, tb = 0;
            const Vec3 a = samplePoint(ta), b = samplePoint(tb);
            if (ta == tb) continue;
            Segment s;
            s.origin = a;
            s.direction = b - a;
            // The solver's offsets (links/evaluate.cpp): relative to the segment and the scene.
            const double len = length(s.direction);
            const double eps = std::min(1e-4, 1e-6 / std::max(len, 1e-300));
            s.tNear = float(eps);
            s.tFar = float(1 - eps);
            f.segments.push_back(s);
        }
        return f;
    }();
    return fixture;
}

/// An Embree 3 device and scene over the fixture's triangles (one geometry), built with the
/// given scene flags and build quality, single-threaded.
struct EmbreeScene {
    RTCDevice device = nullptr;
    RTCScene scene = nullptr;
    EmbreeScene(RTCSceneFlags flags, RTCBuildQuality quality) {
        const RayFixture& f = rayFixture();
        device = rtcNewDevice("threads=1");
        if (!device) throw std::runtime_error("Embree: cannot create a device");
        scene = rtcNewScene(device);
        rtcSetSceneFlags(scene, flags);
        rtcSetSceneBuildQuality(scene, quality);
        RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
        float* vb = static_cast<float*>(
            rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), f.vertices.size() / 3));
        std::copy(f.vertices.begin(), f.vertices.end(), vb);
        uint32_t* ib = static_cast<uint32_t*>(
            rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(uint32_t), f.triangles.size() / 3));
        std::copy(f.triangles.begin(), f.triangles.end(), ib);
        rtcSetGeometryBuildQuality(g, quality);
        rtcCommitGeometry(g);
        rtcAttachGeometry(scene, g);
        rtcReleaseGeometry(g);
        rtcCommitScene(scene);
        if (rtcGetDeviceError(device) != RTC_ERROR_NONE) throw std::runtime_error("Embree: scene build failed");
    }
    ~EmbreeScene() {
        if (scene) rtcReleaseScene(scene);
        if (device) rtcReleaseDevice(device);
    }
    EmbreeScene(const EmbreeScene&) = delete;
    EmbreeScene& operator=(const EmbreeScene&) = delete;
};

RTCSceneFlags sceneFlags(int64_t robust) { return robust ? RTC_SCENE_FLAG_ROBUST : RTC_SCENE_FLAG_NONE; }
RTCBuildQuality buildQuality(int64_t high) { return high ? RTC_BUILD_QUALITY_HIGH : RTC_BUILD_QUALITY_MEDIUM; }

const EmbreeScene& embreeScene(int64_t robust, int64_t high) {
    static std::map<int64_t, std::unique_ptr<EmbreeScene>> cache;
    auto& slot = cache[robust * 2 + high];
    if (!slot) slot = std::make_unique<EmbreeScene>(sceneFlags(robust), buildQuality(high));
    return *slot;
}

std::string embreeLabel(int64_t robust, int64_t high) {
    return std::string(robust ? "ROBUST" : "NONE") + (high ? " HIGH" : " MEDIUM");
}

/// Scene build time (BVH over the fixture's triangles), single-threaded device.
void BM_EmbreeBuild(benchmark::State& state) {
    const RayFixture& f = rayFixture();
    for (auto _ : state) {
        EmbreeScene scene(sceneFlags(state.range(0)), buildQuality(state.range(1)));
        benchmark::DoNotOptimize(scene.scene);
    }
    state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(f.triangles.size() / 3));
    state.SetLabel(embreeLabel(state.range(0), state.range(1)) + ", items = triangles (incl. device creation)");
}
BENCHMARK(BM_EmbreeBuild)->ArgNames({"robust", "high"})->ArgsProduct({{0, 1}, {0, 1}})->Unit(benchmark::kMillisecond);

template <int N>
struct RayPacket;
template <>
struct RayPacket<4> {
    using Type = RTCRay4;
    static void occluded(const int* valid, RTCScene s, RTCIntersectContext* c, Type* r) { rtcOccluded4(valid, s, c, r); }
};
template <>
struct RayPacket<8> {
    using Type = RTCRay8;
    static void occluded(const int* valid, RTCScene s, RTCIntersectContext* c, Type* r) { rtcOccluded8(valid, s, c, r); }
};
template <>
struct RayPacket<16> {
    using Type = RTCRay16;
    static void occluded(const int* valid, RTCScene s, RTCIntersectContext* c, Type* r) { rtcOccluded16(valid, s, c, r); }
};

/// rtcOccluded1 / rtcOccluded4/8/16 over the fixture's segments (float conversion included,
/// as Visibility does it), incoherent context; items = rays.
template <int N>
void BM_EmbreeOccluded(benchmark::State& state) {
    const RayFixture& f = rayFixture();
    const EmbreeScene& es = embreeScene(state.range(0), state.range(1));
    const size_t count = f.segments.size();
    std::vector<uint8_t> blocked(count);
    for (auto _ : state) {
        RTCIntersectContext context;
        rtcInitIntersectContext(&context);
        context.flags = RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
        if constexpr (N == 1) {
            for (size_t i = 0; i < count; ++i) {
                const Segment& s = f.segments[i];
                RTCRay r;
                r.org_x = float(s.origin.x); r.org_y = float(s.origin.y); r.org_z = float(s.origin.z);
                r.dir_x = float(s.direction.x); r.dir_y = float(s.direction.y); r.dir_z = float(s.direction.z);
                r.tnear = s.tNear; r.tfar = s.tFar; r.time = 0; r.mask = 0xFFFFFFFFu; r.id = 0; r.flags = 0;
                rtcOccluded1(es.scene, &context, &r);
                blocked[i] = r.tfar < 0;
            }
        } else {
            using Ray = typename RayPacket<N>::Type;
            for (size_t i = 0; i < count; i += N) {  // count is a multiple of 16
                alignas(64) Ray r;
                alignas(64) int valid[N];
                for (int k = 0; k < N; ++k) {
                    const Segment& s = f.segments[i + size_t(k)];
                    valid[k] = -1;
                    r.org_x[k] = float(s.origin.x); r.org_y[k] = float(s.origin.y); r.org_z[k] = float(s.origin.z);
                    r.dir_x[k] = float(s.direction.x); r.dir_y[k] = float(s.direction.y); r.dir_z[k] = float(s.direction.z);
                    r.tnear[k] = s.tNear; r.tfar[k] = s.tFar;
                    r.time[k] = 0; r.mask[k] = 0xFFFFFFFFu; r.id[k] = 0; r.flags[k] = 0;
                }
                RayPacket<N>::occluded(valid, es.scene, &context, &r);
                for (int k = 0; k < N; ++k) blocked[i + size_t(k)] = r.tfar[k] < 0;
            }
        }
        benchmark::DoNotOptimize(blocked.data());
    }
    state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(count));
    state.SetLabel(embreeLabel(state.range(0), state.range(1)));
    size_t b = 0;
    for (uint8_t v : blocked) b += v;
    state.counters["blocked_fraction"] = double(b) / double(count);
}
BENCHMARK_TEMPLATE(BM_EmbreeOccluded, 1)->ArgNames({"robust", "high"})->ArgsProduct({{0, 1}, {0, 1}})->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_EmbreeOccluded, 4)->ArgNames({"robust", "high"})->ArgsProduct({{0, 1}, {0, 1}})->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_EmbreeOccluded, 8)->ArgNames({"robust", "high"})->ArgsProduct({{0, 1}, {0, 1}})->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_EmbreeOccluded, 16)->ArgNames({"robust", "high"})->ArgsProduct({{0, 1}, {0, 1}})->Unit(benchmark::kMillisecond);

/// The solver's Visibility::occluded on the same segments, in calls of `batch` segments:
/// LinkEvaluator::evaluate passes rays × (1 or 4) segments per call (4 or 16 by default), and
/// Visibility sends full groups of 16 through rtcOccluded16, the rest one by one.
void BM_VisibilityOccluded(benchmark::State& state) {
    const RayFixture& f = rayFixture();
    static const Visibility visibility(benchScene(), f.origin, f.scale);
    const size_t batch = size_t(state.range(0));
    const size_t count = f.segments.size() / batch * batch;
    std::vector<uint8_t> blocked(count);
    for (auto _ : state) {
        for (size_t i = 0; i < count; i += batch) visibility.occluded(&f.segments[i], batch, &blocked[i]);
        benchmark::DoNotOptimize(blocked.data());
    }
    state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(count));
    state.SetLabel("dirclust::Visibility (NONE MEDIUM, all threads for the build)");
    size_t b = 0;
    for (uint8_t v : blocked) b += v;
    state.counters["blocked_fraction"] = double(b) / double(count);
}
BENCHMARK(BM_VisibilityOccluded)->ArgName("batch")->Arg(1)->Arg(4)->Arg(16)->Arg(64)->Unit(benchmark::kMillisecond);

}  // namespace
