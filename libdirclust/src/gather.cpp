// Gather, push and pull (paper 3.3-3.4). Links are grouped by receiver so each receiver
// is written by one task: results are independent of the thread count.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include <tbb/parallel_for.h>

#include "solver_impl.h"

namespace dirclust::detail {

void Impl::sortLinks() {
    std::stable_sort(links.begin(), links.end(), [](const Link& a, const Link& b) { return a.receiver < b.receiver; });
    linkBegin.clear();
    receivers.clear();
    for (uint32_t i = 0; i < links.size(); ++i)
        if (i == 0 || links[i].receiver != links[i - 1].receiver) {
            linkBegin.push_back(i);
            receivers.push_back(links[i].receiver);
        }
    linkBegin.push_back(uint32_t(links.size()));
    clusterLinkBegin.assign(clusters.size() + 1, 0);
    // Cluster refs sort after element refs (kind bits), so each cluster's links are one run.
    std::vector<uint32_t> counts(clusters.size(), 0);
    uint32_t firstClusterLink = uint32_t(links.size());
    for (uint32_t i = 0; i < links.size(); ++i)
        if (refKind(links[i].receiver) == NodeKind::Cluster) {
            firstClusterLink = std::min(firstClusterLink, i);
            ++counts[refIndex(links[i].receiver)];
        }
    uint32_t acc = firstClusterLink;
    for (size_t c = 0; c < clusters.size(); ++c) {
        clusterLinkBegin[c] = acc;
        acc += counts[c];
    }
    clusterLinkBegin[clusters.size()] = acc;
    impulse.assign(links.size(), {0, 0, 0});
    stats.links = links.size();
    stats.clusterLinks = 0;
    for (const Link& l : links)
        if (refKind(l.source) == NodeKind::Cluster || refKind(l.receiver) == NodeKind::Cluster) ++stats.clusterLinks;
}

void Impl::gather(bool unit) {
    const size_t n = size_t(shCount(clusterOrder));
    const bool stored = options.gather == GatherMode::StoredIncoming;
    if (stored) {
        std::fill(clusterStored.begin(), clusterStored.end(), 0.0);
        std::fill(clusterStoredLight.begin(), clusterStoredLight.end(), 0.0);
    }
    for (Element& e : elements) e.gatheredSurface = e.gatheredLight = Rgb();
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
                    const Element& es = elements[refIndex(l.source)];
                    Element& er = elements[refIndex(r)];
                    er.gatheredSurface += (unit ? Rgb(1.0) : es.radiosity) * double(l.transfer);
                    continue;
                }
                const Rgb perp = intensity(l.source, w, unit) * double(l.transfer);
                if (refKind(r) == NodeKind::Element) {
                    Element& er = elements[refIndex(r)];
                    const Rgb e = perp * std::max(0.0, -dot(er.normal, w));
                    if (fromLight) er.gatheredLight += e;
                    else er.gatheredSurface += e;
                } else if (!stored) {
                    impulse[li] = {perp.r, perp.g, perp.b};
                } else {
                    shEvaluate(clusterOrder, w, y);
                    double* D = fromLight ? &clusterStoredLight[size_t(refIndex(r)) * 3 * n]
                                          : &clusterStored[size_t(refIndex(r)) * 3 * n];
                    for (int ch = 0; ch < 3; ++ch)
                        for (size_t i = 0; i < n; ++i) D[size_t(ch) * n + i] += perp[ch] * y[i];
                }
            }
        }
    });
}

void Impl::pushPull(bool unit) {
    const size_t n = size_t(shCount(clusterOrder));
    const bool stored = options.gather == GatherMode::StoredIncoming;
    if (stored) {
        // Push the stored distributions down once (pre-order: parents before children).
        for (size_t c = 1; c < clusters.size(); ++c) {
            const size_t p = clusters[c].parent;
            for (size_t i = 0; i < 3 * n; ++i) {
                clusterStored[c * 3 * n + i] += clusterStored[p * 3 * n + i];
                clusterStoredLight[c * 3 * n + i] += clusterStoredLight[p * 3 * n + i];
            }
        }
    }
    tbb::parallel_for(tbb::blocked_range<size_t>(0, leaves.size(), 64), [&](const tbb::blocked_range<size_t>& range) {
        double y[shCount(kMaxShOrder)];
        for (size_t k = range.begin(); k != range.end(); ++k) {
            Element& leaf = elements[leaves[k]];
            Rgb surface, light;
            uint32_t root = leaves[k];
            for (uint32_t e = leaves[k]; e != kNone; e = elements[e].parent) {
                surface += elements[e].gatheredSurface;
                light += elements[e].gatheredLight;
                root = e;
            }
            const Vec3 nrm = leaf.normal;
            const uint32_t leafCluster = elements[root].cluster;
            if (leafCluster != kNone) {
                if (stored) {
                    shEvaluate(clusterOrder, nrm, y);
                    for (int ch = 0; ch < 3; ++ch) {
                        double s = 0, sl = 0;
                        const double* D = &clusterStored[(size_t(leafCluster) * 3 + size_t(ch)) * n];
                        const double* DL = &clusterStoredLight[(size_t(leafCluster) * 3 + size_t(ch)) * n];
                        for (int l = 0; l <= clusterOrder; ++l) {
                            const double a = clusterTangent[size_t(l)] * ((l & 1) ? -1.0 : 1.0);
                            for (int m = -l; m <= l; ++m) {
                                s += a * y[shIndex(l, m)] * D[shIndex(l, m)];
                                sl += a * y[shIndex(l, m)] * DL[shIndex(l, m)];
                            }
                        }
                        surface[ch] += std::max(0.0, s);
                        light[ch] += std::max(0.0, sl);
                    }
                } else {
                    for (uint32_t c = leafCluster; c != kNone; c = clusters[c].parent) {
                        for (uint32_t li = clusterLinkBegin[c]; li < clusterLinkBegin[c + 1]; ++li) {
                            const Link& l = links[li];
                            const double t = -(nrm.x * l.direction[0] + nrm.y * l.direction[1] + nrm.z * l.direction[2]);
                            if (t <= 0) continue;
                            const auto& p = impulse[li];
                            const Rgb e{p[0] * t, p[1] * t, p[2] * t};
                            if (refKind(l.source) == NodeKind::Light) light += e;
                            else surface += e;
                        }
                    }
                }
            }
            if (unit) {
                leaf.irradiance = surface;
            } else {
                leaf.irradiance = surface * double(leaf.closure) + light;
                leaf.radiosity = leaf.emitted + leaf.rho * leaf.irradiance;
            }
        }
    });
    if (unit) return;
    pullElements();
    pullClusters(false);
}

void Impl::pullElements() {
    // Children were created after their parents, so a reverse sweep is bottom-up.
    for (size_t i = elements.size(); i-- > 0;) {
        Element& e = elements[i];
        if (e.childCount == 0) continue;
        Rgb b, irr;
        double area = 0;
        for (uint32_t k = 0; k < e.childCount; ++k) {
            const Element& c = elements[e.firstChild + k];
            b += c.radiosity * c.area;
            irr += c.irradiance * c.area;
            area += c.area;
        }
        e.radiosity = area > 0 ? b / area : e.emitted;
        e.irradiance = area > 0 ? irr / area : Rgb();
    }
}

void Impl::pullClusters(bool unit) {
    (void)unit;
    const size_t n = size_t(shCount(clusterOrder));
    std::fill(clusterIntensity.begin(), clusterIntensity.end(), 0.0);
    std::fill(clusterImax.begin(), clusterImax.end(), 0.0);
    double y[shCount(kMaxShOrder)];
    for (size_t ci = clusters.size(); ci-- > 0;) {
        const Cluster& c = clusters[ci];
        double* I = &clusterIntensity[ci * 3 * n];
        double* M = &clusterImax[ci * 3];
        for (uint32_t k = 0; k < c.childCount; ++k) {
            const NodeRef child = clusterChildren[c.firstChild + k];
            if (refKind(child) == NodeKind::Cluster) {
                const size_t cc = refIndex(child);
                for (size_t i = 0; i < 3 * n; ++i) I[i] += clusterIntensity[cc * 3 * n + i];
                for (int ch = 0; ch < 3; ++ch) M[ch] += clusterImax[cc * 3 + size_t(ch)];
            } else {
                // A diffuse element of area A and radiosity B: I(ω) = (B A/π) T_n(ω).
                const Element& e = elements[refIndex(child)];
                shEvaluate(clusterOrder, e.normal, y);
                for (int ch = 0; ch < 3; ++ch) {
                    const double g = e.radiosity[ch] * e.area * kInvPi;
                    M[ch] += g;
                    if (g == 0) continue;
                    double* Ic = I + size_t(ch) * n;
                    for (int l = 0; l <= clusterOrder; ++l) {
                        const double a = g * clusterTangent[size_t(l)];
                        for (int m = -l; m <= l; ++m) Ic[shIndex(l, m)] += a * y[shIndex(l, m)];
                    }
                }
            }
        }
    }
}

void Impl::computeClosure() {
    if (!options.closureNormalisation) {
        for (Element& e : elements) e.closure = 1;
        return;
    }
    // Unit radiosity on every surface: the gathered irradiance of a leaf is then the sum of
    // its form factors, which is 1 for a receiver that sees a closed environment.
    gather(true);
    pushPull(true);
    for (uint32_t li : leaves) {
        Element& e = elements[li];
        uint32_t root = li;
        while (elements[root].parent != kNone) root = elements[root].parent;
        const double sum = e.irradiance.r;
        e.irradiance = Rgb();
        // The factor is bounded to [0.1, 10] so that a receiver whose links are far from
        // resolved cannot amplify noise without limit; isotropic clusters can be off by 4
        // in the direction of a flat cluster's normal (Φ/4π against BA/π).
        if (elements[root].closed && sum > 0.1 && sum < 10.0) e.closure = float(1.0 / sum);
        else e.closure = 1;
    }
}

}  // namespace dirclust::detail
