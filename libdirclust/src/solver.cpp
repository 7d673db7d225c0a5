// The solver's public interface: its options, the solve driver (build, the refinement
// schedule with the sweeps after each pass, statistics) and the solution it hands out.
#include "dirclust/solver.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <tbb/blocked_range.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include "dirclust/error.h"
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

namespace {

double now() {
    using namespace std::chrono;
    return duration<double>(steady_clock::now().time_since_epoch()).count();
}

}  // namespace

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
    Convergence convergence;
    double solveTime = 0;
    const double refineTime = runRefinementSchedule(d, refineDeadline, [&](const SchedulePass& pass) {
        // Sweeps: a few per intermediate pass (enough to inform the next refinement), to
        // convergence on the final one.
        const double t1 = d.elapsed();
        SweepControl control;
        control.maxSweeps = pass.last ? opt.maxIterations : 4;
        control.tolerance = opt.tolerance;
        control.progress = [&](double iterationError) {
            const double frac = pass.last ? std::min(1.0, std::log(std::max(iterationError, 1e-300)) / std::log(opt.tolerance)) : 0.0;
            return report(pass.last ? "solve" : "refine", pass.last ? frac : std::min(0.99, opt.epsilon / pass.epsilon));
        };
        control.outOfTime = [&] { return budget > 0 && d.elapsed() > budget; };
        const SweepEnd end = runSweeps(d.sweeps, control, convergence);
        if (end == SweepEnd::Converged) d.stats.converged = pass.last;
        if (end == SweepEnd::OutOfTime) d.stats.budgetExhausted = true;
        solveTime += d.elapsed() - t1;
        return end != SweepEnd::Cancelled && end != SweepEnd::OutOfTime;
    });
    if (d.stats.budgetExhausted && d.stats.stopReason.empty()) d.stats.stopReason = "time budget";
    if (d.stats.stopReason.empty()) d.stats.stopReason = d.stats.converged ? "converged" : "iteration limit";
    d.stats.timeRefine = refineTime;
    d.stats.timeSolve = solveTime;

    d.finishStats(convergence);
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
                auto it = std::lower_bound(d.sweeps.receivers.begin(), d.sweeps.receivers.end(), ref);
                if (it == d.sweeps.receivers.end() || *it != ref) continue;
                const size_t row = size_t(it - d.sweeps.receivers.begin());
                for (uint32_t k = d.sweeps.linkBegin[row]; k < d.sweeps.linkBegin[row + 1]; ++k) {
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
                    for (uint32_t k = d.sweeps.clusterLinkBegin[c]; k < d.sweeps.clusterLinkBegin[c + 1]; ++k) {
                        const Link& l = d.links[k];
                        const Vec3 w{l.direction[0], l.direction[1], l.direction[2]};
                        if (-dot(e.normal, w) <= 0) continue;
                        addImpulse(Rgb(d.sweeps.impulse[k][0], d.sweeps.impulse[k][1], d.sweeps.impulse[k][2]), -w);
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
