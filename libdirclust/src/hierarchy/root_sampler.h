// Drawing the roots (input faces) of a cluster in proportion to their projected area, or
// power, toward a direction: the sample points of a link's cluster ends (links/evaluate.cpp).
#pragma once

#include <algorithm>
#include <cmath>

#include "hierarchy/hierarchy.h"
#include "rng.h"

namespace dirclust::detail {

/// Draws the roots of a cluster in proportion to their projected area toward `facing`
/// (A·max(0, n·facing)), times their radiosity if `byPower`: from a table over the roots
/// in a small cluster; in a large one by rejection from the signed-axis tables
/// (Hierarchy::AxisTables), whose mixture Σ_a |f_a| w max(0, ±n_a) bounds w max(0, n·f) from
/// above and equals it for axis-aligned faces. (Drawing by area or power alone and
/// accepting with max(0, n·f) took 12 draws a root on `cubes`, where the lit faces look
/// away from most receivers, and hit the cap of 16 often.) Not a cluster: nothing to draw.
class RootSampler {
public:
    RootSampler(const Hierarchy& h, NodeRef node, const Vec3& facing, bool byPower)
        : h_(h), facing_(facing), byPower_(byPower) {
        if (refKind(node) != NodeKind::Cluster) return;
        cluster_ = refIndex(node);
        const Cluster& c = h.clusters[cluster_];
        if (c.rootEnd - c.rootBegin > kTabulated) {
            const Hierarchy::AxisTables& tables = byPower ? h.rootAxisPower : h.rootAxisArea;
            for (int a = 0; a < 3; ++a) {
                table_[a] = 2 * a + (facing[a] < 0 ? 1 : 0);
                const std::vector<double>& prefix = tables.prefix[size_t(table_[a])];
                mixture_[a] = std::abs(facing[a]) * (prefix[c.rootEnd] - prefix[c.rootBegin]);
                mixtureTotal_ += mixture_[a];
            }
            return;
        }
        double acc = 0;
        for (uint32_t k = c.rootBegin; k < c.rootEnd; ++k) {
            const Element& e = h.elements[h.rootOrder[k]];
            acc += e.area * std::max(0.0, dot(e.normal, facing)) * (byPower ? e.radiosity.sum() : 1.0);
            cdf_[k - c.rootBegin] = acc;
        }
        if (acc > 0) tabulated_ = c.rootEnd - c.rootBegin;
    }
    /// A root; `u` is used for the table (stratified by the caller) or the first draw.
    uint32_t root(double u, Rng& rng) const {
        const Cluster& c = h_.clusters[cluster_];
        if (tabulated_ > 0) {
            const double target = u * cdf_[tabulated_ - 1];
            uint32_t k = 0;
            while (k + 1 < tabulated_ && cdf_[k] <= target) ++k;
            return h_.rootOrder[c.rootBegin + k];
        }
        const NodeRef node = makeRef(NodeKind::Cluster, cluster_);
        if (!(mixtureTotal_ > 0)) {
            // Nothing below faces `facing` (or no table: a small cluster of zero weight):
            // by area or power alone; the pair's kernel is then zero.
            return byPower_ ? h_.sampledRootByPower(node, u) : h_.sampledRoot(node, u);
        }
        const Hierarchy::AxisTables& tables = byPower_ ? h_.rootAxisPower : h_.rootAxisArea;
        uint32_t root = 0;
        for (int attempt = 0; attempt < 16; ++attempt) {
            // The axis by the mixture's weights; the rest of the draw places the root in it.
            double v = (attempt == 0 ? u : rng.uniform()) * mixtureTotal_;
            int a = 0;
            while (a < 2 && (v >= mixture_[a] || mixture_[a] <= 0)) {
                v -= mixture_[a];
                ++a;
            }
            const double within = mixture_[a] > 0 ? std::clamp(v / mixture_[a], 0.0, 1.0 - 1e-16) : 0.0;
            const size_t t = size_t(table_[a]);
            root = h_.sampledRootIn(tables.prefix[t], tables.guide[t], node, within);
            const Vec3& n = h_.elements[root].normal;
            double envelope = 0;
            for (int b = 0; b < 3; ++b) envelope += std::abs(facing_[b]) * std::max(0.0, (table_[b] % 2 ? -1.0 : 1.0) * n[b]);
            if (rng.uniform() * envelope < std::max(0.0, dot(n, facing_))) break;
        }
        return root;
    }
    /// A point on `root`. A coarse subdivision root: on its finest faces, in proportion to
    /// their projected area too (by rejection), as the flat finest mesh's roots would be.
    SurfaceSample point(uint32_t root, double u1, double u2, Rng& rng) const {
        if (!h_.hasFine(root)) return h_.sampleElement(root, u1, u2, 0);
        SurfaceSample x = h_.sampleElement(root, u1, u2, rng.uniform());
        for (int attempt = 0; attempt < 16; ++attempt) {
            if (rng.uniform() < std::max(0.0, dot(x.normal, facing_))) break;
            x = h_.sampleElement(root, u1, u2, rng.uniform());
        }
        return x;
    }

private:
    static constexpr uint32_t kTabulated = 32;
    const Hierarchy& h_;
    Vec3 facing_;
    bool byPower_;
    uint32_t cluster_ = kNone;
    double cdf_[kTabulated];
    uint32_t tabulated_ = 0;
    int table_[3] = {0, 2, 4};        ///< the signed-axis table of each axis (facing's sign)
    double mixture_[3] = {0, 0, 0};   ///< |facing_a| × the cluster's weight in that table
    double mixtureTotal_ = 0;
};

}  // namespace dirclust::detail
