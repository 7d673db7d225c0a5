#include "dirclust/solution.h"

#include <algorithm>

#include "dirclust/sh.h"

namespace dirclust {

Rgb elementRadiance(const Solution& solution, const SolutionElement& element, const Vec3& toViewer) {
    const double cosine = dot(element.normal, toViewer);
    if (cosine <= 0) return Rgb();
    if (element.glossy < 0 || size_t(element.glossy) >= solution.glossy.size()) return element.radiosity * kInvPi;
    const GlossyIntensity& g = solution.glossy[size_t(element.glossy)];
    double y[shCount(kMaxShOrder)];
    shEvaluate(g.order, toViewer, y);
    Rgb intensity;
    for (int i = 0; i < shCount(g.order); ++i) intensity += g.coefficients[size_t(i)] * y[i];
    const double projected = element.area * std::max(cosine, 1e-3);
    return {std::max(0.0, intensity.r) / projected, std::max(0.0, intensity.g) / projected,
            std::max(0.0, intensity.b) / projected};
}

}  // namespace dirclust
