// refineSubdivision: limit-surface geometry against OpenSubdiv's own limit evaluation
// (Bfr, an independent code path from Far's PrimvarRefiner::Limit used by the importer),
// sharp creases, the element tree, and the topology errors.
#include <gtest/gtest.h>

#include <opensubdiv/bfr/refinerSurfaceFactory.h>
#include <opensubdiv/bfr/surface.h>
#include <opensubdiv/far/topologyDescriptor.h>
#include <opensubdiv/far/topologyRefinerFactory.h>

#include <cmath>
#include <memory>
#include <string>

#include "dirclust/error.h"
#include "dirclust/io/subdivision.h"

namespace dirclust::io {
namespace {

namespace Far = OpenSubdiv::Far;
namespace Bfr = OpenSubdiv::Bfr;
namespace Sdc = OpenSubdiv::Sdc;

/// The cube [-1,1]^3 as a cage, faces counter-clockwise seen from outside.
SubdivisionSource cubeCage(int level, const std::string& scheme = "catmull-clark") {
    SubdivisionSource s;
    s.scheme = scheme;
    s.level = level;
    for (int i = 0; i < 8; ++i)
        s.cagePositions.push_back({(i & 1) ? 1.0 : -1.0, (i & 2) ? 1.0 : -1.0, (i & 4) ? 1.0 : -1.0});
    s.cageFaces = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    return s;
}

Object refined(const SubdivisionSource& s) {
    Object o;
    o.name = "cage";
    o.subdivision = s;
    refineSubdivision(o, "test.json: objects[0] (cage)");
    return o;
}

double levelArea(const Object& o, const std::vector<Face>& faces) {
    double a = 0;
    for (const Face& f : faces) a += faceArea(o, f);
    return a;
}

/// Limit surface of the cube cage through Bfr (no semi-sharp features, so Bfr is exact).
struct BfrCube {
    std::vector<int> counts;
    std::vector<Far::Index> indices;
    std::vector<double> points;
    std::unique_ptr<Far::TopologyRefiner> refiner;
    explicit BfrCube(const SubdivisionSource& s) {
        for (const auto& f : s.cageFaces) {
            counts.push_back(int(f.size()));
            for (uint32_t v : f) indices.push_back(Far::Index(v));
        }
        for (const Vec3& p : s.cagePositions) points.insert(points.end(), {p.x, p.y, p.z});
        Far::TopologyDescriptor d;
        d.numVertices = int(s.cagePositions.size());
        d.numFaces = int(counts.size());
        d.numVertsPerFace = counts.data();
        d.vertIndicesPerFace = indices.data();
        Sdc::Options o;
        o.SetVtxBoundaryInterpolation(Sdc::Options::VTX_BOUNDARY_EDGE_ONLY);
        using Factory = Far::TopologyRefinerFactory<Far::TopologyDescriptor>;
        refiner.reset(Factory::Create(d, Factory::Options(Sdc::SCHEME_CATMARK, o)));
    }
    /// Bfr approximates irregular patches (around the valence-3 corners) by refining them a
    /// few times; ask for the finest approximation so that it is a reference.
    static Bfr::SurfaceFactory::Options options() {
        Bfr::SurfaceFactory::Options o;
        o.SetApproxLevelSmooth(10);
        return o;
    }
    /// Calls visit(P, Du, Dv) at the points of `n` x `n` Gauss-Legendre (3-point) cells
    /// per face, with the weight of each point.
    template <typename F>
    void integrate(int n, F&& visit) const {
        Bfr::RefinerSurfaceFactory<> factory(*refiner, options());
        Bfr::Surface<double> surface;
        const double gx[3] = {0.5 - 0.5 * std::sqrt(0.6), 0.5, 0.5 + 0.5 * std::sqrt(0.6)};
        const double gw[3] = {5.0 / 18, 8.0 / 18, 5.0 / 18};
        for (int f = 0; f < refiner->GetLevel(0).GetNumFaces(); ++f) {
            ASSERT_TRUE(factory.InitVertexSurface(f, &surface));
            std::vector<double> patch(size_t(surface.GetNumPatchPoints()) * 3);
            surface.PreparePatchPoints(points.data(), 3, patch.data(), 3);
            for (int i = 0; i < n; ++i)
                for (int j = 0; j < n; ++j)
                    for (int a = 0; a < 3; ++a)
                        for (int b = 0; b < 3; ++b) {
                            const double uv[2] = {(i + gx[a]) / n, (j + gx[b]) / n};
                            double P[3], Du[3], Dv[3];
                            surface.Evaluate(uv, patch.data(), 3, P, Du, Dv);
                            visit(Vec3{P[0], P[1], P[2]}, Vec3{Du[0], Du[1], Du[2]},
                                  Vec3{Dv[0], Dv[1], Dv[2]}, gw[a] * gw[b] / (n * n));
                        }
        }
    }
    Vec3 evaluate(int face, double u, double v) const {
        Bfr::RefinerSurfaceFactory<> factory(*refiner, options());
        Bfr::Surface<double> surface;
        factory.InitVertexSurface(face, &surface);
        std::vector<double> patch(size_t(surface.GetNumPatchPoints()) * 3);
        surface.PreparePatchPoints(points.data(), 3, patch.data(), 3);
        const double uv[2] = {u, v};
        double P[3];
        surface.Evaluate(uv, patch.data(), 3, P);
        return {P[0], P[1], P[2]};
    }
};

TEST(Subdivision, CubeLevel4AreaMatchesBfrLimitIntegral) {
    const SubdivisionSource cage = cubeCage(4);
    const Object o = refined(cage);
    ASSERT_EQ(o.levels.size(), 4u);
    EXPECT_EQ(o.faces.size(), 6u);
    EXPECT_EQ(o.polygonCount, 6u);
    EXPECT_EQ(o.levels[3].faces.size(), 6u * 256u);

    // Reference: integral of |Du x Dv| over the limit surface (16x16 cells of 3x3 Gauss
    // points per face; the integrand is smooth per cell, so this is converged far below
    // the 0.5% tolerance).
    double reference = 0;
    BfrCube bfr(cage);
    bfr.integrate(32, [&](Vec3, Vec3 du, Vec3 dv, double w) { reference += w * length(cross(du, dv)); });
    // A flat facet through limit points underestimates a convex surface by O(h^2):
    // at level 4 (h = 1/16 of a cage edge) well under 0.5%.
    const double area = levelArea(o, o.levels[3].faces);
    EXPECT_NEAR(area / reference, 1.0, 0.005) << "area " << area << " reference " << reference;
    EXPECT_LT(area, reference) << "facets of a convex limit surface lie inside it";

    // Finer refinement converges to the same value.
    const Object fine = refined(cubeCage(7));
    const double fineArea = levelArea(fine, fine.levels[6].faces);
    EXPECT_NEAR(fineArea / reference, 1.0, 2e-4);
}

TEST(Subdivision, PointsLieOnTheLimitSurface) {
    const SubdivisionSource cage = cubeCage(3);
    const Object o = refined(cage);
    BfrCube bfr(cage);
    // Cage corners: Bfr's limit at the face corners.
    const double corner[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
    for (size_t f = 0; f < o.faces.size(); ++f)
        for (int i = 0; i < 4; ++i) {
            const Vec3 ref = bfr.evaluate(int(f), corner[i][0], corner[i][1]);
            EXPECT_NEAR(length(o.positions[o.faces[f].v[size_t(i)]] - ref), 0, 1e-12)
                << "face " << f << " corner " << i;
        }
    // The face point of level 1 (the face centre) and the level-3 vertex at the quarter
    // of face 0, for a point that is neither a cage vertex nor a face centre.
    for (size_t f = 0; f < 6; ++f) {
        const Vec3 centre = bfr.evaluate(int(f), 0.5, 0.5);
        double nearest = 1e9;
        for (const Vec3& p : o.positions) nearest = std::min(nearest, length(p - centre));
        EXPECT_LT(nearest, 1e-12) << "face " << f;
    }
    const Vec3 quarter = bfr.evaluate(0, 0.25, 0.125);
    double nearest = 1e9;
    for (const Vec3& p : o.positions) nearest = std::min(nearest, length(p - quarter));
    EXPECT_LT(nearest, 1e-12);
}

TEST(Subdivision, NormalsAreUnitOutwardAndMatchTheFaces) {
    const Object o = refined(cubeCage(3));
    ASSERT_EQ(o.normals.size(), o.positions.size());
    for (size_t i = 0; i < o.positions.size(); ++i) {
        EXPECT_NEAR(length(o.normals[i]), 1.0, 1e-12) << "vertex " << i;
        // The limit surface of a cube is convex and symmetric about the origin.
        EXPECT_GT(dot(o.normals[i], o.positions[i]), 0) << "vertex " << i;
    }
    for (size_t k = 0; k < o.levels.size(); ++k)
        for (size_t f = 0; f < o.levels[k].faces.size(); ++f) {
            const Face& face = o.levels[k].faces[f];
            const Vec3 n = faceNormal(o, face);
            EXPECT_GT(dot(n, faceCentroid(o, face)), 0) << "level " << k + 1 << " face " << f;
            for (int i = 0; i < face.count; ++i)
                EXPECT_GT(dot(n, o.normals[face.v[size_t(i)]]), 0.5)
                    << "level " << k + 1 << " face " << f;
        }
}

TEST(Subdivision, SharpCreasesKeepTheCubeEdges) {
    SubdivisionSource cage = cubeCage(4);
    for (const auto& f : cage.cageFaces)
        for (size_t j = 0; j < 4; ++j) {
            const uint32_t a = f[j], b = f[(j + 1) % 4];
            if (a < b) cage.creases.push_back({double(a), double(b), 10.0});
        }
    ASSERT_EQ(cage.creases.size(), 12u);
    const Object o = refined(cage);
    // Three sharp edges at every cage vertex make it a corner, so the creased limit surface
    // is the cube itself: every limit point on the cube's surface, and the points of the
    // creased edges on the edge lines (two coordinates at +-1).
    size_t onEdges = 0;
    for (size_t i = 0; i < o.positions.size(); ++i) {
        const Vec3& p = o.positions[i];
        const double m = std::max({std::abs(p.x), std::abs(p.y), std::abs(p.z)});
        EXPECT_NEAR(m, 1.0, 1e-12) << "vertex " << i;
        int atFace = 0;
        for (int c = 0; c < 3; ++c) atFace += std::abs(std::abs(p[c]) - 1.0) < 1e-12;
        if (atFace >= 2) ++onEdges;
    }
    // 12 edges x 15 interior level-4 edge points + 8 corners.
    EXPECT_EQ(onEdges, 12u * 15u + 8u);

    // Without the creases the same edge midpoint moves inside the cube.
    const Object smooth = refined(cubeCage(4));
    double mostOutside = 0;
    for (const Vec3& p : smooth.positions)
        mostOutside = std::max(mostOutside, std::min(std::abs(p.x), std::abs(p.y)));
    EXPECT_LT(mostOutside, 0.9);
}

TEST(Subdivision, SingleCreasedEdgeStaysOnItsLine) {
    // A creased edge whose ends are also on sharp edges on the cube: crease the four
    // edges around the top face and the four vertical edges. The top edge from vertex 6 to
    // 7 then has sharp corners at both ends and stays on its cage line (y = z = 1).
    SubdivisionSource cage = cubeCage(4);
    const uint32_t sharp[8][2] = {{4, 5}, {5, 7}, {7, 6}, {6, 4}, {0, 4}, {1, 5}, {2, 6}, {3, 7}};
    for (const auto& e : sharp) cage.creases.push_back({double(e[0]), double(e[1]), 10.0});
    const Object o = refined(cage);
    // Level-4 vertices on the 6-7 edge of the cage: those whose limit point is nearest the
    // edge line within the level-4 spacing.
    size_t found = 0;
    for (const Vec3& p : o.positions) {
        const double d = std::hypot(p.y - 1.0, p.z - 1.0);
        if (d < 0.05) {
            EXPECT_NEAR(d, 0, 1e-12) << "x " << p.x;
            ++found;
        }
    }
    EXPECT_EQ(found, 17u);
}

TEST(Subdivision, ParentMappingIsConsistent) {
    const Object o = refined(cubeCage(4));
    for (size_t k = 0; k < o.levels.size(); ++k) {
        const FaceLevel& level = o.levels[k];
        const std::vector<Face>& parents = k == 0 ? o.faces : o.levels[k - 1].faces;
        ASSERT_EQ(level.parent.size(), level.faces.size());
        std::vector<double> childArea(parents.size(), 0);
        std::vector<int> children(parents.size(), 0);
        for (size_t c = 0; c < level.faces.size(); ++c) {
            const uint32_t p = level.parent[c];
            ASSERT_LT(p, parents.size()) << "level " << k + 1 << " face " << c;
            EXPECT_EQ(level.faces[c].polygon, parents[p].polygon);
            EXPECT_EQ(level.faces[c].count, 4);
            childArea[p] += faceArea(o, level.faces[c]);
            ++children[p];
            const Vec3 centroid = faceCentroid(o, level.faces[c]);
            const double toParent = length(centroid - faceCentroid(o, parents[p]));
            for (size_t q = 0; q < parents.size(); ++q) {
                if (q == p) continue;
                EXPECT_LT(toParent, length(centroid - faceCentroid(o, parents[q])))
                    << "level " << k + 1 << " face " << c << " parent " << p << " other " << q;
            }
        }
        EXPECT_GT(levelArea(o, level.faces), levelArea(o, parents)) << "level " << k + 1;
        for (size_t p = 0; p < parents.size(); ++p) {
            EXPECT_EQ(children[p], 4) << "level " << k << " face " << p;
            // Children bulge out of their flat parent towards the limit surface: a little
            // more area (35% for the cage faces of a cube, whose corners are pulled in to
            // the limit; then O(h^2), slowest at the faces around the valence-3 corners).
            const double ratio = childArea[p] / faceArea(o, parents[p]);
            EXPECT_GE(ratio, 1.0) << "level " << k << " face " << p;
            EXPECT_LT(ratio, k == 0 ? 1.4 : 1.1) << "level " << k << " face " << p;
        }
    }
}

TEST(Subdivision, PentagonCageFacesAreFansWithTheirChildrenMapped) {
    // A pentagonal prism: two pentagons and five quads.
    SubdivisionSource s;
    s.scheme = "catmull-clark";
    s.level = 2;
    for (int ring = 0; ring < 2; ++ring)
        for (int i = 0; i < 5; ++i) {
            const double a = 2 * kPi * i / 5;
            s.cagePositions.push_back({std::cos(a), ring ? 1.0 : -1.0, -std::sin(a)});
        }
    s.cageFaces.push_back({4, 3, 2, 1, 0});  // bottom, seen from below
    s.cageFaces.push_back({5, 6, 7, 8, 9});  // top
    for (uint32_t i = 0; i < 5; ++i) s.cageFaces.push_back({i, (i + 1) % 5, (i + 1) % 5 + 5, i + 5});
    const Object o = refined(s);
    EXPECT_EQ(o.polygonCount, 7u);
    ASSERT_EQ(o.faces.size(), 3u + 3u + 5u);
    for (size_t f = 0; f < 6; ++f) EXPECT_EQ(o.faces[f].count, 3) << "face " << f;
    EXPECT_EQ(o.faces[0].polygon, 0u);
    EXPECT_EQ(o.faces[5].polygon, 1u);
    EXPECT_EQ(o.faces[6].polygon, 2u);
    // Level 1: five quads per pentagon, one per quad; every fan triangle gets at least one
    // child, and children stay with their own cage face.
    ASSERT_EQ(o.levels[0].faces.size(), 5u + 5u + 5u * 4u);
    std::vector<int> children(o.faces.size(), 0);
    for (size_t c = 0; c < o.levels[0].faces.size(); ++c) {
        const uint32_t p = o.levels[0].parent[c];
        ASSERT_LT(p, o.faces.size());
        EXPECT_EQ(o.levels[0].faces[c].polygon, o.faces[p].polygon) << "face " << c;
        ++children[p];
    }
    for (size_t f = 0; f < o.faces.size(); ++f) EXPECT_GE(children[f], 1) << "face " << f;
    // Normals point out of the prism (towards +-y on the caps, outwards on the sides).
    for (const Face& f : o.levels[1].faces) {
        const Vec3 c = faceCentroid(o, f);
        EXPECT_GT(dot(faceNormal(o, f), c), 0);
    }
}

TEST(Subdivision, LoopOctahedronIsTrianglesOnAConvexSurface) {
    SubdivisionSource s;
    s.scheme = "loop";
    s.level = 3;
    s.cagePositions = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
    s.cageFaces = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4}, {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
    const Object o = refined(s);
    ASSERT_EQ(o.levels.size(), 3u);
    EXPECT_EQ(o.levels[2].faces.size(), 8u * 64u);
    for (const Face& f : o.levels[2].faces) {
        EXPECT_EQ(f.count, 3);
        EXPECT_GT(dot(faceNormal(o, f), faceCentroid(o, f)), 0);
    }
    for (size_t i = 0; i < o.positions.size(); ++i) {
        EXPECT_GT(dot(o.normals[i], o.positions[i]), 0) << "vertex " << i;
        // Loop's limit surface of the octahedron lies strictly inside it.
        const Vec3& p = o.positions[i];
        EXPECT_LT(std::abs(p.x) + std::abs(p.y) + std::abs(p.z), 1.0) << "vertex " << i;
    }
}

TEST(Subdivision, BilinearStaysOnTheCage) {
    const Object o = refined(cubeCage(2, "bilinear"));
    for (size_t i = 0; i < o.positions.size(); ++i) {
        const Vec3& p = o.positions[i];
        EXPECT_NEAR(std::max({std::abs(p.x), std::abs(p.y), std::abs(p.z)}), 1.0, 1e-12) << i;
    }
    EXPECT_NEAR(levelArea(o, o.levels[1].faces), 24.0, 1e-9);
}

TEST(Subdivision, LevelZeroIsTheCageOnTheLimitSurface) {
    const Object o = refined(cubeCage(0));
    EXPECT_TRUE(o.levels.empty());
    ASSERT_EQ(o.faces.size(), 6u);
    ASSERT_EQ(o.positions.size(), 8u);
    // By symmetry every cage corner is pulled in equally along each axis; Bfr gives the
    // value at a face corner.
    const double m = std::abs(o.positions[0].x);
    for (const Vec3& p : o.positions) {
        EXPECT_NEAR(std::abs(p.x), m, 1e-12);
        EXPECT_NEAR(std::abs(p.y), m, 1e-12);
        EXPECT_NEAR(std::abs(p.z), m, 1e-12);
    }
    EXPECT_LT(m, 1.0);
    BfrCube bfr(cubeCage(0));
    EXPECT_NEAR(m, std::abs(bfr.evaluate(0, 0, 0).x), 1e-12);
}

void expectError(const SubdivisionSource& s, const std::vector<std::string>& parts) {
    Object o;
    o.subdivision = s;
    try {
        refineSubdivision(o, "scene.json: objects[2] (blob)");
        ADD_FAILURE() << "no error for " << parts[0];
    } catch (const Error& e) {
        const std::string message = e.what();
        EXPECT_NE(message.find("scene.json: objects[2] (blob)"), std::string::npos) << message;
        for (const auto& part : parts)
            EXPECT_NE(message.find(part), std::string::npos) << "'" << part << "' not in: " << message;
    }
}

TEST(SubdivisionErrors, NonManifoldEdgeNamesTheFace) {
    SubdivisionSource s = cubeCage(2);
    s.cagePositions.push_back({0, 3, 0});
    s.cageFaces.push_back({0, 2, 8});  // a fin on the edge (0, 2), already used by two faces
    expectError(s, {"face 6", "edge (0, 2)", "non-manifold"});
}

TEST(SubdivisionErrors, OppositeOrientationNamesTheFace) {
    SubdivisionSource s = cubeCage(2);
    s.cageFaces[3] = {3, 7, 6, 2};  // flipped
    expectError(s, {"face 3", "inconsistent orientation"});
}

TEST(SubdivisionErrors, NonManifoldVertexNamesTheFace) {
    // Two triangles touching only at vertex 0 (a bow tie).
    SubdivisionSource s;
    s.scheme = "catmull-clark";
    s.level = 1;
    s.cagePositions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {-1, 0, 0}, {-1, -1, 0}};
    s.cageFaces = {{0, 1, 2}, {0, 3, 4}};
    expectError(s, {"face 1", "vertex 0", "non-manifold"});
}

TEST(SubdivisionErrors, IndexOutOfRangeNamesTheFace) {
    SubdivisionSource s = cubeCage(2);
    s.cageFaces[4][2] = 12;
    expectError(s, {"face 4", "vertex index 12 is out of range", "8 vertices"});
}

TEST(SubdivisionErrors, RepeatedVertexAndTooFewVertices) {
    SubdivisionSource s = cubeCage(1);
    s.cageFaces[2] = {0, 1, 1, 4};
    expectError(s, {"face 2", "uses vertex 1 twice"});
    s = cubeCage(1);
    s.cageFaces.push_back({0, 1});
    expectError(s, {"face 6", "has 2 vertices"});
}

TEST(SubdivisionErrors, LoopNeedsTriangles) {
    expectError(cubeCage(2, "loop"), {"face 0", "has 4 vertices", "loop scheme needs triangles"});
}

TEST(SubdivisionErrors, LevelAboveEightIsRefused) {
    expectError(cubeCage(9), {"subdivision level 9 is above the maximum 8"});
    expectError(cubeCage(-1), {"subdivision level -1 is negative"});
}

TEST(SubdivisionErrors, SchemeBoundaryCreaseAndCorner) {
    expectError(cubeCage(1, "doo-sabin"), {"scheme \"doo-sabin\""});
    SubdivisionSource s = cubeCage(1);
    s.boundary = "none";
    expectError(s, {"boundary \"none\""});
    s = cubeCage(1);
    s.creases = {{0, 1, 2}, {0, 7, 2}};
    expectError(s, {"crease 1 (0, 7, sharpness 2) is not an edge of the cage"});
    s.creases = {{0, 1, -2}};
    expectError(s, {"crease 0", "sharpness must be finite and >= 0"});
    s.creases = {{0, 9, 1}};
    expectError(s, {"crease 0", "vertex 9 is not a cage vertex index"});
    s.creases.clear();
    s.corners = {{8, 1}};
    expectError(s, {"corner 0", "vertex 8 is not a cage vertex index"});
}

TEST(SubdivisionErrors, NonFiniteCageVertex) {
    SubdivisionSource s = cubeCage(1);
    s.cagePositions[5].y = std::nan("");
    expectError(s, {"cage vertex 5 is not finite"});
}

}  // namespace
}  // namespace dirclust::io
