// Points on the hierarchy's nodes: on an element (or its finest faces), on a cluster's
// surfaces in proportion to area or power (prefix sums over the roots in cluster-tree
// order, with guide tables), and the signed-axis tables of root_sampler.h.
#include <algorithm>
#include <cmath>

#include "hierarchy/hierarchy.h"

namespace dirclust::detail {

namespace {

/// A point on a flat triangle or (bilinear) quad.
Vec3 pointOn(const std::array<Vec3, 4>& p, int count, double u1, double u2) {
    if (count == 4) {
        const Vec3 a = p[0] + (p[1] - p[0]) * u1;
        const Vec3 b = p[3] + (p[2] - p[3]) * u1;
        return a + (b - a) * u2;
    }
    const double s = std::sqrt(u1);
    return p[0] * (1 - s) + p[1] * (s * (1 - u2)) + p[2] * (s * u2);
}

/// Guide table (cutpoint method): bucket b of [0, total) starts at the first root whose
/// prefix interval reaches b·total/G. A lookup then walks a few entries instead of a binary
/// search over the whole cluster (sampledRoot was 12% of a `cubes` solve).
void buildGuide(const std::vector<double>& prefix, std::vector<uint32_t>& guide) {
    const size_t count = prefix.empty() ? 0 : prefix.size() - 1;
    guide.assign(count + 1, 0);
    const double total = prefix.empty() ? 0 : prefix.back();
    if (count == 0 || !(total > 0)) return;
    size_t k = 0;
    for (size_t b = 0; b <= count; ++b) {
        const double t = total * double(b) / double(count);
        while (k + 1 < count && prefix[k + 1] <= t) ++k;
        guide[b] = uint32_t(k);
    }
}

}  // namespace

void Hierarchy::buildRootGuide() {
    buildGuide(rootAreaPrefix, rootGuide);
    buildAxisTables(rootAxisArea, false);
}

void Hierarchy::updateRootPower() {
    rootPowerPrefix.assign(rootOrder.size() + 1, 0.0);
    for (size_t i = 0; i < rootOrder.size(); ++i) {
        const Element& e = elements[rootOrder[i]];
        rootPowerPrefix[i + 1] = rootPowerPrefix[i] + e.area * std::max(0.0, e.radiosity.sum());
    }
    buildGuide(rootPowerPrefix, rootPowerGuide);
    if (!clusters.empty()) buildAxisTables(rootAxisPower, true);
}

void Hierarchy::buildAxisTables(AxisTables& tables, bool byPower) {
    for (int t = 0; t < 6; ++t) {
        const int axis = t / 2;
        const double sign = t % 2 ? -1.0 : 1.0;
        std::vector<double>& prefix = tables.prefix[size_t(t)];
        prefix.assign(rootOrder.size() + 1, 0.0);
        for (size_t i = 0; i < rootOrder.size(); ++i) {
            const Element& e = elements[rootOrder[i]];
            const double w = e.area * (byPower ? std::max(0.0, e.radiosity.sum()) : 1.0);
            prefix[i + 1] = prefix[i] + w * std::max(0.0, sign * e.normal[axis]);
        }
        buildGuide(prefix, tables.guide[size_t(t)]);
    }
}

bool Hierarchy::radiates(NodeRef r) const {
    if (refKind(r) != NodeKind::Cluster) return true;
    const Cluster& c = clusters[refIndex(r)];
    return !rootPowerPrefix.empty() && rootPowerPrefix[c.rootEnd] > rootPowerPrefix[c.rootBegin];
}

uint32_t Hierarchy::sampledRoot(NodeRef r, double u) const { return sampledRootIn(rootAreaPrefix, rootGuide, r, u); }

uint32_t Hierarchy::sampledRootByPower(NodeRef r, double u) const { return sampledRootIn(rootPowerPrefix, rootPowerGuide, r, u); }

uint32_t Hierarchy::sampledRootIn(const std::vector<double>& prefix, const std::vector<uint32_t>& guide, NodeRef r, double u) const {
    const Cluster& c = clusters[refIndex(r)];
    const double a0 = prefix[c.rootBegin], a1 = prefix[c.rootEnd];
    const double target = a0 + u * (a1 - a0);
    // The first root k with prefix[k+1] > target (as upper_bound would find), clamped to the
    // cluster's range. The guide's entries narrow the range when they are consistent with
    // the target (rounding can make them not: then the whole cluster is searched).
    const size_t count = rootOrder.size();
    const double total = prefix[count];
    // The answer lies between the guide's entries for the target's bucket and the next
    // one, searched by bisection: a walk could cross long runs of zero-weight roots (the
    // faces a signed-axis table gives no weight).
    size_t lo = c.rootBegin, hi = c.rootEnd - 1;
    if (total > 0) {
        const size_t b = size_t(std::clamp(std::floor(target / total * double(count)), 0.0, double(count)));
        const size_t g0 = guide[b], g1 = guide[std::min(b + 1, count)];
        if (g0 > lo && g0 <= hi && prefix[g0] <= target) lo = g0;
        if (g1 >= lo && g1 < hi && prefix[g1 + 1] > target) hi = g1;
    }
    const auto first = prefix.begin() + std::ptrdiff_t(lo) + 1, last = prefix.begin() + std::ptrdiff_t(hi) + 1;
    const size_t k = size_t(std::upper_bound(first, last, target) - prefix.begin()) - 1;
    return rootOrder[std::min(std::max(k, lo), hi)];
}

SurfaceSample Hierarchy::sampleElement(uint32_t index, double u1, double u2, double u3) const {
    const Element& e = elements[index];
    if (e.fineBegin == kNone) return {pointOn(e.corners, e.count, u1, u2), e.normal, kNone};
    // Area-weighted over the finest descendants: the element measures the surface the
    // finest mesh would, not the flat face between its corners (which lies inside it).
    const FineSurface& fs = fineSurfaces[e.object];
    const double a0 = fs.areaPrefix[e.fineBegin], a1 = fs.areaPrefix[e.fineEnd];
    const double target = a0 + u3 * (a1 - a0);
    auto it = std::upper_bound(fs.areaPrefix.begin() + e.fineBegin + 1, fs.areaPrefix.begin() + e.fineEnd + 1, target);
    uint32_t k = uint32_t(it - fs.areaPrefix.begin()) - 1;
    k = std::min(std::max(k, e.fineBegin), e.fineEnd - 1);
    // On the two triangles the visibility scene holds (v0 v1 v2, v0 v2 v3), not on the
    // bilinear patch, so that a point's own surface cannot shadow it.
    const FineFace f = fineFace(e.object, k, e.back);
    const auto& p = f.corners;
    std::array<Vec3, 4> tri = p;
    if (f.count == 4) {
        const double t1 = length(cross(p[1] - p[0], p[2] - p[0])), t2 = length(cross(p[2] - p[0], p[3] - p[0]));
        const double share = t1 + t2 > 0 ? t1 / (t1 + t2) : 0.5;
        if (u1 < share) {
            u1 = u1 / share;
        } else {
            u1 = share < 1 ? (u1 - share) / (1 - share) : 0.0;
            tri = {p[0], p[2], p[3], p[3]};
        }
        u1 = std::min(u1, 1.0);
    }
    return {pointOn(tri, 3, u1, u2), f.normal, k};
}

Vec3 Hierarchy::samplePoint(NodeRef r, double u1, double u2, double u3) const {
    if (refKind(r) == NodeKind::Light) return lights[refIndex(r)].position;
    if (refKind(r) == NodeKind::Cluster) {
        // An area-weighted point on the surfaces inside the cluster: u3 chooses the root, and
        // its place within the root's share of the area the point's finest face.
        const Cluster& c = clusters[refIndex(r)];
        const double target = rootAreaPrefix[c.rootBegin] + u3 * (rootAreaPrefix[c.rootEnd] - rootAreaPrefix[c.rootBegin]);
        auto it = std::upper_bound(rootAreaPrefix.begin() + c.rootBegin + 1, rootAreaPrefix.begin() + c.rootEnd + 1, target);
        const size_t k = std::min<size_t>(std::max<size_t>(size_t(it - rootAreaPrefix.begin()) - 1, c.rootBegin), c.rootEnd - 1);
        const double w = rootAreaPrefix[k + 1] - rootAreaPrefix[k];
        const double v = w > 0 ? std::clamp((target - rootAreaPrefix[k]) / w, 0.0, 1.0) : 0.0;
        return sampleElement(rootOrder[k], u1, u2, v).point;
    }
    return sampleElement(refIndex(r), u1, u2, u3).point;
}

}  // namespace dirclust::detail
