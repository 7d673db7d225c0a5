// What joins the solver's parts (solver_impl.h): the build sequence, the link sort between
// refinement and sweeps, the memory model and the statistics.
#include "solver_impl.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "dirclust/light.h"

namespace dirclust::detail {

void Impl::build() {
    h.build();
    visibility = std::make_unique<Visibility>(scene, h.worldOrigin, h.worldScale);
    sweeps.probeClosedRoots(*visibility);
    sweeps.pullClusters(false);
    sweeps.buildNormalSlots();
}

void Impl::sortLinks(bool releaseBuffers) {
    sortByReceiver(links, refinement.spare());
    // The spare (now the unsorted buffer) is kept for the next pass only while it is small:
    // there it saves page faults that are a tenth of a `cubes` solve; a large one would be
    // held through the sweeps (34.6 M links without clustering: 1.4 GB) to save faults
    // worth a few percent of a pass over that many links.
    constexpr size_t kKeepSpareBytes = size_t(64) << 20;
    if (releaseBuffers) refinement.releaseBuffers();
    else if (refinement.spare().capacity() * sizeof(Link) > kKeepSpareBytes) LargeVector<Link>().swap(refinement.spare());
    sweeps.index();
    stats.links = links.size();
    stats.clusterLinks = 0;
    for (const Link& l : links)
        if (refKind(l.source) == NodeKind::Cluster || refKind(l.receiver) == NodeKind::Cluster) ++stats.clusterLinks;
}

size_t Impl::bytesAfterSplit(size_t linkCount) const {
    // What the solver holds once this split is made and the links are sorted, with the
    // transients: a vector that must grow holds its old and its new (doubled) buffer at
    // once; the links exist up to three times during refinement (the wave, kept and next;
    // one spare buffer stays from pass to pass until the last); each link then gets an
    // impulse and CSR entries; each element a leaf entry.
    auto grown = [](size_t size, size_t capacity, size_t added, size_t bytes) {
        if (size + added <= capacity) return capacity * bytes;
        const size_t next = std::max(size + added, 2 * capacity);
        return (capacity + next) * bytes;
    };
    const size_t glossyBytes = (h.glossyIncident.capacity() + h.glossyIncidentLight.capacity() + h.glossyOut.capacity()) * sizeof(double);
    const size_t clusterBytes = h.clusters.capacity() * sizeof(Cluster) +
                                (h.clusterProjectedArea.capacity() + h.clusterIntensity.capacity() + h.clusterStored.capacity() +
                                 h.clusterStoredLight.capacity() + h.clusterImax.capacity() + h.rootAreaPrefix.capacity() +
                                 h.rootPowerPrefix.capacity()) *
                                    sizeof(double) +
                                h.rootAxisArea.bytes() + h.rootAxisPower.bytes() + sweeps.slotBytes();
    const size_t embreeBytes = visibility ? size_t(visibility->bytes()) : 0;
    return clusterBytes + glossyBytes + embreeBytes + h.fineSurfaceBytes + grown(h.elements.size(), h.elements.capacity(), 4, sizeof(Element)) +
           h.elements.size() * (sizeof(uint32_t) + options.outputBytesPerLeaf) +
           (linkCount + 4) * (3 * sizeof(Link) + sizeof(std::array<double, 3>) + sizeof(std::array<float, 4>) +
                               2 * sizeof(uint32_t));
}

double Impl::elapsed() const {
    using namespace std::chrono;
    return duration<double>(steady_clock::now().time_since_epoch()).count() - start;
}

void Impl::finishStats(const Convergence& convergence) {
    SolverStats& s = stats;
    s.iterations = convergence.iterations;
    s.residual = convergence.residual;
    s.clusters = h.clusters.size();
    s.elements = h.elements.size();
    s.leafElements = h.leaves.size();
    s.rays = visibility->raysCast();
    Rgb received, absorbed, outgoing;
    for (uint32_t li : h.leaves) {
        const Element& e = h.elements[li];
        received += e.irradiance * e.area;
        // A glossy element's albedo depends on the incidence: its absorbed power is what it
        // received minus what it reflected.
        if (e.glossy >= 0) absorbed += (e.irradiance - (e.radiosity - e.emitted)) * e.area;
        else absorbed += (Rgb(1.0) - e.rho) * e.irradiance * e.area;
        outgoing += e.radiosity * e.area;
    }
    Rgb lightOut;
    for (const Light& l : h.lights) lightOut += lightPower(l);
    outgoing += lightOut;
    // Powers were computed in the normalised frame: areas scale by worldScale².
    const double powerScale = h.worldScale * h.worldScale;
    s.emitted = h.emittedTotal.sum() * powerScale;
    s.absorbed = absorbed.sum() * powerScale;
    s.escaped = (outgoing - received).sum() * powerScale;
    s.received = received.sum() * powerScale;
    double closureAdded = 0;
    for (const double a : sweeps.closureAdded) closureAdded += a;
    s.closurePower = closureAdded * powerScale;
    s.balanceRel = s.emitted > 0 ? std::abs(s.emitted - s.absorbed - s.escaped) / s.emitted : 0;
    // Error estimate (the solver's own, without a reference). Each link's transfer is a
    // stratified estimate over its sample pairs: its relative error is taken as the spread
    // of the kernel over the pairs times N^-3/4 (jittered stratified sampling of a smooth
    // kernel) plus 1/(2√N) when the visibility was partial. A link's power error ΔΦ lands
    // on its receiver of area A as ΔB = ρ ΔΦ / A; summing independent errors over links
    // gives Σ_f A_f ΔB_f² ≈ Σ_l ρ² ΔΦ_l² / A_l, which is compared with Σ_f A_f B_f² (the
    // error metric of docs/format.md), plus the remaining iteration error. Coarser links (larger ε) have
    // larger spreads, so the estimate grows with ε.
    double errorSq = 0;
    const double samples = double(options.rays);
    for (const Link& l : links) {
        if (l.source == l.receiver) continue;
        const Vec3 w{l.direction[0], l.direction[1], l.direction[2]};
        double power;
        if (l.kind == LinkKind::Exact)
            power = h.elements[refIndex(l.source)].radiosity.maxComponent() * l.transfer * h.elements[refIndex(l.receiver)].area;
        else
            power = h.intensity(l.source, w, false).maxComponent() * l.transfer * h.projectedArea(l.receiver, -w);
        const double n = samples * (l.boosted ? 4 : 1);
        const double rel = l.spread * std::pow(n, -0.75) + (raysPartlyBlocked(options, l) ? 0.5 / std::sqrt(n) : 0.0);
        const double area = h.areaOf(l.receiver);
        if (area > 0) errorSq += std::pow(h.rhoMax(l.receiver) * rel * power, 2) / area;
    }
    double solutionSq = 0;
    for (uint32_t li : h.leaves) solutionSq += h.elements[li].area * std::pow(h.elements[li].radiosity.maxComponent(), 2);
    s.errorEstimate = (solutionSq > 0 ? std::sqrt(errorSq / solutionSq) : 0) + convergence.iterationError;
    const size_t n = size_t(shCount(h.clusterOrder));
    s.bytesShClusters = (h.clusterProjectedArea.capacity() + h.clusterIntensity.capacity() + h.clusterStored.capacity() +
                         h.clusterStoredLight.capacity()) * sizeof(double);
    (void)n;
    s.bytesShElements = (h.glossyIncident.capacity() + h.glossyIncidentLight.capacity() + h.glossyOut.capacity()) * sizeof(double);
    s.bytesSh = s.bytesShClusters + s.bytesShElements;
    s.bytesTransmittance = 0;
    s.bytesSolver = h.elements.capacity() * sizeof(Element) + h.clusters.capacity() * sizeof(Cluster) +
                    links.capacity() * sizeof(Link) + sweeps.impulse.capacity() * sizeof(std::array<double, 3>) +
                    sweeps.pushDirection.capacity() * sizeof(std::array<float, 4>) +
                    (sweeps.linkBegin.capacity() + sweeps.receivers.capacity() + sweeps.clusterLinkBegin.capacity() +
                     h.leaves.capacity() + h.roots.capacity() + h.rootOrder.capacity()) * sizeof(uint32_t) +
                    (h.rootAreaPrefix.capacity() + h.rootPowerPrefix.capacity() + h.clusterImax.capacity() +
                     sweeps.closureAdded.capacity()) * sizeof(double) +
                    h.rootAxisArea.bytes() + h.rootAxisPower.bytes() + sweeps.slotBytes() + h.fineSurfaceBytes + s.bytesSh;
}

}  // namespace dirclust::detail
