// Link refinement (paper 3.2): from one self-link of the root cluster (and one link from
// each point light), links whose estimated transfer is too large, or whose ends are too
// close for a point-to-point estimate, are replaced by links to the children of the larger
// end. Work proceeds in waves: the links of a wave are evaluated in parallel (form factors
// and visibility rays), then refined in order, so the result does not depend on threads.
#include <algorithm>
#include <cmath>

#include <tbb/parallel_for.h>

#include "dirclust/light.h"
#include "solver_impl.h"

namespace dirclust::detail {

void Impl::initialLinks() {
    links.clear();
    auto add = [&](NodeRef s, NodeRef r) {
        Link l;
        l.source = s;
        l.receiver = r;
        links.push_back(l);
    };
    if (options.clustering == Clustering::None) {
        // Hierarchical radiosity without clustering: every pair of input faces is linked.
        links.reserve(h.roots.size() * (h.roots.size() + h.lights.size()));
        for (uint32_t a : h.roots)
            for (uint32_t b : h.roots)
                if (a != b) add(makeRef(NodeKind::Element, a), makeRef(NodeKind::Element, b));
        for (uint32_t li = 0; li < h.lights.size(); ++li)
            for (uint32_t b : h.roots) add(makeRef(NodeKind::Light, li), makeRef(NodeKind::Element, b));
        return;
    }
    if (h.clusters.empty()) return;
    add(makeRef(NodeKind::Cluster, 0), makeRef(NodeKind::Cluster, 0));
    for (uint32_t li = 0; li < h.lights.size(); ++li) add(makeRef(NodeKind::Light, li), makeRef(NodeKind::Cluster, 0));
}

/// The share of the threshold that a link's estimate times the variation of its transfer
/// across its ends may reach (needsRefinement): variation errors are coherent, the same
/// sign on many links, so they are held below the threshold (as in tooClose).
constexpr double kVariationFraction = 0.1;
/// The same for the variation of an exact link's source radiosity. At 0.1 the Cornell box's
/// ceiling kept a deficit of 1.1% (0.5% at 0.03) and the wall of
/// Refinement.ExactLinksCarryTheTransferOfTheirSourcesUnevenRadiosity 3.5% (1.5-2.2%); at
/// 0.03 the box has 4 times the links (12k, 0.05 s), `cubes` 2.6% more, and its face error
/// goes from 2.7-4.6% (non-emitting faces, seeds 1-3) to 1.9-2.1%.
constexpr double kSourceVariationFraction = 0.03;

/// Whether a link's transfer is too large (paper 3.2; its ends too close: tooClose). Reads
/// only the link and the hierarchy: safe to call in parallel.
bool Impl::needsRefinement(const Link& l, double threshold) const {
    const NodeRef s = l.source, r = l.receiver;
    const Vec3 w{l.direction[0], l.direction[1], l.direction[2]};
    const double rho = h.rhoMax(r);
    double estimate = 0;
    if (l.kind == LinkKind::Exact) {
        const Element& es = h.elements[refIndex(s)];
        const Element& er = h.elements[refIndex(r)];
        estimate = es.radiosity.maxComponent() * l.oracle * er.area * rho;
    } else {
        double is = h.intensity(s, w, false).maxComponent();
        // A cluster's truncated I(ω) can hide its dimmer members' light under a bright
        // member's ringing (an emitter's lobe cancelling the reflectors beside it): the
        // oracle uses the bound max(0, I) + ringing · Σ BA/π, so such a link is refined
        // until the members are apart (a closed room lost 17% of its light otherwise).
        if (refKind(s) == NodeKind::Cluster) is += h.clusterRinging * h.intensityBound(s).maxComponent();
        // The same for a receiving cluster's projected area (Σ A max(0, n·ω), truncated).
        double pr = h.projectedArea(r, -w);
        if (refKind(r) == NodeKind::Cluster) pr += h.clusterRinging * h.areaOf(r);
        estimate = is * l.oracle * pr * rho;
    }
    bool refine = estimate > threshold;
    if (!refine && l.kind == LinkKind::Exact && h.elements[refIndex(s)].childCount > 0) {
        // An exact link carries the source's mean radiosity, while the receiver sees the
        // source's parts unevenly: where the radiosity varies across the source, the link
        // misses the covariance of B and the kernel. It does so the same way on many
        // links: in a room lit from the ceiling the walls are brightest near the top,
        // which the ceiling sees best and the floor least, so the Cornell box's ceiling got
        // 2% less than the exact transfer of the solver's own radiosity (the floor 1.7%),
        // a deficit the bounces compound (its walls 4-6% dark against the reference).
        // Refined when (B_max − B_min) over the source's children (they exist once the
        // source has been split as a receiver) times the oracle's transfer exceeds
        // kSourceVariationFraction of the threshold.
        const Element& es = h.elements[refIndex(s)];
        double lo = 1e300, hi = 0;
        for (uint32_t k = 0; k < es.childCount; ++k) {
            const double b = h.elements[es.firstChild + k].radiosity.maxComponent();
            lo = std::min(lo, b);
            hi = std::max(hi, b);
        }
        refine = (hi - lo) * l.oracle * h.elements[refIndex(r)].area * rho > kSourceVariationFraction * threshold;
    }
    if (!refine && l.kind == LinkKind::Intensity && refKind(r) == NodeKind::Cluster && h.canSubdivide(r)) {
        // A receiving cluster gets one E⊥ per link, pushed evenly to its members (times
        // their cosines); when the transfer varies much across it, its near members get too
        // little and the far ones too much. Refined when the estimate times the variation
        // across the link exceeds a tenth of the threshold: the classic error-driven
        // criterion (F_max − F_min)·B, with the variation taken as the relative spread of
        // the oracle's kernel samples, or 1 when the parent link was partly visible (a
        // shadow boundary runs from the full kernel to 0); both independent of this link's
        // own samples. On `cubes` the ceiling, a few large clusters under light that leaves
        // the block partly hidden and at grazing angles, got 27% too much, concentrated
        // beside the block; with this 12%, for 1% more links, two more sweeps and 11% more
        // time (face error 7.0% → 6.8%).
        const double variation = l.boosted ? 1.0 : l.oracleSpread / 255.0;
        refine = estimate * variation > kVariationFraction * threshold;
    }
    if (!refine && l.kind == LinkKind::Intensity && refKind(s) == NodeKind::Cluster && h.canSubdivide(s)) {
        // A radiating cluster is one I(ω) at its centre: where the kernel varies across its
        // members (the oracle's spread over its source and receiver points, or 1 below a
        // partly visible link), the members near the receiver give too little and the far
        // ones too much, the same way on the many small links from a large cluster to a
        // surface it lights from one side. On `cubes` the ceiling, lit only by the block,
        // got 13-15% too much light (over seeds 1-4) with the receiving-cluster rule above
        // alone; held like an exact link's source variation (kSourceVariationFraction):
        // 9.5-14%, face error 6.5-6.9% → 5.8-6.2%, for 4% more links.
        const double variation = l.boosted ? 1.0 : l.oracleSpread / 255.0;
        refine = estimate * variation > kSourceVariationFraction * threshold;
    }
    if (!refine && refKind(s) == NodeKind::Light && h.canSubdivide(r)) {
        // A narrow spot can miss every sample point of a large receiver that its cone
        // still crosses: bound the transfer by the peak intensity at the nearest
        // distance when the cone meets the receiver's bounding sphere.
        const Light& light = h.lights[refIndex(s)];
        const Vec3 toR = h.centerOf(r) - light.position;
        const double d = length(toR), rr = h.radiusOf(r);
        bool inCone = true;
        if (light.type == LightType::Spot && d > rr) {
            const double angle = std::acos(std::clamp(dot(light.direction, toR / d), -1.0, 1.0));
            inCone = angle - std::asin(std::min(1.0, rr / d)) < light.coneDeg * kPi / 180;
        }
        if (inCone) {
            const double dmin = std::max(d - rr, 1e-3 * rr);
            const double bound = h.intensityBound(s).maxComponent() * h.areaOf(r) * rho / (dmin * dmin);
            refine = bound > threshold;
        }
    }
    return refine;
}

uint8_t Impl::childVisible(const Link& l) const {
    // Refined without rays (too close): what it was created with.
    if (l.evaluated == Link::Evaluated::No) return l.visible;
    // The parent's own fraction k/n alone gave the children of a link whose few rays were
    // all blocked an oracle of 0 for good: never refined, whatever their own rays then
    // found. On `cubes` 7433 such links (3% of them) carried 5% of all the transferred
    // power, 110 times the threshold; one, from a sixth of the block to a ceiling cluster
    // of 92 faces, was seen 75% visible by its own rays and gave a face beside the block
    // 8 times the reference's radiosity (twice it now). Instead the parent's n rays
    // update, as a posterior mean, the fraction it inherited (a prior worth one ray):
    // (k + v0)/(n + 1). It is 1 where both are, never 0 below a link that was visible, and
    // still independent of the children's own rays.
    const double n = samplesOf(options, l);
    const double v = (n * l.visible + double(l.inheritedVisible)) / (n + 1);
    return uint8_t(std::clamp(std::lround(v), l.inheritedVisible > 0 ? 1L : 0L, 255L));
}

bool Impl::tooClose(const Link& l, double threshold) const {
    const NodeRef s = l.source, r = l.receiver;
    // Between surface elements the exact point-to-polygon kernel is good at any distance,
    // except from a coarse subdivision element: its form factor is estimated from one
    // finest face at a time weighted by A/a, whose tail is heavy where the receiver comes
    // close (a floor under a blob: 1 stream in 6 gave the whole floor's link 175 times its
    // oracle's transfer, and the floor 6% too much light).
    const bool curvedSource = refKind(s) == NodeKind::Element && h.hasFine(refIndex(s));
    if (refKind(s) != NodeKind::Cluster && refKind(r) != NodeKind::Cluster && !curvedSource) return false;
    if (!h.canSubdivide(s) && !h.canSubdivide(r)) return false;
    // Too close for a point-to-point estimate: refine if the bound on the transfer
    // (maximum intensity, minimum distance, whole projected area) is significant. The
    // estimate of such a link is not only noisy but biased, by up to the bound itself and
    // the same way for all of them (the disk form and the central direction understate what
    // the nearest pairs of surfaces exchange): in a dense block, thousands of them add up
    // coherently where independent errors would add in quadrature. So the bound is held to
    // a tenth of the threshold. On `cubes` (default ε), with the bound at the threshold, the
    // block's faces got 24% too little light and its inner faces 2-5× too little (face
    // error 15.6%, solver 0.61 s); at a fifth 7.5% (1.05 s), a tenth 7.0% (1.1 s), a
    // hundredth 7.0%: the rest is not this. These links are refined without being
    // evaluated, since the decision needs only the bound.
    constexpr double kCloseFraction = 0.1;
    const double d = length(h.centerOf(r) - h.centerOf(s));
    const double rs = h.radiusOf(s), rr = h.radiusOf(r);
    if (!(d < options.closeness * (rs + rr))) return false;
    const double dmin = std::max(0.0, d - rs - rr);
    const double gmax = 1.0 / (dmin * dmin + h.areaOf(s) * kInvPi);
    const double bound = h.intensityBound(s).maxComponent() * gmax * h.areaOf(r) * h.rhoMax(r);
    return bound > kCloseFraction * threshold;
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

bool Impl::refinePass(double epsilon, double deadline) {
    const double threshold = epsilon * std::max(h.emittedPower, 1e-300);
    const LinkEvaluator eval = evaluator();
    h.updateRootPower();
    // The kept links of a pass go into the buffer the previous one left (spareLinks): on
    // `cubes` growing fresh ones cost a tenth of the solve in page faults and copies. One
    // spare only, and only while it is small (sortLinks): a large one would be held through
    // the sweeps for little.
    LargeVector<Link> wave, kept, next;
    wave.swap(links);
    kept.swap(spareLinks);
    kept.clear();
    // The per-link arrays of the sweeps are rebuilt after the pass (sortLinks): not held
    // through it.
    LargeVector<std::array<double, 3>>().swap(impulse);
    LargeVector<std::array<float, 4>>().swap(pushDirection);
    kept.reserve(wave.size());
    bool refinedAny = false;
    bool stop = false;
    // What becomes of each link of a wave, and where it goes (its slot in `kept`, or its
    // first child's in `next`).
    enum Action : uint8_t { Keep, SplitSource, SplitReceiver, SplitSelf };
    std::vector<uint8_t>& action = waveAction;
    std::vector<uint32_t>& slot = waveSlot;  // links are indexed in 32 bits (SolverOptions::maxLinks)
    // The links that replace wave[i] (decided, with its end's children in place): calls
    // emit(source, receiver, parent) for each, in order. Both the count and the fill use it.
    auto forEachChild = [&](size_t i, auto&& emit) {
        const Link& l = wave[i];
        const NodeRef s = l.source, r = l.receiver;
        if (action[i] == SplitSelf) {
            // A cluster's self-link is always refined into links between its children.
            const Cluster& c = h.clusters[refIndex(s)];
            for (uint32_t a = 0; a < c.childCount; ++a)
                for (uint32_t b = 0; b < c.childCount; ++b) {
                    const NodeRef x = h.clusterChildren[c.firstChild + a], y = h.clusterChildren[c.firstChild + b];
                    if (x == y && refKind(x) == NodeKind::Element) continue;  // planar: no self-transfer
                    emit(x, y, false);
                }
            return;
        }
        const bool splitSource = action[i] == SplitSource;
        const NodeRef split = splitSource ? s : r;
        const bool isCluster = refKind(split) == NodeKind::Cluster;
        const uint32_t first = isCluster ? h.clusters[refIndex(split)].firstChild : h.elements[refIndex(split)].firstChild;
        const uint32_t count = isCluster ? h.clusters[refIndex(split)].childCount : h.elements[refIndex(split)].childCount;
        for (uint32_t k = 0; k < count; ++k) {
            const NodeRef child = isCluster ? h.clusterChildren[first + k] : makeRef(NodeKind::Element, first + k);
            const NodeRef cs = splitSource ? child : s, cr = splitSource ? r : child;
            if (cs == cr && refKind(cs) == NodeKind::Element) continue;
            emit(cs, cr, true);
        }
    };
    while (!wave.empty()) {
        // The refinement oracle of every link, in parallel: links whose ends are too close
        // are refined as they are; the others are evaluated first (form factors and
        // visibility rays; again, once there are weights, if evaluated without) and refined
        // on their transfer. A refined link splits the larger end that can be split.
        action.assign(wave.size(), Keep);
        tbb::parallel_for(tbb::blocked_range<size_t>(0, wave.size(), 64), [&](const tbb::blocked_range<size_t>& range) {
            for (size_t i = range.begin(); i != range.end(); ++i) {
                Link& l = wave[i];
                const NodeRef s = l.source, r = l.receiver;
                if (s == r) {
                    action[i] = SplitSelf;
                    continue;
                }
                bool refine = tooClose(l, threshold);
                if (!refine) {
                    if (l.evaluated == Link::Evaluated::No || (l.evaluated == Link::Evaluated::WithoutWeights && h.radiates(s)))
                        eval.evaluate(l);
                    refine = needsRefinement(l, threshold);
                }
                if (!refine) continue;
                const bool sOk = h.canSubdivide(s), rOk = h.canSubdivide(r);
                if (!sOk && !rOk) continue;
                action[i] = sOk && (!rOk || h.radiusOf(s) > h.radiusOf(r)) ? SplitSource : SplitReceiver;
            }
        });
        // In wave order, the one part that must be serial: the limits, the splits of
        // elements (which create elements), and the slots of the new links; the links are
        // then written in parallel, so the result does not depend on threads.
        slot.resize(wave.size());
        uint64_t keptCount = kept.size(), nextCount = 0;
        for (size_t i = 0; i < wave.size(); ++i) {
            if (action[i] != SplitSelf && action[i] != Keep && !stop &&
                (keptCount + nextCount >= options.maxLinks ||
                 (options.maxMemoryBytes > 0 && bytesAfterSplit(keptCount + nextCount + (wave.size() - i)) > options.maxMemoryBytes))) {
                // One more split could take the hierarchy past the limit: keep every
                // remaining link as it is (a valid, coarser solution).
                stop = true;
                stats.memoryLimited = true;
            }
            if (stop && action[i] != SplitSelf) action[i] = Keep;
            if (action[i] == SplitSource || action[i] == SplitReceiver) {
                const NodeRef split = action[i] == SplitSource ? wave[i].source : wave[i].receiver;
                if (refKind(split) == NodeKind::Element) {
                    h.subdivideElement(refIndex(split));
                    if (h.elements[refIndex(split)].childCount == 0) action[i] = Keep;
                }
            }
            if (action[i] == Keep) {
                slot[i] = uint32_t(keptCount++);
                continue;
            }
            slot[i] = uint32_t(nextCount);
            forEachChild(i, [&](NodeRef, NodeRef, bool) { ++nextCount; });
            refinedAny = true;
        }
        kept.resize(keptCount);
        next.clear();
        next.resize(nextCount);
        tbb::parallel_for(tbb::blocked_range<size_t>(0, wave.size(), 256), [&](const tbb::blocked_range<size_t>& range) {
            for (size_t i = range.begin(); i != range.end(); ++i) {
                const Link& l = wave[i];
                if (action[i] == Keep) {
                    kept[slot[i]] = l;
                    continue;
                }
                size_t out = slot[i];
                const bool boosted = raysPartlyBlocked(options, l) || l.boosted;
                forEachChild(i, [&](NodeRef cs, NodeRef cr, bool inherits) {
                    Link& c = next[out++];  // default-constructed by the resize
                    c.source = cs;
                    c.receiver = cr;
                    if (inherits) {
                        c.boosted = boosted;
                        c.visible = childVisible(l);
                    }
                });
            }
        });
        wave.swap(next);
        if (deadline > 0 && elapsed() > deadline && !stop) {
            stop = true;
            stats.budgetExhausted = true;
        }
    }
    // Links kept without an evaluation: too close, but the split gave no children, or past
    // the memory or time limit.
    tbb::parallel_for(tbb::blocked_range<size_t>(0, kept.size(), 64), [&](const tbb::blocked_range<size_t>& range) {
        for (size_t i = range.begin(); i != range.end(); ++i)
            if (kept[i].evaluated == Link::Evaluated::No && kept[i].source != kept[i].receiver) eval.evaluate(kept[i]);
    });
    links.swap(kept);
    // The larger of the two buffers left is the next sort's and pass's spare.
    LargeVector<Link>& spare = wave.capacity() >= next.capacity() ? wave : next;
    spare.clear();
    spareLinks.swap(spare);
    return refinedAny;
}

void Impl::releaseRefinementBuffers() {
    LargeVector<Link>().swap(spareLinks);
    std::vector<uint8_t>().swap(waveAction);
    std::vector<uint32_t>().swap(waveSlot);
}

}  // namespace dirclust::detail
