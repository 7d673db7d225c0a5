#include "dirclust/scene.h"

#include <cmath>

namespace dirclust {

size_t Scene::faceCount() const {
    size_t n = 0;
    for (const Object& o : objects) n += o.faces.size();
    return n;
}

size_t Scene::polygonCount() const {
    size_t n = 0;
    for (const Object& o : objects) n += o.polygonCount;
    return n;
}

static Vec3 faceAreaVector(const Object& object, const Face& face) {
    const Vec3& p0 = object.positions[face.v[0]];
    const Vec3& p1 = object.positions[face.v[1]];
    const Vec3& p2 = object.positions[face.v[2]];
    Vec3 a = cross(p1 - p0, p2 - p0) * 0.5;
    if (face.count == 4) a += cross(p2 - p0, object.positions[face.v[3]] - p0) * 0.5;
    return a;
}

Bounds3 sceneBounds(const Scene& scene) {
    Bounds3 b;
    for (const Object& o : scene.objects)
        for (const Vec3& p : o.positions) b.extend(p);
    for (const Light& l : scene.lights) b.extend(l.position);
    return b;
}

double faceArea(const Object& object, const Face& face) {
    return length(faceAreaVector(object, face));
}

Vec3 faceNormal(const Object& object, const Face& face) {
    return normalize(faceAreaVector(object, face));
}

Vec3 faceCentroid(const Object& object, const Face& face) {
    Vec3 c;
    for (int i = 0; i < face.count; ++i) c += object.positions[face.v[i]];
    return c / double(face.count);
}

uint32_t appendPolygon(Object& object, const std::vector<uint32_t>& idx, uint32_t polygon,
                       const std::vector<uint32_t>* uvIdx) {
    uint32_t skipped = 0;
    // A face is degenerate when its area is negligible against its squared extent: such
    // faces carry no energy and only make the element tree ill-conditioned.
    auto degenerate = [&](const Face& f) {
        double extent2 = 0;
        for (int i = 0; i < f.count; ++i)
            for (int j = i + 1; j < f.count; ++j)
                extent2 = std::max(extent2, lengthSquared(object.positions[f.v[i]] -
                                                          object.positions[f.v[j]]));
        const double area = faceArea(object, f);
        return !(extent2 > 0) || !(area > 1e-12 * extent2);
    };
    // Corner k of a face refers to corner cornerOf[k] of the polygon; copy its UV index.
    auto push = [&](Face f, std::array<size_t, 4> cornerOf) {
        f.polygon = polygon;
        if (uvIdx)
            for (int k = 0; k < f.count; ++k) f.uv[k] = (*uvIdx)[cornerOf[k]];
        if (degenerate(f)) ++skipped;
        else object.faces.push_back(f);
    };
    if (idx.size() == 3) {
        Face f; f.count = 3; f.v = {idx[0], idx[1], idx[2], 0};
        push(f, {0, 1, 2, 0});
    } else if (idx.size() == 4) {
        Face f; f.count = 4; f.v = {idx[0], idx[1], idx[2], idx[3]};
        // Keep a quad whole when it is planar and convex enough for bilinear subdivision.
        const Vec3 n = faceNormal(object, f);
        bool ok = length(n) > 0;
        for (int i = 0; ok && i < 4; ++i) {
            const Vec3& a = object.positions[idx[i]];
            const Vec3& b = object.positions[idx[(i + 1) % 4]];
            const Vec3& c = object.positions[idx[(i + 2) % 4]];
            ok = dot(cross(b - a, c - b), n) > 0;
        }
        if (ok) {
            double size = std::sqrt(faceArea(object, f));
            for (int i = 0; ok && i < 4; ++i)
                ok = std::abs(dot(object.positions[idx[i]] - object.positions[idx[0]], n)) <
                     1e-3 * size;
        }
        if (ok) push(f, {0, 1, 2, 3});
        else {
            Face a; a.count = 3; a.v = {idx[0], idx[1], idx[2], 0};
            Face b; b.count = 3; b.v = {idx[0], idx[2], idx[3], 0};
            push(a, {0, 1, 2, 0});
            push(b, {0, 2, 3, 0});
        }
    } else {
        for (size_t i = 1; i + 1 < idx.size(); ++i) {
            Face f; f.count = 3; f.v = {idx[0], idx[i], idx[i + 1], 0};
            push(f, {0, i, i + 1, 0});
        }
    }
    return skipped;
}

}  // namespace dirclust
