// Internal data of the solver: the element trees, the cluster tree, links, and the SH pools.
// Indices, not pointers; SH coefficients in contiguous arrays.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <vector>

#include "dirclust/glossy.h"
#include "dirclust/solver.h"
#include "dirclust/visibility.h"
#include "large_buffer.h"

namespace dirclust::detail {

/// The solver's large arrays (huge pages: large_buffer.h).
template <class T>
using LargeVector = std::vector<T, LargeBufferAllocator<T>>;

/// A node reference: 2 kind bits and a 30-bit index.
using NodeRef = uint32_t;
enum class NodeKind : uint32_t { Element = 0, Cluster = 1, Light = 2 };
constexpr uint32_t kNone = 0xFFFFFFFFu;
inline NodeRef makeRef(NodeKind kind, uint32_t index) { return (uint32_t(kind) << 30) | index; }
inline NodeKind refKind(NodeRef r) { return NodeKind(r >> 30); }
inline uint32_t refIndex(NodeRef r) { return r & 0x3FFFFFFFu; }

/// SplitMix64: a counter-based generator, so each link's (and each probe set's) random
/// numbers depend only on its identity and the seed, not on thread scheduling.
struct Rng {
    uint64_t state;
    explicit Rng(uint64_t seed) : state(seed) {}
    uint64_t next() {
        uint64_t z = (state += 0x9E3779B97F4A7C15ull);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        return z ^ (z >> 31);
    }
    double uniform() { return double(next() >> 11) * (1.0 / 9007199254740992.0); }
    /// An integer in [0, n): the high half of (next()'s top 32 bits)·n (Lemire), without the
    /// 64-bit division of next() % n, which the per-link shuffles spent ~40 cycles a draw
    /// on. Bias below n/2^32 (1e-6 for the shuffles' n <= 4096).
    uint32_t below(uint32_t n) { return uint32_t(((next() >> 32) * uint64_t(n)) >> 32); }
};

struct Element {
    // What the sweeps read and write for every element (the first 224 bytes: they are
    // memory-bound on this array), then what refinement, sampling and output use.
    Rgb radiosity;      ///< B
    double area = 0;
    Vec3 normal;
    int32_t glossy = -1;  ///< slot in the glossy arrays (Phong material), or -1 (diffuse)
    uint32_t parent = kNone, firstChild = kNone;
    uint8_t count = 3, childCount = 0, depth = 0;
    bool back = false;  ///< back side of a two-sided face
    float closure = 1;       ///< normalisation factor of the approximate (non-exact) surface part
    float closureExact = 1;  ///< and of the exact part (1 unless the approximate part is absent)
    uint32_t cluster = kNone;  ///< leaf cluster holding this element's root
    Rgb gatheredExact;   ///< irradiance gathered this sweep through exact element links
    Rgb gatheredSurface, gatheredLight;  ///< through the other links from surfaces / point lights
    Rgb irradiance;     ///< total irradiance after push (leaves)
    Rgb rho, emitted;   ///< reflectance, emitted radiosity Be = π Le
    std::array<Vec3, 4> corners{};
    std::array<Vec2, 4> param{};
    Vec3 center;
    double radius = 0;
    uint32_t object = 0, face = 0, material = 0;
    uint32_t level = 0, levelFace = 0;  ///< explicit hierarchy position (subdivision surfaces)
    bool closed = false;
    /// A coarse element of an explicit hierarchy (subdivision surface) stands for its finest
    /// descendants, fineBegin..fineEnd in Impl::fineSurfaces[object]: area, normal and
    /// centre above are theirs (total, area-weighted), and its sample points lie on them.
    /// kNone for every other element (flat faces, finest levels).
    uint32_t fineBegin = kNone, fineEnd = kNone;
};

/// A sampled point on an element's surface: its normal there, and the finest face it lies
/// on (index into the object's FineSurface, kNone for a flat element).
struct SurfaceSample {
    Vec3 point, normal;
    uint32_t fine = kNone;
};

/// The finest faces of one explicit-hierarchy object in depth-first order of its element
/// tree, so that every face of every level covers one contiguous range of them.
struct FineSurface {
    std::vector<uint32_t> face;      ///< index into Object::levels.back().faces
    std::vector<double> areaPrefix;  ///< local-frame areas, size + 1
    /// Per level k (0 = Object::faces, k = Object::levels[k-1]): range of each face.
    std::vector<std::vector<uint32_t>> begin, end;
    double area(uint32_t i) const { return areaPrefix[i + 1] - areaPrefix[i]; }
};

/// Geometry of one finest face (local frame), computed when needed.
struct FineFace {
    std::array<Vec3, 4> corners{};
    Vec3 normal, center;
    uint8_t count = 3;
};

struct Cluster {
    Vec3 lo, hi, center;
    double radius = 0, volume = 0, area = 0;
    double rhoMax = 0;
    uint32_t parent = kNone;
    uint32_t firstChild = 0, childCount = 0;  ///< into Impl::clusterChildren
    uint32_t rootBegin = 0, rootEnd = 0;      ///< range of Impl::rootOrder
    uint8_t depth = 0;
};

enum class LinkKind : uint8_t { Exact, Intensity };

struct Link {
    NodeRef source = 0, receiver = 0;
    float transfer = 0;          ///< Exact: form factor F (E = F·B); Intensity: G (E⊥ = I·G)
    std::array<float, 3> direction{};  ///< unit, source → receiver
    float spread = 0;            ///< relative spread of the kernel over sample pairs
    /// What the refinement oracle uses in place of `transfer`, independent of the samples
    /// that estimated it (deciding on a link's own noisy estimate keeps the links that
    /// drew low and replaces the ones that drew high, a bias towards dark): the unoccluded
    /// kernel over other sample points, times the visible fraction of the parent link.
    float oracle = 0;
    LinkKind kind = LinkKind::Intensity;
    /// Not yet, or with the source's radiosity still zero (a cluster source's visible
    /// fraction is weighted by its members' radiosity: evaluated again once there is some),
    /// or for good.
    enum class Evaluated : uint8_t { No, WithoutWeights, Yes };
    Evaluated evaluated = Evaluated::No;
    bool boosted = false;  ///< refined from a partially visible link: more rays
    /// Relative spread (max − min)/(max + min) of the oracle's kernel samples, in 1/255:
    /// how much the transfer varies across the link's ends.
    uint8_t oracleSpread = 0;
    /// Visible fraction in 1/255: before evaluation what the parent passed down
    /// (Impl::childVisible; 255 for the first links), after it the link's own.
    uint8_t visible = 255;
    /// The visible fraction the link was created with (its `visible` before evaluation), in
    /// 1/255: the prior its own rays update for its children (Impl::childVisible).
    uint8_t inheritedVisible = 255;
    bool partial() const { return visible > 0 && visible < 255; }  ///< neither fully visible nor blocked
};

struct Impl {
    const Scene& scene;
    SolverOptions options;
    SolverStats stats;
    std::unique_ptr<Visibility> visibility;

    LargeVector<Element> elements;
    std::vector<uint32_t> roots;      ///< root element indices in object/face order
    std::vector<uint32_t> rootOrder;  ///< root element indices in cluster-tree order
    std::vector<double> rootAreaPrefix;  ///< prefix sums of area over rootOrder
    std::vector<uint32_t> rootGuide;     ///< guide table into rootAreaPrefix (sampledRoot)
    std::vector<Cluster> clusters;
    std::vector<NodeRef> clusterChildren;
    std::vector<Light> lights;
    std::vector<double> lightPower;

    int clusterOrder = 0;      ///< SH order of cluster distributions
    std::vector<double> clusterProjectedArea;  ///< shCount(clusterOrder) per cluster
    std::vector<double> clusterIntensity;      ///< 3 × shCount per cluster (channel-major)
    std::vector<double> clusterImax;           ///< 3 per cluster: bound on I
    std::vector<double> clusterStored;         ///< StoredIncoming: 3 × shCount per cluster (surface)
    std::vector<double> clusterStoredLight;    ///< StoredIncoming: from point lights
    std::vector<double> clusterTangent;        ///< Â_l w_l per band
    double clusterRinging = 0;  ///< most negative truncated clamped cosine / its peak (≥ 0)

    // Glossy elements (DESIGN 2.7): per glossy material a BRDF transfer; per glossy element
    // (slot) the incident distribution D (surface and point-light parts, order of the
    // material) and the outgoing intensity, in world SH, channel-major.
    struct GlossyMaterial {
        std::unique_ptr<GlossyTransfer> transfer;
        int order = 0;
    };
    std::vector<GlossyMaterial> glossyMaterials;  ///< per scene material; transfer null if diffuse
    std::vector<uint32_t> glossyElement;          ///< element of each slot
    std::vector<size_t> glossyOffset;             ///< start of each slot's 3 × shCount(order) values
    std::vector<int> glossyOrder;
    std::vector<uint32_t> glossyFrame;            ///< index into frames
    std::vector<double> glossyIncident, glossyIncidentLight, glossyOut;
    /// Per slot and channel: factor that makes the clamped distribution max(0, I) carry the
    /// same power as I (√(4π) I_00): clamping a ringing lobe would otherwise add energy.
    std::vector<std::array<double, 3>> glossyClampScale;
    std::vector<std::unique_ptr<ShQuadrature>> glossyQuadrature;  ///< per order
    void updateClampScale(uint32_t slot);
    std::vector<std::unique_ptr<ShFrame>> frames;
    int maxGlossyOrder = 0;
    /// Per-cluster order and offset of the intensity distribution: clusters with glossy
    /// content carry the order of that content, the others clusterOrder (DESIGN 2.10).
    std::vector<int> clusterIntensityOrder;
    std::vector<size_t> clusterIntensityOffset;
    uint32_t addGlossySlot(uint32_t element, uint32_t frameHint);
    void glossyOutgoing(uint32_t slot, const double* incidentSurface, const double* incidentLight, float closure);

    LargeVector<Link> links;
    /// A link buffer the refinement passes and the sort reuse, released after the last pass.
    LargeVector<Link> spareLinks;
    std::vector<uint8_t> waveAction;
    std::vector<uint32_t> waveSlot;
    std::vector<uint32_t> linkBegin;  ///< CSR over receivers after sortLinks()
    std::vector<NodeRef> receivers;   ///< receiver of each CSR row
    LargeVector<std::array<double, 3>> impulse;  ///< E⊥ per link (immediate push)
    std::vector<uint32_t> clusterLinkBegin;  ///< per cluster: its links in `links`
    uint32_t firstClusterLink = 0;           ///< links[firstClusterLink..] have cluster receivers
    /// Per cluster-receiver link (from firstClusterLink): direction, and 1 if from a light.
    LargeVector<std::array<float, 4>> pushDirection;
    std::vector<uint32_t> elementLinkBegin;
    std::vector<uint32_t> leaves;

    double totalArea = 0, sceneDiagonal = 0, minElementArea = 0;
    /// The solver works in a normalised frame, world = local·worldScale + worldOrigin, with
    /// the scene's bounds mapped to a unit diagonal: every decision, ray and tie then sees
    /// the same numbers whatever the scene's unit or scale (DESIGN 5, stability).
    Vec3 worldOrigin;
    double worldScale = 1;
    /// Local coordinates are snapped to a 2^-40 grid so that a scaled copy of a scene maps
    /// to bit-identical numbers (the division itself rounds differently per scale).
    Vec3 toLocal(const Vec3& p) const {
        const Vec3 q = (p - worldOrigin) / worldScale;
        constexpr double grid = 1099511627776.0;  // 2^40
        return {std::nearbyint(q.x * grid) / grid, std::nearbyint(q.y * grid) / grid, std::nearbyint(q.z * grid) / grid};
    }
    Vec3 toWorld(const Vec3& p) const { return p * worldScale + worldOrigin; }
    void chooseFrame();
    /// Frame, elements, clusters, emitted power, Embree, closure probes and the first
    /// cluster pull: everything before refinement (solver.cpp).
    void build();
    double emittedPower = 0;
    Rgb emittedTotal;  ///< emitted power per channel (surfaces and lights, local frame)
    double start = 0;

    Impl(const Scene& s, const SolverOptions& o) : scene(s), options(o) {}

    // hierarchy.cpp
    void buildElements();
    void buildClusters();
    bool canSubdivide(NodeRef r) const;
    void subdivideElement(uint32_t e);
    double radiusOf(NodeRef r) const;
    Vec3 centerOf(NodeRef r) const;
    double areaOf(NodeRef r) const;
    Vec3 samplePoint(NodeRef r, double u1, double u2, double u3) const;
    uint32_t sampledRoot(NodeRef cluster, double u) const;  ///< area-weighted root in a cluster
    /// A root in a cluster in proportion to its power A·ΣB (rootPowerPrefix).
    uint32_t sampledRootByPower(NodeRef cluster, double u) const;
    /// Whether any root in the cluster has radiosity (as of the last updateRootPower).
    bool radiates(NodeRef cluster) const;
    /// Prefix sums over rootOrder of A·(B_r + B_g + B_b) and their guide table: a cluster
    /// source's sample points are drawn by power. Updated at each refinement pass.
    void updateRootPower();
    std::vector<double> rootPowerPrefix;
    std::vector<uint32_t> rootPowerGuide;
    /// Prefix sums over rootOrder of w·max(0, ±n_axis) for the six signed axes (table
    /// 2·axis + (1 if negative)), w the root's area or power, with guide tables: the
    /// proposal from which a large cluster's roots are drawn by projected area toward a
    /// direction (root_sampler.h).
    struct AxisTables {
        std::array<std::vector<double>, 6> prefix;
        std::array<std::vector<uint32_t>, 6> guide;
        size_t bytes() const {
            size_t b = 0;
            for (int t = 0; t < 6; ++t) b += prefix[size_t(t)].capacity() * sizeof(double) + guide[size_t(t)].capacity() * sizeof(uint32_t);
            return b;
        }
    };
    AxisTables rootAxisArea, rootAxisPower;
    void buildAxisTables(AxisTables& tables, bool byPower);
    /// A point on element e (on its finest descendants, area-weighted by u3, for a coarse
    /// element of an explicit hierarchy; u3 is unused otherwise).
    SurfaceSample sampleElement(uint32_t e, double u1, double u2, double u3) const;
    bool hasFine(uint32_t e) const { return elements[e].fineBegin != kNone; }
    /// The visible fraction a refined link passes to its children, for their oracle.
    uint8_t childVisible(const Link& l) const;
    /// Some but not all of a link's visibility rays were blocked (never with extinction
    /// visibility, whose transmittance carries no sampling noise).
    bool raysPartlyBlocked(const Link& l) const { return options.visibility == VisibilityMode::Rays && l.partial(); }
    /// Finest face i (in FineSurface order) of an object; the normal is reversed for the
    /// back side of a two-sided face.
    FineFace fineFace(uint32_t object, uint32_t i, bool back) const;
    void buildFineSurfaces();
    void applyFineGeometry(Element& e) const;
    void buildRootGuide();
    /// The root (in rootOrder) of a cluster at fraction u of its share of `prefix`.
    uint32_t sampledRootIn(const std::vector<double>& prefix, const std::vector<uint32_t>& guide, NodeRef cluster, double u) const;
    void collectLeaves();

    // transfer.cpp
    Rgb intensity(NodeRef r, const Vec3& w, bool unit) const;
    double projectedArea(NodeRef r, const Vec3& w) const;
    Rgb intensityBound(NodeRef r) const;
    double rhoMax(NodeRef r) const;
    void evaluateLink(Link& link) const;
    int samplesOf(const Link& link) const;  ///< sample pairs (rays) of a link
    double transmittance(const Vec3& a, const Vec3& b, NodeRef s, NodeRef r) const;

    // refine.cpp
    void initialLinks();
    bool refinePass(double epsilon, double deadline);
    void releaseRefinementBuffers();
    bool needsRefinement(const Link& link, double threshold) const;
    /// Whether a link's ends are too close for a point-to-point estimate and what it could
    /// carry is significant: refined without being evaluated (geometry and bounds only).
    bool tooClose(const Link& link, double threshold) const;
    /// Estimated bytes of the solver's data after one more split with `linkCount` links.
    size_t bytesAfterSplit(size_t linkCount) const;

    // gather.cpp
    /// Links by receiver, the CSR rows and the per-link arrays; with `releaseBuffers` the
    /// refinement's buffers are freed first (releaseRefinementBuffers).
    void sortLinks(bool releaseBuffers = false);
    void gather(bool unit);
    void pushPull(bool unit);
    /// Irradiance pushed to a surface of normal `nrm` below `leafCluster` by the links of the
    /// clusters above it (immediate push); with gorder >= 0 also its incident D (glossy).
    void pushFromClusters(uint32_t leafCluster, const Vec3& nrm, Rgb& surface, Rgb& light, int gorder, double* gs,
                          double* gl, double* y, uint32_t stop = kNone) const;  ///< up to, not including, `stop`
    /// The normal slots of the push (gather.cpp): per slot its normal, cluster, and slot in
    /// the parent cluster (kNone if the parent has none); per root its slot in the first
    /// cluster above it that has slots (kNone if none); slots by level, level 0 first.
    void buildNormalSlots();
    std::vector<Vec3> slotNormal;
    std::vector<uint32_t> slotCluster, slotParent, rootSlot, levelSlotBegin;
    std::vector<std::array<Rgb, 2>> slotPush;  ///< per slot, this sweep: surface and light irradiance
    size_t slotBytes() const {
        return slotNormal.capacity() * sizeof(Vec3) + slotPush.capacity() * sizeof(std::array<Rgb, 2>) +
               (slotCluster.capacity() + slotParent.capacity() + rootSlot.capacity() + levelSlotBegin.capacity()) * sizeof(uint32_t);
    }
    /// Per leaf, the last sweep: the irradiance × area that closure normalisation added to
    /// what its links gathered (SolverStats::closurePower).
    std::vector<double> closureAdded;
    void pullElements();
    void pullClusters(bool unit);
    void pullCluster(uint32_t cluster);  ///< one cluster's I(ω) and bound from its children
    std::vector<std::vector<uint32_t>> clusterLevels;  ///< cluster indices by tree depth
    void computeClosure();
    double elapsed() const;

    std::vector<FineSurface> fineSurfaces;  ///< per object; empty for objects without levels
    size_t fineSurfaceBytes = 0;            ///< what fineSurfaces holds (memory estimate)
};

}  // namespace dirclust::detail
