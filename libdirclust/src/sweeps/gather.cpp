// Gather (paper 3.3): links by receiver (the CSR rows the sweeps walk) and every link's
// transfer into its receiver.
#include <algorithm>
#include <cmath>

#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include "sweeps/sweeps.h"

namespace dirclust::detail {

void sortByReceiver(LargeVector<Link>& links, LargeVector<Link>& scratch) {
    // By receiver, and in refinement order within a receiver (what a stable sort gives),
    // through 8-byte keys sorted in parallel and one parallel gather of the links: the
    // stable sort of the 40-byte links was serial, 2% of a `cubes` solve.
    LargeVector<uint64_t> keys(links.size());
    tbb::parallel_for(tbb::blocked_range<size_t>(0, links.size(), 4096), [&](const tbb::blocked_range<size_t>& range) {
        for (size_t i = range.begin(); i != range.end(); ++i) keys[i] = uint64_t(links[i].receiver) << 32 | uint64_t(i);
    });
    tbb::parallel_sort(keys.begin(), keys.end());
    LargeVector<Link>& sorted = scratch;
    sorted.resize(links.size());
    tbb::parallel_for(tbb::blocked_range<size_t>(0, links.size(), 4096), [&](const tbb::blocked_range<size_t>& range) {
        for (size_t i = range.begin(); i != range.end(); ++i) sorted[i] = links[uint32_t(keys[i])];
    });
    links.swap(sorted);
    sorted.clear();
}

void Sweeps::index() {
    linkBegin.clear();
    receivers.clear();
    for (uint32_t i = 0; i < links.size(); ++i)
        if (i == 0 || links[i].receiver != links[i - 1].receiver) {
            linkBegin.push_back(i);
            receivers.push_back(links[i].receiver);
        }
    linkBegin.push_back(uint32_t(links.size()));
    clusterLinkBegin.assign(h.clusters.size() + 1, 0);
    // Cluster refs sort after element refs (kind bits), so each cluster's links are one run.
    std::vector<uint32_t> counts(h.clusters.size(), 0);
    uint32_t firstClusterLink = uint32_t(links.size());
    for (uint32_t i = 0; i < links.size(); ++i)
        if (refKind(links[i].receiver) == NodeKind::Cluster) {
            firstClusterLink = std::min(firstClusterLink, i);
            ++counts[refIndex(links[i].receiver)];
        }
    uint32_t acc = firstClusterLink;
    for (size_t c = 0; c < h.clusters.size(); ++c) {
        clusterLinkBegin[c] = acc;
        acc += counts[c];
    }
    clusterLinkBegin[h.clusters.size()] = acc;
    impulse.assign(links.size(), {0, 0, 0});
    // Direction and source kind of each cluster-receiver link, packed for the push.
    this->firstClusterLink = firstClusterLink;
    pushDirection.resize(links.size() - firstClusterLink);
    for (uint32_t i = firstClusterLink; i < links.size(); ++i) {
        const Link& l = links[i];
        pushDirection[i - firstClusterLink] = {l.direction[0], l.direction[1], l.direction[2],
                                               refKind(l.source) == NodeKind::Light ? 1.0f : 0.0f};
    }
}

void Sweeps::releaseLinkArrays() {
    LargeVector<std::array<double, 3>>().swap(impulse);
    LargeVector<std::array<float, 4>>().swap(pushDirection);
}

void Sweeps::gather(bool unit) {
    const size_t n = size_t(shCount(h.clusterOrder));
    const bool stored = options.gather == GatherMode::StoredIncoming;
    if (stored) {
        std::fill(h.clusterStored.begin(), h.clusterStored.end(), 0.0);
        std::fill(h.clusterStoredLight.begin(), h.clusterStoredLight.end(), 0.0);
    }
    for (Element& e : h.elements) e.gatheredExact = e.gatheredSurface = e.gatheredLight = Rgb();
    if (!unit) {
        std::fill(h.glossyIncident.begin(), h.glossyIncident.end(), 0.0);
        std::fill(h.glossyIncidentLight.begin(), h.glossyIncidentLight.end(), 0.0);
    }
    tbb::parallel_for(tbb::blocked_range<size_t>(0, receivers.size(), 16), [&](const tbb::blocked_range<size_t>& range) {
        double y[shCount(kMaxShOrder)];
        for (size_t row = range.begin(); row != range.end(); ++row) {
            const NodeRef r = receivers[row];
            for (uint32_t li = linkBegin[row]; li < linkBegin[row + 1]; ++li) {
                const Link& l = links[li];
                const bool fromLight = refKind(l.source) == NodeKind::Light;
                if (unit && fromLight) continue;
                const Vec3 w{l.direction[0], l.direction[1], l.direction[2]};
                if (l.kind == LinkKind::Exact) {
                    const Element& es = h.elements[refIndex(l.source)];
                    Element& er = h.elements[refIndex(r)];
                    er.gatheredExact += (unit ? Rgb(1.0) : es.radiosity) * double(l.transfer);
                    continue;
                }
                const Rgb perp = h.intensity(l.source, w, unit) * double(l.transfer);
                if (refKind(r) == NodeKind::Element) {
                    Element& er = h.elements[refIndex(r)];
                    const Rgb e = perp * std::max(0.0, -dot(er.normal, w));
                    if (fromLight) er.gatheredLight += e;
                    else er.gatheredSurface += e;
                    if (!unit && er.glossy >= 0) {
                        // A glossy receiver keeps the direction: D += E⊥ Y(ω).
                        const size_t slot = size_t(er.glossy);
                        const int order = h.glossyOrder[slot];
                        const size_t gn = size_t(shCount(order));
                        shEvaluate(order, w, y);
                        double* D = &(fromLight ? h.glossyIncidentLight : h.glossyIncident)[h.glossyOffset[slot]];
                        for (int ch = 0; ch < 3; ++ch)
                            for (size_t i = 0; i < gn; ++i) D[size_t(ch) * gn + i] += perp[ch] * y[i];
                    }
                } else if (!stored) {
                    impulse[li] = {perp.r, perp.g, perp.b};
                } else {
                    shEvaluate(h.clusterOrder, w, y);
                    double* D = fromLight ? &h.clusterStoredLight[size_t(refIndex(r)) * 3 * n]
                                          : &h.clusterStored[size_t(refIndex(r)) * 3 * n];
                    for (int ch = 0; ch < 3; ++ch)
                        for (size_t i = 0; i < n; ++i) D[size_t(ch) * n + i] += perp[ch] * y[i];
                }
            }
        }
    });
}

}  // namespace dirclust::detail
