#include "dirclust/io/vertex_radiance.h"

#include <cmath>
#include <optional>

namespace dirclust::io {
namespace {

/// Root-face parameters of root corner k (SolutionElement::param conventions).
Vec2 rootCornerParam(int count, int k) {
    if (count == 4) {
        constexpr double kQuad[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
        return {kQuad[k][0], kQuad[k][1]};
    }
    constexpr double kTriangle[3][2] = {{0, 0}, {1, 0}, {0, 1}};
    return {kTriangle[k][0], kTriangle[k][1]};
}

}  // namespace

std::vector<std::vector<Rgb>> vertexRadiance(const Scene& scene, const Solution& solution,
                                             const ReconstructOptions& options,
                                             const RadiosityField* sharedField) {
    std::optional<RadiosityField> ownField;
    if (!sharedField) ownField.emplace(scene, solution, options);
    const RadiosityField& field = sharedField ? *sharedField : *ownField;
    std::vector<std::vector<Rgb>> sum(scene.objects.size());
    std::vector<std::vector<int>> count(scene.objects.size());
    for (size_t o = 0; o < scene.objects.size(); ++o) {
        sum[o].assign(scene.objects[o].positions.size(), Rgb(0.0));
        count[o].assign(scene.objects[o].positions.size(), 0);
    }
    // A root corner is a corner of exactly one leaf of its face; leaf parameters are exact
    // at root corners up to rounding of the refinement.
    constexpr double kTolerance = 1e-9;
    for (size_t o = 0; o < scene.objects.size() && o < solution.faceElementBegin.size(); ++o) {
        const Object& object = scene.objects[o];
        const std::vector<uint32_t>& begin = solution.faceElementBegin[o];
        for (size_t f = 0; f < object.faces.size() && f + 1 < begin.size(); ++f) {
            const Face& face = object.faces[f];
            if (begin[f] == begin[f + 1]) continue;
            for (int k = 0; k < face.count; ++k) {
                const Vec2 corner = rootCornerParam(face.count, k);
                Rgb radiosity(0.0);
                bool found = false;
                for (uint32_t e = begin[f]; e < begin[f + 1] && !found; ++e) {
                    const SolutionElement& leaf = solution.elements[e];
                    for (int c = 0; c < leaf.count && !found; ++c)
                        if (std::abs(leaf.param[c].u - corner.u) <= kTolerance &&
                            std::abs(leaf.param[c].v - corner.v) <= kTolerance) {
                            radiosity = field.cornerRadiosity(e, c);
                            found = true;
                        }
                }
                if (!found) radiosity = field.radiosityAt(uint32_t(o), uint32_t(f), corner);
                sum[o][face.v[k]] += radiosity;
                ++count[o][face.v[k]];
            }
        }
    }
    for (size_t o = 0; o < sum.size(); ++o)
        for (size_t v = 0; v < sum[o].size(); ++v)
            if (count[o][v] > 0) sum[o][v] = sum[o][v] / (kPi * count[o][v]);
    return sum;
}

}  // namespace dirclust::io
