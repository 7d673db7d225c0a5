// Closure normalisation: receivers that see a closed environment (probe rays) get factors
// that make their form factors sum to 1 (one sweep of unit radiosity).
#include <algorithm>
#include <cmath>

#include <tbb/parallel_for.h>

#include "rng.h"
#include "sweeps/sweeps.h"

namespace dirclust::detail {

namespace {

/// Probes whether a root element sees a closed environment: all of a set of stratified,
/// cosine-distributed rays from points on it hit a surface.
bool seesClosedEnvironment(const Hierarchy& h, const Visibility& visibility, const Element& e, int probes, uint64_t seed) {
    Rng rng(seed);
    auto uniform = [&] { return rng.uniform(); };
    Vec3 t, b;
    orthonormalBasis(e.normal, t, b);
    const int side = std::max(1, int(std::sqrt(double(probes))));
    // Probes go 16 at a time through occlusion queries (any hit ends a probe, and one escape
    // settles the answer): cheaper than closest-hit rays one by one, with the same answers.
    Segment batch[16];
    uint8_t hit[16];
    int filled = 0;
    auto flush = [&] {
        visibility.occluded(batch, size_t(filled), hit);
        for (int j = 0; j < filled; ++j)
            if (!hit[j]) return false;
        filled = 0;
        return true;
    };
    for (int k = 0; k < probes; ++k) {
        const double u1 = ((k % side) + uniform()) / side, u2 = (((k / side) % side) + uniform()) / side;
        Vec3 p, nrm = e.normal, t1 = t, b1 = b;
        if (e.fineBegin != kNone) {
            // A coarse subdivision element lies inside its limit surface: probe from its
            // finest faces, or every probe would hit the object's own surface.
            const double v1 = uniform(), v2 = uniform(), v3 = uniform();
            const SurfaceSample x = h.sampleElement(uint32_t(&e - h.elements.data()), v1, v2, v3);
            p = x.point;
            nrm = x.normal;
            orthonormalBasis(nrm, t1, b1);
        } else if (e.count == 4) {
            const Vec3 a = e.corners[0] + (e.corners[1] - e.corners[0]) * uniform();
            const Vec3 c = e.corners[3] + (e.corners[2] - e.corners[3]) * uniform();
            p = a + (c - a) * uniform();
        } else {
            const double s = std::sqrt(uniform()), v = uniform();
            p = e.corners[0] * (1 - s) + e.corners[1] * (s * (1 - v)) + e.corners[2] * (s * v);
        }
        const double r = std::sqrt(u1), phi = 2 * kPi * u2;
        const Vec3 d = t1 * (r * std::cos(phi)) + b1 * (r * std::sin(phi)) + nrm * std::sqrt(std::max(0.0, 1 - u1));
        const Vec3 origin = p + nrm * (1e-6 * h.sceneDiagonal);
        Segment& seg = batch[filled++];
        seg.origin = origin;
        seg.direction = d;
        seg.tNear = 0;
        seg.tFar = 1e30f;
        if (filled == 16 && !flush()) return false;
    }
    return filled == 0 || flush();
}

}  // namespace

void Sweeps::probeClosedRoots(const Visibility& visibility) {
    if (!options.closureNormalisation) return;
    tbb::parallel_for(size_t(0), h.roots.size(), [&](size_t i) {
        Element& e = h.elements[h.roots[i]];
        // A coarse subdivision root stands for its finest faces, each of which would get
        // its own probes as a flat face: it is closed only if all of them would be.
        const int probes = options.closureProbes * (e.fineBegin != kNone ? int(std::min<uint32_t>(e.fineEnd - e.fineBegin, 16)) : 1);
        e.closed = seesClosedEnvironment(h, visibility, e, probes, options.seed * 7919 + i);
    });
}

void Sweeps::computeClosure() {
    if (!options.closureNormalisation) {
        for (Element& e : h.elements) e.closure = e.closureExact = 1;
        return;
    }
    // Unit radiosity on every surface: the gathered irradiance of a leaf is then the sum of
    // its form factors, which is 1 for a receiver that sees a closed environment. Exact
    // element links (point-to-polygon factors) are right as they are; only the approximate
    // part (cluster and intensity links) is scaled so that the sum reaches 1. Scaling the
    // whole would let coarse links from dark sources, which refinement never resolves,
    // amplify the accurate links that carry the light.
    gather(true);
    pushPull(true);
    for (uint32_t li : h.leaves) {
        Element& e = h.elements[li];
        uint32_t root = li;
        while (h.elements[root].parent != kNone) root = h.elements[root].parent;
        const double exact = e.irradiance.r, approximate = e.irradiance.g;
        e.irradiance = Rgb();
        // Bounded to [0.1, 10] so that a receiver whose links are far from resolved cannot
        // amplify noise without limit; isotropic clusters can be off by 4 in the direction of
        // a flat cluster's normal (Φ/4π against BA/π).
        // When there is (almost) no approximate part to absorb the deficit — everything
        // refined to exact links, whose jittered receiver points leave a small noise in
        // their sum — the whole sum is normalised instead.
        e.closure = e.closureExact = 1;
        if (!h.elements[root].closed) continue;
        const double k = approximate > 0 ? (1.0 - exact) / approximate : 0.0;
        const double total = exact + approximate;
        if (exact < 1.0 && k > 0.1 && k < 10.0) e.closure = float(k);
        else if (total > 0.5 && total < 2.0) e.closure = e.closureExact = float(1.0 / total);
    }
}

}  // namespace dirclust::detail
