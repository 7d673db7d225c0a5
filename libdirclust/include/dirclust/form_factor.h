// Point-to-polygon form factor (Lambert's contour integral), exact for an unoccluded
// planar polygon; the part of the polygon behind the receiving point's tangent plane is
// clipped away first, so the result is in [0, 1] for any configuration, including
// touching and interpenetrating surfaces.
#pragma once

#include "dirclust/vec.h"

namespace dirclust {

/// Form factor from a differential area at `x` with unit normal `n` to the polygon
/// `vertices[0..count)` (3 or 4 vertices, any winding; count <= 4): the fraction of the
/// radiosity of a uniform diffuse polygon that arrives as irradiance at x.
double pointToPolygonFormFactor(const Vec3& x, const Vec3& n, const Vec3* vertices, int count);

/// Exact form factor between directly opposed parallel rectangles a×b at distance c.
double parallelRectanglesFormFactor(double a, double b, double c);
/// Exact form factor from surface 1 (width w) to surface 2 (height h), perpendicular,
/// sharing an edge of length l.
double perpendicularRectanglesFormFactor(double w, double h, double l);
/// Exact form factor between coaxial parallel disks of radii r1 (from) and r2 at distance h.
double coaxialDisksFormFactor(double r1, double r2, double h);

}  // namespace dirclust
