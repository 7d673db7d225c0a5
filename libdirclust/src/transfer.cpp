// Transfer between two objects (surface elements, clusters, point lights): radiant
// intensity, projected area, the link's form factor and its visibility.
#include <algorithm>
#include <cmath>

#include "dirclust/form_factor.h"
#include "dirclust/light.h"
#include "solver_impl.h"

namespace dirclust::detail {

namespace {

/// Parameter t in [0,1] at which the segment o + t·d (o inside the box) leaves the box.
double segmentExit(const Vec3& o, const Vec3& d, const Vec3& lo, const Vec3& hi) {
    double t = 1;
    for (int a = 0; a < 3; ++a) {
        if (d[a] > 0) t = std::min(t, (hi[a] - o[a]) / d[a]);
        else if (d[a] < 0) t = std::min(t, (lo[a] - o[a]) / d[a]);
    }
    return std::max(0.0, t);
}

uint64_t hashLink(uint64_t seed, NodeRef s, NodeRef r) {
    Rng rng(seed ^ (uint64_t(s) << 32 | r));
    rng.next();
    return rng.next();
}

}  // namespace

Rgb Impl::intensity(NodeRef r, const Vec3& w, bool unit) const {
    switch (refKind(r)) {
        case NodeKind::Light: {
            // Point and spot lights: the spot's angular profile is part of the link's
            // transfer (averaged over the receiver's sample points), so only the colour
            // intensity is returned here.
            const Light& l = lights[refIndex(r)];
            if (unit) return Rgb();
            return l.type == LightType::ShDistribution ? lightIntensity(l, w) : l.intensity;
        }
        case NodeKind::Element: {
            const Element& e = elements[refIndex(r)];
            const double cosine = dot(e.normal, w);
            if (cosine <= 0) return Rgb();
            const double g = e.area * kInvPi * cosine;
            if (unit) return Rgb(g);
            if (e.glossy < 0) return e.radiosity * g;
            const size_t slot = size_t(e.glossy);
            const int order = glossyOrder[slot];
            const size_t n = size_t(shCount(order));
            Rgb out;
            for (int ch = 0; ch < 3; ++ch)
                out[ch] = evalClamped(order, &glossyOut[glossyOffset[slot] + size_t(ch) * n], w) * glossyClampScale[slot][size_t(ch)];
            return out;
        }
        case NodeKind::Cluster: {
            const uint32_t c = refIndex(r);
            const int order = unit ? clusterOrder : clusterIntensityOrder[c];
            const size_t n = size_t(shCount(order));
            double y[shCount(kMaxShOrder)];
            shEvaluate(order, w, y);
            if (unit) {
                const double* P = &clusterProjectedArea[c * n];
                double s = 0;
                for (size_t i = 0; i < n; ++i) s += P[i] * y[i];
                return Rgb(std::max(0.0, s) * kInvPi);
            }
            Rgb out;
            for (int ch = 0; ch < 3; ++ch) {
                const double* I = &clusterIntensity[clusterIntensityOffset[c] + size_t(ch) * n];
                double s = 0;
                for (size_t i = 0; i < n; ++i) s += I[i] * y[i];
                out[ch] = std::max(0.0, s);  // SH ringing must never send negative energy
            }
            return out;
        }
    }
    return {};
}

double Impl::projectedArea(NodeRef r, const Vec3& w) const {
    switch (refKind(r)) {
        case NodeKind::Light: return 0;
        case NodeKind::Element: {
            const Element& e = elements[refIndex(r)];
            return e.area * std::max(0.0, dot(e.normal, w));
        }
        case NodeKind::Cluster: {
            const size_t n = size_t(shCount(clusterOrder));
            double y[shCount(kMaxShOrder)];
            shEvaluate(clusterOrder, w, y);
            const double* P = &clusterProjectedArea[refIndex(r) * n];
            double s = 0;
            for (size_t i = 0; i < n; ++i) s += P[i] * y[i];
            return std::max(0.0, s);
        }
    }
    return 0;
}

Rgb Impl::intensityBound(NodeRef r) const {
    switch (refKind(r)) {
        case NodeKind::Light: {
            const Light& l = lights[refIndex(r)];
            return l.type == LightType::ShDistribution ? Rgb(lightPower[refIndex(r)]) : l.intensity;
        }
        case NodeKind::Element: {
            const Element& e = elements[refIndex(r)];
            if (e.glossy < 0) return e.radiosity * (e.area * kInvPi);
            // |Y_lm| <= √((2l+1)/4π) bounds the SH sum coefficient by coefficient.
            const size_t slot = size_t(e.glossy);
            const int order = glossyOrder[slot];
            const size_t n = size_t(shCount(order));
            Rgb bound;
            for (int ch = 0; ch < 3; ++ch)
                for (int l = 0; l <= order; ++l)
                    for (int m = -l; m <= l; ++m)
                        bound[ch] += std::abs(glossyOut[glossyOffset[slot] + size_t(ch) * n + size_t(shIndex(l, m))]) *
                                     std::sqrt((2 * l + 1) / (4 * kPi));
            return bound;
        }
        case NodeKind::Cluster: {
            const double* m = &clusterImax[size_t(refIndex(r)) * 3];
            return {m[0], m[1], m[2]};
        }
    }
    return {};
}

double Impl::rhoMax(NodeRef r) const {
    switch (refKind(r)) {
        case NodeKind::Element: return elements[refIndex(r)].rho.maxComponent();
        case NodeKind::Cluster: return clusters[refIndex(r)].rhoMax;
        case NodeKind::Light: return 0;
    }
    return 0;
}

double Impl::transmittance(const Vec3& a, const Vec3& b, NodeRef s, NodeRef r) const {
    // Volume analogy (paper 2.4): the segment crosses clusters that act as absorbing media
    // with extinction κ(ω) = (P(ω)+P(−ω))/V (directional) or its spherical mean. Clusters
    // that contain an end of the segment are opened up; the rest are used as volumes once
    // they are small against the segment (or are leaves).
    const Vec3 d = b - a;
    const double len = length(d);
    if (!(len > 0) || clusters.empty()) return 1;
    const Vec3 w = d / len;
    auto ancestorOf = [&](uint32_t c, NodeRef x) {
        uint32_t k = kNone;
        if (refKind(x) == NodeKind::Cluster) k = refIndex(x);
        else if (refKind(x) == NodeKind::Element) {
            uint32_t e = refIndex(x);
            while (elements[e].parent != kNone) e = elements[e].parent;
            k = elements[e].cluster;
        } else return false;
        for (; k != kNone; k = clusters[k].parent)
            if (k == c) return true;
        return false;
    };
    auto isOrInside = [&](uint32_t c, NodeRef x) {
        if (refKind(x) != NodeKind::Cluster) return false;
        for (uint32_t k = c; k != kNone; k = clusters[k].parent)
            if (k == refIndex(x)) return true;
        return false;
    };
    const size_t n = size_t(shCount(clusterOrder));
    double y[shCount(kMaxShOrder)];
    shEvaluate(clusterOrder, w, y);
    double opticalDepth = 0;
    std::vector<uint32_t> stack{0};
    while (!stack.empty()) {
        const uint32_t ci = stack.back();
        stack.pop_back();
        const Cluster& c = clusters[ci];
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
            hasClusterChildren |= refKind(clusterChildren[c.firstChild + k]) == NodeKind::Cluster;
        if ((holdsEnd || !small) && hasClusterChildren) {
            for (uint32_t k = 0; k < c.childCount; ++k) {
                const NodeRef child = clusterChildren[c.firstChild + k];
                if (refKind(child) == NodeKind::Cluster) stack.push_back(refIndex(child));
            }
            continue;
        }
        if (holdsEnd) continue;  // a leaf cluster holding an end: its own surfaces are not in the way
        const double* P = &clusterProjectedArea[size_t(ci) * n];
        double blocking;
        if (options.visibility == VisibilityMode::IsotropicExtinction || clusterOrder == 0) {
            // mean over directions of P(ω)+P(−ω) is 2·(mean of P) = 2·P_00·Y_00
            blocking = 2 * P[0] / std::sqrt(4 * kPi);
        } else {
            // P(ω)+P(−ω) keeps the even bands, doubled.
            blocking = 0;
            for (int l = 0; l <= clusterOrder; l += 2)
                for (int m = -l; m <= l; ++m) blocking += 2 * P[shIndex(l, m)] * y[shIndex(l, m)];
            blocking = std::max(0.0, blocking);
        }
        opticalDepth += blocking / c.volume * (t1 - t0);
    }
    return std::exp(-opticalDepth);
}

void Impl::evaluateLink(Link& link) const {
    const NodeRef s = link.source, r = link.receiver;
    const Vec3 cs = centerOf(s), cr = centerOf(r);
    const Vec3 dir = normalize(cr - cs);
    link.direction = {float(dir.x), float(dir.y), float(dir.z)};
    // Exact (point-to-polygon) transfer needs a uniform diffuse source, and a glossy
    // receiver needs the incoming direction: both use the intensity form.
    const bool exact = refKind(s) == NodeKind::Element && refKind(r) == NodeKind::Element &&
                       elements[refIndex(s)].glossy < 0 && elements[refIndex(r)].glossy < 0;
    link.kind = exact ? LinkKind::Exact : LinkKind::Intensity;
    const int n = options.rays;
    Rng rng(hashLink(options.seed, s, r));
    const int strata = std::max(1, int(std::lround(std::sqrt(double(n)))));
    // The disk-form bound uses the source's projected area toward the receiver: a disk of
    // that area seen face-on gives E⊥ = I/(r² + P/π), which never exceeds the source's
    // radiosity however close the receiver is.
    const double sourceArea = projectedArea(s, dir);
    const double scale = sceneDiagonal;
    // Receiver points in a cluster are drawn in proportion to each surface's projected area
    // toward the source (area sampling accepted with probability max(0, −n·ω)): the visible
    // fraction then weighs surfaces as P_r(−ω) does, so the power the link delivers,
    // E⊥·V·P_r(−ω), counts surfaces hidden inside the receiver once, and surfaces facing
    // away do not shadow the rest.
    // The object a sample lies on, for the ray mask (a subdivision object's coarse elements
    // lie inside its limit surface and must not be shadowed by it).
    // In a small receiver cluster the distribution is tabulated once per link (a CDF over its
    // roots) and sampled with the stratified u3; in a large one, by rejection.
    constexpr uint32_t kTabulated = 32;
    double cdf[kTabulated];
    uint32_t tabulated = 0;
    if (refKind(r) == NodeKind::Cluster) {
        const Cluster& c = clusters[refIndex(r)];
        if (c.rootEnd - c.rootBegin <= kTabulated) {
            double acc = 0;
            for (uint32_t k = c.rootBegin; k < c.rootEnd; ++k) {
                const Element& e = elements[rootOrder[k]];
                acc += e.area * std::max(0.0, -dot(e.normal, dir));
                cdf[k - c.rootBegin] = acc;
            }
            if (acc > 0) tabulated = c.rootEnd - c.rootBegin;
        }
    }
    uint32_t sampleObject = kNone;
    auto sampleReceiver = [&](double u1, double u2, double u3) -> SurfaceSample {
        sampleObject = kNone;
        if (refKind(r) != NodeKind::Cluster) return sampleElement(refIndex(r), u1, u2, u3);
        uint32_t root;
        if (tabulated > 0) {
            const double target = u3 * cdf[tabulated - 1];
            uint32_t k = 0;
            while (k + 1 < tabulated && cdf[k] <= target) ++k;
            root = rootOrder[clusters[refIndex(r)].rootBegin + k];
        } else {
            root = sampledRoot(r, u3);
            for (int attempt = 0; attempt < 16; ++attempt) {
                if (rng.uniform() < std::max(0.0, -dot(elements[root].normal, dir))) break;
                root = sampledRoot(r, rng.uniform());
            }
        }
        sampleObject = elements[root].object;
        if (!hasFine(root)) return sampleElement(root, u1, u2, 0);
        // A coarse subdivision root: its finest face, in proportion to its projected area
        // toward the source too (by rejection), as the flat finest mesh's roots would be.
        SurfaceSample x = sampleElement(root, u1, u2, rng.uniform());
        for (int attempt = 0; attempt < 16; ++attempt) {
            if (rng.uniform() < std::max(0.0, -dot(x.normal, dir))) break;
            x = sampleElement(root, u1, u2, rng.uniform());
        }
        return x;
    };
    uint32_t mask = 0xFFFFFFFFu;
    if (refKind(s) == NodeKind::Element) mask &= Visibility::maskExcluding(scene, elements[refIndex(s)].object);
    if (refKind(r) == NodeKind::Element) mask &= Visibility::maskExcluding(scene, elements[refIndex(r)].object);
    Segment segments[64];
    double kernel[64];
    double sum = 0, kmin = 1e300, kmax = 0;
    // A coarse subdivision receiver is curved: the form factor varies over it with its
    // normal far more than over a flat face, and a few sample points would make a noisy
    // link. Control variate: the unoccluded form factor to the source's polygon, G(x),
    // whose mean over the receiver is integrated separately with more points (no rays);
    // transfer = mean(K·V − G) + mean G, unbiased, and exact when nothing is in the way.
    const bool controlled = exact && hasFine(refIndex(r));
    double control[64];
    double controlSum = 0;
    auto unoccluded = [&](const SurfaceSample& at) {
        const Element& es = elements[refIndex(s)];
        return dot(at.point - es.center, es.normal) > 0 ? pointToPolygonFormFactor(at.point, at.normal, es.corners.data(), es.count) : 0.0;
    };
    int blockedCount = 0;
    // Links refined from a partially visible parent get four times the rays: partial
    // visibility is where the estimate is noisy. The decision uses the parent's samples,
    // not the link's own, so the estimate stays unbiased.
    const int total = (link.boosted ? 4 : 1) * n;
    {
    for (int base = 0; base < total; base += 64) {
        const int batch = std::min(64, total - base);
        for (int j = 0; j < batch; ++j) {
            const int k = base + j;
            // Receiver and source points jittered within strata: an unbiased stratified
            // estimate. (Stratum centres would alias with regular occluders, such as a grid
            // of cubes whose gaps line up with them, and bias the visibility.)
            const double su = ((k % strata) + rng.uniform()) / strata;
            const double sv = (((k / strata) % strata) + rng.uniform()) / strata;
            const double ju = ((k % strata) + rng.uniform()) / strata;
            const double jv = (((k / strata) % strata) + rng.uniform()) / strata;
            const SurfaceSample xs = sampleReceiver(su, sv, (k + rng.uniform()) / total);
            const Vec3 x = xs.point;
            uint32_t segmentMask = mask;
            if (sampleObject != kNone) segmentMask &= Visibility::maskExcluding(scene, sampleObject);
            Vec3 y;
            SurfaceSample ys;
            if (refKind(s) == NodeKind::Cluster) {
                const uint32_t root = sampledRoot(s, rng.uniform());
                segmentMask &= Visibility::maskExcluding(scene, elements[root].object);
                y = sampleElement(root, ju, jv, hasFine(root) ? rng.uniform() : 0).point;
            } else if (refKind(s) == NodeKind::Element) {
                ys = sampleElement(refIndex(s), ju, jv, rng.uniform());
                y = ys.point;
            } else {
                y = samplePoint(s, ju, jv, rng.uniform());
            }
            if (exact) {
                const Element& es = elements[refIndex(s)];
                // The receiving point's own normal (a coarse subdivision element's points
                // lie on its finest faces). A coarse subdivision source: the form factor of
                // the finest face its sample point lies on, over the probability of drawing
                // it (a/A), an unbiased estimate of the whole curved surface's.
                const Vec3* poly = es.corners.data();
                int polyCount = es.count;
                Vec3 sc = es.center, sn = es.normal;
                double weight = 1;
                std::array<Vec3, 4> fineCorners;
                if (ys.fine != kNone) {
                    const FineSurface& fs = fineSurfaces[es.object];
                    const FineFace f = fineFace(es.object, ys.fine, es.back);
                    fineCorners = f.corners;
                    poly = fineCorners.data();
                    polyCount = f.count;
                    sc = f.center;
                    sn = f.normal;
                    weight = (fs.areaPrefix[es.fineEnd] - fs.areaPrefix[es.fineBegin]) / fs.area(ys.fine);
                }
                // A one-sided source radiates only into the half-space in front of it: a
                // receiving point behind its plane (a surface under another) gets nothing.
                kernel[j] = dot(x - sc, sn) > 0 ? weight * pointToPolygonFormFactor(x, xs.normal, poly, polyCount) : 0.0;
                if (controlled) control[j] = poly == es.corners.data() ? kernel[j] : unoccluded(xs);
            } else {
                // Point-to-point factor 1/r², bounded as r → 0 by the disk form
                // 1/(r² + P_s/π) so close objects can never gain energy.
                kernel[j] = 1.0 / (lengthSquared(x - y) + sourceArea * kInvPi);
                if (refKind(s) == NodeKind::Light && lights[refIndex(s)].type == LightType::Spot)
                    kernel[j] *= spotProfile(lights[refIndex(s)], dot(lights[refIndex(s)].direction, normalize(x - y)));
            }
            Segment& seg = segments[j];
            seg.origin = y;
            seg.direction = x - y;
            const double len = length(seg.direction);
            // Offsets relative to the segment and the scene keep the test scale-invariant.
            const double eps = std::min(1e-4, 1e-6 * scale / std::max(len, 1e-300));
            double t0 = eps;
            const double t1 = 1 - eps;
            // On the source side, the part of the segment inside a source cluster's bounds
            // is not tested (paper 3.2: intra-cluster visibility is not treated; the
            // cluster's intensity already counts only surfaces facing the receiver), or its
            // surfaces facing away would shadow the ones that radiate. The receiver side is
            // tested in full: clipping it too would deliver light to surfaces covered inside
            // the receiver on top of the ones covering them, creating energy. (Sampling
            // source points by intensity instead of clipping was measured as well: on
            // `cubes` it halves the light reaching the ceiling against the reference.)
            if (refKind(s) == NodeKind::Cluster) {
                const Cluster& c = clusters[refIndex(s)];
                t0 = std::max(t0, segmentExit(y, x - y, c.lo, c.hi));
            }
            seg.tNear = float(t0);
            seg.mask = segmentMask;
            seg.tFar = float(std::max(t0, t1));
        }
        uint8_t blocked[64];
        if (options.visibility == VisibilityMode::Rays) {
            visibility->occluded(segments, size_t(batch), blocked);
            for (int j = 0; j < batch; ++j) {
                const double v = blocked[j] ? 0.0 : 1.0;
                blockedCount += blocked[j];
                kmin = std::min(kmin, kernel[j]);
                kmax = std::max(kmax, kernel[j]);
                sum += kernel[j] * v;
                if (controlled) controlSum += control[j];
            }
        } else {
            for (int j = 0; j < batch; ++j) {
                const double tau = transmittance(segments[j].origin, segments[j].origin + segments[j].direction, s, r);
                kmin = std::min(kmin, kernel[j]);
                kmax = std::max(kmax, kernel[j]);
                sum += kernel[j] * tau;
                if (controlled) controlSum += control[j];
            }
        }
    }
    }
    double mean = sum / total;
    if (controlled) {
        constexpr int kControlPoints = 32;
        double g = 0;
        for (int m = 0; m < kControlPoints; ++m) {
            const double u1 = rng.uniform(), u2 = rng.uniform();
            g += unoccluded(sampleElement(refIndex(r), u1, u2, (m + rng.uniform()) / kControlPoints));
        }
        mean = std::max(0.0, mean - controlSum / total + g / kControlPoints);
    }
    link.transfer = float(mean);
    double spread = kmax > 0 ? (kmax - kmin) / (kmax + kmin) : 0;
    if (blockedCount > 0 && blockedCount < total) spread += 0.5;  // partial visibility
    link.spread = float(std::min(1.0, spread));
    link.partial = blockedCount > 0 && blockedCount < total;
    link.evaluated = true;
}

}  // namespace dirclust::detail
