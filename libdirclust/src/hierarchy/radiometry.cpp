// What each node radiates: the intensity of an element (diffuse: B A/π cos; glossy: its
// clamped SH intensity), of a cluster (its SH I(ω)) and of a point light, the projected
// areas, and the bounds the refinement oracle uses.
#include <algorithm>
#include <array>
#include <cmath>

#include "dirclust/light.h"
#include "hierarchy/hierarchy.h"

namespace dirclust::detail {

Rgb Hierarchy::intensity(NodeRef r, const Vec3& w, bool unit) const {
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

double Hierarchy::projectedArea(NodeRef r, const Vec3& w) const {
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

Rgb Hierarchy::intensityBound(NodeRef r) const {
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

double Hierarchy::rhoMax(NodeRef r) const {
    switch (refKind(r)) {
        case NodeKind::Element: return elements[refIndex(r)].rho.maxComponent();
        case NodeKind::Cluster: return clusters[refIndex(r)].rhoMax;
        case NodeKind::Light: return 0;
    }
    return 0;
}

void Hierarchy::updateClampScale(uint32_t slot) {
    const int order = glossyOrder[slot];
    const size_t n = size_t(shCount(order));
    const ShQuadrature& q = *glossyQuadrature[size_t(order)];
    const double* out = &glossyOut[glossyOffset[slot]];
    double y[shCount(kMaxShOrder)];
    std::array<double, 3> clamped{0, 0, 0};
    for (size_t k = 0; k < q.size(); ++k) {
        shEvaluate(order, q.direction(k), y);
        for (int ch = 0; ch < 3; ++ch) {
            double v = 0;
            for (size_t i = 0; i < n; ++i) v += out[size_t(ch) * n + i] * y[i];
            clamped[size_t(ch)] += q.weight(k) * std::max(0.0, v);
        }
    }
    for (int ch = 0; ch < 3; ++ch) {
        const double power = std::sqrt(4 * kPi) * out[size_t(ch) * n];
        glossyClampScale[slot][size_t(ch)] = clamped[size_t(ch)] > 0 && power > 0 ? std::min(1.0, power / clamped[size_t(ch)]) : 1.0;
    }
}

}  // namespace dirclust::detail
