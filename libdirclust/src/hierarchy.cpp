// Element trees (one per input face, split into four, or following an explicit
// subdivision-surface hierarchy) and the cluster tree over all root elements.
#include <algorithm>
#include <cmath>
#include <climits>
#include <numeric>

#include "dirclust/error.h"
#include "solver_impl.h"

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

/// A point on a flat triangle or (bilinear) quad.
Vec3 pointOn(const std::array<Vec3, 4>& p, int count, double u1, double u2) {
    if (count == 4) {
        const Vec3 a = p[0] + (p[1] - p[0]) * u1;
        const Vec3 b = p[3] + (p[2] - p[3]) * u1;
        return a + (b - a) * u2;
    }
    const double s = std::sqrt(u1);
    return p[0] * (1 - s) + p[1] * (s * (1 - u2)) + p[2] * (s * u2);
}

}  // namespace

void Impl::buildFineSurfaces() {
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

FineFace Impl::fineFace(uint32_t object, uint32_t i, bool back) const {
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

void Impl::applyFineGeometry(Element& e) const {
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

void Impl::chooseFrame() {
    Vec3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
    for (const Object& o : scene.objects)
        for (const Vec3& p : o.positions) {
            lo = vmin(lo, p);
            hi = vmax(hi, p);
        }
    for (const Light& l : scene.lights) {
        lo = vmin(lo, l.position);
        hi = vmax(hi, l.position);
    }
    const double diagonal = lo.x <= hi.x ? length(hi - lo) : 0.0;
    worldOrigin = lo.x <= hi.x ? lo : Vec3{};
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

uint32_t Impl::addGlossySlot(uint32_t element, uint32_t frameHint) {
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

void Impl::buildElements() {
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
    Vec3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
    for (uint32_t r : roots) {
        totalArea += elements[r].area;
        for (int k = 0; k < elements[r].count; ++k) {
            lo = vmin(lo, elements[r].corners[size_t(k)]);
            hi = vmax(hi, elements[r].corners[size_t(k)]);
        }
    }
    for (const Light& l : lights) {
        lo = vmin(lo, l.position);
        hi = vmax(hi, l.position);
    }
    sceneDiagonal = roots.empty() && scene.lights.empty() ? 1.0 : length(hi - lo);
    if (!(sceneDiagonal > 0)) sceneDiagonal = 1;
    minElementArea = totalArea * options.minElementAreaFraction;
}

bool Impl::canSubdivide(NodeRef r) const {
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

void Impl::subdivideElement(uint32_t index) {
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

double Impl::radiusOf(NodeRef r) const {
    switch (refKind(r)) {
        case NodeKind::Element: return elements[refIndex(r)].radius;
        case NodeKind::Cluster: return clusters[refIndex(r)].radius;
        case NodeKind::Light: return 0;
    }
    return 0;
}

Vec3 Impl::centerOf(NodeRef r) const {
    switch (refKind(r)) {
        case NodeKind::Element: return elements[refIndex(r)].center;
        case NodeKind::Cluster: return clusters[refIndex(r)].center;
        case NodeKind::Light: return lights[refIndex(r)].position;
    }
    return {};
}

double Impl::areaOf(NodeRef r) const {
    switch (refKind(r)) {
        case NodeKind::Element: return elements[refIndex(r)].area;
        case NodeKind::Cluster: return clusters[refIndex(r)].area;
        case NodeKind::Light: return 0;
    }
    return 0;
}

namespace {

/// Guide table (cutpoint method): bucket b of [0, total) starts at the first root whose
/// prefix interval reaches b·total/G. A lookup then walks a few entries instead of a binary
/// search over the whole cluster (sampledRoot was 12% of a `cubes` solve).
void buildGuide(const std::vector<double>& prefix, std::vector<uint32_t>& guide) {
    const size_t count = prefix.empty() ? 0 : prefix.size() - 1;
    guide.assign(count + 1, 0);
    const double total = prefix.empty() ? 0 : prefix.back();
    if (count == 0 || !(total > 0)) return;
    size_t k = 0;
    for (size_t b = 0; b <= count; ++b) {
        const double t = total * double(b) / double(count);
        while (k + 1 < count && prefix[k + 1] <= t) ++k;
        guide[b] = uint32_t(k);
    }
}

}  // namespace

void Impl::buildRootGuide() {
    buildGuide(rootAreaPrefix, rootGuide);
    buildAxisTables(rootAxisArea, false);
}

void Impl::updateRootPower() {
    rootPowerPrefix.assign(rootOrder.size() + 1, 0.0);
    for (size_t i = 0; i < rootOrder.size(); ++i) {
        const Element& e = elements[rootOrder[i]];
        rootPowerPrefix[i + 1] = rootPowerPrefix[i] + e.area * std::max(0.0, e.radiosity.sum());
    }
    buildGuide(rootPowerPrefix, rootPowerGuide);
    if (!clusters.empty()) buildAxisTables(rootAxisPower, true);
}

void Impl::buildAxisTables(AxisTables& tables, bool byPower) {
    for (int t = 0; t < 6; ++t) {
        const int axis = t / 2;
        const double sign = t % 2 ? -1.0 : 1.0;
        std::vector<double>& prefix = tables.prefix[size_t(t)];
        prefix.assign(rootOrder.size() + 1, 0.0);
        for (size_t i = 0; i < rootOrder.size(); ++i) {
            const Element& e = elements[rootOrder[i]];
            const double w = e.area * (byPower ? std::max(0.0, e.radiosity.sum()) : 1.0);
            prefix[i + 1] = prefix[i] + w * std::max(0.0, sign * e.normal[axis]);
        }
        buildGuide(prefix, tables.guide[size_t(t)]);
    }
}

bool Impl::radiates(NodeRef r) const {
    if (refKind(r) != NodeKind::Cluster) return true;
    const Cluster& c = clusters[refIndex(r)];
    return !rootPowerPrefix.empty() && rootPowerPrefix[c.rootEnd] > rootPowerPrefix[c.rootBegin];
}

uint32_t Impl::sampledRoot(NodeRef r, double u) const { return sampledRootIn(rootAreaPrefix, rootGuide, r, u); }

uint32_t Impl::sampledRootByPower(NodeRef r, double u) const { return sampledRootIn(rootPowerPrefix, rootPowerGuide, r, u); }

uint32_t Impl::sampledRootIn(const std::vector<double>& prefix, const std::vector<uint32_t>& guide, NodeRef r, double u) const {
    const Cluster& c = clusters[refIndex(r)];
    const double a0 = prefix[c.rootBegin], a1 = prefix[c.rootEnd];
    const double target = a0 + u * (a1 - a0);
    // The first root k with prefix[k+1] > target (as upper_bound would find), clamped to the
    // cluster's range. The guide's entries narrow the range when they are consistent with
    // the target (rounding can make them not: then the whole cluster is searched).
    const size_t count = rootOrder.size();
    const double total = prefix[count];
    // The answer lies between the guide's entries for the target's bucket and the next
    // one, searched by bisection: a walk could cross long runs of zero-weight roots (the
    // faces a signed-axis table gives no weight).
    size_t lo = c.rootBegin, hi = c.rootEnd - 1;
    if (total > 0) {
        const size_t b = size_t(std::clamp(std::floor(target / total * double(count)), 0.0, double(count)));
        const size_t g0 = guide[b], g1 = guide[std::min(b + 1, count)];
        if (g0 > lo && g0 <= hi && prefix[g0] <= target) lo = g0;
        if (g1 >= lo && g1 < hi && prefix[g1 + 1] > target) hi = g1;
    }
    const auto first = prefix.begin() + std::ptrdiff_t(lo) + 1, last = prefix.begin() + std::ptrdiff_t(hi) + 1;
    const size_t k = size_t(std::upper_bound(first, last, target) - prefix.begin()) - 1;
    return rootOrder[std::min(std::max(k, lo), hi)];
}

SurfaceSample Impl::sampleElement(uint32_t index, double u1, double u2, double u3) const {
    const Element& e = elements[index];
    if (e.fineBegin == kNone) return {pointOn(e.corners, e.count, u1, u2), e.normal, kNone};
    // Area-weighted over the finest descendants: the element measures the surface the
    // finest mesh would, not the flat face between its corners (which lies inside it).
    const FineSurface& fs = fineSurfaces[e.object];
    const double a0 = fs.areaPrefix[e.fineBegin], a1 = fs.areaPrefix[e.fineEnd];
    const double target = a0 + u3 * (a1 - a0);
    auto it = std::upper_bound(fs.areaPrefix.begin() + e.fineBegin + 1, fs.areaPrefix.begin() + e.fineEnd + 1, target);
    uint32_t k = uint32_t(it - fs.areaPrefix.begin()) - 1;
    k = std::min(std::max(k, e.fineBegin), e.fineEnd - 1);
    // On the two triangles the visibility scene holds (v0 v1 v2, v0 v2 v3), not on the
    // bilinear patch, so that a point's own surface cannot shadow it.
    const FineFace f = fineFace(e.object, k, e.back);
    const auto& p = f.corners;
    std::array<Vec3, 4> tri = p;
    if (f.count == 4) {
        const double t1 = length(cross(p[1] - p[0], p[2] - p[0])), t2 = length(cross(p[2] - p[0], p[3] - p[0]));
        const double share = t1 + t2 > 0 ? t1 / (t1 + t2) : 0.5;
        if (u1 < share) {
            u1 = u1 / share;
        } else {
            u1 = share < 1 ? (u1 - share) / (1 - share) : 0.0;
            tri = {p[0], p[2], p[3], p[3]};
        }
        u1 = std::min(u1, 1.0);
    }
    return {pointOn(tri, 3, u1, u2), f.normal, k};
}

Vec3 Impl::samplePoint(NodeRef r, double u1, double u2, double u3) const {
    if (refKind(r) == NodeKind::Light) return lights[refIndex(r)].position;
    if (refKind(r) == NodeKind::Cluster) {
        // An area-weighted point on the surfaces inside the cluster: u3 chooses the root, and
        // its place within the root's share of the area the point's finest face.
        const Cluster& c = clusters[refIndex(r)];
        const double target = rootAreaPrefix[c.rootBegin] + u3 * (rootAreaPrefix[c.rootEnd] - rootAreaPrefix[c.rootBegin]);
        auto it = std::upper_bound(rootAreaPrefix.begin() + c.rootBegin + 1, rootAreaPrefix.begin() + c.rootEnd + 1, target);
        const size_t k = std::min<size_t>(std::max<size_t>(size_t(it - rootAreaPrefix.begin()) - 1, c.rootBegin), c.rootEnd - 1);
        const double w = rootAreaPrefix[k + 1] - rootAreaPrefix[k];
        const double v = w > 0 ? std::clamp((target - rootAreaPrefix[k]) / w, 0.0, 1.0) : 0.0;
        return sampleElement(rootOrder[k], u1, u2, v).point;
    }
    return sampleElement(refIndex(r), u1, u2, u3).point;
}

void Impl::buildClusters() {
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
    Vec3 sceneLo{1e300, 1e300, 1e300}, sceneHi{-1e300, -1e300, -1e300};
    for (uint32_t r : roots) {
        sceneLo = vmin(sceneLo, elements[r].center);
        sceneHi = vmax(sceneHi, elements[r].center);
    }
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
        Vec3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
        std::array<int64_t, 3> klo{INT64_MAX, INT64_MAX, INT64_MAX}, khi{INT64_MIN, INT64_MIN, INT64_MIN};
        for (uint32_t i = t.begin; i < t.end; ++i) {
            const Element& e = elements[rootOrder[i]];
            for (int k = 0; k < e.count; ++k) {
                lo = vmin(lo, e.corners[size_t(k)]);
                hi = vmax(hi, e.corners[size_t(k)]);
            }
            for (size_t a = 0; a < 3; ++a) {
                klo[a] = std::min(klo[a], key[rootOrder[i]][a]);
                khi[a] = std::max(khi[a], key[rootOrder[i]][a]);
            }
        }
        c.lo = lo;
        c.hi = hi;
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

void Impl::collectLeaves() {
    leaves.clear();
    for (uint32_t i = 0; i < elements.size(); ++i)
        if (elements[i].childCount == 0) leaves.push_back(i);
}

}  // namespace dirclust::detail
