// Transfer between two objects (surface elements, clusters, point lights): radiant
// intensity, projected area, the link's form factor and its visibility.
#include <algorithm>
#include <array>
#include <cmath>

#include "dirclust/form_factor.h"
#include "dirclust/light.h"
#include "hierarchy/root_sampler.h"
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

/// The state of a link's random stream: the seed, then each end, through SplitMix64's
/// output function in turn. (seed ^ (s << 32 | r) gave seed 2 on a link the stream seed 1
/// gives the link to the receiver r ^ 3, often a sibling element of nearly the same
/// geometry, so runs with different seeds were far from independent: they understated the
/// spread of results, and hid a heavy-tailed estimator that 1 independent stream in 6
/// exposed, refine.cpp tooClose.)
uint64_t hashLink(uint64_t seed, NodeRef s, NodeRef r) {
    Rng a(seed);
    Rng b(a.next() ^ s);
    Rng c(b.next() ^ r);
    return c.next();
}

}  // namespace

double Impl::transmittance(const Vec3& a, const Vec3& b, NodeRef s, NodeRef r) const {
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

int Impl::samplesOf(const Link& link) const {
    int n = options.rays;
    // Links refined from a partially visible parent get four times the rays: partial
    // visibility is where the estimate is noisy. The decision uses the parent's samples,
    // not the link's own, so the estimate stays unbiased.
    if (link.boosted) n *= 4;
    // Point lights' links carry the direct light, the largest transfers there are, and
    // their only noise is visibility (the source is a point). Four times the rays: on
    // `cubes`, where the spot's light reaches the inner faces through the gaps between the
    // cubes, the face error went from 8.7% to 7.0% (twice the rays: 7.5%), for 12% more
    // time.
    if (refKind(link.source) == NodeKind::Light) n *= 4;
    return std::min(n, 4096);  // the permutation tables' size
}

void Impl::evaluateLink(Link& link) const {
    const NodeRef s = link.source, r = link.receiver;
    const Vec3 cs = h.centerOf(s), cr = h.centerOf(r);
    const Vec3 dir = normalize(cr - cs);
    link.direction = {float(dir.x), float(dir.y), float(dir.z)};
    // Exact (point-to-polygon) transfer needs a uniform diffuse source, and a glossy
    // receiver needs the incoming direction: both use the intensity form.
    const bool exact = refKind(s) == NodeKind::Element && refKind(r) == NodeKind::Element &&
                       h.elements[refIndex(s)].glossy < 0 && h.elements[refIndex(r)].glossy < 0;
    link.kind = exact ? LinkKind::Exact : LinkKind::Intensity;
    const int n = options.rays;
    Rng rng(hashLink(options.seed, s, r));
    const int strata = std::max(1, int(std::lround(std::sqrt(double(n)))));
    // The disk-form bound uses the source's projected area toward the receiver: a disk of
    // that area seen face-on gives E⊥ = I/(r² + P/π), which never exceeds the source's
    // radiosity however close the receiver is.
    const double sourceArea = h.projectedArea(s, dir);
    const double scale = h.sceneDiagonal;
    // Points in a cluster are drawn in proportion to each surface's projected area toward
    // the other end, on both sides of the link (area sampling accepted with probability
    // T_n(±ω)). On the receiver side the visible fraction then weighs surfaces as P_r(−ω)
    // does, so the power the link delivers, E⊥·V·P_r(−ω), counts surfaces hidden inside the
    // receiver once, and surfaces facing away do not shadow the rest. On the source side
    // the points are where I_s(ω) comes from (the surfaces facing the receiver), so the
    // mean of 1/r² is taken over them: with points spread over the whole source, two cubes
    // a gap of 0.6 sides apart exchanged 0.19 of the light where the exact face-to-face
    // form factor is 0.36, and `cubes` lost a quarter of its interreflected light.
    // A cluster source's points are drawn by projected area times radiosity (B_i P_i(ω)),
    // and its visibility tested in full (see the segments below). Before it has any
    // radiosity (first pass, no emitter inside), by projected area, with the source part of
    // the segments untested; the link is then evaluated again once it has.
    const bool weighted = refKind(s) == NodeKind::Cluster && options.visibility == VisibilityMode::Rays && h.radiates(s);
    RootSampler receiverRoots(h, r, -dir, false), sourceRoots(h, s, dir, weighted);
    // The object a receiver sample lies on, for the ray mask (a subdivision object's coarse
    // elements lie inside its limit surface and must not be shadowed by it).
    uint32_t sampleObject = kNone;
    auto sampleReceiver = [&](double u1, double u2, double u3, Rng& g) -> SurfaceSample {
        sampleObject = kNone;
        if (refKind(r) != NodeKind::Cluster) return h.sampleElement(refIndex(r), u1, u2, u3);
        const uint32_t root = receiverRoots.root(u3, g);
        sampleObject = h.elements[root].object;
        return receiverRoots.point(root, u1, u2, g);
    };
    // A point on the source, its surface (none for a light) and the object it lies on.
    uint32_t sourceObject = kNone;
    auto sampleSource = [&](double u1, double u2, Rng& g) -> SurfaceSample {
        sourceObject = kNone;
        if (refKind(s) == NodeKind::Cluster) {
            const uint32_t root = sourceRoots.root(g.uniform(), g);
            sourceObject = h.elements[root].object;
            return sourceRoots.point(root, u1, u2, g);
        }
        if (refKind(s) == NodeKind::Element) return h.sampleElement(refIndex(s), u1, u2, g.uniform());
        return {h.samplePoint(s, u1, u2, g.uniform()), Vec3(), kNone};
    };
    uint32_t mask = 0xFFFFFFFFu;
    if (refKind(s) == NodeKind::Element) mask &= Visibility::maskExcluding(scene, h.elements[refIndex(s)].object);
    if (refKind(r) == NodeKind::Element) mask &= Visibility::maskExcluding(scene, h.elements[refIndex(r)].object);
    Segment segments[64];
    double kernel[64], pairWeight[64];
    // Exact links: the mean unoccluded form factor and the kernel-weighted visible fraction.
    double unoccludedSum = 0, weightSum = 0, visibleWeight = 0;
    double sum = 0, kmin = 1e300, kmax = 0;
    // A coarse subdivision receiver is curved: the form factor varies over it with its
    // normal far more than over a flat face, and a few sample points would make a noisy
    // link. Control variate: the unoccluded form factor to the source's polygon, G(x),
    // whose mean over the receiver is integrated separately with more points (no rays);
    // transfer = mean(K·V − G) + mean G, unbiased, and exact when nothing is in the way.
    const bool controlled = exact && h.hasFine(refIndex(r));
    double control[64];
    double controlSum = 0;
    auto unoccluded = [&](const SurfaceSample& at) {
        const Element& es = h.elements[refIndex(s)];
        return dot(at.point - es.center, es.normal) > 0 ? pointToPolygonFormFactor(at.point, at.normal, es.corners.data(), es.count) : 0.0;
    };
    // The kernel of one sample pair (x on the receiver, y on the source), unoccluded;
    // `control`, when given, receives the control variate's value there.
    auto kernelOf = [&](const SurfaceSample& xs, const SurfaceSample& ys, double* control) -> double {
        const Vec3 x = xs.point;
        if (exact) {
            const Element& es = h.elements[refIndex(s)];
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
                const FineSurface& fs = h.fineSurfaces[es.object];
                const FineFace f = h.fineFace(es.object, ys.fine, es.back);
                fineCorners = f.corners;
                poly = fineCorners.data();
                polyCount = f.count;
                sc = f.center;
                sn = f.normal;
                weight = (fs.areaPrefix[es.fineEnd] - fs.areaPrefix[es.fineBegin]) / fs.area(ys.fine);
            }
            // A one-sided source radiates only into the half-space in front of it: a
            // receiving point behind its plane (a surface under another) gets nothing.
            const double k = dot(x - sc, sn) > 0 ? weight * pointToPolygonFormFactor(x, xs.normal, poly, polyCount) : 0.0;
            if (control) *control = poly == es.corners.data() ? k : unoccluded(xs);
            return k;
        }
        // A pair whose points face away from each other exchanges nothing, whatever the
        // link's central direction says (the cosines are taken along it). Its ray would
        // pass through the surfaces' own objects, which the ray mask leaves out: from the
        // lit faces of a block of cubes to the part of the ceiling behind them, through
        // the cubes (8% of the ceiling's light on `cubes`).
        const Vec3 yx = x - ys.point;
        if (refKind(s) != NodeKind::Light && dot(ys.normal, yx) <= 0) return 0.0;
        if (dot(xs.normal, yx) >= 0) return 0.0;
        // Point-to-point factor 1/r², bounded as r → 0 by the disk form
        // 1/(r² + P_s/π) so close objects can never gain energy: the on-axis form factor of
        // a disk of the source's projected area, whose cosines it includes. (The cosines of
        // each pair instead, with the disk form of one pair's share of P_s, were measured:
        // the source's as an importance ratio to the cosine along the link, and the
        // receiver's in full on a face or as a ratio on a cluster. That is exact for two
        // facing squares at 1024 rays, but depends on the ray count through the disk term,
        // and left the 4×4×4 block 5% and `cubes` 9% short of light; with the source's
        // ratio only, the facing squares got 30% too much.)
        double k = 1.0 / (lengthSquared(yx) + sourceArea * kInvPi);
        if (refKind(s) == NodeKind::Light && h.lights[refIndex(s)].type == LightType::Spot)
            k *= spotProfile(h.lights[refIndex(s)], dot(h.lights[refIndex(s)].direction, normalize(x - ys.point)));
        return k;
    };
    int blockedCount = 0;
    double tauSum = 0;
    const int total = samplesOf(link);
    // Receiver and source points are jittered within strata (strata × strata cells of each
    // end's parameter square; stratum centres would alias with regular occluders, such as a
    // grid of cubes whose gaps line up with them). For the mean to be unbiased every sample
    // pair must be distributed as the product of the two ends' distributions: sample k
    // takes receiver cell (k + o_r) mod cells and source cell (π_s(k) + o_s) mod cells, and
    // receiver root stratum π_u(k), with random offsets o and permutations π drawn per
    // link. (With the same cell index on both ends, each receiver point was paired with the
    // same part of the source and each root stratum with the same part of its root; and a
    // ray count that is not a square, such as 8, never sampled the last cells.)
    const int cells = strata * strata;
    const double cellArea = exact ? h.elements[refIndex(s)].area / cells : 0.0;
    const int receiverOffset = int(rng.below(uint32_t(cells))), sourceOffset = int(rng.below(uint32_t(cells)));
    std::array<uint16_t, 4 * 1024> sourcePerm, rootPerm;
    for (int k = 0; k < total; ++k) sourcePerm[size_t(k)] = rootPerm[size_t(k)] = uint16_t(k);
    for (int k = total - 1; k > 0; --k) {
        std::swap(sourcePerm[size_t(k)], sourcePerm[rng.below(uint32_t(k + 1))]);
        std::swap(rootPerm[size_t(k)], rootPerm[rng.below(uint32_t(k + 1))]);
    }
    {
    for (int base = 0; base < total; base += 64) {
        const int batch = std::min(64, total - base);
        // With rays, only pairs with something to carry (facing away: intensity links only)
        // get a segment, packed in order (castIndex: their pairs).
        const bool rays = options.visibility == VisibilityMode::Rays;
        int castIndex[64], cast = 0;
        for (int j = 0; j < batch; ++j) {
            const int k = base + j;
            const int rc = (k + receiverOffset) % cells, sc = (sourcePerm[size_t(k)] + sourceOffset) % cells;
            const double su = ((rc % strata) + rng.uniform()) / strata;
            const double sv = ((rc / strata) + rng.uniform()) / strata;
            const double ju = ((sc % strata) + rng.uniform()) / strata;
            const double jv = ((sc / strata) + rng.uniform()) / strata;
            const SurfaceSample xs = sampleReceiver(su, sv, (rootPerm[size_t(k)] + rng.uniform()) / total, rng);
            const Vec3 x = xs.point;
            uint32_t segmentMask = mask;
            if (sampleObject != kNone) segmentMask &= Visibility::maskExcluding(scene, sampleObject);
            const SurfaceSample ys = sampleSource(ju, jv, rng);
            const Vec3 y = ys.point;
            if (sourceObject != kNone) segmentMask &= Visibility::maskExcluding(scene, sourceObject);
            kernel[j] = kernelOf(xs, ys, controlled ? &control[j] : nullptr);
            if (exact) {
                // The pair's weight in the visible fraction: the point-to-point kernel
                // cos θ_x cos θ_y / (π r² + a), in the disk form of a source cell's area a.
                const Vec3 d = x - y;
                const double r2 = lengthSquared(d);
                const double cy = std::max(0.0, dot(ys.normal, d)), cx = std::max(0.0, -dot(xs.normal, d));
                pairWeight[j] = r2 > 0 ? cx * cy / (r2 * (kPi * r2 + cellArea)) : 0.0;
            }
            if (rays && !(exact || kernel[j] > 0)) continue;
            if (rays) castIndex[cast] = j;
            Segment& seg = segments[rays ? cast++ : j];
            seg.origin = y;
            seg.direction = x - y;
            const double len = length(seg.direction);
            // Offsets relative to the segment and the scene keep the test scale-invariant.
            const double eps = std::min(1e-4, 1e-6 * scale / std::max(len, 1e-300));
            double t0 = eps;
            const double t1 = 1 - eps;
            // The receiver side is tested in full: clipping it would deliver light to
            // surfaces covered inside the receiver on top of the ones covering them,
            // creating energy. The source side too: a cluster's I(ω) sums all its members,
            // including the ones its other members hide from the receiver, and what reaches
            // the receiver is I(ω) times the power-weighted visible fraction
            // Σ_i B_i P_i(ω) V_i / Σ_i B_i P_i(ω), which the points drawn by B_i P_i(ω)
            // estimate without weights: the surfaces a dense cluster shows are not as bright
            // as the ones it hides (the tops of a block of cubes lit from the side), nor as
            // dark. Paper 3.2 leaves intra-cluster visibility untreated, which is what testing
            // only the part of the segment outside the source's bounds did: on `cubes` the
            // ceiling got 30% too much light and the error did not fall with ε (12.5% at
            // 1e-3, 11.4% at 1e-4). With the points drawn by projected area alone, the block
            // lost 23% of its light and the ceiling half; weighting those by B in a ratio
            // estimator was biased low at 4 rays (a bright member among dim ones is missed by
            // most links): the ceiling 12% dark. Until the source has radiosity, the segment
            // outside the source's bounds is tested, and the link evaluated again later.
            if (refKind(s) == NodeKind::Cluster && !weighted) {
                const Cluster& c = h.clusters[refIndex(s)];
                t0 = std::max(t0, segmentExit(y, x - y, c.lo, c.hi));
            }
            seg.tNear = float(t0);
            seg.mask = segmentMask;
            seg.tFar = float(std::max(t0, t1));
        }
        if (rays) {
            uint8_t blocked[64] = {}, castBlocked[64];
            if (cast > 0) visibility->occluded(segments, size_t(cast), castBlocked);
            for (int c = 0; c < cast; ++c) blocked[castIndex[c]] = castBlocked[c];
            for (int j = 0; j < batch; ++j) {
                const double v = blocked[j] ? 0.0 : 1.0;
                blockedCount += blocked[j];
                kmin = std::min(kmin, kernel[j]);
                kmax = std::max(kmax, kernel[j]);
                sum += kernel[j] * v;
                if (exact) {
                    unoccludedSum += kernel[j];
                    weightSum += pairWeight[j];
                    visibleWeight += pairWeight[j] * v;
                }
                if (controlled) controlSum += control[j];
            }
        } else {
            for (int j = 0; j < batch; ++j) {
                const double tau = exact || kernel[j] > 0 ? transmittance(segments[j].origin, segments[j].origin + segments[j].direction, s, r) : 1.0;
                tauSum += tau;
                kmin = std::min(kmin, kernel[j]);
                kmax = std::max(kmax, kernel[j]);
                sum += kernel[j] * tau;
                if (controlled) controlSum += control[j];
            }
        }
    }
    }
    double mean = sum / total;
    // An exact link's transfer is mean F(x)·V over the receiver, F the unoccluded
    // point-to-polygon factor. Taking V at one uniform source point per receiver point
    // weighs the source's area evenly, where F weighs its near part more: under a large
    // emitter whose near part a blocker hides, that gave 2.25× the exact irradiance (and the
    // Cornell box's block sides 20-25% too little). The visible fraction is instead weighted
    // by the point-to-point kernel over all pairs: a ratio estimator, exact when nothing is
    // in the way, consistent as the rays grow. (Subdivision receivers keep their control
    // variate, which needs the plain mean.)
    if (exact && !controlled && weightSum > 0) mean = unoccludedSum / total * (visibleWeight / weightSum);
    if (controlled) {
        constexpr int kControlPoints = 32;
        double g = 0;
        for (int m = 0; m < kControlPoints; ++m) {
            const double u1 = rng.uniform(), u2 = rng.uniform();
            g += unoccluded(h.sampleElement(refIndex(r), u1, u2, (m + rng.uniform()) / kControlPoints));
        }
        mean = std::max(0.0, mean - controlSum / total + g / kControlPoints);
    }
    link.transfer = float(mean);
    double spread = kmax > 0 ? (kmax - kmin) / (kmax + kmin) : 0;
    if (blockedCount > 0 && blockedCount < total) spread += 0.5;  // partial visibility
    link.spread = float(std::min(1.0, spread));
    // The oracle's transfer: the unoccluded kernel over n pairs drawn with another stream,
    // times the parent's visible fraction; the decision to refine then cannot select on
    // this link's own visibility or kernel samples. (Kept when a link is evaluated again
    // for its weights: `visible` is its own by then.)
    if (link.evaluated == Link::Evaluated::No) {
        Rng oracleRng(hashLink(options.seed ^ 0x9E3779B97F4A7C15ull, s, r));
        double kernelSum = 0, oracleMin = 1e300, oracleMax = 0;
        for (int k = 0; k < n; ++k) {
            const SurfaceSample xs = sampleReceiver(oracleRng.uniform(), oracleRng.uniform(), (k + oracleRng.uniform()) / n, oracleRng);
            const SurfaceSample ys = sampleSource(oracleRng.uniform(), oracleRng.uniform(), oracleRng);
            const double kv = kernelOf(xs, ys, nullptr);
            kernelSum += kv;
            oracleMin = std::min(oracleMin, kv);
            oracleMax = std::max(oracleMax, kv);
        }
        link.oracle = float(kernelSum / n * (link.visible / 255.0));
        link.oracleSpread = uint8_t(std::lround(255 * (oracleMax > 0 ? (oracleMax - oracleMin) / (oracleMax + oracleMin) : 0.0)));
    }
    if (link.evaluated == Link::Evaluated::No) link.inheritedVisible = link.visible;
    const double visibleFraction = options.visibility == VisibilityMode::Rays ? 1.0 - double(blockedCount) / total : tauSum / total;
    // Rounded, except that a partly visible link never reads as fully visible or blocked.
    long q = std::lround(visibleFraction * 255);
    if (blockedCount > 0 && blockedCount < total) q = std::clamp(q, 1L, 254L);
    link.visible = uint8_t(std::clamp(q, 0L, 255L));
    link.evaluated = weighted || refKind(s) != NodeKind::Cluster || options.visibility != VisibilityMode::Rays
                         ? Link::Evaluated::Yes
                         : Link::Evaluated::WithoutWeights;
}

}  // namespace dirclust::detail
