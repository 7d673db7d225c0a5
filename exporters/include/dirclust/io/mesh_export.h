// Scene geometry as plain polygon meshes (OBJ, PLY), without a solution: `dirclust convert`
// to .obj/.ply and the mesh files beside a written scene JSON (scene_json_writer.h).
// Coordinates are world space, right-handed, scene units, written with 17 significant
// digits; faces keep the scene's corner order (front side counter-clockwise).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dirclust/scene.h"

namespace dirclust::io {

/// An object's input polygons: Object::faces with the triangle fans (and split quads) that
/// appendPolygon made from one polygon merged back, so that reading them again gives the
/// same faces and polygon numbering. `uvs` holds per-corner indices into Object::uvs
/// (fans are merged only where they agree; empty when the object has no UVs).
struct ObjectPolygons {
    std::vector<std::vector<uint32_t>> vertices;
    std::vector<std::vector<uint32_t>> uvs;
};
ObjectPolygons inputPolygons(const Object& object);

/// One object as OBJ text: a polygon object's input polygons (only the positions they use,
/// in index order, and its UVs as `vt`), or a subdivision object's cage (every cage
/// vertex, in index order, so crease and corner indices stay valid).
std::string formatObjectObj(const Object& object);

/// Every object in one OBJ: `o NAME` and `g NAME` per object, polygon objects as their
/// input polygons (with `vt` when they have UVs), subdivision objects as their finest
/// refined level on the limit surface. Objects without faces are left out.
std::string formatSceneObj(const Scene& scene);

/// Every object's faces (as in formatSceneObj) in one binary little-endian PLY: double
/// x, y, z and `vertex_indices` lists; a `comment object NAME` line per object gives its
/// face range. No colours (writePly in ply.h writes a solution's).
std::string formatScenePly(const Scene& scene);

}  // namespace dirclust::io
