// Internal to the importers: subdivision refinement with face-varying lightmap UVs, for
// readers whose cages carry them (USD primvars:st). The public entry point is
// dirclust/io/subdivision.h.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dirclust/scene.h"

namespace dirclust::io::detail {

/// Face-varying UVs of a cage: corner j of cage face f uses values[faceCorners[f][j]].
/// faceCorners has one entry per cage face, each as long as the face.
struct CageUvs {
    std::vector<Vec2> values;
    std::vector<std::vector<uint32_t>> faceCorners;
};

/// refineSubdivision (see dirclust/io/subdivision.h); when `uvs` is not null the UVs are
/// refined bilinearly (OpenSubdiv FVAR_LINEAR_ALL, so lightmap charts keep straight
/// seams) and stored in object.uvs / Face::uv at every level. Throws dirclust::Error.
void refineSubdivision(Object& object, const std::string& where, const CageUvs* uvs);

}  // namespace dirclust::io::detail
