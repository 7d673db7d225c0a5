// The solve driver: build, BF refinement with decreasing ε, gather–push–pull sweeps with
// an ambient (dominant-mode) extrapolation, energy bookkeeping and the error estimate.
#include "dirclust/solver.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>

#include <tbb/blocked_range.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include "dirclust/error.h"
#include "dirclust/light.h"
#include "refine/schedule.h"
#include "solver_impl.h"

namespace dirclust {

using namespace detail;

Clustering parseClustering(const std::string& name) {
    if (name == "directional") return Clustering::Directional;
    if (name == "isotropic") return Clustering::Isotropic;
    if (name == "none") return Clustering::None;
    throw Error("clustering = \"" + name + "\" is not one of directional, isotropic, none");
}
VisibilityMode parseVisibility(const std::string& name) {
    if (name == "rays") return VisibilityMode::Rays;
    if (name == "extinction") return VisibilityMode::Extinction;
    if (name == "isotropic-extinction") return VisibilityMode::IsotropicExtinction;
    throw Error("visibility = \"" + name + "\" is not one of rays, extinction, isotropic-extinction");
}
GatherMode parseGatherMode(const std::string& name) {
    if (name == "immediate-push") return GatherMode::ImmediatePush;
    if (name == "stored") return GatherMode::StoredIncoming;
    throw Error("gather = \"" + name + "\" is not one of immediate-push, stored");
}
std::string toString(Clustering c) {
    return c == Clustering::Directional ? "directional" : c == Clustering::Isotropic ? "isotropic" : "none";
}
std::string toString(VisibilityMode v) {
    return v == VisibilityMode::Rays ? "rays" : v == VisibilityMode::Extinction ? "extinction" : "isotropic-extinction";
}
std::string toString(GatherMode g) { return g == GatherMode::ImmediatePush ? "immediate-push" : "stored"; }

void applySceneSettings(const SceneSolverSettings& settings, SolverOptions& options) {
    if (settings.clustering) options.clustering = parseClustering(*settings.clustering);
    if (settings.shOrder) options.shOrder = *settings.shOrder;
    if (settings.epsilon) options.epsilon = *settings.epsilon;
    if (settings.visibility) options.visibility = parseVisibility(*settings.visibility);
    if (settings.rays) options.rays = *settings.rays;
}

void SolverOptions::validate() const {
    auto bad = [](const std::string& field, const std::string& value, const std::string& why) {
        throw Error("solver option " + field + " = " + value + " " + why);
    };
    if (shOrder < 0 || shOrder > kMaxShOrder) bad("sh_order", std::to_string(shOrder), "is outside 0..16");
    if (!(epsilon > 0) || !std::isfinite(epsilon)) bad("epsilon", std::to_string(epsilon), "must be a positive number");
    if (rays < 1 || rays > 1024) bad("rays", std::to_string(rays), "is outside 1..1024");
    if (glossyOrderCap < 2 || glossyOrderCap > kMaxShOrder)
        bad("glossy_order_cap", std::to_string(glossyOrderCap), "is outside 2..16");
    if (!(timeBudgetSeconds >= 0) || !std::isfinite(timeBudgetSeconds))
        bad("time_budget", std::to_string(timeBudgetSeconds), "must be >= 0");
    if (threads < 0 || threads > 1024) bad("threads", std::to_string(threads), "is outside 0..1024");
    if (!(minElementAreaFraction > 0 && minElementAreaFraction < 1))
        bad("min_element_area", std::to_string(minElementAreaFraction), "is outside (0,1)");
    if (maxIterations < 1) bad("max_iterations", std::to_string(maxIterations), "must be >= 1");
    if (!(tolerance > 0)) bad("tolerance", std::to_string(tolerance), "must be > 0");
    if (!(refinementSettle >= 0 && refinementSettle < 1)) bad("refinement_settle", std::to_string(refinementSettle), "must be in [0, 1)");
    // Links are indexed in 32 bits (the sort's keys, the refinement's slots, the CSR rows),
    // with room for the splits of a wave past the limit.
    if (maxLinks < 1 || maxLinks > 4'000'000'000ull) bad("max_links", std::to_string(maxLinks), "is outside 1..4000000000");
}

size_t Impl::bytesAfterSplit(size_t linkCount) const {
    // What the solver holds once this split is made and the links are sorted, with the
    // transients: a vector that must grow holds its old and its new (doubled) buffer at
    // once; the links exist up to three times during refinement (the wave, kept and next;
    // one spare buffer stays from pass to pass until the last); each link then gets an
    // impulse and CSR entries; each element a leaf entry.
    auto grown = [](size_t size, size_t capacity, size_t added, size_t bytes) {
        if (size + added <= capacity) return capacity * bytes;
        const size_t next = std::max(size + added, 2 * capacity);
        return (capacity + next) * bytes;
    };
    const size_t glossyBytes = (h.glossyIncident.capacity() + h.glossyIncidentLight.capacity() + h.glossyOut.capacity()) * sizeof(double);
    const size_t clusterBytes = h.clusters.capacity() * sizeof(Cluster) +
                                (h.clusterProjectedArea.capacity() + h.clusterIntensity.capacity() + h.clusterStored.capacity() +
                                 h.clusterStoredLight.capacity() + h.clusterImax.capacity() + h.rootAreaPrefix.capacity() +
                                 h.rootPowerPrefix.capacity()) *
                                    sizeof(double) +
                                h.rootAxisArea.bytes() + h.rootAxisPower.bytes() + slotBytes();
    const size_t embreeBytes = visibility ? size_t(visibility->bytes()) : 0;
    return clusterBytes + glossyBytes + embreeBytes + h.fineSurfaceBytes + grown(h.elements.size(), h.elements.capacity(), 4, sizeof(Element)) +
           h.elements.size() * (sizeof(uint32_t) + options.outputBytesPerLeaf) +
           (linkCount + 4) * (3 * sizeof(Link) + sizeof(std::array<double, 3>) + sizeof(std::array<float, 4>) +
                               2 * sizeof(uint32_t));
}

double Impl::elapsed() const {
    using namespace std::chrono;
    return duration<double>(steady_clock::now().time_since_epoch()).count() - start;
}

namespace {

double now() {
    using namespace std::chrono;
    return duration<double>(steady_clock::now().time_since_epoch()).count();
}

/// Probes whether a root element sees a closed environment: all of a set of stratified,
/// cosine-distributed rays from points on it hit a surface.
bool seesClosedEnvironment(const Impl& impl, const Element& e, int probes, uint64_t seed) {
    Rng rng(seed);
    auto uniform = [&] { return rng.uniform(); };
    Vec3 t, b;
    orthonormalBasis(e.normal, t, b);
    const int side = std::max(1, int(std::sqrt(double(probes))));
    // Probes go 16 at a time through occlusion queries (any hit ends a probe, and one escape
    // settles the answer): cheaper than closest-hit rays one by one, with the same answers.
    Segment batch[16];
    uint8_t hit[16];
    int filled = 0;
    auto flush = [&] {
        impl.visibility->occluded(batch, size_t(filled), hit);
        for (int j = 0; j < filled; ++j)
            if (!hit[j]) return false;
        filled = 0;
        return true;
    };
    for (int k = 0; k < probes; ++k) {
        const double u1 = ((k % side) + uniform()) / side, u2 = (((k / side) % side) + uniform()) / side;
        Vec3 p, nrm = e.normal, t1 = t, b1 = b;
        if (e.fineBegin != kNone) {
            // A coarse subdivision element lies inside its limit surface: probe from its
            // finest faces, or every probe would hit the object's own surface.
            const double v1 = uniform(), v2 = uniform(), v3 = uniform();
            const SurfaceSample x = impl.h.sampleElement(uint32_t(&e - impl.h.elements.data()), v1, v2, v3);
            p = x.point;
            nrm = x.normal;
            orthonormalBasis(nrm, t1, b1);
        } else if (e.count == 4) {
            const Vec3 a = e.corners[0] + (e.corners[1] - e.corners[0]) * uniform();
            const Vec3 c = e.corners[3] + (e.corners[2] - e.corners[3]) * uniform();
            p = a + (c - a) * uniform();
        } else {
            const double s = std::sqrt(uniform()), v = uniform();
            p = e.corners[0] * (1 - s) + e.corners[1] * (s * (1 - v)) + e.corners[2] * (s * v);
        }
        const double r = std::sqrt(u1), phi = 2 * kPi * u2;
        const Vec3 d = t1 * (r * std::cos(phi)) + b1 * (r * std::sin(phi)) + nrm * std::sqrt(std::max(0.0, 1 - u1));
        const Vec3 origin = p + nrm * (1e-6 * impl.h.sceneDiagonal);
        Segment& seg = batch[filled++];
        seg.origin = origin;
        seg.direction = d;
        seg.tNear = 0;
        seg.tFar = 1e30f;
        if (filled == 16 && !flush()) return false;
    }
    return filled == 0 || flush();
}

}  // namespace

void Impl::build() {
    h.build();
    visibility = std::make_unique<Visibility>(scene, h.worldOrigin, h.worldScale);
    if (options.closureNormalisation) {
        tbb::parallel_for(size_t(0), h.roots.size(), [&](size_t i) {
            Element& e = h.elements[h.roots[i]];
            // A coarse subdivision root stands for its finest faces, each of which would get
            // its own probes as a flat face: it is closed only if all of them would be.
            const int probes = options.closureProbes * (e.fineBegin != kNone ? int(std::min<uint32_t>(e.fineEnd - e.fineBegin, 16)) : 1);
            e.closed = seesClosedEnvironment(*this, e, probes, options.seed * 7919 + i);
        });
    }
    pullClusters(false);
    buildNormalSlots();
}

Solver::Solver(const Scene& scene, const SolverOptions& options)
    : m_impl(std::make_unique<Impl>(scene, options)) {
    options.validate();
}

Solver::~Solver() = default;

const SolverStats& Solver::stats() const { return m_impl->stats; }

void Solver::solve(const ProgressCallback& progress) {
    Impl& d = *m_impl;
    const SolverOptions& opt = d.options;
    std::unique_ptr<tbb::global_control> threadLimit;
    if (opt.threads > 0)
        threadLimit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, size_t(opt.threads));
    d.start = now();
    auto report = [&](const std::string& stage, double f) {
        if (progress && !progress(stage, std::min(1.0, std::max(0.0, f)))) {
            d.stats.stopReason = "cancelled";
            return false;
        }
        return true;
    };
    const double budget = opt.timeBudgetSeconds;

    d.build();
    d.stats.timeBuild = d.elapsed();
    if (!report("build", 1)) return;

    const double refineDeadline = budget > 0 ? 0.6 * budget : 0;
    d.refinement.initialLinks(d.links);
    if (const size_t needed = d.bytesAfterSplit(d.links.size()); opt.maxMemoryBytes > 0 && needed > opt.maxMemoryBytes)
        throw Error("memory limit: the unrefined hierarchy of this scene needs about " + std::to_string(needed) +
                    " bytes, more than the " + std::to_string(opt.maxMemoryBytes) + " bytes the solver may use");
    std::vector<Rgb> previous;
    int iterations = 0;
    double residual = 1, lambda = 0, iterationError = 1;
    double solveTime = 0;

    const double refineTime = runRefinementSchedule(d, refineDeadline, [&](const SchedulePass& p) {
        const double eps = p.epsilon;
        const bool finalPass = p.last;
        bool stopAll = false;
        // Sweeps: a few per intermediate pass (enough to inform the next refinement), to
        // convergence on the final one.
        const double t1 = d.elapsed();
        const int sweeps = finalPass ? opt.maxIterations : 4;
        std::vector<double> prevChange(3, 0.0), prevLambda(3, 0.0);
        int stableCount = 0, cooldown = 0;
        bool extrapolated = false;
        double changeBeforeExtrapolation = 0;
        std::vector<Rgb> jacobiIterate;
        std::vector<double> previousGlossy, jacobiGlossy;
        for (int sweep = 0; sweep < sweeps; ++sweep) {
            previous.resize(d.h.leaves.size());
            for (size_t k = 0; k < d.h.leaves.size(); ++k) previous[k] = d.h.elements[d.h.leaves[k]].radiosity;
            previousGlossy = d.h.glossyOut;
            d.gather(false);
            d.pushPull(false);
            ++iterations;
            std::array<double, 3> change{0, 0, 0}, total{0, 0, 0};
            for (size_t k = 0; k < d.h.leaves.size(); ++k) {
                const Element& e = d.h.elements[d.h.leaves[k]];
                for (int ch = 0; ch < 3; ++ch) {
                    change[size_t(ch)] += std::abs(e.radiosity[ch] - previous[k][ch]) * e.area;
                    total[size_t(ch)] += std::abs(e.radiosity[ch]) * e.area;
                }
            }
            const double totalAll = total[0] + total[1] + total[2];
            const double changeAll = change[0] + change[1] + change[2];
            residual = totalAll > 0 ? changeAll / totalAll : 0;
            if (extrapolated) {
                extrapolated = false;
                // The sweep after an extrapolation checks it: if it did not shrink the
                // change, the dominant-mode assumption was wrong here; return to the plain
                // iterate and leave extrapolation off for a while.
                if (changeAll > changeBeforeExtrapolation) {
                    for (size_t k = 0; k < d.h.leaves.size(); ++k) d.h.elements[d.h.leaves[k]].radiosity = jacobiIterate[k];
                    d.h.glossyOut = jacobiGlossy;
                    d.pullElements();
                    d.pullClusters(false);
                    cooldown = 8;
                    stableCount = 0;
                    std::fill(prevChange.begin(), prevChange.end(), 0.0);
                    residual = 1;
                    continue;
                }
            }
            // Ambient extrapolation: once successive changes shrink at a steady ratio λ (the
            // dominant eigenvalue of the transfer operator), the remaining change is
            // λ/(1−λ) times the last one; add it (per channel).
            std::array<double, 3> lam{0, 0, 0};
            bool stable = sweep > 0;
            for (int ch = 0; ch < 3; ++ch) {
                lam[size_t(ch)] = prevChange[size_t(ch)] > 0 ? change[size_t(ch)] / prevChange[size_t(ch)] : 0;
                if (change[size_t(ch)] > 1e-14 * std::max(total[size_t(ch)], 1e-300))
                    stable = stable && lam[size_t(ch)] > 0 && lam[size_t(ch)] < 0.9999 &&
                             std::abs(lam[size_t(ch)] - prevLambda[size_t(ch)]) < 0.01 * lam[size_t(ch)];
            }
            lambda = std::max({lam[0], lam[1], lam[2]});
            stableCount = stable ? stableCount + 1 : 0;
            iterationError = residual * (lambda > 0 && lambda < 1 ? lambda / (1 - lambda) : 1.0);
            for (int ch = 0; ch < 3; ++ch) {
                prevLambda[size_t(ch)] = lam[size_t(ch)];
                prevChange[size_t(ch)] = change[size_t(ch)];
            }
            const double frac = finalPass ? std::min(1.0, std::log(std::max(iterationError, 1e-300)) / std::log(opt.tolerance)) : 0.0;
            if (!report(finalPass ? "solve" : "refine", finalPass ? frac : std::min(0.99, opt.epsilon / eps))) {
                stopAll = true;
                break;
            }
            if (iterationError < opt.tolerance && sweep > 0) {
                d.stats.converged = finalPass;
                break;
            }
            if (budget > 0 && d.elapsed() > budget) {
                d.stats.budgetExhausted = true;
                stopAll = true;
                break;
            }
            if (cooldown > 0) {
                --cooldown;
            } else if (stableCount >= 1 && lambda > 0.3) {
                jacobiIterate.resize(d.h.leaves.size());
                for (size_t k = 0; k < d.h.leaves.size(); ++k) {
                    Element& e = d.h.elements[d.h.leaves[k]];
                    jacobiIterate[k] = e.radiosity;
                    for (int ch = 0; ch < 3; ++ch) {
                        const double l = lam[size_t(ch)];
                        if (!(l > 0 && l < 0.9999)) continue;
                        const double delta = e.radiosity[ch] - previous[k][ch];
                        e.radiosity[ch] = std::max(e.emitted[ch], e.radiosity[ch] + l / (1 - l) * delta);
                    }
                }
                // Glossy leaves: extrapolate their outgoing distributions the same way.
                jacobiGlossy = d.h.glossyOut;
                for (uint32_t li : d.h.leaves) {
                    const Element& e = d.h.elements[li];
                    if (e.glossy < 0) continue;
                    const size_t slot = size_t(e.glossy), n = size_t(shCount(d.h.glossyOrder[slot]));
                    for (int ch = 0; ch < 3; ++ch) {
                        const double l = lam[size_t(ch)];
                        if (!(l > 0 && l < 0.9999)) continue;
                        for (size_t i = 0; i < n; ++i) {
                            const size_t j = d.h.glossyOffset[slot] + size_t(ch) * n + i;
                            d.h.glossyOut[j] += l / (1 - l) * (d.h.glossyOut[j] - previousGlossy[j]);
                        }
                    }
                }
                d.pullElements();
                d.pullClusters(false);  // clusters radiate the extrapolated solution
                extrapolated = true;
                changeBeforeExtrapolation = changeAll;
                stableCount = 0;
            }
        }
        solveTime += d.elapsed() - t1;
        return !stopAll;
    });
    if (d.stats.budgetExhausted && d.stats.stopReason.empty()) d.stats.stopReason = "time budget";
    if (d.stats.stopReason.empty()) d.stats.stopReason = d.stats.converged ? "converged" : "iteration limit";

    // --- statistics, energy, error estimate
    SolverStats& s = d.stats;
    s.iterations = iterations;
    s.residual = residual;
    s.timeRefine = refineTime;
    s.timeSolve = solveTime;
    s.clusters = d.h.clusters.size();
    s.elements = d.h.elements.size();
    s.leafElements = d.h.leaves.size();
    s.rays = d.visibility->raysCast();
    Rgb received, absorbed, outgoing;
    for (uint32_t li : d.h.leaves) {
        const Element& e = d.h.elements[li];
        received += e.irradiance * e.area;
        // A glossy element's albedo depends on the incidence: its absorbed power is what it
        // received minus what it reflected.
        if (e.glossy >= 0) absorbed += (e.irradiance - (e.radiosity - e.emitted)) * e.area;
        else absorbed += (Rgb(1.0) - e.rho) * e.irradiance * e.area;
        outgoing += e.radiosity * e.area;
    }
    Rgb lightOut;
    for (const Light& l : d.h.lights) lightOut += lightPower(l);
    outgoing += lightOut;
    // Powers were computed in the normalised frame: areas scale by worldScale².
    const double powerScale = d.h.worldScale * d.h.worldScale;
    s.emitted = d.h.emittedTotal.sum() * powerScale;
    s.absorbed = absorbed.sum() * powerScale;
    s.escaped = (outgoing - received).sum() * powerScale;
    s.received = received.sum() * powerScale;
    double closureAdded = 0;
    for (const double a : d.closureAdded) closureAdded += a;
    s.closurePower = closureAdded * powerScale;
    s.balanceRel = s.emitted > 0 ? std::abs(s.emitted - s.absorbed - s.escaped) / s.emitted : 0;
    // Error estimate (the solver's own, without a reference). Each link's transfer is a
    // stratified estimate over its sample pairs: its relative error is taken as the spread
    // of the kernel over the pairs times N^-3/4 (jittered stratified sampling of a smooth
    // kernel) plus 1/(2√N) when the visibility was partial. A link's power error ΔΦ lands
    // on its receiver of area A as ΔB = ρ ΔΦ / A; summing independent errors over links
    // gives Σ_f A_f ΔB_f² ≈ Σ_l ρ² ΔΦ_l² / A_l, which is compared with Σ_f A_f B_f² (the
    // DESIGN 5 metric), plus the remaining iteration error. Coarser links (larger ε) have
    // larger spreads, so the estimate grows with ε.
    double errorSq = 0;
    const double samples = double(opt.rays);
    for (const Link& l : d.links) {
        if (l.source == l.receiver) continue;
        const Vec3 w{l.direction[0], l.direction[1], l.direction[2]};
        double power;
        if (l.kind == LinkKind::Exact)
            power = d.h.elements[refIndex(l.source)].radiosity.maxComponent() * l.transfer * d.h.elements[refIndex(l.receiver)].area;
        else
            power = d.h.intensity(l.source, w, false).maxComponent() * l.transfer * d.h.projectedArea(l.receiver, -w);
        const double n = samples * (l.boosted ? 4 : 1);
        const double rel = l.spread * std::pow(n, -0.75) + (raysPartlyBlocked(d.options, l) ? 0.5 / std::sqrt(n) : 0.0);
        const double area = d.h.areaOf(l.receiver);
        if (area > 0) errorSq += std::pow(d.h.rhoMax(l.receiver) * rel * power, 2) / area;
    }
    double solutionSq = 0;
    for (uint32_t li : d.h.leaves) solutionSq += d.h.elements[li].area * std::pow(d.h.elements[li].radiosity.maxComponent(), 2);
    s.errorEstimate = (solutionSq > 0 ? std::sqrt(errorSq / solutionSq) : 0) + iterationError;
    const size_t n = size_t(shCount(d.h.clusterOrder));
    s.bytesShClusters = (d.h.clusterProjectedArea.capacity() + d.h.clusterIntensity.capacity() + d.h.clusterStored.capacity() +
                         d.h.clusterStoredLight.capacity()) * sizeof(double);
    (void)n;
    s.bytesShElements = (d.h.glossyIncident.capacity() + d.h.glossyIncidentLight.capacity() + d.h.glossyOut.capacity()) * sizeof(double);
    s.bytesSh = s.bytesShClusters + s.bytesShElements;
    s.bytesTransmittance = 0;
    s.bytesSolver = d.h.elements.capacity() * sizeof(Element) + d.h.clusters.capacity() * sizeof(Cluster) +
                    d.links.capacity() * sizeof(Link) + d.impulse.capacity() * sizeof(std::array<double, 3>) +
                    d.pushDirection.capacity() * sizeof(std::array<float, 4>) +
                    (d.linkBegin.capacity() + d.receivers.capacity() + d.clusterLinkBegin.capacity() +
                     d.h.leaves.capacity() + d.h.roots.capacity() + d.h.rootOrder.capacity()) * sizeof(uint32_t) +
                    (d.h.rootAreaPrefix.capacity() + d.h.rootPowerPrefix.capacity() + d.h.clusterImax.capacity() +
                     d.closureAdded.capacity()) * sizeof(double) +
                    d.h.rootAxisArea.bytes() + d.h.rootAxisPower.bytes() + d.slotBytes() + d.h.fineSurfaceBytes + s.bytesSh;
    report("solve", 1);
}

Solution Solver::solution() const {
    const Impl& d = *m_impl;
    Solution out;
    std::vector<uint32_t> order = d.h.leaves;
    std::sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) {
        const Element& ea = d.h.elements[a];
        const Element& eb = d.h.elements[b];
        if (ea.object != eb.object) return ea.object < eb.object;
        if (ea.face != eb.face) return ea.face < eb.face;
        if (ea.back != eb.back) return eb.back;
        return a < b;
    });
    out.faceElementBegin.resize(d.scene.objects.size());
    out.polygonRadiosity.resize(d.scene.objects.size());
    out.polygonArea.resize(d.scene.objects.size());
    for (size_t o = 0; o < d.scene.objects.size(); ++o) {
        out.faceElementBegin[o].assign(d.scene.objects[o].faces.size() + 1, 0);
        out.polygonRadiosity[o].assign(d.scene.objects[o].polygonCount, Rgb());
        out.polygonArea[o].assign(d.scene.objects[o].polygonCount, 0.0);
    }
    // Each leaf's element and incident L1 SH are independent of the others: computed in
    // parallel (the SH walks every cluster link above the leaf, the largest part of this
    // function on `cubes`); the glossy slots and the per-polygon sums then serially, in
    // leaf order, so the result does not depend on the thread count.
    out.elements.resize(order.size());
    out.incidentSh1.resize(order.size());
    tbb::parallel_for(tbb::blocked_range<size_t>(0, order.size(), 64), [&](const tbb::blocked_range<size_t>& range) {
        double y[4];
        for (size_t i = range.begin(); i != range.end(); ++i) {
            const uint32_t li = order[i];
            const Element& e = d.h.elements[li];
            SolutionElement& se = out.elements[i];
            se.object = e.object;
            se.face = e.face;
            se.count = e.count;
            for (int k = 0; k < 4; ++k) se.corners[size_t(k)] = d.h.toWorld(e.corners[size_t(k)]);
            se.param = e.param;
            se.normal = e.normal;
            se.area = e.area * d.h.worldScale * d.h.worldScale;
            se.radiosity = e.radiosity;
            se.irradiance = e.irradiance;
            // L1 SH of the incident radiance. The solver's irradiance is known in total, not
            // per direction at surfaces, so the directional part comes from the links into
            // the element's ancestors (each link is an impulse from the direction of its
            // source).
            std::array<Rgb, 4>& sh = out.incidentSh1[i];
            sh = {};
            auto addImpulse = [&](const Rgb& perp, const Vec3& towardSource) {
                shEvaluate(1, towardSource, y);
                for (int j = 0; j < 4; ++j) sh[size_t(j)] += perp * y[j];
            };
            uint32_t root = li;
            for (uint32_t a = li; a != kNone; a = d.h.elements[a].parent) {
                root = a;
                const NodeRef ref = makeRef(NodeKind::Element, a);
                auto it = std::lower_bound(d.receivers.begin(), d.receivers.end(), ref);
                if (it == d.receivers.end() || *it != ref) continue;
                const size_t row = size_t(it - d.receivers.begin());
                for (uint32_t k = d.linkBegin[row]; k < d.linkBegin[row + 1]; ++k) {
                    const Link& l = d.links[k];
                    const Vec3 w{l.direction[0], l.direction[1], l.direction[2]};
                    const double c = std::max(0.05, -dot(e.normal, w));
                    Rgb irr = l.kind == LinkKind::Exact ? d.h.elements[refIndex(l.source)].radiosity * double(l.transfer)
                                                        : d.h.intensity(l.source, w, false) * double(l.transfer) * std::max(0.0, -dot(e.normal, w));
                    addImpulse(irr / c, -w);
                }
            }
            const uint32_t lc = d.h.elements[root].cluster;
            if (d.options.gather == GatherMode::ImmediatePush)
                for (uint32_t c = lc; c != kNone; c = d.h.clusters[c].parent)
                    for (uint32_t k = d.clusterLinkBegin[c]; k < d.clusterLinkBegin[c + 1]; ++k) {
                        const Link& l = d.links[k];
                        const Vec3 w{l.direction[0], l.direction[1], l.direction[2]};
                        if (-dot(e.normal, w) <= 0) continue;
                        addImpulse(Rgb(d.impulse[k][0], d.impulse[k][1], d.impulse[k][2]), -w);
                    }
        }
    });
    for (size_t i = 0; i < order.size(); ++i) {
        const Element& e = d.h.elements[order[i]];
        SolutionElement& se = out.elements[i];
        if (e.glossy >= 0) {
            const size_t slot = size_t(e.glossy), n = size_t(shCount(d.h.glossyOrder[slot]));
            GlossyIntensity g;
            g.order = d.h.glossyOrder[slot];
            g.coefficients.resize(n);
            // Intensities scale with area: back to world units.
            const double k = d.h.worldScale * d.h.worldScale;
            for (size_t j = 0; j < n; ++j)
                for (int ch = 0; ch < 3; ++ch) g.coefficients[j][ch] = d.h.glossyOut[d.h.glossyOffset[slot] + size_t(ch) * n + j] * k;
            se.glossy = int32_t(out.glossy.size());
            out.glossy.push_back(std::move(g));
        }
        const Face& f = d.scene.objects[e.object].faces[e.face];
        out.polygonRadiosity[e.object][f.polygon] += e.radiosity * se.area;
        out.polygonArea[e.object][f.polygon] += se.area;
    }
    // faceElementBegin: cumulative counts per (object, face).
    std::vector<std::vector<uint32_t>> counts(d.scene.objects.size());
    for (size_t o = 0; o < d.scene.objects.size(); ++o) counts[o].assign(d.scene.objects[o].faces.size(), 0);
    for (const SolutionElement& se : out.elements) ++counts[se.object][se.face];
    uint32_t acc = 0;
    for (size_t o = 0; o < d.scene.objects.size(); ++o) {
        for (size_t f = 0; f < counts[o].size(); ++f) {
            out.faceElementBegin[o][f] = acc;
            acc += counts[o][f];
        }
        out.faceElementBegin[o][counts[o].size()] = acc;
    }
    // A two-sided polygon reports the mean radiosity of its two sides and its area once.
    for (size_t o = 0; o < d.scene.objects.size(); ++o) {
        const double sides = d.scene.materials[d.scene.objects[o].material].twoSided ? 2.0 : 1.0;
        for (size_t p = 0; p < out.polygonRadiosity[o].size(); ++p) {
            if (out.polygonArea[o][p] > 0) out.polygonRadiosity[o][p] = out.polygonRadiosity[o][p] / out.polygonArea[o][p];
            out.polygonArea[o][p] /= sides;
        }
    }
    return out;
}

}  // namespace dirclust
