// The solver's hierarchy: the element trees (one per input face, split into four, or
// following an explicit subdivision-surface hierarchy), the cluster tree over all root
// elements, the point lights, and what each node radiates: a diffuse element its radiosity,
// a glossy element its SH intensity, a cluster its SH intensity I(ω) and projected area P(ω)
// (paper 2.2-2.3). Also the tables from which links draw points on a node (root sampling).
//
// Built once (build), then grown by refinement (subdivideElement); the sweeps write the
// radiometric state (element radiosity, glossy and cluster distributions). Everything is in
// the solver's normalised local frame (toLocal).
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <vector>

#include "dirclust/glossy.h"
#include "dirclust/scene.h"
#include "dirclust/sh.h"
#include "dirclust/solver.h"
#include "hierarchy/nodes.h"

namespace dirclust::detail {

struct Hierarchy {
    Hierarchy(const Scene& s, const SolverOptions& o) : scene(s), options(o) {}

    const Scene& scene;
    const SolverOptions& options;

    /// Frame, elements, clusters (with P(ω)), root tables and emitted power (build.cpp).
    void build();

    // ---------------------------------------------------------------- frame
    /// The solver works in a normalised frame, world = local·worldScale + worldOrigin, with
    /// the scene's bounds mapped to a unit diagonal: every decision, ray and tie then sees
    /// the same numbers whatever the scene's unit or scale.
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
    double totalArea = 0, sceneDiagonal = 0, minElementArea = 0;
    double emittedPower = 0;  ///< largest channel of emittedTotal: the refinement threshold's unit
    Rgb emittedTotal;         ///< emitted power per channel (surfaces and lights, local frame)

    // ---------------------------------------------------------------- nodes
    LargeVector<Element> elements;
    std::vector<uint32_t> roots;   ///< root element indices in object/face order
    std::vector<uint32_t> leaves;  ///< elements without children (collectLeaves)
    std::vector<Cluster> clusters;
    std::vector<NodeRef> clusterChildren;
    std::vector<std::vector<uint32_t>> clusterLevels;  ///< cluster indices by tree depth
    std::vector<Light> lights;       ///< the scene's point lights in the local frame
    std::vector<double> lightPower;  ///< largest channel of each light's power
    std::vector<FineSurface> fineSurfaces;  ///< per object; empty for objects without levels
    size_t fineSurfaceBytes = 0;            ///< what fineSurfaces holds (memory estimate)

    /// Whether a node can be split: a cluster with children, an element above the depth
    /// and area limits or with a finer explicit level.
    bool canSubdivide(NodeRef r) const;
    /// Splits an element into its children (four, or its explicit level's faces), once.
    void subdivideElement(uint32_t e);
    void collectLeaves();
    double radiusOf(NodeRef r) const;
    Vec3 centerOf(NodeRef r) const;
    double areaOf(NodeRef r) const;
    bool hasFine(uint32_t e) const { return elements[e].fineBegin != kNone; }
    /// Finest face i (in FineSurface order) of an object; the normal is reversed for the
    /// back side of a two-sided face.
    FineFace fineFace(uint32_t object, uint32_t i, bool back) const;

    // ---------------------------------------------------------------- radiometry (radiometry.cpp)
    /// Radiant intensity of a node toward w (with `unit`, for unit radiosity everywhere).
    Rgb intensity(NodeRef r, const Vec3& w, bool unit) const;
    /// Projected area toward w: A max(0, n·w) for an element, P(w) for a cluster.
    double projectedArea(NodeRef r, const Vec3& w) const;
    /// A bound on the node's intensity over all directions.
    Rgb intensityBound(NodeRef r) const;
    /// The largest reflectance below a node.
    double rhoMax(NodeRef r) const;

    // ---------------------------------------------------------------- cluster distributions
    int clusterOrder = 0;                      ///< SH order of cluster distributions
    std::vector<double> clusterProjectedArea;  ///< shCount(clusterOrder) per cluster
    std::vector<double> clusterIntensity;      ///< 3 × shCount per cluster (channel-major)
    std::vector<double> clusterImax;           ///< 3 per cluster: bound on I
    std::vector<double> clusterStored;         ///< StoredIncoming: 3 × shCount per cluster (surface)
    std::vector<double> clusterStoredLight;    ///< StoredIncoming: from point lights
    std::vector<double> clusterTangent;        ///< Â_l w_l per band
    double clusterRinging = 0;  ///< most negative truncated clamped cosine / its peak (≥ 0)
    /// Per-cluster order and offset of the intensity distribution: clusters with glossy
    /// content carry the order of that content, the others clusterOrder.
    std::vector<int> clusterIntensityOrder;
    std::vector<size_t> clusterIntensityOffset;

    // ---------------------------------------------------------------- glossy elements
    // Per glossy material a BRDF transfer; per glossy element (slot) the incident
    // distribution D (surface and point-light parts, order of the material) and the outgoing
    // intensity, in world SH, channel-major.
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
    std::vector<std::unique_ptr<ShFrame>> frames;
    int maxGlossyOrder = 0;
    /// Recomputes a slot's glossyClampScale from its glossyOut (radiometry.cpp).
    void updateClampScale(uint32_t slot);

    // ---------------------------------------------------------------- root sampling (sampling.cpp)
    std::vector<uint32_t> rootOrder;       ///< root element indices in cluster-tree order
    std::vector<double> rootAreaPrefix;    ///< prefix sums of area over rootOrder
    std::vector<uint32_t> rootGuide;       ///< guide table into rootAreaPrefix (sampledRoot)
    /// Prefix sums over rootOrder of A·(B_r + B_g + B_b) and their guide table: a cluster
    /// source's sample points are drawn by power. Updated at each refinement pass.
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

    /// A point on element e (on its finest descendants, area-weighted by u3, for a coarse
    /// element of an explicit hierarchy; u3 is unused otherwise).
    SurfaceSample sampleElement(uint32_t e, double u1, double u2, double u3) const;
    /// A point on a node: area-weighted over a cluster's surfaces, a light's position.
    Vec3 samplePoint(NodeRef r, double u1, double u2, double u3) const;
    uint32_t sampledRoot(NodeRef cluster, double u) const;  ///< area-weighted root in a cluster
    /// A root in a cluster in proportion to its power A·ΣB (rootPowerPrefix).
    uint32_t sampledRootByPower(NodeRef cluster, double u) const;
    /// The root (in rootOrder) of a cluster at fraction u of its share of `prefix`.
    uint32_t sampledRootIn(const std::vector<double>& prefix, const std::vector<uint32_t>& guide, NodeRef cluster, double u) const;
    /// Whether any root in the cluster has radiosity (as of the last updateRootPower).
    bool radiates(NodeRef cluster) const;
    /// Rebuilds the power tables from the current radiosities.
    void updateRootPower();

private:
    void chooseFrame();
    void buildElements();
    /// The cluster tree: a top-down median split of the roots (buildClusters), then the
    /// clusters' SH orders, P(ω) and the truncation's ringing (buildClusterDistributions).
    void buildClusters();
    void buildClusterDistributions();
    void buildFineSurfaces();
    void applyFineGeometry(Element& e) const;
    uint32_t addGlossySlot(uint32_t element, uint32_t frameHint);
    void buildRootGuide();
    void buildAxisTables(AxisTables& tables, bool byPower);
};

}  // namespace dirclust::detail
