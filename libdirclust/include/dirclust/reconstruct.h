// Smooth reconstruction of per-element values (radiosity, SH coefficients) over the leaf
// elements of a Solution, for rendering, lightmaps and baked exports.
//
// Scheme (per object; values never mix across objects):
//  1. Nodes. Leaf corners are welded by position (tolerance 1e-7 of the object's extent).
//     At each welded vertex, the incident leaves are grouped by normal: two leaves are in
//     one group when their normals differ by at most `creaseAngleDeg` (connected
//     components). A (vertex, group) pair is a node; values are never shared across groups,
//     so creases (cube edges) stay sharp.
//  2. T-vertices. A node whose vertex lies strictly inside an edge (a,b) of a
//     normal-compatible leaf (a T-junction: a finer neighbour's corner on a coarser
//     leaf's edge) is constrained: value = (1-t)·value(a) + t·value(b), t the position
//     along the edge. Chains are resolved coarse to fine (a constraining edge is always
//     longer than the constrained node's own edges, so there are no cycles).
//  3. Free nodes: a weighted least-squares plane fit v(u,w) = c0 + c1·u + c2·w of the
//     element means at their centroids, in the node's tangent plane, over the 1-ring of
//     normal-compatible leaves, widened ring by ring (up to 3) until the fit is well
//     conditioned; the node value is c0, limited to [min - range, max + range] of the
//     fitted means and to >= 0. (Weights area/d²; a single leaf falls back to its mean.)
//     Since the mean of a linear function over a planar polygon is its value at the
//     centroid, a linear field is reproduced exactly, boundaries and corners included.
//  4. Inside a leaf: bilinear (quads, in the leaf's own corner parameters) or barycentric
//     (triangles) interpolation of its corner nodes.
//  5. Means: plus C·bubble over each ROOT face, with a bubble that is zero on the face's
//     boundary (16s(1-s)t(1-t) in root parameters for quads, 27·b0·b1·b2 for triangles)
//     and C chosen so that the face's area mean equals the area-weighted mean of its
//     leaves exactly (`preserveFaceMeans`: faces.csv and lightmap/render means agree;
//     C = 0 for linear fields). Optionally (`preserveElementMeans`) a bubble per leaf makes
//     each leaf's mean exact too; that shows the leaves as "pillows" where neighbours
//     differ strongly, so it is off by default. Results are clamped at 0.
// Continuity: on an edge shared by two leaves, both interpolate linearly between the same
// two node values (the bubbles vanish on leaf and face boundaries; inside a face, the face
// bubble is one smooth function); on a T-junction, the finer leaves' sub-edges interpolate
// between values that lie on the coarser leaf's linear edge function (cyclic constraints of
// non-nested subdivisions are solved to the linear function along the chain), so they
// coincide with it. Hence the field is C0 across leaves, faces and T-junctions of one
// object wherever normals are within the crease angle.
#pragma once

#include <array>
#include <cstdint>
#include <utility>
#include <vector>

#include "dirclust/scene.h"
#include "dirclust/solution.h"

namespace dirclust {

struct ReconstructOptions {
    /// Leaves whose normals differ by more than this share no values (degrees, in [0,180]).
    double creaseAngleDeg = 30;
    /// Add the zero-boundary bubble per root face that makes each face's mean exact.
    bool preserveFaceMeans = true;
    /// Add a zero-boundary bubble per leaf that makes each leaf's mean exact (pillows).
    bool preserveElementMeans = false;
};

/// Where a point of a root face lies: its leaf and the leaf-local coordinates (quads:
/// bilinear (a,b) in [0,1]² with leaf corner k at (0,0),(1,0),(1,1),(0,1); triangles:
/// barycentric (b1,b2) of leaf corners 1 and 2).
struct ElementLocation {
    uint32_t element = 0;
    Vec2 local;
};

/// A smooth field of `components` values per leaf element. Immutable after construction;
/// all const methods are thread-safe. Keeps no reference to the scene or the solution.
class ElementField {
public:
    /// `values` holds components × solution.elements.size() numbers, element-major.
    /// `nonNegative` clamps node values and evaluations at 0 (radiosity; not SH).
    /// Throws InternalError when sizes disagree or an element names a missing object/face.
    ElementField(const Scene& scene, const Solution& solution, const std::vector<double>& values,
                 int components, bool nonNegative, const ReconstructOptions& options = {});

    int components() const { return m_components; }
    /// Smooth value at a leaf-local point; writes `components()` numbers to `out`.
    void evaluate(uint32_t element, const Vec2& local, double* out) const;
    /// The reconstructed value at leaf corner `corner` (what POV/PLY vertex colours use).
    void cornerValue(uint32_t element, int corner, double* out) const;

    /// Finds the leaf of root face (object, face) containing `paramInRootFace` (root-face
    /// parameters as in SolutionElement::param); points outside every leaf (rounding at
    /// edges) go to the nearest leaf. Returns false when the face has no leaves.
    bool locate(uint32_t object, uint32_t face, const Vec2& paramInRootFace,
                ElementLocation& location) const;

    /// Leaf-local coordinates of a world point on leaf `element` (projected on its plane).
    Vec2 localFromWorld(uint32_t element, const Vec3& point) const;
    /// World point of leaf-local coordinates.
    Vec3 worldFromLocal(uint32_t element, const Vec2& local) const;

private:
    struct FaceGrid {
        int resolution = 0;
        std::vector<uint32_t> elements;   ///< leaves of the face
        std::vector<uint32_t> cellStart;  ///< resolution² + 1 offsets into cellElements
        std::vector<uint32_t> cellElements;
    };
    int m_components = 0;
    bool m_nonNegative = true;
    std::vector<std::array<Vec3, 4>> m_corners;
    std::vector<std::array<Vec2, 4>> m_params;
    std::vector<uint8_t> m_counts;
    std::vector<std::array<uint32_t, 4>> m_cornerNode;
    std::vector<double> m_nodeValues;    ///< components per node
    std::vector<double> m_bubbleScale;   ///< components per element
    std::vector<uint32_t> m_faceBase;    ///< flat index of each object's first root face
    std::vector<uint8_t> m_faceCount;    ///< corners of each root face (flat index)
    std::vector<uint32_t> m_elementFace; ///< flat root-face index of each element
    std::vector<double> m_faceBubbleScale;  ///< components per root face
    void leafQuadrature(uint32_t element, std::vector<std::pair<Vec2, double>>& out) const;
    std::vector<std::vector<FaceGrid>> m_faceGrids;
};

/// Smooth radiosity B (W/m²) over the leaves: an ElementField of SolutionElement::radiosity.
class RadiosityField {
public:
    RadiosityField(const Scene& scene, const Solution& solution,
                   const ReconstructOptions& options = {});
    /// B at a point of root face (object, face); zero when the face has no leaves.
    Rgb radiosityAt(uint32_t object, uint32_t face, const Vec2& paramInRootFace) const;
    Rgb radiosityAtElement(uint32_t element, const Vec2& local) const;
    Rgb cornerRadiosity(uint32_t element, int corner) const;
    const ElementField& field() const { return m_field; }

private:
    ElementField m_field;
};

/// Root-face parameters of a world point on a root face (inverse bilinear for quads,
/// barycentric for triangles; the point is projected on the face plane first).
Vec2 rootParamFromWorld(const Object& object, const Face& face, const Vec3& point);
/// World point of root-face parameters.
Vec3 worldFromRootParam(const Object& object, const Face& face, const Vec2& param);

}  // namespace dirclust
