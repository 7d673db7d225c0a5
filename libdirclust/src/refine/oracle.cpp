// The refinement oracle's rules (refine/oracle.h).
#include "refine/oracle.h"

#include <algorithm>
#include <cmath>

#include "dirclust/light.h"
#include "links/evaluate.h"

namespace dirclust::detail {

namespace {

/// The share of the threshold that a link's estimate times the variation of its transfer
/// across its ends may reach (receiverClusterVaries): variation errors are coherent, the same
/// sign on many links, so they are held below the threshold (as in tooClose).
constexpr double kVariationFraction = 0.1;
/// The same for the variation of an exact link's source radiosity. At 0.1 the Cornell box's
/// ceiling kept a deficit of 1.1% (0.5% at 0.03) and the wall of
/// Refinement.ExactLinksCarryTheTransferOfTheirSourcesUnevenRadiosity 3.5% (1.5-2.2%); at
/// 0.03 the box has 4 times the links (12k, 0.05 s), `cubes` 2.6% more, and its face error
/// goes from 2.7-4.6% (non-emitting faces, seeds 1-3) to 1.9-2.1%.
constexpr double kSourceVariationFraction = 0.03;

}  // namespace

double Oracle::transferEstimate(const Link& l) const {
    const NodeRef s = l.source, r = l.receiver;
    const Vec3 w{l.direction[0], l.direction[1], l.direction[2]};
    const double rho = h.rhoMax(r);
    if (l.kind == LinkKind::Exact) {
        const Element& es = h.elements[refIndex(s)];
        const Element& er = h.elements[refIndex(r)];
        return es.radiosity.maxComponent() * l.oracle * er.area * rho;
    }
    double is = h.intensity(s, w, false).maxComponent();
    // A cluster's truncated I(ω) can hide its dimmer members' light under a bright
    // member's ringing (an emitter's lobe cancelling the reflectors beside it): the
    // oracle uses the bound max(0, I) + ringing · Σ BA/π, so such a link is refined
    // until the members are apart (a closed room lost 17% of its light otherwise).
    if (refKind(s) == NodeKind::Cluster) is += h.clusterRinging * h.intensityBound(s).maxComponent();
    // The same for a receiving cluster's projected area (Σ A max(0, n·ω), truncated).
    double pr = h.projectedArea(r, -w);
    if (refKind(r) == NodeKind::Cluster) pr += h.clusterRinging * h.areaOf(r);
    return is * l.oracle * pr * rho;
}

bool Oracle::sourceRadiosityVaries(const Link& l) const {
    const NodeRef s = l.source, r = l.receiver;
    if (l.kind != LinkKind::Exact || h.elements[refIndex(s)].childCount == 0) return false;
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
    return (hi - lo) * l.oracle * h.elements[refIndex(r)].area * h.rhoMax(r) > kSourceVariationFraction * threshold;
}

bool Oracle::receiverClusterVaries(const Link& l, double estimate) const {
    const NodeRef r = l.receiver;
    if (l.kind != LinkKind::Intensity || refKind(r) != NodeKind::Cluster || !h.canSubdivide(r)) return false;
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
    return estimate * variation > kVariationFraction * threshold;
}

bool Oracle::sourceClusterVaries(const Link& l, double estimate) const {
    const NodeRef s = l.source;
    if (l.kind != LinkKind::Intensity || refKind(s) != NodeKind::Cluster || !h.canSubdivide(s)) return false;
    // A radiating cluster is one I(ω) at its centre: where the kernel varies across its
    // members (the oracle's spread over its source and receiver points, or 1 below a
    // partly visible link), the members near the receiver give too little and the far
    // ones too much, the same way on the many small links from a large cluster to a
    // surface it lights from one side. On `cubes` the ceiling, lit only by the block,
    // got 13-15% too much light (over seeds 1-4) with the receiving-cluster rule above
    // alone; held like an exact link's source variation (kSourceVariationFraction):
    // 9.5-14%, face error 6.5-6.9% → 5.8-6.2%, for 4% more links.
    const double variation = l.boosted ? 1.0 : l.oracleSpread / 255.0;
    return estimate * variation > kSourceVariationFraction * threshold;
}

bool Oracle::spotMayMissReceiver(const Link& l) const {
    const NodeRef s = l.source, r = l.receiver;
    if (refKind(s) != NodeKind::Light || !h.canSubdivide(r)) return false;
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
    if (!inCone) return false;
    const double dmin = std::max(d - rr, 1e-3 * rr);
    const double bound = h.intensityBound(s).maxComponent() * h.areaOf(r) * h.rhoMax(r) / (dmin * dmin);
    return bound > threshold;
}

bool Oracle::needsRefinement(const Link& l) const {
    const double estimate = transferEstimate(l);
    return transferTooLarge(estimate) || sourceRadiosityVaries(l) || receiverClusterVaries(l, estimate) ||
           sourceClusterVaries(l, estimate) || spotMayMissReceiver(l);
}

bool Oracle::tooClose(const Link& l) const {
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

uint8_t childVisible(const SolverOptions& options, const Link& l) {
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

}  // namespace dirclust::detail
