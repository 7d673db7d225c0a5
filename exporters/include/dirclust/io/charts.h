// Lightmap charts of objects without UVs, and rectangle packing of their bounding boxes.
//
// Segmentation: an object's faces (positions welded by exact coordinates) are first
// grouped into edge-connected coplanar regions (normals within 1e-3 rad of the region's
// first face, corners on its plane), which are never split: a floor or a cube face is one
// chart (or part of one). Regions are grown into charts over shared edges, flattest
// candidate first, as long as every face stays within a cone around the chart's
// area-weighted mean normal; then a few Lloyd steps regrow all charts at once from their
// central regions, with a cost that adds the distance from the seed to the normal's
// deviation, so that charts become compact and the slivers left between the first charts
// are absorbed; small charts are merged into a neighbour when the cone allows. Each chart is
// projected orthographically on the plane of its mean normal; a chart whose projected
// triangles would overlap is split in two (grown again from two regions far apart), until
// no chart overlaps (a single face never does). The projection's u axis is that of the
// minimum-area bounding rectangle of the projected corners (rotating calipers on their
// convex hull), so rectangles are tight and axis-aligned regions keep axis-aligned
// rectangles.
//
// Packing: skyline bottom-left over pages of a fixed size, optionally rotating items by 90°.
//
// A chart point maps to texels through chartTexel (below), which extends the generated
// lightmap UVs of lightmap.h (x right, y down, texel centres at half-integers, `padding`
// empty texels around each chart) with the 90° rotation of a rotated placement.
#pragma once

#include <cstdint>
#include <vector>

#include "dirclust/scene.h"

namespace dirclust::io {

/// One chart: faces of one object projected orthographically onto a plane.
struct Chart {
    std::vector<uint32_t> faces;  ///< indices into Object::faces, ascending
    Vec3 origin, axisU, axisV;    ///< orthonormal axes of the projection plane
    /// Extent of the faces' corners projected: dot(p - origin, axisU) etc.
    double umin = 0, umax = 0, vmin = 0, vmax = 0;
    Vec3 normal;                  ///< cross(axisU, axisV): the faces' area-weighted mean normal
};

struct ChartOptions {
    double maxConeAngleDeg = 40;  ///< every face normal within this angle of the chart's normal
    /// A chart smaller than this fraction of the mean chart area (object area / chart count)
    /// is merged into an edge-adjacent chart when the merged chart still satisfies the
    /// cone; after the first growth and after each Lloyd step. 0 disables merging.
    double mergeAreaFraction = 0.5;
    /// Lloyd steps: all charts regrown at once from their central regions. 0 keeps the
    /// charts of the first (sequential) growth.
    int relaxRounds = 3;

    /// Throws dirclust::Error naming the first invalid field: maxConeAngleDeg must lie in
    /// (0, 89] (an orthographic projection flattens faces at 90°), mergeAreaFraction >= 0,
    /// relaxRounds in 0..100.
    void validate() const;
};

/// Charts of an object: deterministic, every face with nonzero normal in exactly one chart
/// (faces with zero or non-finite normals in none), each chart edge-connected (positions
/// welded by exact coordinates), every face normal within maxConeAngleDeg of the chart
/// normal, projected triangles of one chart never overlapping each other (checked, quads as
/// the triangles v0v1v2 and v0v2v3; a chart of one face is not, as a warped quad's two
/// triangles may overlap and there is nothing left to split), and axisU chosen so that the
/// bounding rectangle of the projection has minimal area among the directions of the convex
/// hull's edges (which is the minimum over all directions). A coplanar edge-connected region
/// lies in one chart, unless its own triangles overlap in its plane (then it is split into
/// faces). Charts are ordered by their lowest face index. Runs in O(n log n) for n faces,
/// plus the overlap check's pairs of triangles whose bounding boxes share a grid cell
/// (linear for meshes of similar-sized faces). Object::uvs is ignored. Throws
/// dirclust::Error for invalid options.
std::vector<Chart> segmentCharts(const Object& obj, const ChartOptions& options = {});

/// Coordinates of a point in a chart's plane: {dot(p - origin, axisU), dot(p - origin, axisV)}.
Vec2 chartCoordinates(const Chart& chart, const Vec3& p);

struct PackItem {
    int w = 0, h = 0;  ///< rectangle in texels, padding already included
};
struct PackPlacement {
    int page = -1, x = 0, y = 0;  ///< the rectangle's top-left texel in its page (y down)
    bool rotated = false;         ///< placed h wide and w high
};

/// Packs rectangles into pages of pageW × pageH (skyline bottom-left: each item goes where
/// its top edge is lowest, then leftmost; both orientations tried when allowRotation).
/// Items go larger first (longer side, then shorter side, then index); an item goes into
/// the first open page with room, else a new page is opened. Items that do not fit an empty
/// page (or have a non-positive size) get page = -1. No two placed rectangles overlap, all
/// lie inside their page, and the result depends only on the arguments. Page numbers are
/// 0, 1, ... in the order pages were opened.
std::vector<PackPlacement> packRects(const std::vector<PackItem>& items, int pageW, int pageH,
                                     bool allowRotation);

/// The texel rectangle of a chart at `texelsPerUnit` texels per scene unit with `padding`
/// empty texels on each side: ceil(extent · texelsPerUnit) + 1 + 2·padding in each
/// direction (u gives w, v gives h), the 1 holding chartTexel's two half-texel margins.
PackItem chartItem(const Chart& chart, double texelsPerUnit, int padding);

/// Texel-space position (x right, y down, in texels from the page's top-left corner; texel
/// (i, j) spans [i, i+1] × [j, j+1]) of a point of `chart` placed at `at`, for the item
/// chartItem(chart, texelsPerUnit, padding). Unrotated: x = at.x + padding + 0.5 +
/// (u - umin)·s, y = at.y + padding + 0.5 + (vmax - v)·s (u right, v up, as lightmap.h).
/// Rotated: the chart turned 90° counter-clockwise (v points left, u up; no mirroring):
/// x = at.x + padding + 0.5 + (vmax - v)·s, y = at.y + padding + 0.5 + (umax - u)·s.
/// The chart's corners land inside the item's rectangle shrunk by padding + 0.5.
Vec2 chartTexel(const Chart& chart, const PackPlacement& at, const Vec3& p, double texelsPerUnit,
                int padding);

}  // namespace dirclust::io
