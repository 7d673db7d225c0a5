// One refinement pass in waves (refine/pass.h).
#include "refine/pass.h"

#include <algorithm>
#include <cmath>

#include <tbb/parallel_for.h>

namespace dirclust::detail {

void Refinement::initialLinks(LargeVector<Link>& links) const {
    links.clear();
    auto add = [&](NodeRef s, NodeRef r) {
        Link l;
        l.source = s;
        l.receiver = r;
        links.push_back(l);
    };
    if (options_.clustering == Clustering::None) {
        // Hierarchical radiosity without clustering: every pair of input faces is linked.
        links.reserve(h_.roots.size() * (h_.roots.size() + h_.lights.size()));
        for (uint32_t a : h_.roots)
            for (uint32_t b : h_.roots)
                if (a != b) add(makeRef(NodeKind::Element, a), makeRef(NodeKind::Element, b));
        for (uint32_t li = 0; li < h_.lights.size(); ++li)
            for (uint32_t b : h_.roots) add(makeRef(NodeKind::Light, li), makeRef(NodeKind::Element, b));
        return;
    }
    if (h_.clusters.empty()) return;
    add(makeRef(NodeKind::Cluster, 0), makeRef(NodeKind::Cluster, 0));
    for (uint32_t li = 0; li < h_.lights.size(); ++li) add(makeRef(NodeKind::Light, li), makeRef(NodeKind::Cluster, 0));
}

template <class Emit>
void Refinement::forEachChild(const Link& l, uint8_t action, Emit&& emit) const {
    const NodeRef s = l.source, r = l.receiver;
    if (action == SplitSelf) {
        // A cluster's self-link is always refined into links between its children.
        const Cluster& c = h_.clusters[refIndex(s)];
        for (uint32_t a = 0; a < c.childCount; ++a)
            for (uint32_t b = 0; b < c.childCount; ++b) {
                const NodeRef x = h_.clusterChildren[c.firstChild + a], y = h_.clusterChildren[c.firstChild + b];
                if (x == y && refKind(x) == NodeKind::Element) continue;  // planar: no self-transfer
                emit(x, y, false);
            }
        return;
    }
    const bool splitSource = action == SplitSource;
    const NodeRef split = splitSource ? s : r;
    const bool isCluster = refKind(split) == NodeKind::Cluster;
    const uint32_t first = isCluster ? h_.clusters[refIndex(split)].firstChild : h_.elements[refIndex(split)].firstChild;
    const uint32_t count = isCluster ? h_.clusters[refIndex(split)].childCount : h_.elements[refIndex(split)].childCount;
    for (uint32_t k = 0; k < count; ++k) {
        const NodeRef child = isCluster ? h_.clusterChildren[first + k] : makeRef(NodeKind::Element, first + k);
        const NodeRef cs = splitSource ? child : s, cr = splitSource ? r : child;
        if (cs == cr && refKind(cs) == NodeKind::Element) continue;
        emit(cs, cr, true);
    }
}

PassResult Refinement::pass(LargeVector<Link>& links, const LinkEvaluator& eval, double epsilon, const PassLimits& limits) {
    const Oracle oracle{h_, options_, epsilon * std::max(h_.emittedPower, 1e-300)};
    h_.updateRootPower();
    // The kept links of a pass go into the buffer the previous one left (spare_): on
    // `cubes` growing fresh ones cost a tenth of the solve in page faults and copies. One
    // spare only, and only while it is small (Impl::sortLinks): a large one would be held
    // through the sweeps for little.
    LargeVector<Link> wave, kept, next;
    wave.swap(links);
    kept.swap(spare_);
    kept.clear();
    kept.reserve(wave.size());
    PassResult result;
    bool stop = false;
    while (!wave.empty()) {
        decide(wave, oracle, eval);
        uint64_t keptCount = kept.size();
        const uint64_t nextCount = place(wave, keptCount, limits, result, stop);
        kept.resize(keptCount);
        next.clear();
        next.resize(nextCount);
        write(wave, kept, next);
        wave.swap(next);
        if (limits.deadline > 0 && limits.elapsed() > limits.deadline && !stop) {
            stop = true;
            result.deadlineReached = true;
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
    spare_.swap(spare);
    return result;
}

void Refinement::decide(LargeVector<Link>& wave, const Oracle& oracle, const LinkEvaluator& eval) {
    // The refinement oracle of every link, in parallel: links whose ends are too close
    // are refined as they are; the others are evaluated first (form factors and
    // visibility rays; again, once there are weights, if evaluated without) and refined
    // on their transfer. A refined link splits the larger end that can be split.
    std::vector<uint8_t>& action = action_;
    action.assign(wave.size(), Keep);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, wave.size(), 64), [&](const tbb::blocked_range<size_t>& range) {
        for (size_t i = range.begin(); i != range.end(); ++i) {
            Link& l = wave[i];
            const NodeRef s = l.source, r = l.receiver;
            if (s == r) {
                action[i] = SplitSelf;
                continue;
            }
            bool refine = oracle.tooClose(l);
            if (!refine) {
                if (l.evaluated == Link::Evaluated::No || (l.evaluated == Link::Evaluated::WithoutWeights && h_.radiates(s)))
                    eval.evaluate(l);
                refine = oracle.needsRefinement(l);
            }
            if (!refine) continue;
            const bool sOk = h_.canSubdivide(s), rOk = h_.canSubdivide(r);
            if (!sOk && !rOk) continue;
            action[i] = sOk && (!rOk || h_.radiusOf(s) > h_.radiusOf(r)) ? SplitSource : SplitReceiver;
        }
    });
}

uint64_t Refinement::place(const LargeVector<Link>& wave, uint64_t& keptCount, const PassLimits& limits, PassResult& result, bool& stop) {
    // In wave order, the one part that must be serial: the limits, the splits of
    // elements (which create elements), and the slots of the new links; the links are
    // then written in parallel, so the result does not depend on threads.
    std::vector<uint8_t>& action = action_;
    std::vector<uint32_t>& slot = slot_;
    slot.resize(wave.size());
    uint64_t nextCount = 0;
    for (size_t i = 0; i < wave.size(); ++i) {
        if (action[i] != SplitSelf && action[i] != Keep && !stop &&
            (keptCount + nextCount >= limits.maxLinks ||
             (limits.maxMemoryBytes > 0 && limits.bytesAfterSplit(keptCount + nextCount + (wave.size() - i)) > limits.maxMemoryBytes))) {
            // One more split could take the hierarchy past the limit: keep every
            // remaining link as it is (a valid, coarser solution).
            stop = true;
            result.memoryLimited = true;
        }
        if (stop && action[i] != SplitSelf) action[i] = Keep;
        if (action[i] == SplitSource || action[i] == SplitReceiver) {
            const NodeRef split = action[i] == SplitSource ? wave[i].source : wave[i].receiver;
            if (refKind(split) == NodeKind::Element) {
                h_.subdivideElement(refIndex(split));
                if (h_.elements[refIndex(split)].childCount == 0) action[i] = Keep;
            }
        }
        if (action[i] == Keep) {
            slot[i] = uint32_t(keptCount++);
            continue;
        }
        slot[i] = uint32_t(nextCount);
        forEachChild(wave[i], action[i], [&](NodeRef, NodeRef, bool) { ++nextCount; });
        result.refined = true;
    }
    return nextCount;
}

void Refinement::write(const LargeVector<Link>& wave, LargeVector<Link>& kept, LargeVector<Link>& next) const {
    const std::vector<uint8_t>& action = action_;
    const std::vector<uint32_t>& slot = slot_;
    tbb::parallel_for(tbb::blocked_range<size_t>(0, wave.size(), 256), [&](const tbb::blocked_range<size_t>& range) {
        for (size_t i = range.begin(); i != range.end(); ++i) {
            const Link& l = wave[i];
            if (action[i] == Keep) {
                kept[slot[i]] = l;
                continue;
            }
            size_t out = slot[i];
            const bool boosted = raysPartlyBlocked(options_, l) || l.boosted;
            forEachChild(l, action[i], [&](NodeRef cs, NodeRef cr, bool inherits) {
                Link& c = next[out++];  // default-constructed by the resize
                c.source = cs;
                c.receiver = cr;
                if (inherits) {
                    c.boosted = boosted;
                    c.visible = childVisible(options_, l);
                }
            });
        }
    });
}

void Refinement::releaseBuffers() {
    LargeVector<Link>().swap(spare_);
    std::vector<uint8_t>().swap(action_);
    std::vector<uint32_t>().swap(slot_);
}

}  // namespace dirclust::detail
