// Hierarchical radiosity with directional clustering (Sillion, Drettakis, Soler 1995).
//
// Usage: Solver solver(scene, options); solver.solve(progress); solver.solution().
// The solver keeps a reference to the scene, which must outlive it. Not thread-safe as an
// object; it parallelises internally with TBB (options.threads), and its results do not
// depend on the thread count.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "dirclust/log.h"
#include "dirclust/scene.h"
#include "dirclust/sh.h"
#include "dirclust/solution.h"

namespace dirclust {

namespace detail {
struct Impl;
}

enum class Clustering { Directional, Isotropic, None };
enum class VisibilityMode { Rays, Extinction, IsotropicExtinction };
/// How light arriving at a cluster reaches its surfaces (paper 3.3): pushed per link as
/// (E⊥, ω) impulses, or stored as an SH distribution and pushed once per iteration.
enum class GatherMode { ImmediatePush, StoredIncoming };

Clustering parseClustering(const std::string& name);  ///< throws Error naming the value
VisibilityMode parseVisibility(const std::string& name);
GatherMode parseGatherMode(const std::string& name);
std::string toString(Clustering);
std::string toString(VisibilityMode);
std::string toString(GatherMode);

struct SolverOptions {
    Clustering clustering = Clustering::Directional;
    /// SH order of cluster distributions (directional mode); 0..kMaxShOrder.
    int shOrder = 2;
    ShWindow shWindow = ShWindow::None;
    /// Refinement threshold: a link is refined when its estimated transfer exceeds
    /// epsilon × total emitted power. > 0.
    double epsilon = 1e-3;
    /// BF refinement starts at epsilon × this factor and halves it each pass.
    double epsilonStartFactor = 16;
    VisibilityMode visibility = VisibilityMode::Rays;
    int rays = 4;  ///< occlusion rays per link, 1..1024
    /// Largest SH order of a glossy element (2..16); each glossy material gets the order its
    /// Phong lobe needs (glossyOrderForExponent), up to this cap.
    int glossyOrderCap = 8;
    /// Window on glossy outgoing distributions. Hanning by default: clamping an unwindowed
    /// narrow lobe at 0 removes its negative ringing and so adds up to ~60% energy (order 8,
    /// exponent 40; docs/glossy.md); the window keeps that to a few per cent, and the solver
    /// rescales the clamped distribution to the exact power besides.
    ShWindow glossyWindow = ShWindow::Hanning;
    GatherMode gather = GatherMode::ImmediatePush;
    /// Smallest element, as a fraction of the total surface area (elements below are leaves).
    double minElementAreaFraction = 2e-5;
    int maxElementDepth = 12;
    /// Links between objects whose centres are closer than this multiple of the sum of
    /// their bounding radii are refined (point-to-point transfer is not valid there).
    double closeness = 1.0;
    /// Rescale the gathered irradiance of receivers that see a closed environment so that a
    /// uniform radiosity field stays uniform (row normalisation of the transfer operator).
    bool closureNormalisation = true;
    int closureProbes = 64;
    /// Refinement at the target ε ends after a pass that grows the links by less than this
    /// fraction (0 = only when a pass refines nothing).
    double refinementSettle = 0.01;
    double tolerance = 1e-4;   ///< relative change (extrapolated) at which the solve stops
    int maxIterations = 200;   ///< gather–push–pull sweeps
    double timeBudgetSeconds = 0;  ///< 0 = unlimited
    uint64_t maxLinks = 200'000'000;  ///< refinement stops at this many links
    /// 0 = unlimited. Refinement stops before the solver's estimated memory would exceed
    /// it: its hierarchy, links and SH with their growth transients, Embree's structure,
    /// and `outputBytesPerLeaf` for each leaf (what the caller builds from the solution).
    uint64_t maxMemoryBytes = 0;
    uint64_t outputBytesPerLeaf = 512;
    int threads = 0;  ///< 0 = all hardware threads
    uint64_t seed = 1;

    /// Throws dirclust::Error naming the first invalid field and its value.
    void validate() const;
};

/// Overrides `options` with the solver defaults a scene carries (its `solver` block); flags
/// given on a command line are applied after this. Throws Error on an unknown clustering
/// or visibility name.
void applySceneSettings(const SceneSolverSettings& settings, SolverOptions& options);

struct SolverStats {
    uint64_t clusters = 0, elements = 0, leafElements = 0, links = 0;
    uint64_t clusterLinks = 0;  ///< links with a cluster at either end
    uint64_t rays = 0;
    int iterations = 0, refinementPasses = 0;
    double residual = 0;        ///< relative change of the last unextrapolated sweep
    double errorEstimate = 0;   ///< see Solver::solve
    double emitted = 0, absorbed = 0, escaped = 0, balanceRel = 0;
    double received = 0;        ///< Σ irradiance × area over the leaves (W per channel, summed)
    /// The power (W, channels summed) that closure normalisation (SolverOptions::
    /// closureNormalisation) added to what the links gathered: each closed receiver's
    /// form-factor sum is scaled to 1, making up for light its unresolved links miss. It
    /// normalises receivers, not the sources' reciprocal sums, so a closed scene's energy
    /// balance can be off by up to this much either way.
    double closurePower = 0;
    double timeBuild = 0, timeRefine = 0, timeSolve = 0;
    uint64_t bytesSolver = 0;   ///< memory held by the solver's arrays
    uint64_t bytesSh = 0;       ///< of which SH coefficients
    uint64_t bytesShClusters = 0, bytesShElements = 0;
    uint64_t bytesTransmittance = 0;
    bool budgetExhausted = false, memoryLimited = false, converged = false;
    std::string stopReason;
};

class Solver {
public:
    Solver(const Scene& scene, const SolverOptions& options);
    ~Solver();
    Solver(const Solver&) = delete;
    Solver& operator=(const Solver&) = delete;

    /// Builds the hierarchy, refines and solves. Returns normally with the best solution so
    /// far when the time budget or memory limit is reached or when progress asks to stop.
    /// The error estimate is Σ over links of |transfer| × the relative spread of the
    /// transfer kernel over the link's sample pairs, over the total received power, plus
    /// the extrapolated iteration error.
    void solve(const ProgressCallback& progress = {});

    Solution solution() const;
    const SolverStats& stats() const;

private:
    std::unique_ptr<detail::Impl> m_impl;
};

}  // namespace dirclust
