// Building the hierarchy: the normalised frame, the element trees (one per input face, or
// the levels of a subdivision surface), the cluster tree over all root elements with its
// projected areas P(ω), and element subdivision during refinement.
#include <algorithm>
#include <cmath>
#include <climits>
#include <numeric>

#include "dirclust/error.h"
#include "dirclust/light.h"
#include "hierarchy/hierarchy.h"

namespace dirclust::detail {

namespace {

void finishGeometry(Element& e) {
    const Vec3& p0 = e.corners[0];
    Vec3 a = cross(e.corners[1] - p0, e.corners[2] - p0) * 0.5;
    if (e.count == 4) a += cross(e.corners[2] - p0, e.corners[3] - p0) * 0.5;
    e.area = length(a);
    e.normal = normalize(a);
    Vec3 c;
    for (int i = 0; i < e.count; ++i) c += e.corners[size_t(i)];
    e.center = c / double(e.count);
    e.radius = 0;
    for (int i = 0; i < e.count; ++i) e.radius = std::max(e.radius, length(e.corners[size_t(i)] - e.center));
}

Vec2 lerp2(const Vec2& a, const Vec2& b, double t) { return {a.u + (b.u - a.u) * t, a.v + (b.v - a.v) * t}; }

}  // namespace

void Hierarchy::build() {
    chooseFrame();
    buildElements();
    buildClusters();
    lightPower.clear();
    Rgb emitted;
    for (uint32_t r : roots) emitted += elements[r].emitted * elements[r].area;
    for (const Light& l : lights) {
        const Rgb p = dirclust::lightPower(l);
        lightPower.push_back(p.maxComponent());
        emitted += p;
    }
    emittedTotal = emitted;
    emittedPower = emitted.maxComponent();
    // The clusters by tree depth: the pull runs one level at a time, bottom-up.
    clusterLevels.clear();
    for (uint32_t ci = 0; ci < clusters.size(); ++ci) {
        if (clusters[ci].depth >= clusterLevels.size()) clusterLevels.resize(size_t(clusters[ci].depth) + 1);
        clusterLevels[clusters[ci].depth].push_back(ci);
    }
}

void Hierarchy::buildFineSurfaces() {
    fineSurfaces.assign(scene.objects.size(), FineSurface{});
    for (size_t o = 0; o < scene.objects.size(); ++o) {
        const Object& object = scene.objects[o];
        if (object.levels.empty()) continue;
        const size_t L = object.levels.size();
        FineSurface& fs = fineSurfaces[o];
        // Children of every face of levels 0..L-1 (CSR), from the parent arrays.
        std::vector<std::vector<uint32_t>> childBegin(L), childList(L);
        for (size_t k = 0; k < L; ++k) {
            const size_t nk = k == 0 ? object.faces.size() : object.levels[k - 1].faces.size();
            const std::vector<uint32_t>& parent = object.levels[k].parent;
            childBegin[k].assign(nk + 1, 0);
            for (uint32_t p : parent)
                if (p < nk) ++childBegin[k][p + 1];
            for (size_t f = 0; f < nk; ++f) childBegin[k][f + 1] += childBegin[k][f];
            childList[k].resize(childBegin[k][nk]);
            std::vector<uint32_t> fill(childBegin[k].begin(), childBegin[k].end() - 1);
            for (uint32_t c = 0; c < parent.size(); ++c)
                if (parent[c] < nk) childList[k][fill[parent[c]]++] = c;
        }
        fs.begin.resize(L + 1);
        fs.end.resize(L + 1);
        fs.begin[0].assign(object.faces.size(), 0);
        fs.end[0].assign(object.faces.size(), 0);
        for (size_t k = 1; k <= L; ++k) {
            fs.begin[k].assign(object.levels[k - 1].faces.size(), 0);
            fs.end[k].assign(object.levels[k - 1].faces.size(), 0);
        }
        const std::vector<Face>& finest = object.levels.back().faces;
        std::vector<uint32_t> order;
        order.reserve(finest.size());
        // Depth-first from each root: a face's range opens before its children and closes
        // after them.
        struct Item { uint32_t level, face; bool close; };
        std::vector<Item> stack;
        for (uint32_t r = 0; r < object.faces.size(); ++r) {
            stack.push_back({0, r, false});
            while (!stack.empty()) {
                const Item it = stack.back();
                stack.pop_back();
                if (it.close) {
                    fs.end[it.level][it.face] = uint32_t(order.size());
                    continue;
                }
                fs.begin[it.level][it.face] = uint32_t(order.size());
                if (it.level == L) {
                    order.push_back(it.face);
                    fs.end[it.level][it.face] = uint32_t(order.size());
                    continue;
                }
                stack.push_back({it.level, it.face, true});
                const auto& cb = childBegin[it.level];
                for (uint32_t c = cb[it.face + 1]; c-- > cb[it.face];)
                    stack.push_back({it.level + 1, childList[it.level][c], false});
            }
        }
        fs.face = order;
        fs.areaPrefix.assign(order.size() + 1, 0.0);
        for (size_t i = 0; i < order.size(); ++i) {
            Element e;
            const FineFace f = fineFace(uint32_t(o), uint32_t(i), false);
            e.count = f.count;
            e.corners = f.corners;
            finishGeometry(e);
            fs.areaPrefix[i + 1] = fs.areaPrefix[i] + e.area;
        }
    }
}

FineFace Hierarchy::fineFace(uint32_t object, uint32_t i, bool back) const {
    const Object& o = scene.objects[object];
    const Face& face = o.levels.back().faces[fineSurfaces[object].face[i]];
    FineFace f;
    f.count = face.count;
    Vec3 c;
    for (int k = 0; k < face.count; ++k) {
        f.corners[size_t(k)] = toLocal(o.positions[face.v[size_t(k)]]);
        c += f.corners[size_t(k)];
    }
    const auto& p = f.corners;
    Vec3 a = cross(p[1] - p[0], p[2] - p[0]);
    if (f.count == 4) a += cross(p[2] - p[0], p[3] - p[0]);
    f.normal = normalize(back ? -a : a);
    f.center = c / double(f.count);
    return f;
}

void Hierarchy::applyFineGeometry(Element& e) const {
    // The element stands for its finest descendants: their total area, area-weighted normal
    // and centre, and a bounding sphere around them.
    const FineSurface& fs = fineSurfaces[e.object];
    double area = 0, radius = 0;
    Vec3 n, c;
    for (uint32_t i = e.fineBegin; i < e.fineEnd; ++i) {
        const FineFace f = fineFace(e.object, i, e.back);
        const double a = fs.area(i);
        area += a;
        n += f.normal * a;
        c += f.center * a;
    }
    if (!(area > 0) || !(length(n) > 1e-12 * area)) return;
    e.area = area;
    e.normal = normalize(n);
    e.center = c / area;
    for (uint32_t i = e.fineBegin; i < e.fineEnd; ++i) {
        const FineFace f = fineFace(e.object, i, e.back);
        for (int k = 0; k < f.count; ++k) radius = std::max(radius, length(f.corners[size_t(k)] - e.center));
    }
    e.radius = radius;
}

void Hierarchy::chooseFrame() {
    const Bounds3 bounds = sceneBounds(scene);
    const double diagonal = bounds.diagonal();
    worldOrigin = bounds.empty() ? Vec3{} : bounds.lo;
    worldScale = diagonal > 0 && std::isfinite(diagonal) ? diagonal : 1.0;
    // Point lights in the local frame: E = I/r², so intensities scale by 1/worldScale².
    lights = scene.lights;
    const double k = 1.0 / (worldScale * worldScale);
    for (Light& l : lights) {
        l.position = toLocal(l.position);
        l.intensity = l.intensity * k;
        for (Rgb& c : l.shCoefficients) c = c * k;
    }
}

uint32_t Hierarchy::addGlossySlot(uint32_t element, uint32_t frameHint) {
    Element& e = elements[element];
    const int order = glossyMaterials[e.material].order;
    const uint32_t slot = uint32_t(glossyElement.size());
    e.glossy = int32_t(slot);
    glossyElement.push_back(element);
    glossyOffset.push_back(glossyIncident.size());
    glossyOrder.push_back(order);
    if (frameHint == kNone) {
        frames.push_back(std::make_unique<ShFrame>(maxGlossyOrder, e.normal));
        frameHint = uint32_t(frames.size() - 1);
    }
    glossyFrame.push_back(frameHint);
    const size_t n = 3 * size_t(shCount(order));
    glossyIncident.resize(glossyIncident.size() + n, 0.0);
    glossyIncidentLight.resize(glossyIncidentLight.size() + n, 0.0);
    glossyOut.resize(glossyOut.size() + n, 0.0);
    glossyClampScale.push_back({1, 1, 1});
    // A glossy emitter is a Lambertian emitter: I = (Be A/π) T_n.
    for (int ch = 0; ch < 3; ++ch)
        shAddTangentSphere(order, e.normal, e.emitted[ch] * e.area * kInvPi,
                           &glossyOut[glossyOffset[slot] + size_t(ch) * size_t(shCount(order))]);
    return slot;
}

void Hierarchy::buildElements() {
    // One BRDF transfer per glossy material; the back side of a two-sided face is its own
    // one-sided element, so the transfer is built one-sided.
    glossyMaterials.clear();
    glossyMaterials.resize(scene.materials.size());
    maxGlossyOrder = 0;
    for (size_t m = 0; m < scene.materials.size(); ++m) {
        const Material& mat = scene.materials[m];
        if (!mat.isGlossy()) continue;
        Material oneSided = mat;
        oneSided.twoSided = false;
        const int order = glossyOrderForExponent(mat.exponent, options.glossyOrderCap);
        glossyMaterials[m].order = order;
        glossyMaterials[m].transfer = std::make_unique<GlossyTransfer>(oneSided, order, order, options.glossyWindow);
        maxGlossyOrder = std::max(maxGlossyOrder, order);
    }
    glossyQuadrature.clear();
    glossyQuadrature.resize(size_t(maxGlossyOrder + 1));
    for (int o = 0; o <= maxGlossyOrder; ++o) glossyQuadrature[size_t(o)] = std::make_unique<ShQuadrature>(4 * o + 4);
    buildFineSurfaces();
    fineSurfaceBytes = 0;
    for (const FineSurface& fs : fineSurfaces) {
        fineSurfaceBytes += fs.face.capacity() * sizeof(uint32_t) + fs.areaPrefix.capacity() * sizeof(double);
        for (const auto& v : fs.begin) fineSurfaceBytes += v.capacity() * sizeof(uint32_t);
        for (const auto& v : fs.end) fineSurfaceBytes += v.capacity() * sizeof(uint32_t);
    }
    for (uint32_t o = 0; o < scene.objects.size(); ++o) {
        const Object& object = scene.objects[o];
        const Material& m = scene.materials.at(object.material);
        for (int side = 0; side < (m.twoSided ? 2 : 1); ++side) {
            for (uint32_t f = 0; f < object.faces.size(); ++f) {
                const Face& face = object.faces[f];
                Element e;
                e.object = o;
                e.face = f;
                e.material = object.material;
                e.count = face.count;
                e.back = side == 1;
                for (int k = 0; k < face.count; ++k) {
                    // The back side reverses the winding so that its normal points backwards.
                    const int src = e.back ? (face.count - k) % face.count : k;
                    e.corners[size_t(k)] = toLocal(object.positions[face.v[size_t(src)]]);
                }
                if (face.count == 4) e.param = {Vec2{0, 0}, Vec2{1, 0}, Vec2{1, 1}, Vec2{0, 1}};
                else e.param = {Vec2{0, 0}, Vec2{1, 0}, Vec2{0, 1}, Vec2{0, 0}};
                if (e.back) {
                    std::array<Vec2, 4> p = e.param;
                    for (int k = 0; k < face.count; ++k) e.param[size_t(k)] = p[size_t((face.count - k) % face.count)];
                }
                finishGeometry(e);
                e.levelFace = f;
                if (!object.levels.empty() && fineSurfaces[o].end[0][f] > fineSurfaces[o].begin[0][f]) {
                    e.fineBegin = fineSurfaces[o].begin[0][f];
                    e.fineEnd = fineSurfaces[o].end[0][f];
                    applyFineGeometry(e);
                }
                e.rho = m.diffuse;
                if (m.model == BrdfModel::Phong) e.rho = m.diffuse + m.specular;
                e.emitted = m.emission * kPi;
                e.radiosity = e.emitted;
                const uint32_t index = uint32_t(elements.size());
                roots.push_back(index);
                elements.push_back(e);
                if (glossyMaterials[object.material].transfer) addGlossySlot(index, kNone);
            }
        }
    }
    totalArea = 0;
    Bounds3 bounds;
    for (uint32_t r : roots) {
        totalArea += elements[r].area;
        for (int k = 0; k < elements[r].count; ++k) bounds.extend(elements[r].corners[size_t(k)]);
    }
    for (const Light& l : lights) bounds.extend(l.position);
    sceneDiagonal = roots.empty() && scene.lights.empty() ? 1.0 : length(bounds.hi - bounds.lo);
    if (!(sceneDiagonal > 0)) sceneDiagonal = 1;
    minElementArea = totalArea * options.minElementAreaFraction;
}

bool Hierarchy::canSubdivide(NodeRef r) const {
    switch (refKind(r)) {
        case NodeKind::Cluster: return clusters[refIndex(r)].childCount > 0;
        case NodeKind::Light: return false;
        case NodeKind::Element: {
            const Element& e = elements[refIndex(r)];
            if (e.childCount > 0) return true;
            const Object& object = scene.objects[e.object];
            if (!object.levels.empty() && e.level < object.levels.size()) return true;
            return e.depth < options.maxElementDepth && e.area * 0.25 >= minElementArea;
        }
    }
    return false;
}

void Hierarchy::subdivideElement(uint32_t index) {
    if (elements[index].childCount > 0) return;
    const Element parent = elements[index];
    const Object& object = scene.objects[parent.object];
    // Reused between calls (refinement splits serially): no allocation per split.
    static thread_local std::vector<Element> children;
    children.clear();
    if (!object.levels.empty() && parent.level < object.levels.size()) {
        const FaceLevel& level = object.levels[parent.level];
        for (uint32_t f = 0; f < level.faces.size(); ++f) {
            if (level.parent[f] != parent.levelFace) continue;
            const Face& face = level.faces[f];
            Element c = parent;
            c.count = face.count;
            for (int k = 0; k < face.count; ++k) {
                const int src = parent.back ? (face.count - k) % face.count : k;
                c.corners[size_t(k)] = toLocal(object.positions[face.v[size_t(src)]]);
            }
            c.level = parent.level + 1;
            c.levelFace = f;
            c.fineBegin = c.fineEnd = kNone;
            const FineSurface& fs = fineSurfaces[parent.object];
            if (c.level < object.levels.size() && fs.end[c.level][f] > fs.begin[c.level][f]) {
                c.fineBegin = fs.begin[c.level][f];
                c.fineEnd = fs.end[c.level][f];
            }
            children.push_back(c);
        }
    } else if (parent.count == 4) {
        const auto& p = parent.corners;
        const auto& q = parent.param;
        const Vec3 m01 = (p[0] + p[1]) * 0.5, m12 = (p[1] + p[2]) * 0.5, m23 = (p[2] + p[3]) * 0.5,
                   m30 = (p[3] + p[0]) * 0.5, mc = (p[0] + p[1] + p[2] + p[3]) * 0.25;
        const Vec2 n01 = lerp2(q[0], q[1], 0.5), n12 = lerp2(q[1], q[2], 0.5),
                   n23 = lerp2(q[2], q[3], 0.5), n30 = lerp2(q[3], q[0], 0.5),
                   nc = lerp2(n01, n23, 0.5);
        const std::array<std::array<Vec3, 4>, 4> cs = {{{p[0], m01, mc, m30}, {m01, p[1], m12, mc},
                                                        {mc, m12, p[2], m23}, {m30, mc, m23, p[3]}}};
        const std::array<std::array<Vec2, 4>, 4> ps = {{{q[0], n01, nc, n30}, {n01, q[1], n12, nc},
                                                        {nc, n12, q[2], n23}, {n30, nc, n23, q[3]}}};
        for (int i = 0; i < 4; ++i) {
            Element c = parent;
            c.corners = cs[size_t(i)];
            c.param = ps[size_t(i)];
            children.push_back(c);
        }
    } else {
        const auto& p = parent.corners;
        const auto& q = parent.param;
        const Vec3 m01 = (p[0] + p[1]) * 0.5, m12 = (p[1] + p[2]) * 0.5, m20 = (p[2] + p[0]) * 0.5;
        const Vec2 n01 = lerp2(q[0], q[1], 0.5), n12 = lerp2(q[1], q[2], 0.5), n20 = lerp2(q[2], q[0], 0.5);
        const std::array<std::array<Vec3, 3>, 4> cs = {{{p[0], m01, m20}, {m01, p[1], m12}, {m20, m12, p[2]}, {m12, m20, m01}}};
        const std::array<std::array<Vec2, 3>, 4> ps = {{{q[0], n01, n20}, {n01, q[1], n12}, {n20, n12, q[2]}, {n12, n20, n01}}};
        for (int i = 0; i < 4; ++i) {
            Element c = parent;
            for (int k = 0; k < 3; ++k) {
                c.corners[size_t(k)] = cs[size_t(i)][size_t(k)];
                c.param[size_t(k)] = ps[size_t(i)][size_t(k)];
            }
            children.push_back(c);
        }
    }
    if (children.empty()) {
        // An explicit level without children for this face: nothing below it.
        elements[index].level = uint32_t(object.levels.size());
        return;
    }
    const uint32_t first = uint32_t(elements.size());
    for (Element& c : children) {
        finishGeometry(c);
        if (c.fineBegin != kNone) applyFineGeometry(c);
        c.parent = index;
        c.firstChild = kNone;
        c.childCount = 0;
        c.depth = uint8_t(parent.depth + 1);
        c.gatheredExact = c.gatheredSurface = c.gatheredLight = c.irradiance = Rgb();
        elements.push_back(c);
    }
    elements[index].firstChild = first;
    elements[index].childCount = uint8_t(children.size());
    if (parent.glossy >= 0) {
        // Children of a flat face share its normal, so they share its SH frame.
        const bool flat = scene.objects[parent.object].levels.empty();
        for (uint32_t k = 0; k < children.size(); ++k) {
            elements[first + k].glossy = -1;
            addGlossySlot(first + k, flat ? glossyFrame[size_t(parent.glossy)] : kNone);
        }
    }
}

double Hierarchy::radiusOf(NodeRef r) const {
    switch (refKind(r)) {
        case NodeKind::Element: return elements[refIndex(r)].radius;
        case NodeKind::Cluster: return clusters[refIndex(r)].radius;
        case NodeKind::Light: return 0;
    }
    return 0;
}

Vec3 Hierarchy::centerOf(NodeRef r) const {
    switch (refKind(r)) {
        case NodeKind::Element: return elements[refIndex(r)].center;
        case NodeKind::Cluster: return clusters[refIndex(r)].center;
        case NodeKind::Light: return lights[refIndex(r)].position;
    }
    return {};
}

double Hierarchy::areaOf(NodeRef r) const {
    switch (refKind(r)) {
        case NodeKind::Element: return elements[refIndex(r)].area;
        case NodeKind::Cluster: return clusters[refIndex(r)].area;
        case NodeKind::Light: return 0;
    }
    return 0;
}

void Hierarchy::buildClusters() {
    clusters.clear();
    clusterChildren.clear();
    rootOrder = roots;
    if (options.clustering == Clustering::None || roots.empty()) {
        rootAreaPrefix.assign(rootOrder.size() + 1, 0.0);
        for (size_t i = 0; i < rootOrder.size(); ++i)
            rootAreaPrefix[i + 1] = rootAreaPrefix[i] + elements[rootOrder[i]].area;
        return;
    }
    // Top-down median split on the longest axis of the centroid bounds: O(N log N).
    // Leaves hold up to kLeafSize root elements. Splits use centroids quantised to 2^-30 of
    // the scene bounds, so that ties (tessellated walls have many equal coordinates) break
    // the same way whatever the scene's scale: the tree, and so the solution, is scale-
    // invariant.
    constexpr uint32_t kLeafSize = 4;
    Bounds3 centres;
    for (uint32_t r : roots) centres.extend(elements[r].center);
    const Vec3 sceneLo = centres.lo, sceneHi = centres.hi;
    const double extent = std::max({sceneHi.x - sceneLo.x, sceneHi.y - sceneLo.y, sceneHi.z - sceneLo.z, 1e-300});
    std::vector<std::array<int64_t, 3>> key(elements.size());
    for (uint32_t r : roots)
        for (int a = 0; a < 3; ++a)
            key[r][size_t(a)] = std::llround((elements[r].center[a] - sceneLo[a]) / extent * 1073741824.0);
    struct Task { uint32_t begin, end, cluster; };
    clusters.push_back(Cluster{});
    std::vector<Task> stack{{0, uint32_t(rootOrder.size()), 0}};
    while (!stack.empty()) {
        const Task t = stack.back();
        stack.pop_back();
        Cluster& c = clusters[t.cluster];
        c.rootBegin = t.begin;
        c.rootEnd = t.end;
        Bounds3 box;
        std::array<int64_t, 3> klo{INT64_MAX, INT64_MAX, INT64_MAX}, khi{INT64_MIN, INT64_MIN, INT64_MIN};
        for (uint32_t i = t.begin; i < t.end; ++i) {
            const Element& e = elements[rootOrder[i]];
            for (int k = 0; k < e.count; ++k) box.extend(e.corners[size_t(k)]);
            for (size_t a = 0; a < 3; ++a) {
                klo[a] = std::min(klo[a], key[rootOrder[i]][a]);
                khi[a] = std::max(khi[a], key[rootOrder[i]][a]);
            }
        }
        c.lo = box.lo;
        c.hi = box.hi;
        if (t.end - t.begin <= kLeafSize) {
            c.firstChild = uint32_t(clusterChildren.size());
            c.childCount = t.end - t.begin;
            for (uint32_t i = t.begin; i < t.end; ++i) {
                clusterChildren.push_back(makeRef(NodeKind::Element, rootOrder[i]));
                elements[rootOrder[i]].cluster = t.cluster;
            }
            continue;
        }
        const int64_t ex = khi[0] - klo[0], ey = khi[1] - klo[1], ez = khi[2] - klo[2];
        const size_t axis = ex >= ey && ex >= ez ? 0 : (ey >= ez ? 1 : 2);
        const uint32_t mid = (t.begin + t.end) / 2;
        std::nth_element(rootOrder.begin() + t.begin, rootOrder.begin() + mid, rootOrder.begin() + t.end,
                         [&](uint32_t a, uint32_t b) {
                             const int64_t ka = key[a][axis], kb = key[b][axis];
                             return ka < kb || (ka == kb && a < b);
                         });
        const uint32_t left = uint32_t(clusters.size()), right = left + 1;
        const uint8_t depth = uint8_t(clusters[t.cluster].depth + 1);
        const uint32_t parentIndex = t.cluster;
        clusters.push_back(Cluster{});
        clusters.push_back(Cluster{});
        Cluster& parent = clusters[parentIndex];
        parent.firstChild = uint32_t(clusterChildren.size());
        parent.childCount = 2;
        clusterChildren.push_back(makeRef(NodeKind::Cluster, left));
        clusterChildren.push_back(makeRef(NodeKind::Cluster, right));
        clusters[left].parent = clusters[right].parent = parentIndex;
        clusters[left].depth = clusters[right].depth = depth;
        stack.push_back({mid, t.end, right});
        stack.push_back({t.begin, mid, left});
    }
    rootAreaPrefix.assign(rootOrder.size() + 1, 0.0);
    for (size_t i = 0; i < rootOrder.size(); ++i)
        rootAreaPrefix[i + 1] = rootAreaPrefix[i] + elements[rootOrder[i]].area;
    buildRootGuide();
    buildClusterDistributions();
}

void Hierarchy::buildClusterDistributions() {
    clusterOrder = options.clustering == Clustering::Directional ? options.shOrder : 0;
    const size_t n = size_t(shCount(clusterOrder));
    clusterTangent.assign(size_t(clusterOrder + 1), 0.0);
    for (int l = 0; l <= clusterOrder; ++l)
        clusterTangent[size_t(l)] = tangentSphereCoefficient(l) * shWindowFactor(options.shWindow, l, clusterOrder);
    // Ringing of the truncated clamped cosine: its most negative value over directions,
    // relative to its value along the normal. A cluster's I(ω) is a sum of such lobes, so
    // where a bright member's ringing cancels dimmer members' light, the true intensity may
    // exceed max(0, I(ω)) by up to clusterRinging · Σ (B A/π) (the refinement oracle adds it).
    {
        // f(c) = Σ_l Â_l w_l (2l+1)/(4π) P_l(c), c = n·ω (addition theorem).
        auto f = [&](double c) {
            double sum = 0, pPrev = 0, p = 1;
            for (int l = 0; l <= clusterOrder; ++l) {
                sum += clusterTangent[size_t(l)] * (2 * l + 1) / (4 * kPi) * p;
                const double next = ((2 * l + 1) * c * p - l * pPrev) / (l + 1);
                pPrev = p;
                p = next;
            }
            return sum;
        };
        double lowest = 0;
        for (int k = 0; k <= 2000; ++k) lowest = std::min(lowest, f(-1 + 2 * double(k) / 2000));
        const double peak = f(1);
        clusterRinging = peak > 0 ? -lowest / peak : 0;
    }
    clusterProjectedArea.assign(clusters.size() * n, 0.0);
    // Intensity order per cluster: the largest of the base order and its glossy content's.
    clusterIntensityOrder.assign(clusters.size(), clusterOrder);
    if (options.clustering == Clustering::Directional)
        for (size_t ci = clusters.size(); ci-- > 0;) {
            const Cluster& c = clusters[ci];
            for (uint32_t k = 0; k < c.childCount; ++k) {
                const NodeRef child = clusterChildren[c.firstChild + k];
                const int o = refKind(child) == NodeKind::Cluster
                                  ? clusterIntensityOrder[refIndex(child)]
                                  : (elements[refIndex(child)].glossy >= 0 ? glossyOrder[size_t(elements[refIndex(child)].glossy)] : 0);
                clusterIntensityOrder[ci] = std::max(clusterIntensityOrder[ci], o);
            }
        }
    clusterIntensityOffset.assign(clusters.size() + 1, 0);
    for (size_t ci = 0; ci < clusters.size(); ++ci)
        clusterIntensityOffset[ci + 1] = clusterIntensityOffset[ci] + 3 * size_t(shCount(clusterIntensityOrder[ci]));
    clusterIntensity.assign(clusterIntensityOffset.back(), 0.0);
    clusterImax.assign(clusters.size() * 3, 0.0);
    if (options.gather == GatherMode::StoredIncoming) {
        clusterStored.assign(clusters.size() * n * 3, 0.0);
        clusterStoredLight.assign(clusters.size() * n * 3, 0.0);
    }
    // Bottom-up (children have larger indices): bounds-derived quantities and P(ω).
    std::vector<double> y(n);
    for (size_t ci = clusters.size(); ci-- > 0;) {
        Cluster& c = clusters[ci];
        c.center = (c.lo + c.hi) * 0.5;
        c.radius = 0.5 * length(c.hi - c.lo);
        // A flat cluster has zero box volume; give it a thickness of 1e-3 of its size so
        // that κ = (P(ω)+P(−ω))/V stays finite (κ·d, the optical depth, is unchanged).
        const Vec3 ext = c.hi - c.lo;
        const double minThickness = 1e-3 * std::max({ext.x, ext.y, ext.z, 1e-30});
        c.volume = std::max(ext.x, minThickness) * std::max(ext.y, minThickness) * std::max(ext.z, minThickness);
        double* P = &clusterProjectedArea[ci * n];
        c.area = 0;
        c.rhoMax = 0;
        for (uint32_t k = 0; k < c.childCount; ++k) {
            const NodeRef child = clusterChildren[c.firstChild + k];
            if (refKind(child) == NodeKind::Cluster) {
                const uint32_t cc = refIndex(child);
                const double* Pc = &clusterProjectedArea[cc * n];
                for (size_t i = 0; i < n; ++i) P[i] += Pc[i];
                c.area += clusters[cc].area;
                c.rhoMax = std::max(c.rhoMax, clusters[cc].rhoMax);
            } else {
                const Element& e = elements[refIndex(child)];
                if (e.fineBegin != kNone) {
                    // A coarse subdivision root: the projected area of its finest faces.
                    const FineSurface& fs = fineSurfaces[e.object];
                    for (uint32_t i = e.fineBegin; i < e.fineEnd; ++i) {
                        shEvaluate(clusterOrder, fineFace(e.object, i, e.back).normal, y.data());
                        for (int l = 0; l <= clusterOrder; ++l)
                            for (int m = -l; m <= l; ++m)
                                P[shIndex(l, m)] += fs.area(i) * clusterTangent[size_t(l)] * y[size_t(shIndex(l, m))];
                    }
                } else {
                    shEvaluate(clusterOrder, e.normal, y.data());
                    for (int l = 0; l <= clusterOrder; ++l)
                        for (int m = -l; m <= l; ++m)
                            P[shIndex(l, m)] += e.area * clusterTangent[size_t(l)] * y[size_t(shIndex(l, m))];
                }
                c.area += e.area;
                c.rhoMax = std::max(c.rhoMax, e.rho.maxComponent());
            }
        }
    }
}

void Hierarchy::collectLeaves() {
    leaves.clear();
    for (uint32_t i = 0; i < elements.size(); ++i)
        if (elements[i].childCount == 0) leaves.push_back(i);
}

}  // namespace dirclust::detail
