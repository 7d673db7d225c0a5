// Visibility by extinction (paper 2.4): clusters between a link's ends absorb light as
// volumes, with the extinction coefficient κ(ω) = (P(ω)+P(−ω))/V of their projected area.
#include <algorithm>
#include <cmath>
#include <vector>

#include "links/evaluate.h"

namespace dirclust::detail {

double LinkEvaluator::transmittance(const Vec3& a, const Vec3& b, NodeRef s, NodeRef r) const {
    // Volume analogy (paper 2.4): the segment crosses clusters that act as absorbing media
    // with extinction κ(ω) = (P(ω)+P(−ω))/V (directional) or its spherical mean. Clusters
    // that contain an end of the segment are opened up; the rest are used as volumes once
    // they are small against the segment (or are leaves).
    const Vec3 d = b - a;
    const double len = length(d);
    if (!(len > 0) || h.clusters.empty()) return 1;
    const Vec3 w = d / len;
    auto ancestorOf = [&](uint32_t c, NodeRef x) {
        uint32_t k = kNone;
        if (refKind(x) == NodeKind::Cluster) k = refIndex(x);
        else if (refKind(x) == NodeKind::Element) {
            uint32_t e = refIndex(x);
            while (h.elements[e].parent != kNone) e = h.elements[e].parent;
            k = h.elements[e].cluster;
        } else return false;
        for (; k != kNone; k = h.clusters[k].parent)
            if (k == c) return true;
        return false;
    };
    auto isOrInside = [&](uint32_t c, NodeRef x) {
        if (refKind(x) != NodeKind::Cluster) return false;
        for (uint32_t k = c; k != kNone; k = h.clusters[k].parent)
            if (k == refIndex(x)) return true;
        return false;
    };
    const size_t n = size_t(shCount(h.clusterOrder));
    double y[shCount(kMaxShOrder)];
    shEvaluate(h.clusterOrder, w, y);
    double opticalDepth = 0;
    std::vector<uint32_t> stack{0};
    while (!stack.empty()) {
        const uint32_t ci = stack.back();
        stack.pop_back();
        const Cluster& c = h.clusters[ci];
        if (isOrInside(ci, s) || isOrInside(ci, r)) continue;
        // Slab test of the segment against the box.
        double t0 = 0, t1 = len;
        for (int axis = 0; axis < 3 && t0 <= t1; ++axis) {
            const double o = a[axis], dir = w[axis];
            if (std::abs(dir) < 1e-300) {
                if (o < c.lo[axis] || o > c.hi[axis]) t1 = -1;
                continue;
            }
            double ta = (c.lo[axis] - o) / dir, tb = (c.hi[axis] - o) / dir;
            if (ta > tb) std::swap(ta, tb);
            t0 = std::max(t0, ta);
            t1 = std::min(t1, tb);
        }
        if (t1 <= t0) continue;
        const bool holdsEnd = ancestorOf(ci, s) || ancestorOf(ci, r);
        const bool small = c.radius < 0.25 * len;
        bool hasClusterChildren = false;
        for (uint32_t k = 0; k < c.childCount; ++k)
            hasClusterChildren |= refKind(h.clusterChildren[c.firstChild + k]) == NodeKind::Cluster;
        if ((holdsEnd || !small) && hasClusterChildren) {
            for (uint32_t k = 0; k < c.childCount; ++k) {
                const NodeRef child = h.clusterChildren[c.firstChild + k];
                if (refKind(child) == NodeKind::Cluster) stack.push_back(refIndex(child));
            }
            continue;
        }
        if (holdsEnd) continue;  // a leaf cluster holding an end: its own surfaces are not in the way
        const double* P = &h.clusterProjectedArea[size_t(ci) * n];
        double blocking;
        if (options.visibility == VisibilityMode::IsotropicExtinction || h.clusterOrder == 0) {
            // mean over directions of P(ω)+P(−ω) is 2·(mean of P) = 2·P_00·Y_00
            blocking = 2 * P[0] / std::sqrt(4 * kPi);
        } else {
            // P(ω)+P(−ω) keeps the even bands, doubled.
            blocking = 0;
            for (int l = 0; l <= h.clusterOrder; l += 2)
                for (int m = -l; m <= l; ++m) blocking += 2 * P[shIndex(l, m)] * y[shIndex(l, m)];
            blocking = std::max(0.0, blocking);
        }
        opticalDepth += blocking / c.volume * (t1 - t0);
    }
    return std::exp(-opticalDepth);
}

}  // namespace dirclust::detail
