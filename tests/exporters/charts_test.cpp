#include "dirclust/io/charts.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <random>
#include <tuple>

#include "dirclust/error.h"

namespace dirclust {
namespace {

void addFace(Object& o, std::initializer_list<uint32_t> v) {
    Face f;
    f.count = uint8_t(v.size());
    std::copy(v.begin(), v.end(), f.v.begin());
    o.faces.push_back(f);
}

// Unit cube [0,1]³, one outward quad per side; position index = x + 2y + 4z.
Object unitCube() {
    Object o;
    for (int i = 0; i < 8; ++i)
        o.positions.push_back({double(i & 1), double((i >> 1) & 1), double((i >> 2) & 1)});
    addFace(o, {0, 2, 3, 1});  // z = 0
    addFace(o, {4, 5, 7, 6});  // z = 1
    addFace(o, {0, 1, 5, 4});  // y = 0
    addFace(o, {2, 6, 7, 3});  // y = 1
    addFace(o, {0, 4, 6, 2});  // x = 0
    addFace(o, {1, 3, 7, 5});  // x = 1
    return o;
}

// A w × h floor at height z, n × m cells of two triangles each (shared positions), turned by
// `angle` about the vertical axis through `offset`.
Object floorGrid(double w, double h, int n, int m, double angle, const Vec3& offset) {
    Object o;
    const double c = std::cos(angle), s = std::sin(angle);
    for (int j = 0; j <= m; ++j)
        for (int i = 0; i <= n; ++i) {
            const double x = w * i / n, y = h * j / m;
            o.positions.push_back(offset + Vec3{c * x - s * y, s * x + c * y, 0});
        }
    auto id = [&](int i, int j) { return uint32_t(j * (n + 1) + i); };
    for (int j = 0; j < m; ++j)
        for (int i = 0; i < n; ++i) {
            addFace(o, {id(i, j), id(i + 1, j), id(i + 1, j + 1)});
            addFace(o, {id(i, j), id(i + 1, j + 1), id(i, j + 1)});
        }
    return o;
}

// Latitude-longitude unit sphere: 2·nLon·(nLat - 1) triangles, fans at the poles.
Object latLongSphere(int nLat, int nLon) {
    Object o;
    o.positions.push_back({0, 0, 1});
    for (int i = 1; i < nLat; ++i)
        for (int j = 0; j < nLon; ++j) {
            const double th = kPi * i / nLat, ph = 2 * kPi * j / nLon;
            o.positions.push_back({std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th)});
        }
    o.positions.push_back({0, 0, -1});
    const uint32_t south = uint32_t(o.positions.size() - 1);
    auto id = [&](int i, int j) { return uint32_t(1 + (i - 1) * nLon + j % nLon); };
    for (int j = 0; j < nLon; ++j) addFace(o, {0, id(1, j), id(1, j + 1)});
    for (int i = 1; i + 1 < nLat; ++i)
        for (int j = 0; j < nLon; ++j) {
            addFace(o, {id(i, j), id(i + 1, j), id(i + 1, j + 1)});
            addFace(o, {id(i, j), id(i + 1, j + 1), id(i, j + 1)});
        }
    for (int j = 0; j < nLon; ++j) addFace(o, {id(nLat - 1, j), south, id(nLat - 1, j + 1)});
    return o;
}

// A closed blob: the cube's six faces, n × n cells of two triangles each, pushed onto the
// sphere and displaced radially by radius(direction). Each cube face has its own positions,
// so the seams are joined only by equal coordinates (the welding segmentCharts does).
Object cubeSphere(int n, const std::function<double(const Vec3&)>& radius) {
    Object o;
    for (int axis = 0; axis < 3; ++axis)
        for (int sign = -1; sign <= 1; sign += 2) {
            const uint32_t base = uint32_t(o.positions.size());
            for (int i = 0; i <= n; ++i)
                for (int j = 0; j <= n; ++j) {
                    double c[3];
                    c[axis] = sign;
                    c[(axis + 1) % 3] = -1 + 2.0 * i / n;
                    c[(axis + 2) % 3] = -1 + 2.0 * j / n;
                    const Vec3 d = normalize(Vec3{c[0], c[1], c[2]});
                    o.positions.push_back(d * radius(d));
                }
            auto id = [&](int i, int j) { return base + uint32_t(i * (n + 1) + j); };
            for (int i = 0; i < n; ++i)
                for (int j = 0; j < n; ++j) {
                    uint32_t a = id(i, j), b = id(i + 1, j), c = id(i + 1, j + 1), d = id(i, j + 1);
                    if (sign < 0) std::swap(b, d);
                    addFace(o, {a, b, c});
                    addFace(o, {a, c, d});
                }
        }
    return o;
}

// 27648 triangles; radius 1 ± 0.25 from three low-frequency sines.
Object bumpyBlob() {
    return cubeSphere(48, [](const Vec3& d) {
        return 1 + 0.12 * std::sin(3 * d.x + 0.5) * std::sin(2 * d.y + 1) +
               0.08 * std::sin(4 * d.z + 2 * d.x) + 0.05 * std::cos(5 * d.y - 3 * d.z);
    });
}

// A helicoid strip (radius 1..2, 1.5 turns, rising 0.1 per radian): every normal within 6°
// of +z, so one cone holds it all, but its projection on the horizontal covers itself.
Object helicoid() {
    Object o;
    const int nr = 4, nt = 180;
    for (int t = 0; t <= nt; ++t)
        for (int r = 0; r <= nr; ++r) {
            const double th = 3 * kPi * t / nt, rad = 1 + double(r) / nr;
            o.positions.push_back({rad * std::cos(th), rad * std::sin(th), 0.1 * th});
        }
    auto id = [&](int t, int r) { return uint32_t(t * (nr + 1) + r); };
    for (int t = 0; t < nt; ++t)
        for (int r = 0; r < nr; ++r) {
            addFace(o, {id(t, r), id(t, r + 1), id(t + 1, r + 1)});
            addFace(o, {id(t, r), id(t + 1, r + 1), id(t + 1, r)});
        }
    return o;
}

// A closed cylinder (radius 1, height 2, axis z): n side quads, and each cap an n-gon fanned
// into triangles from its first corner, as appendPolygon splits polygons.
Object cylinder(int n) {
    Object o;
    for (int z = 0; z < 2; ++z)
        for (int i = 0; i < n; ++i) {
            const double a = 2 * kPi * i / n;
            o.positions.push_back({std::cos(a), std::sin(a), 2.0 * z});
        }
    const uint32_t top = uint32_t(n);
    for (uint32_t i = 0; i < uint32_t(n); ++i) addFace(o, {i, (i + 1) % n, top + (i + 1) % n, top + i});
    for (uint32_t i = 1; i + 1 < uint32_t(n); ++i) {
        addFace(o, {top, top + i, top + i + 1});  // z = 2, facing up
        addFace(o, {0, i + 1, i});                // z = 0, facing down
    }
    return o;
}

Vec2 project(const io::Chart& c, const Vec3& p) {
    return {dot(p - c.origin, c.axisU), dot(p - c.origin, c.axisV)};
}

double orient(const Vec2& a, const Vec2& b, const Vec2& c) {
    return (b.u - a.u) * (c.v - a.v) - (b.v - a.v) * (c.u - a.u);
}

using Tri = std::array<Vec2, 3>;

// Interiors of two counter-clockwise triangles overlap: an edge of one properly crosses an
// edge of the other, or a corner or the centroid of one is strictly inside the other.
// `eps` (an area) keeps shared corners and edges, which round to ~1e-16, from counting.
bool overlap(const Tri& a, const Tri& b, double eps) {
    auto opposite = [&](double x, double y) { return (x > eps && y < -eps) || (x < -eps && y > eps); };
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            const Vec2 &p = a[i], &q = a[(i + 1) % 3], &r = b[j], &s = b[(j + 1) % 3];
            if (opposite(orient(p, q, r), orient(p, q, s)) && opposite(orient(r, s, p), orient(r, s, q)))
                return true;
        }
    auto inside = [&](const Tri& t, const Vec2& q) {
        return orient(t[0], t[1], q) > eps && orient(t[1], t[2], q) > eps && orient(t[2], t[0], q) > eps;
    };
    for (int k = 0; k < 2; ++k) {
        const Tri &t = k ? b : a, &other = k ? a : b;
        const Vec2 centroid{(t[0].u + t[1].u + t[2].u) / 3, (t[0].v + t[1].v + t[2].v) / 3};
        if (inside(other, centroid)) return true;
        for (const Vec2& p : t)
            if (inside(other, p)) return true;
    }
    return false;
}

// Faces sharing a welded edge (positions welded by exact coordinates).
std::vector<std::vector<uint32_t>> faceNeighbours(const Object& o) {
    std::map<std::tuple<double, double, double>, uint32_t> weld;
    std::vector<uint32_t> welded;
    for (const Vec3& p : o.positions)
        welded.push_back(weld.emplace(std::make_tuple(p.x, p.y, p.z), uint32_t(weld.size())).first->second);
    std::map<std::pair<uint32_t, uint32_t>, std::vector<uint32_t>> edges;
    for (uint32_t f = 0; f < o.faces.size(); ++f)
        for (int k = 0; k < o.faces[f].count; ++k) {
            const uint32_t a = welded[o.faces[f].v[k]], b = welded[o.faces[f].v[(k + 1) % o.faces[f].count]];
            edges[{std::min(a, b), std::max(a, b)}].push_back(f);
        }
    std::vector<std::vector<uint32_t>> out(o.faces.size());
    for (const auto& [e, faces] : edges)
        for (uint32_t a : faces)
            for (uint32_t b : faces)
                if (a != b) out[a].push_back(b);
    return out;
}

struct ChartStats {
    double projectedArea = 0;  // sum over charts of the faces' projected areas
    double rectangleArea = 0;  // sum over charts of (umax - umin)(vmax - vmin)
    double leastStretch = 1;   // smallest projected area / area of a face
};

// Checks every invariant segmentCharts promises, independently of its implementation.
ChartStats checkCharts(const Object& o, const std::vector<io::Chart>& charts, double coneDeg) {
    ChartStats stats;
    const double cosCone = std::cos(coneDeg * kPi / 180);
    std::vector<int> chartOf(o.faces.size(), -1);
    for (size_t c = 0; c < charts.size(); ++c)
        for (uint32_t f : charts[c].faces) {
            EXPECT_EQ(chartOf[f], -1) << "face " << f << " in two charts";
            chartOf[f] = int(c);
        }
    for (size_t f = 0; f < o.faces.size(); ++f)
        EXPECT_EQ(chartOf[f] >= 0, faceArea(o, o.faces[f]) > 0) << "face " << f;
    const auto neighbours = faceNeighbours(o);
    for (size_t ci = 0; ci < charts.size(); ++ci) {
        const io::Chart& c = charts[ci];
        SCOPED_TRACE("chart " + std::to_string(ci) + " of " + std::to_string(c.faces.size()) + " faces");
        EXPECT_FALSE(c.faces.empty());
        if (c.faces.empty()) continue;
        EXPECT_TRUE(std::is_sorted(c.faces.begin(), c.faces.end()));
        // Orthonormal axes; rounding of a few ulps.
        EXPECT_NEAR(length(c.axisU), 1, 1e-12);
        EXPECT_NEAR(length(c.axisV), 1, 1e-12);
        EXPECT_NEAR(dot(c.axisU, c.axisV), 0, 1e-12);
        const Vec3 n = cross(c.axisU, c.axisV);
        EXPECT_NEAR(length(n - c.normal), 0, 1e-12);
        // Edge-connected: a walk over shared edges inside the chart reaches every face.
        std::vector<uint32_t> stack{c.faces[0]}, seen{c.faces[0]};
        while (!stack.empty()) {
            const uint32_t f = stack.back();
            stack.pop_back();
            for (uint32_t g : neighbours[f])
                if (chartOf[g] == int(ci) && std::find(seen.begin(), seen.end(), g) == seen.end()) {
                    seen.push_back(g);
                    stack.push_back(g);
                }
        }
        EXPECT_EQ(seen.size(), c.faces.size()) << "chart not edge-connected";
        // Cone, stretch, extents, and the projected triangles.
        double umin = 1e300, umax = -1e300, vmin = 1e300, vmax = -1e300;
        std::vector<Tri> tris;
        for (uint32_t f : c.faces) {
            const Face& face = o.faces[f];
            EXPECT_GE(dot(faceNormal(o, face), n), cosCone - 1e-12) << "face " << f << " outside the cone";
            Vec2 p[4];
            for (int k = 0; k < face.count; ++k) {
                p[k] = project(c, o.positions[face.v[k]]);
                umin = std::min(umin, p[k].u);
                umax = std::max(umax, p[k].u);
                vmin = std::min(vmin, p[k].v);
                vmax = std::max(vmax, p[k].v);
            }
            tris.push_back({p[0], p[1], p[2]});
            if (face.count == 4) tris.push_back({p[0], p[2], p[3]});
            double projected = 0;
            for (int k = 1; k + 1 < face.count; ++k) projected += 0.5 * orient(p[0], p[k], p[k + 1]);
            // Orthographic projection scales a face's area by the cosine of its tilt.
            EXPECT_GE(projected / faceArea(o, face), cosCone - 1e-9) << "face " << f;
            stats.leastStretch = std::min(stats.leastStretch, projected / faceArea(o, face));
            stats.projectedArea += projected;
        }
        const double extent = std::max(umax - umin, vmax - vmin);
        EXPECT_NEAR(c.umin, umin, 1e-12 * extent);
        EXPECT_NEAR(c.umax, umax, 1e-12 * extent);
        EXPECT_NEAR(c.vmin, vmin, 1e-12 * extent);
        EXPECT_NEAR(c.vmax, vmax, 1e-12 * extent);
        stats.rectangleArea += (c.umax - c.umin) * (c.vmax - c.vmin);
        // No two projected triangles overlap: a sweep over x of all pairs whose boxes meet.
        const double eps = 1e-10 * extent * extent;
        std::vector<std::array<double, 4>> box;  // x0, x1, y0, y1
        for (const Tri& t : tris) {
            EXPECT_GT(orient(t[0], t[1], t[2]), 0) << "a projected triangle is flipped";
            box.push_back({std::min({t[0].u, t[1].u, t[2].u}), std::max({t[0].u, t[1].u, t[2].u}),
                           std::min({t[0].v, t[1].v, t[2].v}), std::max({t[0].v, t[1].v, t[2].v})});
        }
        std::vector<size_t> order(tris.size());
        for (size_t i = 0; i < order.size(); ++i) order[i] = i;
        std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return box[a][0] < box[b][0]; });
        size_t overlaps = 0;
        for (size_t i = 0; i < order.size(); ++i)
            for (size_t j = i + 1; j < order.size() && box[order[j]][0] < box[order[i]][1]; ++j) {
                const auto &a = box[order[i]], &b = box[order[j]];
                if (a[3] <= b[2] || b[3] <= a[2]) continue;
                overlaps += overlap(tris[order[i]], tris[order[j]], eps);
            }
        EXPECT_EQ(overlaps, 0u) << "overlapping triangle pairs";
    }
    return stats;
}

bool sameCharts(const std::vector<io::Chart>& a, const std::vector<io::Chart>& b) {
    if (a.size() != b.size()) return false;
    for (size_t i = 0; i < a.size(); ++i)
        if (a[i].faces != b[i].faces || !(a[i].axisU == b[i].axisU) || !(a[i].origin == b[i].origin) ||
            a[i].umin != b[i].umin || a[i].vmax != b[i].vmax)
            return false;
    return true;
}

TEST(Charts, UnitCubeGivesSixAxisAlignedUnitSquares) {
    const Object cube = unitCube();
    const auto charts = io::segmentCharts(cube);
    ASSERT_EQ(charts.size(), 6u);
    checkCharts(cube, charts, 40);
    for (const io::Chart& c : charts) {
        ASSERT_EQ(c.faces.size(), 1u);
        // Exact axis-aligned unit square: the axes come out of exact coordinates.
        EXPECT_NEAR(c.umax - c.umin, 1, 1e-12);
        EXPECT_NEAR(c.vmax - c.vmin, 1, 1e-12);
        EXPECT_NEAR(std::max({std::abs(c.axisU.x), std::abs(c.axisU.y), std::abs(c.axisU.z)}), 1, 1e-12);
        EXPECT_NEAR(std::max({std::abs(c.axisV.x), std::abs(c.axisV.y), std::abs(c.axisV.z)}), 1, 1e-12);
        EXPECT_NEAR(dot(c.normal, faceNormal(cube, cube.faces[c.faces[0]])), 1, 1e-12);
    }
}

TEST(Charts, QuadFloorIsOneChart) {
    Object floor;
    floor.positions = {{0, 0, 0}, {4, 0, 0}, {4, 2, 0}, {0, 2, 0}};
    addFace(floor, {0, 1, 2, 3});
    const auto charts = io::segmentCharts(floor);
    ASSERT_EQ(charts.size(), 1u);
    checkCharts(floor, charts, 40);
    const double w = charts[0].umax - charts[0].umin, h = charts[0].vmax - charts[0].vmin;
    EXPECT_NEAR(std::max(w, h), 4, 1e-12);
    EXPECT_NEAR(std::min(w, h), 2, 1e-12);
}

TEST(Charts, TessellatedTurnedFloorIsOneChartAlignedWithItsSides) {
    // 30° about z: the minimum-area rectangle is the floor itself, not its 4.46 × 3.73 box.
    const Object floor = floorGrid(4, 2, 16, 8, kPi / 6, {10, -3, 1.5});
    const auto charts = io::segmentCharts(floor);
    ASSERT_EQ(charts.size(), 1u);
    checkCharts(floor, charts, 40);
    EXPECT_EQ(charts[0].faces.size(), floor.faces.size());
    const double w = charts[0].umax - charts[0].umin, h = charts[0].vmax - charts[0].vmin;
    // Coordinates of magnitude ~10 rotated by sin/cos: rounding of ~1e-15 relative.
    EXPECT_NEAR(std::max(w, h), 4, 1e-12);
    EXPECT_NEAR(std::min(w, h), 2, 1e-12);
    EXPECT_NEAR(std::abs(charts[0].normal.z), 1, 1e-12);
}

TEST(Charts, CylinderCapsAreOneChartEachAndTheSideIsCutWithinTheCone) {
    const Object cyl = cylinder(64);
    const auto charts = io::segmentCharts(cyl);
    checkCharts(cyl, charts, 40);
    // Faces 0..63 are the side quads, then the caps' triangles alternate top, bottom.
    size_t capCharts = 0, sideCharts = 0;
    for (const io::Chart& c : charts) {
        if (c.faces.front() < 64) {
            ++sideCharts;
            EXPECT_LT(c.faces.back(), 64u) << "a side chart holds cap faces";
            continue;
        }
        ++capCharts;
        EXPECT_EQ(c.faces.size(), 62u);  // all of one cap
        EXPECT_NEAR(std::abs(c.normal.z), 1, 1e-12);
        for (uint32_t f : c.faces) EXPECT_EQ((f - 64) % 2, (c.faces.front() - 64) % 2);
        // The minimum-area rectangle of a regular 64-gon is a square of side 2·cos(π/64).
        EXPECT_NEAR(c.umax - c.umin, 2 * std::cos(kPi / 64), 1e-9);
        EXPECT_NEAR(c.vmax - c.vmin, 2 * std::cos(kPi / 64), 1e-9);
    }
    EXPECT_EQ(capCharts, 2u);
    // Around the side the normal turns by 360°: an 80° arc at most per chart, so 5 or more.
    EXPECT_GE(sideCharts, 5u);
    EXPECT_LE(sideCharts, 8u);
}

TEST(Charts, WarpedQuadBlobKeepsTheInvariants) {
    // The blob's cells as single (slightly non-planar) quads: 6144 of them.
    const Object tris =
        cubeSphere(32, [](const Vec3& d) { return 1 + 0.1 * std::sin(3 * d.x) * std::cos(2 * d.y); });
    Object quads = tris;
    quads.faces.clear();
    for (size_t f = 0; f < tris.faces.size(); f += 2) {
        const Face &a = tris.faces[f], &b = tris.faces[f + 1];  // a c d + a b c of one cell
        addFace(quads, {a.v[0], a.v[1], a.v[2], b.v[2]});
    }
    const auto charts = io::segmentCharts(quads);
    checkCharts(quads, charts, 40);
    EXPECT_LE(charts.size(), 100u);
}

TEST(Charts, LatLongSphereHasFewChartsWithinTheCone) {
    const Object sphere = latLongSphere(100, 140);
    ASSERT_EQ(sphere.faces.size(), 27720u);
    const auto charts = io::segmentCharts(sphere);
    const ChartStats stats = checkCharts(sphere, charts, 40);
    EXPECT_LE(charts.size(), 300u);
    RecordProperty("charts", int(charts.size()));
    std::printf("lat-long sphere: %zu faces, %zu charts, projected / rectangle area %.3f, "
                "least stretch %.3f\n",
                sphere.faces.size(), charts.size(), stats.projectedArea / stats.rectangleArea,
                stats.leastStretch);
}

TEST(Charts, BumpyBlobHasFewChartsFillingTheirRectangles) {
    const Object blob = bumpyBlob();
    ASSERT_EQ(blob.faces.size(), 27648u);
    const auto charts = io::segmentCharts(blob);
    const ChartStats stats = checkCharts(blob, charts, 40);
    EXPECT_LE(charts.size(), 300u);
    // Utilisation proxy: the charts' projected area over their bounding rectangles' area,
    // the fraction of the packed rectangles (before padding) that texels of the surface fill.
    const double fill = stats.projectedArea / stats.rectangleArea;
    EXPECT_GE(fill, 0.6);
    RecordProperty("charts", int(charts.size()));
    RecordProperty("fill", std::to_string(fill));
    std::printf("bumpy blob: %zu faces, %zu charts, projected / rectangle area %.3f, least stretch %.3f\n",
                blob.faces.size(), charts.size(), fill, stats.leastStretch);
}

TEST(Charts, NarrowerConeGivesMoreChartsStillWithinIt) {
    const Object blob = bumpyBlob();
    io::ChartOptions options;
    options.maxConeAngleDeg = 20;
    const auto narrow = io::segmentCharts(blob, options);
    checkCharts(blob, narrow, 20);
    EXPECT_GT(narrow.size(), io::segmentCharts(blob).size());
}

TEST(Charts, SelfCoveringHelicoidIsSplitIntoChartsThatDoNotOverlap) {
    const Object spiral = helicoid();
    const auto charts = io::segmentCharts(spiral);
    checkCharts(spiral, charts, 40);
    // 1.5 turns cannot lie flat without overlap: at least two charts.
    EXPECT_GE(charts.size(), 2u);
    std::printf("helicoid: %zu faces, %zu charts\n", spiral.faces.size(), charts.size());
}

TEST(Charts, DeterministicAndIndependentOfDuplicatedPositions) {
    const Object blob = bumpyBlob();
    const auto a = io::segmentCharts(blob);
    EXPECT_TRUE(sameCharts(a, io::segmentCharts(blob)));
    // The lat-long sphere with every face's corners copied to positions of its own: welding
    // by coordinates joins them again, so the charts are the same.
    const Object sphere = latLongSphere(40, 60);
    Object split = sphere;
    split.positions.clear();
    for (Face& f : split.faces)
        for (int k = 0; k < f.count; ++k) {
            split.positions.push_back(sphere.positions[f.v[k]]);
            f.v[k] = uint32_t(split.positions.size() - 1);
        }
    const auto joined = io::segmentCharts(sphere), separate = io::segmentCharts(split);
    ASSERT_EQ(joined.size(), separate.size());
    for (size_t i = 0; i < joined.size(); ++i) EXPECT_EQ(joined[i].faces, separate[i].faces);
}

TEST(Charts, DegenerateFacesBelongToNoChart) {
    Object cube = unitCube();
    addFace(cube, {0, 1, 1});  // zero area
    addFace(cube, {0, 1, 0});
    const auto charts = io::segmentCharts(cube);
    EXPECT_EQ(charts.size(), 6u);
    checkCharts(cube, charts, 40);
    EXPECT_TRUE(io::segmentCharts(Object{}).empty());
}

TEST(Charts, TriangleSoupOnAGridKeepsTheInvariants) {
    // Random triangles between the points of a 4 × 4 × 4 grid: non-manifold edges, flipped
    // neighbours, and coplanar regions whose triangles overlap in their own plane (split
    // into faces); plus a triangle with a NaN corner, which belongs to no chart.
    std::mt19937 rng(99);
    std::uniform_int_distribution<uint32_t> corner(0, 63);
    Object soup;
    for (int i = 0; i < 64; ++i) soup.positions.push_back({double(i % 4), double(i / 4 % 4), double(i / 16)});
    soup.positions.push_back({std::nan(""), 0, 0});
    for (int f = 0; f < 3000; ++f) addFace(soup, {corner(rng), corner(rng), corner(rng)});
    addFace(soup, {0, 1, 64});
    const auto charts = io::segmentCharts(soup);
    checkCharts(soup, charts, 40);
    EXPECT_TRUE(sameCharts(charts, io::segmentCharts(soup)));
}

TEST(Charts, RejectsConesThatCannotProject) {
    io::ChartOptions options;
    for (double deg : {0.0, -5.0, 90.0, std::nan("")}) {
        options.maxConeAngleDeg = deg;
        EXPECT_THROW(io::segmentCharts(unitCube(), options), Error) << deg;
    }
}

// Rectangles of one page pairwise apart and inside it; returns the placed area.
long checkPacking(const std::vector<io::PackItem>& items, const std::vector<io::PackPlacement>& placed,
                  int pageW, int pageH) {
    EXPECT_EQ(items.size(), placed.size());
    struct Rect {
        int page, x0, y0, x1, y1;
    };
    std::vector<Rect> rects;
    long area = 0;
    for (size_t i = 0; i < items.size(); ++i) {
        if (placed[i].page < 0) continue;
        const bool turned = placed[i].rotated;
        const int w = turned ? items[i].h : items[i].w, h = turned ? items[i].w : items[i].h;
        const Rect r{placed[i].page, placed[i].x, placed[i].y, placed[i].x + w, placed[i].y + h};
        EXPECT_GE(r.x0, 0);
        EXPECT_GE(r.y0, 0);
        EXPECT_LE(r.x1, pageW);
        EXPECT_LE(r.y1, pageH);
        rects.push_back(r);
        area += long(w) * h;
    }
    size_t overlaps = 0;
    for (size_t i = 0; i < rects.size(); ++i)
        for (size_t j = i + 1; j < rects.size(); ++j) {
            const Rect &a = rects[i], &b = rects[j];
            overlaps += a.page == b.page && a.x0 < b.x1 && b.x0 < a.x1 && a.y0 < b.y1 && b.y0 < a.y1;
        }
    EXPECT_EQ(overlaps, 0u);
    return area;
}

bool samePlacements(const std::vector<io::PackPlacement>& a, const std::vector<io::PackPlacement>& b) {
    if (a.size() != b.size()) return false;
    for (size_t i = 0; i < a.size(); ++i)
        if (a[i].page != b[i].page || a[i].x != b[i].x || a[i].y != b[i].y || a[i].rotated != b[i].rotated)
            return false;
    return true;
}

TEST(ChartsPack, RandomRectanglesApartInsideTheirPagesDeterministic) {
    std::mt19937 rng(12345);
    std::uniform_int_distribution<int> side(1, 120);
    std::vector<io::PackItem> items(600);
    for (auto& it : items) it = {side(rng), side(rng)};
    for (bool rotate : {false, true}) {
        const auto placed = io::packRects(items, 256, 192, rotate);
        long area = checkPacking(items, placed, 256, 192);
        int pages = 0;
        for (const auto& p : placed) {
            EXPECT_GE(p.page, 0);  // every item fits an empty page
            EXPECT_TRUE(rotate || !p.rotated);
            pages = std::max(pages, p.page + 1);
        }
        long total = 0;
        for (const auto& it : items) total += long(it.w) * it.h;
        EXPECT_EQ(area, total);
        EXPECT_GT(pages, 1);
        EXPECT_TRUE(samePlacements(placed, io::packRects(items, 256, 192, rotate)));
    }
}

TEST(ChartsPack, RotatesAnItemOnlyWhenThatMakesItFit) {
    const std::vector<io::PackItem> items{{100, 10}};
    const auto rotated = io::packRects(items, 20, 200, true);
    ASSERT_EQ(rotated[0].page, 0);
    EXPECT_TRUE(rotated[0].rotated);
    checkPacking(items, rotated, 20, 200);
    EXPECT_EQ(io::packRects(items, 20, 200, false)[0].page, -1);
    const auto plain = io::packRects(items, 200, 20, true);
    EXPECT_EQ(plain[0].page, 0);
    EXPECT_FALSE(plain[0].rotated);
}

TEST(ChartsPack, ItemsLargerThanAPageOrEmptyGetNoPage) {
    const std::vector<io::PackItem> items{{10, 10}, {65, 5}, {64, 64}, {0, 5}, {5, -1}, {70, 70}};
    const auto placed = io::packRects(items, 64, 64, true);
    EXPECT_EQ(placed[2].page, 0);   // larger, so placed first: it fills page 0
    EXPECT_EQ(placed[0].page, 1);   // no room left on page 0
    EXPECT_EQ(placed[1].page, -1);  // 65 > 64 either way round
    EXPECT_EQ(placed[3].page, -1);
    EXPECT_EQ(placed[4].page, -1);
    EXPECT_EQ(placed[5].page, -1);
    checkPacking(items, placed, 64, 64);
    EXPECT_EQ(placed[2].x, 0);
    EXPECT_EQ(placed[2].y, 0);
    EXPECT_EQ(io::packRects(items, 0, 64, true)[0].page, -1);
}

TEST(ChartsPack, SmallRectanglesFillThePageUpToTheSkyline) {
    std::mt19937 rng(7);
    std::uniform_int_distribution<int> side(4, 40);
    std::vector<io::PackItem> items(1000);
    for (auto& it : items) it = {side(rng), side(rng)};
    for (bool rotate : {false, true}) {
        const auto placed = io::packRects(items, 1024, 4096, rotate);
        const long area = checkPacking(items, placed, 1024, 4096);
        int top = 0;
        for (size_t i = 0; i < items.size(); ++i) {
            ASSERT_EQ(placed[i].page, 0);
            top = std::max(top, placed[i].y + (placed[i].rotated ? items[i].w : items[i].h));
        }
        // Utilisation: placed area over the page area above the highest rectangle's edge.
        const double used = double(area) / (1024.0 * top);
        EXPECT_GE(used, 0.8) << "rotation " << rotate;
        std::printf("1000 random rectangles, rotation %s: %.3f of the page used up to the skyline\n",
                    rotate ? "on" : "off", used);
    }
}

TEST(ChartsPack, BlobChartsPackedAtADensityFillHalfTheAtlas) {
    // End to end, as lightmap.h would: charts at ~512² texels of surface with 2 texels of
    // padding, packed into a page as wide as the square root of the items' area (+10%).
    const Object blob = bumpyBlob();
    const auto charts = io::segmentCharts(blob);
    const ChartStats stats = checkCharts(blob, charts, 40);
    const double s = 512 / std::sqrt(stats.projectedArea);
    std::vector<io::PackItem> items;
    double itemArea = 0;
    for (const io::Chart& c : charts) {
        items.push_back(io::chartItem(c, s, 2));
        itemArea += double(items.back().w) * items.back().h;
    }
    const int width = int(std::ceil(std::sqrt(itemArea * 1.1)));
    const auto placed = io::packRects(items, width, 4 * width, true);
    checkPacking(items, placed, width, 4 * width);
    int top = 0;
    for (size_t i = 0; i < items.size(); ++i) {
        ASSERT_EQ(placed[i].page, 0);
        top = std::max(top, placed[i].y + (placed[i].rotated ? items[i].w : items[i].h));
    }
    // Chart texels (the surface's projected area in texels) over the atlas's texels.
    const double utilization = stats.projectedArea * s * s / (double(width) * top);
    EXPECT_GE(utilization, 0.5);
    RecordProperty("utilization", std::to_string(utilization));
    std::printf("bumpy blob atlas: %zu charts in %d × %d texels, utilisation %.3f\n", charts.size(),
                width, top, utilization);
}

TEST(ChartsTexel, CornersLandInsideTheirRectangleAndKeepTheirOrientation) {
    const Object blob = bumpyBlob();
    const auto charts = io::segmentCharts(blob);
    const double s = 37.5;
    const int padding = 3;
    for (const io::Chart& c : charts) {
        const io::PackItem item = io::chartItem(c, s, padding);
        EXPECT_EQ(item.w, int(std::ceil((c.umax - c.umin) * s)) + 1 + 2 * padding);
        EXPECT_EQ(item.h, int(std::ceil((c.vmax - c.vmin) * s)) + 1 + 2 * padding);
        for (bool rotated : {false, true}) {
            const io::PackPlacement at{0, 17, 29, rotated};
            const int w = rotated ? item.h : item.w, h = rotated ? item.w : item.h;
            for (uint32_t f : c.faces) {
                const Face& face = blob.faces[f];
                Vec2 t[3];
                for (int k = 0; k < 3; ++k) {
                    t[k] = io::chartTexel(c, at, blob.positions[face.v[k]], s, padding);
                    // Inside the rectangle less padding + half a texel (rounding 1e-9 texel).
                    EXPECT_GE(t[k].u, at.x + padding + 0.5 - 1e-9);
                    EXPECT_LE(t[k].u, at.x + w - padding - 0.5 + 1e-9);
                    EXPECT_GE(t[k].v, at.y + padding + 0.5 - 1e-9);
                    EXPECT_LE(t[k].v, at.y + h - padding - 0.5 + 1e-9);
                }
                // Front faces are counter-clockwise in (u, v); with y down that is a negative
                // signed area, rotated or not (a rotation, not a mirror).
                EXPECT_LT(orient(t[0], t[1], t[2]), 0);
                // Texel distances are s times chart distances.
                const Vec2 a = io::chartCoordinates(c, blob.positions[face.v[0]]);
                const Vec2 b = io::chartCoordinates(c, blob.positions[face.v[1]]);
                EXPECT_NEAR(std::hypot(t[1].u - t[0].u, t[1].v - t[0].v),
                            s * std::hypot(b.u - a.u, b.v - a.v), 1e-9);
            }
        }
    }
}

}  // namespace
}  // namespace dirclust
