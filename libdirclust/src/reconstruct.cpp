#include "dirclust/reconstruct.h"

#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "dirclust/error.h"
#include "dirclust/union_find.h"

namespace dirclust {

namespace {

Vec2 operator*(const Vec2& a, double s) { return {a.u * s, a.v * s}; }
Vec2 operator+(const Vec2& a, const Vec2& b) { return {a.u + b.u, a.v + b.v}; }

// Corner weights of leaf-local coordinates (see ElementLocation).
void cornerWeights(int count, const Vec2& p, double* w) {
    if (count == 3) {
        w[0] = 1 - p.u - p.v;
        w[1] = p.u;
        w[2] = p.v;
        w[3] = 0;
    } else {
        w[0] = (1 - p.u) * (1 - p.v);
        w[1] = p.u * (1 - p.v);
        w[2] = p.u * p.v;
        w[3] = (1 - p.u) * p.v;
    }
}

double bubble(int count, const Vec2& p) {
    if (count == 3) return 27.0 * (1 - p.u - p.v) * p.u * p.v;
    return 16.0 * p.u * (1 - p.u) * p.v * (1 - p.v);
}

template <typename P>
P mapCorners(int count, const std::array<P, 4>& c, const Vec2& p) {
    double w[4];
    cornerWeights(count, p, w);
    P r = c[0] * w[0] + c[1] * w[1] + c[2] * w[2];
    if (count == 4) r = r + c[3] * w[3];
    return r;
}


// Least-squares coordinates of q in the affine frame c0 + u·e1 + v·e2.
Vec2 inverseAffine(const Vec3& c0, const Vec3& e1, const Vec3& e2, const Vec3& q, Vec2 fallback) {
    const Vec3 d = q - c0;
    const double a = dot(e1, e1), b = dot(e1, e2), cc = dot(e2, e2);
    const double r1 = dot(d, e1), r2 = dot(d, e2);
    const double det = a * cc - b * b;
    if (!(std::abs(det) > 0)) return fallback;
    return {(cc * r1 - b * r2) / det, (a * r2 - b * r1) / det};
}

// Inverse of the bilinear/barycentric map of 3D corners (Gauss-Newton on the least-squares
// problem, so points slightly off the plane project onto it).
Vec2 inverseMap3(int count, const std::array<Vec3, 4>& c, const Vec3& q) {
    if (count == 3) return inverseAffine(c[0], c[1] - c[0], c[2] - c[0], q, {1.0 / 3, 1.0 / 3});
    // A parallelogram (every element of a rectangle, and the parameter rectangles of the
    // leaves) has no u·v term: the map is affine and its inverse direct. (Point location
    // in the render spent a fifth of its time in the iteration below.)
    const Vec3 twist = c[0] + c[2] - c[1] - c[3];
    const double size = lengthSquared(c[2] - c[0]) + lengthSquared(c[3] - c[1]);
    if (lengthSquared(twist) <= 1e-24 * size) return inverseAffine(c[0], c[1] - c[0], c[3] - c[0], q, {0.5, 0.5});
    Vec2 p{0.5, 0.5};
    for (int it = 0; it < 30; ++it) {
        const Vec3 x = mapCorners(4, c, p);
        const Vec3 da = (c[1] - c[0]) * (1 - p.v) + (c[2] - c[3]) * p.v;
        const Vec3 db = (c[3] - c[0]) * (1 - p.u) + (c[2] - c[1]) * p.u;
        const Vec3 r = q - x;
        const double a = dot(da, da), b = dot(da, db), cc = dot(db, db);
        const double r1 = dot(r, da), r2 = dot(r, db);
        const double det = a * cc - b * b;
        if (!(std::abs(det) > 0)) break;
        const Vec2 step{(cc * r1 - b * r2) / det, (a * r2 - b * r1) / det};
        p.u += step.u;
        p.v += step.v;
        if (std::abs(step.u) + std::abs(step.v) < 1e-14) break;
    }
    return p;
}

Vec2 inverseMap2(int count, const std::array<Vec2, 4>& c, const Vec2& q) {
    std::array<Vec3, 4> c3;
    for (int k = 0; k < 4; ++k) c3[k] = {c[k].u, c[k].v, 0};
    return inverseMap3(count, c3, {q.u, q.v, 0});
}

// How far local coordinates are outside the leaf's domain (0 inside).
double outside(int count, const Vec2& p) {
    double d = std::max(0.0, -p.u) + std::max(0.0, -p.v);
    if (count == 3) d += std::max(0.0, p.u + p.v - 1);
    else d += std::max(0.0, p.u - 1) + std::max(0.0, p.v - 1);
    return d;
}

// Dunavant's 7-point rule on the triangle (degree 5): barycentrics (b1, b2) and weights.
constexpr double kTriA = 0.059715871789770, kTriB = 0.470142064105115;
constexpr double kTriC = 0.797426985353087, kTriD = 0.101286507323456;
constexpr double kTriW1 = 0.132394152788506, kTriW2 = 0.125939180544827;
constexpr double kTriPoints[7][3] = {{1.0 / 3, 1.0 / 3, 0.225},
                                     {kTriB, kTriB, kTriW1}, {kTriA, kTriB, kTriW1}, {kTriB, kTriA, kTriW1},
                                     {kTriD, kTriD, kTriW2}, {kTriC, kTriD, kTriW2}, {kTriD, kTriC, kTriW2}};

using detail::UnionFind;

struct CellKey {
    int64_t x, y, z;
    bool operator==(const CellKey& o) const { return x == o.x && y == o.y && z == o.z; }
};
struct CellHash {
    size_t operator()(const CellKey& k) const {
        return size_t(k.x * 73856093LL ^ k.y * 19349663LL ^ k.z * 83492791LL);
    }
};

// A hash grid of points for welding and segment queries.
class PointGrid {
public:
    explicit PointGrid(double cell) : m_cell(cell) {}
    CellKey key(const Vec3& p) const {
        return {int64_t(std::floor(p.x / m_cell)), int64_t(std::floor(p.y / m_cell)),
                int64_t(std::floor(p.z / m_cell))};
    }
    void insert(const Vec3& p, uint32_t id) { m_cells[key(p)].push_back(id); }
    template <typename F>
    void forNear(const Vec3& p, F&& f) const {
        const CellKey k = key(p);
        for (int64_t dx = -1; dx <= 1; ++dx)
            for (int64_t dy = -1; dy <= 1; ++dy)
                for (int64_t dz = -1; dz <= 1; ++dz) {
                    auto it = m_cells.find({k.x + dx, k.y + dy, k.z + dz});
                    if (it == m_cells.end()) continue;
                    for (uint32_t id : it->second) f(id);
                }
    }
    double cell() const { return m_cell; }

private:
    double m_cell;
    std::unordered_map<CellKey, std::vector<uint32_t>, CellHash> m_cells;
};

Vec3 elementCentroid(const SolutionElement& e) {
    if (e.count == 3) return (e.corners[0] + e.corners[1] + e.corners[2]) / 3.0;
    const Vec3 c1 = (e.corners[0] + e.corners[1] + e.corners[2]) / 3.0;
    const Vec3 c2 = (e.corners[0] + e.corners[2] + e.corners[3]) / 3.0;
    const double a1 = length(cross(e.corners[1] - e.corners[0], e.corners[2] - e.corners[0]));
    const double a2 = length(cross(e.corners[2] - e.corners[0], e.corners[3] - e.corners[0]));
    if (!(a1 + a2 > 0)) return (c1 + c2) * 0.5;
    return (c1 * a1 + c2 * a2) / (a1 + a2);
}

Vec3 elementNormal(const SolutionElement& e) {
    if (lengthSquared(e.normal) > 0) return normalize(e.normal);
    Vec3 a = cross(e.corners[1] - e.corners[0], e.corners[2] - e.corners[0]);
    if (e.count == 4) a += cross(e.corners[2] - e.corners[0], e.corners[3] - e.corners[0]);
    return normalize(a);
}

// 3-point Gauss-Legendre on [0,1].
constexpr double kGaussX[3] = {0.5 - 0.3872983346207417, 0.5, 0.5 + 0.3872983346207417};
constexpr double kGaussW[3] = {5.0 / 18, 8.0 / 18, 5.0 / 18};

}  // namespace

ElementField::ElementField(const Scene& scene, const Solution& solution,
                           const std::vector<double>& values, int components, bool nonNegative,
                           const ReconstructOptions& options)
    : m_components(components), m_nonNegative(nonNegative) {
    const size_t n = solution.elements.size();
    const size_t nc = size_t(components);
    DC_CHECK(components > 0);
    DC_CHECK_EQ(values.size(), n * nc);
    m_corners.resize(n);
    m_params.resize(n);
    m_counts.resize(n);
    m_cornerNode.resize(n);
    m_bubbleScale.assign(n * nc, 0.0);
    m_faceGrids.resize(scene.objects.size());
    for (size_t o = 0; o < scene.objects.size(); ++o)
        m_faceGrids[o].resize(scene.objects[o].faces.size());

    std::vector<std::vector<uint32_t>> objectElements(scene.objects.size());
    for (uint32_t i = 0; i < n; ++i) {
        const SolutionElement& e = solution.elements[i];
        DC_CHECK_LT(e.object, scene.objects.size());
        DC_CHECK_LT(e.face, scene.objects[e.object].faces.size());
        DC_CHECK(e.count == 3 || e.count == 4);
        m_corners[i] = e.corners;
        m_params[i] = e.param;
        m_counts[i] = e.count;
        objectElements[e.object].push_back(i);
        m_faceGrids[e.object][e.face].elements.push_back(i);
    }

    const double cosCrease = std::cos(options.creaseAngleDeg * kPi / 180.0);
    // The constrained nodes' sweeps stop at changes below 1e-15 of the largest value of the
    // whole field (computed once: per object it made the construction objects × values).
    double scale = 0;
    for (double v : values) scale = std::max(scale, std::abs(v));

    for (size_t o = 0; o < scene.objects.size(); ++o) {
        const std::vector<uint32_t>& elems = objectElements[o];
        if (elems.empty()) continue;
        Bounds3 box;
        double areaSum = 0;
        for (uint32_t i : elems) {
            for (int k = 0; k < m_counts[i]; ++k) box.extend(m_corners[i][k]);
            areaSum += solution.elements[i].area;
        }
        const double extent = std::max(length(box.hi - box.lo), 1e-300);
        const double tol = 1e-7 * extent;

        // 1. Weld corners into vertices.
        PointGrid weld(tol * 4);
        std::vector<Vec3> vertexPos;
        std::vector<std::array<uint32_t, 4>> cornerVertex(elems.size());
        for (size_t li = 0; li < elems.size(); ++li) {
            const uint32_t i = elems[li];
            for (int k = 0; k < m_counts[i]; ++k) {
                const Vec3& p = m_corners[i][k];
                uint32_t found = UINT32_MAX;
                weld.forNear(p, [&](uint32_t v) {
                    if (found == UINT32_MAX && lengthSquared(vertexPos[v] - p) <= tol * tol)
                        found = v;
                });
                if (found == UINT32_MAX) {
                    found = uint32_t(vertexPos.size());
                    vertexPos.push_back(p);
                    weld.insert(p, found);
                }
                cornerVertex[li][k] = found;
            }
        }
        const size_t nv = vertexPos.size();
        // Incident (local element, corner) per vertex.
        std::vector<std::vector<std::pair<uint32_t, int>>> incident(nv);
        for (size_t li = 0; li < elems.size(); ++li)
            for (int k = 0; k < m_counts[elems[li]]; ++k)
                incident[cornerVertex[li][k]].push_back({uint32_t(li), k});

        std::vector<Vec3> normals(elems.size());
        std::vector<Vec3> centroids(elems.size());
        for (size_t li = 0; li < elems.size(); ++li) {
            normals[li] = elementNormal(solution.elements[elems[li]]);
            centroids[li] = elementCentroid(solution.elements[elems[li]]);
        }

        // 2. Nodes: normal groups at each vertex.
        struct Node {
            uint32_t vertex;
            Vec3 normal;
            std::vector<uint32_t> elements;  // local indices
        };
        std::vector<Node> nodes;
        std::vector<std::vector<uint32_t>> vertexNodes(nv);
        std::vector<std::array<uint32_t, 4>> cornerNodeLocal(elems.size());
        for (uint32_t v = 0; v < nv; ++v) {
            const auto& inc = incident[v];
            UnionFind uf(inc.size());
            for (size_t a = 0; a < inc.size(); ++a)
                for (size_t b = a + 1; b < inc.size(); ++b)
                    if (dot(normals[inc[a].first], normals[inc[b].first]) >= cosCrease - 1e-12)
                        uf.unite(uint32_t(a), uint32_t(b));
            std::unordered_map<uint32_t, uint32_t> rootNode;
            for (size_t a = 0; a < inc.size(); ++a) {
                const uint32_t r = uf.find(uint32_t(a));
                auto it = rootNode.find(r);
                uint32_t node;
                if (it == rootNode.end()) {
                    node = uint32_t(nodes.size());
                    rootNode[r] = node;
                    nodes.push_back({v, {}, {}});
                    vertexNodes[v].push_back(node);
                } else {
                    node = it->second;
                }
                const uint32_t li = inc[a].first;
                nodes[node].elements.push_back(li);
                nodes[node].normal += normals[li] * solution.elements[elems[li]].area;
                cornerNodeLocal[li][inc[a].second] = node;
            }
        }
        for (Node& nd : nodes) {
            nd.normal = normalize(nd.normal);
            if (lengthSquared(nd.normal) == 0) nd.normal = normals[nd.elements.front()];
        }

        // 3. T-vertices: nodes strictly inside a compatible leaf's edge.
        struct Constraint {
            uint32_t a = UINT32_MAX, b = UINT32_MAX;
            double t = 0, edgeLength = 0;
            uint32_t element = 0;  // local index of the constraining leaf
        };
        std::vector<Constraint> constraint(nodes.size());
        // Leaves touching a vertex: corners plus leaves whose edge contains it.
        std::vector<std::vector<uint32_t>> touching(nv);
        for (uint32_t v = 0; v < nv; ++v)
            for (auto& ic : incident[v]) touching[v].push_back(ic.first);
        const double meanSize = std::sqrt(areaSum / double(elems.size()));
        PointGrid vgrid(std::max(meanSize, tol * 8));
        for (uint32_t v = 0; v < nv; ++v) vgrid.insert(vertexPos[v], v);
        std::vector<uint32_t> candidates;
        for (size_t li = 0; li < elems.size(); ++li) {
            const int count = m_counts[elems[li]];
            for (int k = 0; k < count; ++k) {
                const uint32_t va = cornerVertex[li][k], vb = cornerVertex[li][(k + 1) % count];
                const Vec3 pa = vertexPos[va], pb = vertexPos[vb];
                const double len = length(pb - pa);
                if (!(len > tol)) continue;
                candidates.clear();
                const int steps = int(std::ceil(len / (0.5 * vgrid.cell()))) + 1;
                for (int s = 0; s <= steps; ++s) {
                    const Vec3 q = pa + (pb - pa) * (double(s) / steps);
                    vgrid.forNear(q, [&](uint32_t v) { candidates.push_back(v); });
                }
                std::sort(candidates.begin(), candidates.end());
                candidates.erase(std::unique(candidates.begin(), candidates.end()),
                                 candidates.end());
                const Vec3 dir = (pb - pa) / len;
                for (uint32_t v : candidates) {
                    if (v == va || v == vb) continue;
                    const double along = dot(vertexPos[v] - pa, dir);
                    if (along <= tol || along >= len - tol) continue;
                    if (lengthSquared(vertexPos[v] - (pa + dir * along)) > tol * tol) continue;
                    touching[v].push_back(uint32_t(li));
                    for (uint32_t node : vertexNodes[v]) {
                        if (dot(nodes[node].normal, normals[li]) < cosCrease - 1e-12) continue;
                        Constraint& c = constraint[node];
                        if (len > c.edgeLength) {
                            c.a = cornerNodeLocal[li][k];
                            c.b = cornerNodeLocal[li][(k + 1) % count];
                            c.t = along / len;
                            c.edgeLength = len;
                            c.element = uint32_t(li);
                        }
                    }
                }
            }
        }
        for (uint32_t v = 0; v < nv; ++v) {
            auto& t = touching[v];
            std::sort(t.begin(), t.end());
            t.erase(std::unique(t.begin(), t.end()), t.end());
        }

        // 4. Free nodes: least-squares plane fit of element means.
        const size_t nodeBase = m_nodeValues.size() / nc;
        m_nodeValues.resize((nodeBase + nodes.size()) * nc, 0.0);
        auto nodeValue = [&](uint32_t node) { return &m_nodeValues[(nodeBase + node) * nc]; };
        std::vector<uint32_t> ring, frontier, next;
        std::vector<char> inRing(elems.size(), 0);
        auto fitNode = [&](uint32_t node) {
            const Node& nd = nodes[node];
            const Vec3 p = vertexPos[nd.vertex];
            Vec3 tu, tw;
            orthonormalBasis(nd.normal, tu, tw);
            ring.assign(nd.elements.begin(), nd.elements.end());
            for (uint32_t li : ring) inRing[li] = 1;
            frontier = ring;
            double* out = nodeValue(node);
            bool fitted = false;
            for (int depth = 0; depth < 4 && !fitted; ++depth) {
                if (depth > 0) {
                    next.clear();
                    for (uint32_t li : frontier)
                        for (int k = 0; k < m_counts[elems[li]]; ++k)
                            for (uint32_t lj : touching[cornerVertex[li][k]]) {
                                if (inRing[lj]) continue;
                                if (dot(normals[lj], nd.normal) < cosCrease - 1e-12) continue;
                                inRing[lj] = 1;
                                next.push_back(lj);
                            }
                    if (next.empty()) break;
                    ring.insert(ring.end(), next.begin(), next.end());
                    frontier.swap(next);
                }
                if (ring.size() < 3) continue;
                double h2 = 0;
                for (uint32_t li : ring) h2 += lengthSquared(centroids[li] - p);
                h2 = std::max(h2 / double(ring.size()), 1e-300);
                const double h = std::sqrt(h2);
                double m[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
                double wsum = 0;
                for (uint32_t li : ring) {
                    const Vec3 d = centroids[li] - p;
                    const double x[3] = {1, dot(d, tu) / h, dot(d, tw) / h};
                    const double w = solution.elements[elems[li]].area / std::max(lengthSquared(d), 1e-300 + 1e-12 * h2);
                    wsum += w;
                    for (int r = 0; r < 3; ++r)
                        for (int c = 0; c < 3; ++c) m[r][c] += w * x[r] * x[c];
                }
                for (auto& row : m)
                    for (double& x : row) x /= wsum;
                const double c00 = m[1][1] * m[2][2] - m[1][2] * m[2][1];
                const double c01 = m[1][2] * m[2][0] - m[1][0] * m[2][2];
                const double c02 = m[1][0] * m[2][1] - m[1][1] * m[2][0];
                const double det = m[0][0] * c00 + m[0][1] * c01 + m[0][2] * c02;
                if (!(det > 1e-6)) continue;
                // c0 = first row of M^-1 times rhs; first row of the inverse is the first
                // column of cofactors / det.
                const double inv0[3] = {c00 / det, (m[0][2] * m[2][1] - m[0][1] * m[2][2]) / det,
                                        (m[0][1] * m[1][2] - m[0][2] * m[1][1]) / det};
                for (size_t ch = 0; ch < nc; ++ch) {
                    double rhs[3] = {0, 0, 0};
                    double lo = 1e300, hi = -1e300;
                    for (uint32_t li : ring) {
                        const Vec3 d = centroids[li] - p;
                        const double x[3] = {1, dot(d, tu) / h, dot(d, tw) / h};
                        const double w = solution.elements[elems[li]].area / std::max(lengthSquared(d), 1e-300 + 1e-12 * h2) / wsum;
                        const double val = values[size_t(elems[li]) * nc + ch];
                        lo = std::min(lo, val);
                        hi = std::max(hi, val);
                        for (int r = 0; r < 3; ++r) rhs[r] += w * x[r] * val;
                    }
                    double c0 = inv0[0] * rhs[0] + inv0[1] * rhs[1] + inv0[2] * rhs[2];
                    const double range = hi - lo;
                    c0 = std::clamp(c0, lo - range, hi + range);
                    if (m_nonNegative) c0 = std::max(c0, 0.0);
                    out[ch] = c0;
                }
                fitted = true;
            }
            if (!fitted) {
                // Too few leaves for a plane: area-weighted mean of the incident leaves.
                double wsum = 0;
                for (size_t ch = 0; ch < nc; ++ch) out[ch] = 0;
                for (uint32_t li : nd.elements) {
                    const double w = solution.elements[elems[li]].area + 1e-300;
                    wsum += w;
                    for (size_t ch = 0; ch < nc; ++ch)
                        out[ch] += w * values[size_t(elems[li]) * nc + ch];
                }
                for (size_t ch = 0; ch < nc; ++ch) out[ch] /= wsum;
            }
            for (uint32_t li : ring) inRing[li] = 0;
        };
        for (uint32_t node = 0; node < nodes.size(); ++node) {
            if (constraint[node].a != UINT32_MAX) continue;
            fitNode(node);
        }
        // Constrained nodes: Gauss-Seidel on node = lerp(edge ends), coarsest edges first,
        // so nested T-junctions resolve in one sweep. Non-nested subdivisions of a shared
        // line (1/2 against 1/3) make cyclic constraints; the sweeps then converge to the
        // values linear along the whole chain, the only continuous choice.
        std::vector<uint32_t> constrained;
        for (uint32_t node = 0; node < nodes.size(); ++node)
            if (constraint[node].a != UINT32_MAX) {
                fitNode(node);  // initial guess
                constrained.push_back(node);
            }
        std::stable_sort(constrained.begin(), constrained.end(), [&](uint32_t x, uint32_t y) {
            return constraint[x].edgeLength > constraint[y].edgeLength;
        });
        for (int sweep = 0; sweep < 10000 && !constrained.empty(); ++sweep) {
            double change = 0;
            for (uint32_t node : constrained) {
                const Constraint& c = constraint[node];
                const double* va = nodeValue(c.a);
                const double* vb = nodeValue(c.b);
                double* out = nodeValue(node);
                for (size_t ch = 0; ch < nc; ++ch) {
                    const double v = (1 - c.t) * va[ch] + c.t * vb[ch];
                    change = std::max(change, std::abs(v - out[ch]));
                    out[ch] = v;
                }
            }
            if (change <= 1e-15 * scale) break;
        }

        for (size_t li = 0; li < elems.size(); ++li)
            for (int k = 0; k < m_counts[elems[li]]; ++k)
                m_cornerNode[elems[li]][k] = uint32_t(nodeBase + cornerNodeLocal[li][k]);
    }

    // 5. Mean corrections: per-leaf bubbles (optional), then per-root-face bubbles.
    m_faceBase.assign(scene.objects.size() + 1, 0);
    for (size_t o = 0; o < scene.objects.size(); ++o)
        m_faceBase[o + 1] = m_faceBase[o] + uint32_t(scene.objects[o].faces.size());
    m_faceCount.resize(m_faceBase.back());
    for (size_t o = 0; o < scene.objects.size(); ++o)
        for (size_t f = 0; f < scene.objects[o].faces.size(); ++f)
            m_faceCount[m_faceBase[o] + f] = scene.objects[o].faces[f].count;
    m_elementFace.resize(n);
    for (uint32_t i = 0; i < n; ++i)
        m_elementFace[i] = m_faceBase[solution.elements[i].object] + solution.elements[i].face;
    m_faceBubbleScale.assign(m_faceCount.size() * nc, 0.0);
    std::vector<double> faceIntegral(m_faceCount.size() * nc, 0.0), faceTarget(m_faceCount.size() * nc, 0.0);
    std::vector<double> faceBubbleIntegral(m_faceCount.size(), 0.0);
    std::vector<std::pair<Vec2, double>> quad;  // leaf-local points and area weights
    std::vector<double> interp(nc), value(nc);
    for (uint32_t i = 0; i < n; ++i) {
        leafQuadrature(i, quad);
        double area = 0, bubbleIntegral = 0;
        std::fill(interp.begin(), interp.end(), 0.0);
        for (const auto& [p, w] : quad) {
            area += w;
            bubbleIntegral += w * bubble(m_counts[i], p);
            double cw[4];
            cornerWeights(m_counts[i], p, cw);
            for (size_t ch = 0; ch < nc; ++ch)
                for (int k = 0; k < m_counts[i]; ++k) interp[ch] += w * cw[k] * m_nodeValues[m_cornerNode[i][k] * nc + ch];
        }
        if (!(area > 0)) continue;
        if (options.preserveElementMeans)
            for (size_t ch = 0; ch < nc; ++ch)
                m_bubbleScale[i * nc + ch] = (values[i * nc + ch] * area - interp[ch]) / bubbleIntegral;
        const uint32_t face = m_elementFace[i];
        for (size_t ch = 0; ch < nc; ++ch) {
            faceIntegral[face * nc + ch] += interp[ch] + m_bubbleScale[i * nc + ch] * bubbleIntegral;
            faceTarget[face * nc + ch] += values[i * nc + ch] * area;
        }
        for (const auto& [p, w] : quad)
            faceBubbleIntegral[face] += w * bubble(m_faceCount[face], mapCorners(m_counts[i], m_params[i], p));
    }
    if (options.preserveFaceMeans)
        for (size_t face = 0; face < m_faceCount.size(); ++face) {
            if (!(faceBubbleIntegral[face] > 0)) continue;
            for (size_t ch = 0; ch < nc; ++ch)
                m_faceBubbleScale[face * nc + ch] =
                    (faceTarget[face * nc + ch] - faceIntegral[face * nc + ch]) / faceBubbleIntegral[face];
        }

    // 6. Point-location grids per root face, in root parameter space [0,1]².
    for (auto& grids : m_faceGrids)
        for (FaceGrid& g : grids) {
            if (g.elements.empty()) continue;
            g.resolution = std::clamp(int(std::sqrt(double(g.elements.size()) / 2.0)), 1, 64);
            const int r = g.resolution;
            std::vector<std::vector<uint32_t>> cells(size_t(r * r));
            for (uint32_t i : g.elements) {
                double ulo = 1e300, uhi = -1e300, vlo = 1e300, vhi = -1e300;
                for (int k = 0; k < m_counts[i]; ++k) {
                    ulo = std::min(ulo, m_params[i][k].u);
                    uhi = std::max(uhi, m_params[i][k].u);
                    vlo = std::min(vlo, m_params[i][k].v);
                    vhi = std::max(vhi, m_params[i][k].v);
                }
                const double eps = 1e-9;
                const int x0 = std::clamp(int(std::floor((ulo - eps) * r)), 0, r - 1);
                const int x1 = std::clamp(int(std::floor((uhi + eps) * r)), 0, r - 1);
                const int y0 = std::clamp(int(std::floor((vlo - eps) * r)), 0, r - 1);
                const int y1 = std::clamp(int(std::floor((vhi + eps) * r)), 0, r - 1);
                for (int y = y0; y <= y1; ++y)
                    for (int x = x0; x <= x1; ++x) cells[size_t(y * r + x)].push_back(i);
            }
            g.cellStart.assign(size_t(r * r) + 1, 0);
            for (size_t c = 0; c < cells.size(); ++c)
                g.cellStart[c + 1] = g.cellStart[c] + uint32_t(cells[c].size());
            for (auto& c : cells) g.cellElements.insert(g.cellElements.end(), c.begin(), c.end());
        }
}

void ElementField::leafQuadrature(uint32_t i, std::vector<std::pair<Vec2, double>>& out) const {
    out.clear();
    const auto& c = m_corners[i];
    if (m_counts[i] == 3) {
        const double area = 0.5 * length(cross(c[1] - c[0], c[2] - c[0]));
        for (const auto& q : kTriPoints) out.push_back({Vec2{q[0], q[1]}, q[2] * area});
        return;
    }
    for (int qa = 0; qa < 3; ++qa)
        for (int qb = 0; qb < 3; ++qb) {
            const Vec2 p{kGaussX[qa], kGaussX[qb]};
            const Vec3 da = (c[1] - c[0]) * (1 - p.v) + (c[2] - c[3]) * p.v;
            const Vec3 db = (c[3] - c[0]) * (1 - p.u) + (c[2] - c[1]) * p.u;
            out.push_back({p, length(cross(da, db)) * kGaussW[qa] * kGaussW[qb]});
        }
}

void ElementField::evaluate(uint32_t element, const Vec2& local, double* out) const {
    const int count = m_counts[element];
    const size_t nc = size_t(m_components);
    double w[4];
    cornerWeights(count, local, w);
    const double bub = bubble(count, local);
    const uint32_t face = m_elementFace[element];
    const double faceBub = bubble(m_faceCount[face], mapCorners(count, m_params[element], local));
    for (size_t ch = 0; ch < nc; ++ch) {
        double v = m_bubbleScale[element * nc + ch] * bub + m_faceBubbleScale[face * nc + ch] * faceBub;
        for (int k = 0; k < count; ++k) v += w[k] * m_nodeValues[m_cornerNode[element][k] * nc + ch];
        out[ch] = m_nonNegative ? std::max(v, 0.0) : v;
    }
}

void ElementField::cornerValue(uint32_t element, int corner, double* out) const {
    const size_t nc = size_t(m_components);
    for (size_t ch = 0; ch < nc; ++ch) out[ch] = m_nodeValues[m_cornerNode[element][corner] * nc + ch];
}

bool ElementField::locate(uint32_t object, uint32_t face, const Vec2& param,
                          ElementLocation& location) const {
    if (object >= m_faceGrids.size() || face >= m_faceGrids[object].size()) return false;
    const FaceGrid& g = m_faceGrids[object][face];
    if (g.elements.empty()) return false;
    const int r = g.resolution;
    const int x = std::clamp(int(std::floor(param.u * r)), 0, r - 1);
    const int y = std::clamp(int(std::floor(param.v * r)), 0, r - 1);
    double best = 1e300;
    auto test = [&](uint32_t i) {
        const Vec2 local = inverseMap2(m_counts[i], m_params[i], param);
        const double d = outside(m_counts[i], local);
        if (d < best) {
            best = d;
            location.element = i;
            location.local = local;
        }
    };
    const size_t cell = size_t(y * r + x);
    for (uint32_t k = g.cellStart[cell]; k < g.cellStart[cell + 1] && best > 0; ++k)
        test(g.cellElements[k]);
    if (best > 1e-9)
        for (uint32_t i : g.elements) {
            test(i);
            if (best == 0) break;
        }
    // Clamp into the leaf so rounding never extrapolates.
    Vec2& p = location.local;
    p.u = std::clamp(p.u, 0.0, 1.0);
    p.v = std::clamp(p.v, 0.0, 1.0);
    if (m_counts[location.element] == 3 && p.u + p.v > 1) {
        const double s = p.u + p.v;
        p.u /= s;
        p.v /= s;
    }
    return true;
}

Vec2 ElementField::localFromWorld(uint32_t element, const Vec3& point) const {
    return inverseMap3(m_counts[element], m_corners[element], point);
}

Vec3 ElementField::worldFromLocal(uint32_t element, const Vec2& local) const {
    return mapCorners(m_counts[element], m_corners[element], local);
}

namespace {
std::vector<double> radiosityValues(const Solution& solution) {
    std::vector<double> v;
    v.reserve(solution.elements.size() * 3);
    for (const SolutionElement& e : solution.elements) {
        v.push_back(e.radiosity.r);
        v.push_back(e.radiosity.g);
        v.push_back(e.radiosity.b);
    }
    return v;
}
}  // namespace

RadiosityField::RadiosityField(const Scene& scene, const Solution& solution,
                               const ReconstructOptions& options)
    : m_field(scene, solution, radiosityValues(solution), 3, true, options) {}

Rgb RadiosityField::radiosityAt(uint32_t object, uint32_t face, const Vec2& param) const {
    ElementLocation loc;
    if (!m_field.locate(object, face, param, loc)) return {};
    return radiosityAtElement(loc.element, loc.local);
}

Rgb RadiosityField::radiosityAtElement(uint32_t element, const Vec2& local) const {
    double v[3];
    m_field.evaluate(element, local, v);
    return {v[0], v[1], v[2]};
}

Rgb RadiosityField::cornerRadiosity(uint32_t element, int corner) const {
    double v[3];
    m_field.cornerValue(element, corner, v);
    return {v[0], v[1], v[2]};
}

Vec2 rootParamFromWorld(const Object& object, const Face& face, const Vec3& point) {
    std::array<Vec3, 4> c{};
    for (int k = 0; k < face.count; ++k) c[k] = object.positions[face.v[k]];
    return inverseMap3(face.count, c, point);
}

Vec3 worldFromRootParam(const Object& object, const Face& face, const Vec2& param) {
    std::array<Vec3, 4> c{};
    for (int k = 0; k < face.count; ++k) c[k] = object.positions[face.v[k]];
    return mapCorners(face.count, c, param);
}

}  // namespace dirclust
