// Subdivision surfaces through OpenSubdiv: a cage refined to `level`, with points and
// normals on the limit surface; the refinement levels become the object's element tree.
#pragma once

#include <string>

#include "dirclust/scene.h"

namespace dirclust::io {

/// Fills object.positions/normals/faces (level-0 faces as roots, evaluated on the limit
/// surface) and object.levels (levels 1..level) from object.subdivision. `where` names
/// the object in messages ("scene.json: objects[3] (blob)"). Throws dirclust::Error for
/// invalid topology naming the object and the face.
void refineSubdivision(Object& object, const std::string& where);

}  // namespace dirclust::io
