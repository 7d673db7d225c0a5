// Link evaluation: one function per link kind (links/evaluate.h), each choosing its kernel
// and how its ends are sampled, and one estimator they share (estimateTransfer): stratified
// sample pairs, visibility rays or extinction, the oracle's independent estimate.
#include "links/evaluate.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "dirclust/form_factor.h"
#include "dirclust/light.h"
#include "hierarchy/root_sampler.h"
#include "rng.h"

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
/// exposed: the oracle's tooClose rule.)
uint64_t hashLink(uint64_t seed, NodeRef s, NodeRef r) {
    Rng a(seed);
    Rng b(a.next() ^ s);
    Rng c(b.next() ^ r);
    return c.next();
}

/// The two ends of a link as generators of sample points: on an element (or its finest
/// faces), on a cluster's surfaces by projected area toward the other end (RootSampler), or
/// a light's position.
///
/// Points in a cluster are drawn in proportion to each surface's projected area toward
/// the other end, on both sides of the link (area sampling accepted with probability
/// T_n(±ω)). On the receiver side the visible fraction then weighs surfaces as P_r(−ω)
/// does, so the power the link delivers, E⊥·V·P_r(−ω), counts surfaces hidden inside the
/// receiver once, and surfaces facing away do not shadow the rest. On the source side
/// the points are where I_s(ω) comes from (the surfaces facing the receiver), so the
/// mean of 1/r² is taken over them: with points spread over the whole source, two cubes
/// a gap of 0.6 sides apart exchanged 0.19 of the light where the exact face-to-face
/// form factor is 0.36, and `cubes` lost a quarter of its interreflected light. A cluster
/// source's points are drawn by power toward the receiver once it radiates
/// (evaluateFromCluster).
class LinkEnds {
public:
    LinkEnds(const Hierarchy& h, NodeRef s, NodeRef r, const Vec3& dir, bool sourceByPower)
        : h_(h), s_(s), r_(r), receiverRoots_(h, r, -dir, false), sourceRoots_(h, s, dir, sourceByPower) {}

    /// A point on the receiver; sets receiverObject (cluster receivers).
    SurfaceSample receiver(double u1, double u2, double u3, Rng& g) {
        receiverObject = kNone;
        if (refKind(r_) != NodeKind::Cluster) return h_.sampleElement(refIndex(r_), u1, u2, u3);
        const uint32_t root = receiverRoots_.root(u3, g);
        receiverObject = h_.elements[root].object;
        return receiverRoots_.point(root, u1, u2, g);
    }
    /// A point on the source, its surface (none for a light); sets sourceObject (cluster
    /// sources).
    SurfaceSample source(double u1, double u2, Rng& g) {
        sourceObject = kNone;
        if (refKind(s_) == NodeKind::Cluster) {
            const uint32_t root = sourceRoots_.root(g.uniform(), g);
            sourceObject = h_.elements[root].object;
            return sourceRoots_.point(root, u1, u2, g);
        }
        if (refKind(s_) == NodeKind::Element) return h_.sampleElement(refIndex(s_), u1, u2, g.uniform());
        return {h_.samplePoint(s_, u1, u2, g.uniform()), Vec3(), kNone};
    }

    /// The object the last sample on a cluster end lies on, for the ray mask (a
    /// subdivision object's coarse elements lie inside its limit surface and must not be
    /// shadowed by it); kNone after a sample on an element or light.
    uint32_t receiverObject = kNone, sourceObject = kNone;

private:
    const Hierarchy& h_;
    NodeRef s_, r_;
    RootSampler receiverRoots_, sourceRoots_;
};

/// Surface–surface links: the exact point-to-polygon form factor from the source element to
/// the receiving point, F(x).
struct FormFactorKernel {
    static constexpr bool kExact = true;
    const Hierarchy& h;
    const Element& es;  ///< the source

    /// F(x) to the source's own polygon (the control variate of a curved receiver).
    double unoccluded(const SurfaceSample& at) const {
        return dot(at.point - es.center, es.normal) > 0 ? pointToPolygonFormFactor(at.point, at.normal, es.corners.data(), es.count) : 0.0;
    }
    /// The kernel of one sample pair (x on the receiver, y on the source), unoccluded;
    /// `control`, when given, receives the control variate's value there.
    double operator()(const SurfaceSample& xs, const SurfaceSample& ys, double* control) const {
        const Vec3 x = xs.point;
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
};

/// Links from a surface or a cluster in the intensity form: the point-to-point kernel
/// between two facing points, in disk form.
struct DiskKernel {
    static constexpr bool kExact = false;
    /// The disk-form bound uses the source's projected area toward the receiver: a disk of
    /// that area seen face-on gives E⊥ = I/(r² + P/π), which never exceeds the source's
    /// radiosity however close the receiver is.
    double sourceArea;

    double operator()(const SurfaceSample& xs, const SurfaceSample& ys, double*) const {
        const Vec3 x = xs.point;
        // A pair whose points face away from each other exchanges nothing, whatever the
        // link's central direction says (the cosines are taken along it). Its ray would
        // pass through the surfaces' own objects, which the ray mask leaves out: from the
        // lit faces of a block of cubes to the part of the ceiling behind them, through
        // the cubes (8% of the ceiling's light on `cubes`).
        const Vec3 yx = x - ys.point;
        if (dot(ys.normal, yx) <= 0) return 0.0;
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
        return 1.0 / (lengthSquared(yx) + sourceArea * kInvPi);
    }
};

/// Links from a point or spot light: 1/r² (a point has no disk term) times the spot's
/// angular profile, toward receiving points that face the light.
struct LightKernel {
    static constexpr bool kExact = false;
    const Light& light;

    double operator()(const SurfaceSample& xs, const SurfaceSample& ys, double*) const {
        const Vec3 x = xs.point;
        const Vec3 yx = x - ys.point;
        if (dot(xs.normal, yx) >= 0) return 0.0;
        double k = 1.0 / lengthSquared(yx);
        if (light.type == LightType::Spot) k *= spotProfile(light, dot(light.direction, normalize(x - ys.point)));
        return k;
    }
};

/// How the shared estimator treats a link of a given kind.
struct Sampling {
    /// Test only the part of each segment outside the source cluster's bounds (a cluster
    /// source without radiosity yet: see estimateTransfer).
    bool clipSource = false;
    /// A surface–surface link onto a curved (coarse subdivision) receiver: control variate.
    bool controlled = false;
    /// What the link's evaluation state becomes.
    Link::Evaluated evaluated = Link::Evaluated::Yes;
};

/// The oracle's transfer: the unoccluded kernel over n pairs drawn with another stream,
/// times the parent's visible fraction; the decision to refine then cannot select on
/// this link's own visibility or kernel samples. (Kept when a link is evaluated again
/// for its weights: `visible` is its own by then.)
template <class Kernel>
void estimateOracle(const SolverOptions& options, Link& link, LinkEnds& ends, const Kernel& kernelOf) {
    const NodeRef s = link.source, r = link.receiver;
    const int n = options.rays;
    Rng oracleRng(hashLink(options.seed ^ 0x9E3779B97F4A7C15ull, s, r));
    double kernelSum = 0, oracleMin = 1e300, oracleMax = 0;
    for (int k = 0; k < n; ++k) {
        const SurfaceSample xs = ends.receiver(oracleRng.uniform(), oracleRng.uniform(), (k + oracleRng.uniform()) / n, oracleRng);
        const SurfaceSample ys = ends.source(oracleRng.uniform(), oracleRng.uniform(), oracleRng);
        const double kv = kernelOf(xs, ys, nullptr);
        kernelSum += kv;
        oracleMin = std::min(oracleMin, kv);
        oracleMax = std::max(oracleMax, kv);
    }
    link.oracle = float(kernelSum / n * (link.visible / 255.0));
    link.oracleSpread = uint8_t(std::lround(255 * (oracleMax > 0 ? (oracleMax - oracleMin) / (oracleMax + oracleMin) : 0.0)));
}

/// The transfer of a link over stratified sample pairs on its ends (LinkEnds) with the
/// kernel of its kind, their visibility, and on its first evaluation the oracle's estimate.
template <class Kernel>
void estimateTransfer(const LinkEvaluator& ev, Link& link, LinkEnds& ends, const Kernel& kernelOf, const Sampling& how) {
    const Hierarchy& h = ev.h;
    const SolverOptions& options = ev.options;
    constexpr bool exact = Kernel::kExact;
    const bool controlled = how.controlled;
    const NodeRef s = link.source, r = link.receiver;
    const int n = options.rays;
    Rng rng(hashLink(options.seed, s, r));
    const int strata = std::max(1, int(std::lround(std::sqrt(double(n)))));
    const double scale = h.sceneDiagonal;
    uint32_t mask = 0xFFFFFFFFu;
    if (refKind(s) == NodeKind::Element) mask &= Visibility::maskExcluding(h.scene, h.elements[refIndex(s)].object);
    if (refKind(r) == NodeKind::Element) mask &= Visibility::maskExcluding(h.scene, h.elements[refIndex(r)].object);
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
    double control[64];
    double controlSum = 0;
    int blockedCount = 0;
    double tauSum = 0;
    const int total = samplesOf(options, link);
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
            const SurfaceSample xs = ends.receiver(su, sv, (rootPerm[size_t(k)] + rng.uniform()) / total, rng);
            const Vec3 x = xs.point;
            uint32_t segmentMask = mask;
            if (ends.receiverObject != kNone) segmentMask &= Visibility::maskExcluding(h.scene, ends.receiverObject);
            const SurfaceSample ys = ends.source(ju, jv, rng);
            const Vec3 y = ys.point;
            if (ends.sourceObject != kNone) segmentMask &= Visibility::maskExcluding(h.scene, ends.sourceObject);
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
            if (how.clipSource) {
                const Cluster& c = h.clusters[refIndex(s)];
                t0 = std::max(t0, segmentExit(y, x - y, c.lo, c.hi));
            }
            seg.tNear = float(t0);
            seg.mask = segmentMask;
            seg.tFar = float(std::max(t0, t1));
        }
        if (rays) {
            uint8_t blocked[64] = {}, castBlocked[64];
            if (cast > 0) ev.visibility.occluded(segments, size_t(cast), castBlocked);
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
                const double tau = exact || kernel[j] > 0 ? ev.transmittance(segments[j].origin, segments[j].origin + segments[j].direction, s, r) : 1.0;
                tauSum += tau;
                kmin = std::min(kmin, kernel[j]);
                kmax = std::max(kmax, kernel[j]);
                sum += kernel[j] * tau;
                if (controlled) controlSum += control[j];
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
    if constexpr (exact) {
        if (controlled) {
            constexpr int kControlPoints = 32;
            double g = 0;
            for (int m = 0; m < kControlPoints; ++m) {
                const double u1 = rng.uniform(), u2 = rng.uniform();
                g += kernelOf.unoccluded(h.sampleElement(refIndex(r), u1, u2, (m + rng.uniform()) / kControlPoints));
            }
            mean = std::max(0.0, mean - controlSum / total + g / kControlPoints);
        }
    }
    link.transfer = float(mean);
    double spread = kmax > 0 ? (kmax - kmin) / (kmax + kmin) : 0;
    if (blockedCount > 0 && blockedCount < total) spread += 0.5;  // partial visibility
    link.spread = float(std::min(1.0, spread));
    if (link.evaluated == Link::Evaluated::No) estimateOracle(options, link, ends, kernelOf);
    if (link.evaluated == Link::Evaluated::No) link.inheritedVisible = link.visible;
    const double visibleFraction = options.visibility == VisibilityMode::Rays ? 1.0 - double(blockedCount) / total : tauSum / total;
    // Rounded, except that a partly visible link never reads as fully visible or blocked.
    long q = std::lround(visibleFraction * 255);
    if (blockedCount > 0 && blockedCount < total) q = std::clamp(q, 1L, 254L);
    link.visible = uint8_t(std::clamp(q, 0L, 255L));
    link.evaluated = how.evaluated;
}

/// The direction from the source's centre to the receiver's, stored on the link.
Vec3 setDirection(const Hierarchy& h, Link& link) {
    const Vec3 cs = h.centerOf(link.source), cr = h.centerOf(link.receiver);
    const Vec3 dir = normalize(cr - cs);
    link.direction = {float(dir.x), float(dir.y), float(dir.z)};
    return dir;
}

}  // namespace

int samplesOf(const SolverOptions& options, const Link& link) {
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

LinkType linkType(const Hierarchy& h, const Link& link) {
    const NodeRef s = link.source, r = link.receiver;
    switch (refKind(s)) {
        case NodeKind::Light: return LinkType::FromLight;
        case NodeKind::Cluster: return LinkType::FromCluster;
        case NodeKind::Element: break;
    }
    // Exact (point-to-polygon) transfer needs a uniform diffuse source, and a glossy
    // receiver needs the incoming direction: both use the intensity form.
    const bool exact = refKind(r) == NodeKind::Element && h.elements[refIndex(s)].glossy < 0 && h.elements[refIndex(r)].glossy < 0;
    return exact ? LinkType::SurfaceToSurface : LinkType::FromSurface;
}

void LinkEvaluator::evaluate(Link& link) const {
    switch (linkType(h, link)) {
        case LinkType::SurfaceToSurface: return evaluateSurfaceToSurface(link);
        case LinkType::FromSurface: return evaluateFromSurface(link);
        case LinkType::FromCluster: return evaluateFromCluster(link);
        case LinkType::FromLight: return evaluateFromLight(link);
    }
}

void LinkEvaluator::evaluateSurfaceToSurface(Link& link) const {
    const Vec3 dir = setDirection(h, link);
    link.kind = LinkKind::Exact;
    LinkEnds ends(h, link.source, link.receiver, dir, false);
    Sampling how;
    how.controlled = h.hasFine(refIndex(link.receiver));
    estimateTransfer(*this, link, ends, FormFactorKernel{h, h.elements[refIndex(link.source)]}, how);
}

void LinkEvaluator::evaluateFromSurface(Link& link) const {
    const Vec3 dir = setDirection(h, link);
    link.kind = LinkKind::Intensity;
    LinkEnds ends(h, link.source, link.receiver, dir, false);
    estimateTransfer(*this, link, ends, DiskKernel{h.projectedArea(link.source, dir)}, Sampling{});
}

void LinkEvaluator::evaluateFromCluster(Link& link) const {
    const Vec3 dir = setDirection(h, link);
    link.kind = LinkKind::Intensity;
    // A cluster source's points are drawn by projected area times radiosity (B_i P_i(ω)),
    // and its visibility tested in full (estimateTransfer, the segments). Before it has any
    // radiosity (first pass, no emitter inside), by projected area, with the source part of
    // the segments untested; the link is then evaluated again once it has.
    const bool weighted = options.visibility == VisibilityMode::Rays && h.radiates(link.source);
    LinkEnds ends(h, link.source, link.receiver, dir, weighted);
    Sampling how;
    how.clipSource = !weighted;
    how.evaluated = weighted || options.visibility != VisibilityMode::Rays ? Link::Evaluated::Yes : Link::Evaluated::WithoutWeights;
    estimateTransfer(*this, link, ends, DiskKernel{h.projectedArea(link.source, dir)}, how);
}

void LinkEvaluator::evaluateFromLight(Link& link) const {
    const Vec3 dir = setDirection(h, link);
    link.kind = LinkKind::Intensity;
    LinkEnds ends(h, link.source, link.receiver, dir, false);
    estimateTransfer(*this, link, ends, LightKernel{h.lights[refIndex(link.source)]}, Sampling{});
}

}  // namespace dirclust::detail
