// Subdivision surfaces through OpenSubdiv (Far): the cage is validated, refined uniformly
// to the requested level, and every vertex of every level is placed on the limit surface
// with its limit normal. The refinement levels become the object's element tree
// (docs/how-it-works.md). Choices, also in docs/subdivision.md:
//
// - Limit points and tangents are computed once, at the finest level, with
//   Far::PrimvarRefiner::Limit. A vertex of a coarser level is the parent of a vertex of
//   the next level ("vertex-vertex" child) with the same limit point, so it takes the limit
//   point of its finest descendant. Those parent/child vertices share one index in
//   Object::positions: positions holds each distinct limit point once (the cage vertices
//   first, then the vertices each level adds, face points and edge points).
// - Cage faces with more than four vertices (level-0 roots must be triangles or quads)
//   become a triangle fan (v0, vi, vi+1) in Object::faces; each of their level-1 children
//   (one quad per corner around the face point) is given as parent the fan triangle whose
//   centroid is nearest its own. Face::polygon is the cage face at every level.
// - Normals are cross(dP/du, dP/dv) of the limit tangents, signed to agree with the
//   winding; where the tangents are degenerate, and for the bilinear scheme whose limit
//   surface has no tangent plane at vertices, the area-weighted mean of the normals of the
//   finest faces around the vertex.
// - Topology is checked before OpenSubdiv sees it (OpenSubdiv accepts non-manifold input
//   silently): faces of fewer than three vertices, repeated or out-of-range indices,
//   edges shared by more than two faces or by two faces of opposite orientation,
//   vertices where the faces do not form one fan, creases that are not cage edges.
#include "dirclust/io/subdivision.h"

#include <opensubdiv/far/primvarRefiner.h>
#include <opensubdiv/far/topologyDescriptor.h>
#include <opensubdiv/far/topologyRefinerFactory.h>

#include <cmath>
#include <limits>
#include <memory>
#include <new>
#include <numeric>
#include <sstream>
#include <unordered_map>

#include "dirclust/error.h"
#include "dirclust/union_find.h"
#include "subdivision_internal.h"

namespace dirclust::io {
namespace {

namespace Far = OpenSubdiv::Far;
namespace Sdc = OpenSubdiv::Sdc;

constexpr int kMaxLevel = 8;
/// Refusing absurd requests early: a level that would make more faces than this at the
/// finest level is an input error, not something to try and run out of memory on.
constexpr double kMaxFinestFaces = 5.0e7;

/// Primvar types for Far::PrimvarRefiner (the interface it expects: Clear, AddWithWeight).
struct Point3 {
    double p[3] = {0, 0, 0};
    void Clear() { p[0] = p[1] = p[2] = 0; }
    void AddWithWeight(const Point3& s, double w) {
        p[0] += w * s.p[0];
        p[1] += w * s.p[1];
        p[2] += w * s.p[2];
    }
    Vec3 vec() const { return {p[0], p[1], p[2]}; }
};
struct Point2 {
    double p[2] = {0, 0};
    void Clear() { p[0] = p[1] = 0; }
    void AddWithWeight(const Point2& s, double w) {
        p[0] += w * s.p[0];
        p[1] += w * s.p[1];
    }
};

uint64_t edgeKey(uint32_t a, uint32_t b) {
    if (a > b) std::swap(a, b);
    return (uint64_t(a) << 32) | b;
}

/// One undirected cage edge and the (at most two) faces using it.
struct EdgeUse {
    uint32_t face[2] = {0, 0};
    /// Global corner indices (into the flattened face-vertex list) of the edge's smaller and
    /// larger vertex in each face.
    uint32_t cornerLo[2] = {0, 0}, cornerHi[2] = {0, 0};
    bool forward[2] = {false, false};  ///< the face walks the edge from the smaller vertex
    int count = 0;
};

using dirclust::detail::UnionFind;

std::string faceWhere(const std::string& where, size_t f) {
    return where + ": face " + std::to_string(f);
}

std::string num(double v) {
    std::ostringstream s;
    s << v;
    return s.str();
}

Sdc::SchemeType parseScheme(const std::string& scheme, const std::string& where) {
    if (scheme == "catmull-clark") return Sdc::SCHEME_CATMARK;
    if (scheme == "loop") return Sdc::SCHEME_LOOP;
    if (scheme == "bilinear") return Sdc::SCHEME_BILINEAR;
    throw Error(where + ": subdivision scheme \"" + scheme +
                "\" is not one of \"catmull-clark\", \"loop\", \"bilinear\"");
}

Sdc::Options::VtxBoundaryInterpolation parseBoundary(const std::string& boundary,
                                                     const std::string& where) {
    if (boundary == "edge-only") return Sdc::Options::VTX_BOUNDARY_EDGE_ONLY;
    if (boundary == "edge-and-corner") return Sdc::Options::VTX_BOUNDARY_EDGE_AND_CORNER;
    throw Error(where + ": subdivision boundary \"" + boundary +
                "\" is not one of \"edge-only\", \"edge-and-corner\"");
}

/// Checks the cage (see the file comment).
void validateCage(const SubdivisionSource& src,
                                                   Sdc::SchemeType scheme,
                                                   const std::string& where) {
    const size_t nv = src.cagePositions.size();
    if (src.cageFaces.empty()) throw Error(where + ": the subdivision cage has no faces");
    for (size_t i = 0; i < nv; ++i)
        if (!isFinite(src.cagePositions[i]))
            throw Error(where + ": cage vertex " + std::to_string(i) + " is not finite");

    std::unordered_map<uint64_t, EdgeUse> edges;
    edges.reserve(src.cageFaces.size() * 4);
    uint32_t corner = 0;
    for (size_t f = 0; f < src.cageFaces.size(); ++f) {
        const auto& face = src.cageFaces[f];
        if (face.size() < 3)
            throw Error(faceWhere(where, f) + " has " + std::to_string(face.size()) +
                        " vertices (at least 3 are needed)");
        if (scheme == Sdc::SCHEME_LOOP && face.size() != 3)
            throw Error(faceWhere(where, f) + " has " + std::to_string(face.size()) +
                        " vertices; the loop scheme needs triangles");
        for (size_t j = 0; j < face.size(); ++j) {
            if (face[j] >= nv)
                throw Error(faceWhere(where, f) + ": vertex index " + std::to_string(face[j]) +
                            " is out of range (the cage has " + std::to_string(nv) +
                            " vertices)");
            for (size_t i = 0; i < j; ++i)
                if (face[i] == face[j])
                    throw Error(faceWhere(where, f) + " uses vertex " + std::to_string(face[j]) +
                                " twice");
        }
        const uint32_t n = uint32_t(face.size());
        for (uint32_t j = 0; j < n; ++j) {
            const uint32_t a = face[j], b = face[(j + 1) % n];
            EdgeUse& e = edges[edgeKey(a, b)];
            if (e.count == 2)
                throw Error(faceWhere(where, f) + ": edge (" + std::to_string(a) + ", " +
                            std::to_string(b) + ") is also used by faces " +
                            std::to_string(e.face[0]) + " and " + std::to_string(e.face[1]) +
                            " (non-manifold edge)");
            const bool forward = a < b;
            if (e.count == 1 && e.forward[0] == forward)
                throw Error(faceWhere(where, f) + ": edge (" + std::to_string(a) + ", " +
                            std::to_string(b) + ") runs the same way in face " +
                            std::to_string(e.face[0]) +
                            " (inconsistent orientation, a non-manifold edge for subdivision)");
            const uint32_t ca = corner + j, cb = corner + (j + 1) % n;
            e.face[e.count] = uint32_t(f);
            e.forward[e.count] = forward;
            e.cornerLo[e.count] = forward ? ca : cb;
            e.cornerHi[e.count] = forward ? cb : ca;
            ++e.count;
        }
        corner += n;
    }

    // Non-manifold vertices: the corners at a vertex must all be connected through the
    // faces' shared edges (one fan, open or closed).
    UnionFind fans(corner);
    for (const auto& [key, e] : edges) {
        if (e.count != 2) continue;
        fans.unite(e.cornerLo[0], e.cornerLo[1]);
        fans.unite(e.cornerHi[0], e.cornerHi[1]);
    }
    std::vector<int64_t> firstCornerOf(nv, -1);
    std::vector<uint32_t> faceOfCorner(corner);
    corner = 0;
    for (size_t f = 0; f < src.cageFaces.size(); ++f)
        for (size_t j = 0; j < src.cageFaces[f].size(); ++j) faceOfCorner[corner++] = uint32_t(f);
    corner = 0;
    for (size_t f = 0; f < src.cageFaces.size(); ++f)
        for (uint32_t v : src.cageFaces[f]) {
            if (firstCornerOf[v] < 0) firstCornerOf[v] = corner;
            else if (fans.find(uint32_t(firstCornerOf[v])) != fans.find(corner))
                throw Error(faceWhere(where, f) + ": vertex " + std::to_string(v) +
                            " is non-manifold (face " +
                            std::to_string(faceOfCorner[size_t(firstCornerOf[v])]) +
                            " touches it in another fan of faces)");
            ++corner;
        }

    for (size_t i = 0; i < src.creases.size(); ++i) {
        const auto& c = src.creases[i];
        const std::string what = where + ": crease " + std::to_string(i) + " (" + num(c[0]) +
                                 ", " + num(c[1]) + ", sharpness " + num(c[2]) + ")";
        for (int k = 0; k < 2; ++k)
            if (!(c[k] >= 0 && c[k] < double(nv) && c[k] == std::floor(c[k])))
                throw Error(what + ": vertex " + num(c[k]) + " is not a cage vertex index");
        if (!(c[2] >= 0) || !std::isfinite(c[2]))
            throw Error(what + ": sharpness must be finite and >= 0");
        if (!edges.count(edgeKey(uint32_t(c[0]), uint32_t(c[1]))))
            throw Error(what + " is not an edge of the cage");
    }
    for (size_t i = 0; i < src.corners.size(); ++i) {
        const auto& c = src.corners[i];
        const std::string what = where + ": corner " + std::to_string(i) + " (" + num(c[0]) +
                                 ", sharpness " + num(c[1]) + ")";
        if (!(c[0] >= 0 && c[0] < double(nv) && c[0] == std::floor(c[0])))
            throw Error(what + ": vertex " + num(c[0]) + " is not a cage vertex index");
        if (!(c[1] >= 0) || !std::isfinite(c[1]))
            throw Error(what + ": sharpness must be finite and >= 0");
    }
}

Vec3 polygonNormalSum(const std::vector<Vec3>& p, Far::ConstIndexArray fv) {
    // Newell-style sum of fan cross products: area-weighted, exact for planar polygons.
    Vec3 n;
    for (int i = 1; i + 1 < fv.size(); ++i)
        n += cross(p[size_t(fv[i])] - p[size_t(fv[0])], p[size_t(fv[i + 1])] - p[size_t(fv[0])]);
    return n * 0.5;
}

Vec3 centroidOf(const Object& object, const Face& f) { return faceCentroid(object, f); }

}  // namespace

namespace detail {

void refineSubdivision(Object& object, const std::string& where, const CageUvs* uvs) {
    if (!object.subdivision) throw InternalError(where + ": object has no subdivision source");
    const SubdivisionSource& src = *object.subdivision;
    const Sdc::SchemeType scheme = parseScheme(src.scheme, where);
    const auto boundary = parseBoundary(src.boundary, where);
    if (src.level < 0)
        throw Error(where + ": subdivision level " + std::to_string(src.level) + " is negative");
    if (src.level > kMaxLevel)
        throw Error(where + ": subdivision level " + std::to_string(src.level) +
                    " is above the maximum " + std::to_string(kMaxLevel));
    validateCage(src, scheme, where);
    const int level = src.level;
    {
        // Every face splits into (at most) one child per corner; triangles into 4 (Loop)
        // or 3 quads (Catmull-Clark, bilinear).
        double finest = 0;
        for (const auto& f : src.cageFaces) finest += double(f.size());
        finest *= std::pow(4.0, std::max(0, level - 1));
        if (finest > kMaxFinestFaces)
            throw Error(where + ": subdivision level " + std::to_string(level) + " would make " +
                        num(finest) + " faces (more than " + num(kMaxFinestFaces) + ")");
    }
    if (uvs) {
        DC_CHECK_EQ(uvs->faceCorners.size(), src.cageFaces.size());
        for (size_t f = 0; f < src.cageFaces.size(); ++f) {
            DC_CHECK_EQ(uvs->faceCorners[f].size(), src.cageFaces[f].size());
            for (uint32_t i : uvs->faceCorners[f]) DC_CHECK_LT(i, uvs->values.size());
        }
    }

    // OpenSubdiv's descriptor wants flat arrays.
    std::vector<int> vertsPerFace;
    std::vector<Far::Index> faceVerts, uvIndices, creaseVerts, cornerVerts;
    std::vector<float> creaseWeights, cornerWeights;
    for (size_t f = 0; f < src.cageFaces.size(); ++f) {
        vertsPerFace.push_back(int(src.cageFaces[f].size()));
        for (uint32_t v : src.cageFaces[f]) faceVerts.push_back(Far::Index(v));
        if (uvs)
            for (uint32_t i : uvs->faceCorners[f]) uvIndices.push_back(Far::Index(i));
    }
    for (const auto& c : src.creases) {
        creaseVerts.push_back(Far::Index(c[0]));
        creaseVerts.push_back(Far::Index(c[1]));
        creaseWeights.push_back(float(c[2]));
    }
    for (const auto& c : src.corners) {
        cornerVerts.push_back(Far::Index(c[0]));
        cornerWeights.push_back(float(c[1]));
    }
    Far::TopologyDescriptor desc;
    desc.numVertices = int(src.cagePositions.size());
    desc.numFaces = int(src.cageFaces.size());
    desc.numVertsPerFace = vertsPerFace.data();
    desc.vertIndicesPerFace = faceVerts.data();
    desc.numCreases = int(creaseWeights.size());
    desc.creaseVertexIndexPairs = creaseVerts.data();
    desc.creaseWeights = creaseWeights.data();
    desc.numCorners = int(cornerWeights.size());
    desc.cornerVertexIndices = cornerVerts.data();
    desc.cornerWeights = cornerWeights.data();
    Far::TopologyDescriptor::FVarChannel uvChannel;
    if (uvs) {
        uvChannel.numValues = int(uvs->values.size());
        uvChannel.valueIndices = uvIndices.data();
        desc.numFVarChannels = 1;
        desc.fvarChannels = &uvChannel;
    }

    Sdc::Options sdcOptions;
    sdcOptions.SetVtxBoundaryInterpolation(boundary);
    sdcOptions.SetFVarLinearInterpolation(Sdc::Options::FVAR_LINEAR_ALL);
    using Factory = Far::TopologyRefinerFactory<Far::TopologyDescriptor>;

    std::unique_ptr<Far::TopologyRefiner> refiner;
    std::vector<Point3> refined;
    std::vector<Point3> limitPos, limitDu, limitDv;
    std::vector<Point2> refinedUv;
    try {
        refiner.reset(Factory::Create(desc, Factory::Options(scheme, sdcOptions)));
        if (!refiner) throw Error(where + ": OpenSubdiv rejected the cage topology");
        Far::TopologyRefiner::UniformOptions uniform(level);
        uniform.fullTopologyInLastLevel = true;  // PrimvarRefiner::Limit needs it
        refiner->RefineUniform(uniform);

        refined.resize(size_t(refiner->GetNumVerticesTotal()));
        for (size_t i = 0; i < src.cagePositions.size(); ++i)
            refined[i].p[0] = src.cagePositions[i].x, refined[i].p[1] = src.cagePositions[i].y,
            refined[i].p[2] = src.cagePositions[i].z;
        Far::PrimvarRefinerReal<double> primvar(*refiner);
        Point3* levelSrc = refined.data();
        for (int k = 1; k <= level; ++k) {
            Point3* levelDst = levelSrc + refiner->GetLevel(k - 1).GetNumVertices();
            primvar.Interpolate(k, levelSrc, levelDst);
            levelSrc = levelDst;
        }
        const size_t nFine = size_t(refiner->GetLevel(level).GetNumVertices());
        limitPos.resize(nFine);
        limitDu.resize(nFine);
        limitDv.resize(nFine);
        primvar.Limit(levelSrc, limitPos, limitDu, limitDv);

        if (uvs) {
            refinedUv.resize(size_t(refiner->GetNumFVarValuesTotal(0)));
            for (size_t i = 0; i < uvs->values.size(); ++i)
                refinedUv[i].p[0] = uvs->values[i].u, refinedUv[i].p[1] = uvs->values[i].v;
            Point2* uvSrc = refinedUv.data();
            for (int k = 1; k <= level; ++k) {
                Point2* uvDst = uvSrc + refiner->GetLevel(k - 1).GetNumFVarValues(0);
                primvar.InterpolateFaceVarying(k, uvSrc, uvDst, 0);
                uvSrc = uvDst;
            }
        }
    } catch (const std::bad_alloc&) {
        throw Error(where + ": out of memory refining the subdivision surface to level " +
                    std::to_string(level));
    }

    // The finest descendant of every vertex of every level.
    std::vector<std::vector<uint32_t>> finest(size_t(level) + 1);
    {
        const auto& fine = refiner->GetLevel(level);
        finest[size_t(level)].resize(size_t(fine.GetNumVertices()));
        std::iota(finest[size_t(level)].begin(), finest[size_t(level)].end(), 0u);
        for (int k = level - 1; k >= 0; --k) {
            const auto& lk = refiner->GetLevel(k);
            finest[size_t(k)].resize(size_t(lk.GetNumVertices()));
            for (int v = 0; v < lk.GetNumVertices(); ++v)
                finest[size_t(k)][size_t(v)] =
                    finest[size_t(k) + 1][size_t(lk.GetVertexChildVertex(v))];
        }
    }

    // Limit normals, with the finest faces around each vertex as the sign reference and
    // the fallback.
    std::vector<Vec3> finePos(limitPos.size());
    for (size_t i = 0; i < limitPos.size(); ++i) finePos[i] = limitPos[i].vec();
    std::vector<Vec3> fineNormal(limitPos.size());
    {
        const auto& fine = refiner->GetLevel(level);
        std::vector<Vec3> around(limitPos.size());
        for (int f = 0; f < fine.GetNumFaces(); ++f) {
            const auto fv = fine.GetFaceVertices(f);
            const Vec3 n = polygonNormalSum(finePos, fv);
            for (int i = 0; i < fv.size(); ++i) around[size_t(fv[i])] += n;
        }
        for (size_t i = 0; i < limitPos.size(); ++i) {
            const Vec3 du = limitDu[i].vec(), dv = limitDv[i].vec();
            Vec3 n = cross(du, dv);
            const double scale = length(du) * length(dv);
            if (scheme == Sdc::SCHEME_BILINEAR || !(length(n) > 1e-9 * scale) || !isFinite(n))
                n = around[i];
            else if (dot(n, around[i]) < 0)
                n = -n;
            fineNormal[i] = normalize(n);
        }
    }

    // Positions: each distinct limit point once (see the file comment).
    object.positions.clear();
    object.normals.clear();
    object.uvs.clear();
    object.faces.clear();
    object.levels.clear();
    std::vector<std::vector<uint32_t>> global(size_t(level) + 1);
    auto addPoint = [&](uint32_t fineIndex) {
        object.positions.push_back(finePos[fineIndex]);
        object.normals.push_back(fineNormal[fineIndex]);
        return uint32_t(object.positions.size() - 1);
    };
    for (int k = 0; k <= level; ++k) {
        const auto& lk = refiner->GetLevel(k);
        auto& g = global[size_t(k)];
        g.assign(size_t(lk.GetNumVertices()), std::numeric_limits<uint32_t>::max());
        if (k > 0) {
            const auto& parent = refiner->GetLevel(k - 1);
            for (int v = 0; v < parent.GetNumVertices(); ++v)
                g[size_t(parent.GetVertexChildVertex(v))] = global[size_t(k) - 1][size_t(v)];
        }
        for (size_t v = 0; v < g.size(); ++v)
            if (g[v] == std::numeric_limits<uint32_t>::max()) g[v] = addPoint(finest[size_t(k)][v]);
    }
    std::vector<uint32_t> uvOffset(size_t(level) + 1, 0);
    if (uvs) {
        object.uvs.reserve(refinedUv.size());
        for (const auto& t : refinedUv) object.uvs.push_back({t.p[0], t.p[1]});
        for (int k = 1; k <= level; ++k)
            uvOffset[size_t(k)] =
                uvOffset[size_t(k) - 1] + uint32_t(refiner->GetLevel(k - 1).GetNumFVarValues(0));
    }

    // Level 0: the cage faces as roots, n-gons as fans.
    std::vector<uint32_t> firstRoot(src.cageFaces.size()), rootCount(src.cageFaces.size());
    for (size_t f = 0; f < src.cageFaces.size(); ++f) {
        const auto& cage = src.cageFaces[f];
        firstRoot[f] = uint32_t(object.faces.size());
        auto corner = [&](Face& face, int slot, size_t j) {
            face.v[size_t(slot)] = global[0][cage[j]];
            if (uvs) face.uv[size_t(slot)] = uvs->faceCorners[f][j];
        };
        if (cage.size() <= 4) {
            Face face;
            face.count = uint8_t(cage.size());
            face.polygon = uint32_t(f);
            for (size_t j = 0; j < cage.size(); ++j) corner(face, int(j), j);
            object.faces.push_back(face);
        } else {
            for (size_t j = 1; j + 1 < cage.size(); ++j) {
                Face face;
                face.count = 3;
                face.polygon = uint32_t(f);
                corner(face, 0, 0);
                corner(face, 1, j);
                corner(face, 2, j + 1);
                object.faces.push_back(face);
            }
        }
        rootCount[f] = uint32_t(object.faces.size()) - firstRoot[f];
    }
    object.polygonCount = uint32_t(src.cageFaces.size());

    // Levels 1..level.
    object.levels.resize(size_t(level));
    for (int k = 1; k <= level; ++k) {
        const auto& lk = refiner->GetLevel(k);
        FaceLevel& out = object.levels[size_t(k) - 1];
        out.faces.resize(size_t(lk.GetNumFaces()));
        out.parent.resize(size_t(lk.GetNumFaces()));
        for (int c = 0; c < lk.GetNumFaces(); ++c) {
            const auto fv = lk.GetFaceVertices(c);
            DC_CHECK(fv.size() == 3 || fv.size() == 4);
            Face& face = out.faces[size_t(c)];
            face.count = uint8_t(fv.size());
            for (int i = 0; i < fv.size(); ++i) face.v[size_t(i)] = global[size_t(k)][size_t(fv[i])];
            if (uvs) {
                const auto fvv = lk.GetFaceFVarValues(c, 0);
                for (int i = 0; i < fvv.size(); ++i)
                    face.uv[size_t(i)] = uvOffset[size_t(k)] + uint32_t(fvv[i]);
            }
            const uint32_t p = uint32_t(lk.GetFaceParentFace(c));
            if (k == 1) {
                uint32_t best = firstRoot[p];
                if (rootCount[p] > 1) {
                    const Vec3 mine = centroidOf(object, face);
                    double bestDistance = std::numeric_limits<double>::infinity();
                    for (uint32_t r = firstRoot[p]; r < firstRoot[p] + rootCount[p]; ++r) {
                        const double d = lengthSquared(centroidOf(object, object.faces[r]) - mine);
                        if (d < bestDistance) bestDistance = d, best = r;
                    }
                }
                out.parent[size_t(c)] = best;
                face.polygon = p;
            } else {
                out.parent[size_t(c)] = p;
                face.polygon = object.levels[size_t(k) - 2].faces[p].polygon;
            }
        }
    }
}

}  // namespace detail

void refineSubdivision(Object& object, const std::string& where) {
    detail::refineSubdivision(object, where, nullptr);
}

}  // namespace dirclust::io
