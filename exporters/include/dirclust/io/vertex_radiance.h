// Per-vertex radiance of a solution, for exports that colour an object's own vertices
// (USD primvars:displayColor) rather than the solver's leaves (PLY, POV-Ray).
#pragma once

#include <vector>

#include "dirclust/reconstruct.h"
#include "dirclust/scene.h"
#include "dirclust/solution.h"

namespace dirclust::io {

/// Outgoing radiance B/π (W/(m² sr) in scene units, the solver's linear working space) at
/// every Object::positions entry, per object: the mean over the root faces using the
/// position of the smooth reconstruction at that face corner (RadiosityField::cornerRadiosity
/// of the leaf holding the corner). Faces on both sides of a crease are averaged, as vertex
/// colours must be. Positions no face with leaves uses are 0. Throws what RadiosityField
/// throws for a solution that does not fit the scene. `field`, when given, must be the
/// RadiosityField of this scene and solution with `options` (exports share one).
std::vector<std::vector<Rgb>> vertexRadiance(const Scene& scene, const Solution& solution,
                                             const ReconstructOptions& options = {},
                                             const RadiosityField* field = nullptr);

}  // namespace dirclust::io
