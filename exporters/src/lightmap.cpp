// Lightmap UVs (input, or generated charts packed per object: charts.h), baking and writing.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <functional>
#include <cmath>
#include <exception>
#include <map>
#include <numeric>
#include <optional>
#include <set>
#include <tuple>

#include "dirclust/error.h"
#include "dirclust/io/charts.h"
#include "dirclust/io/lightmap.h"
#include "dirclust/io/output_stage.h"
#include "lightmap_internal.h"

namespace dirclust::io {

namespace {

constexpr int kMaxAtlas = 16384;

struct Tri2 {
    Vec2 p[3];
};

bool barycentric(const Tri2& t, const Vec2& q, double* l) {
    const double x0 = t.p[0].u, y0 = t.p[0].v;
    const double d = (t.p[1].u - x0) * (t.p[2].v - y0) - (t.p[2].u - x0) * (t.p[1].v - y0);
    if (!(std::abs(d) > 0)) return false;
    l[1] = ((q.u - x0) * (t.p[2].v - y0) - (t.p[2].u - x0) * (q.v - y0)) / d;
    l[2] = ((t.p[1].u - x0) * (q.v - y0) - (q.u - x0) * (t.p[1].v - y0)) / d;
    l[0] = 1 - l[1] - l[2];
    return true;
}

// Closest point of a 2D triangle to q, as barycentrics; returns the distance.
double closestOnTriangle(const Tri2& t, const Vec2& q, double* l) {
    if (barycentric(t, q, l) && l[0] >= 0 && l[1] >= 0 && l[2] >= 0) return 0;
    double best = 1e300;
    for (int k = 0; k < 3; ++k) {
        const Vec2 a = t.p[k], b = t.p[(k + 1) % 3];
        const double ex = b.u - a.u, ey = b.v - a.v;
        const double len2 = ex * ex + ey * ey;
        double s = len2 > 0 ? ((q.u - a.u) * ex + (q.v - a.v) * ey) / len2 : 0;
        s = std::clamp(s, 0.0, 1.0);
        const double dx = a.u + s * ex - q.u, dy = a.v + s * ey - q.v;
        const double d = std::sqrt(dx * dx + dy * dy);
        if (d < best) {
            best = d;
            l[0] = l[1] = l[2] = 0;
            l[k] = 1 - s;
            l[(k + 1) % 3] = s;
        }
    }
    return best;
}

// Area of the unit texel square [x,x+1]×[y,y+1] inside triangle t (Sutherland–Hodgman).
// Fixed-size buffers: called for every texel near a triangle, so no heap allocation. Each
// clip emits at most two vertices per input vertex (a sign change plus the vertex), so the
// square's 4 corners grow to at most 32 after the three edges, whatever the rounding.
double coverage(const Tri2& t, int x, int y) {
    struct Pt {  // no default member initialisers: the buffers stay uninitialised
        double u, v;
    };
    const Pt corners[4] = {{double(x), double(y)}, {x + 1.0, double(y)}, {x + 1.0, y + 1.0}, {double(x), y + 1.0}};
    const double orient = (t.p[1].u - t.p[0].u) * (t.p[2].v - t.p[0].v) - (t.p[2].u - t.p[0].u) * (t.p[1].v - t.p[0].v);
    const double sign = orient > 0 ? 1.0 : -1.0;
    // Whole square inside (every corner on the inner side of every edge, by the test the
    // clipping uses): clipping would keep the four corners, whose shoelace area is exactly
    // 1 (integer coordinates), so return that without clipping.
    bool inside = true;
    for (int k = 0; k < 3 && inside; ++k) {
        const Vec2 a = t.p[k], b = t.p[(k + 1) % 3];
        for (int i = 0; i < 4 && inside; ++i)
            inside = sign * ((b.u - a.u) * (corners[i].v - a.v) - (b.v - a.v) * (corners[i].u - a.u)) >= 0;
    }
    if (inside) return 1.0;
    constexpr size_t kCap = 32;
    Pt bufA[kCap], bufB[kCap];
    Pt* poly = bufA;
    Pt* next = bufB;
    size_t n = 4;
    for (int i = 0; i < 4; ++i) poly[i] = corners[i];
    for (int k = 0; k < 3 && n > 0; ++k) {
        const Vec2 a = t.p[k], b = t.p[(k + 1) % 3];
        auto side = [&](const Pt& q) { return sign * ((b.u - a.u) * (q.v - a.v) - (b.v - a.v) * (q.u - a.u)); };
        size_t m = 0;
        for (size_t i = 0; i < n; ++i) {
            const Pt p = poly[i], q = poly[(i + 1) % n];
            const double sp = side(p), sq = side(q);
            if (sp >= 0) next[m++] = p;
            if ((sp >= 0) != (sq >= 0)) {
                const double r = sp / (sp - sq);
                next[m++] = {p.u + r * (q.u - p.u), p.v + r * (q.v - p.v)};
            }
        }
        std::swap(poly, next);
        n = m;
    }
    double area = 0;
    for (size_t i = 0; i < n; ++i) {
        const Pt p = poly[i], q = poly[(i + 1) % n];
        area += p.u * q.v - q.u * p.v;
    }
    return 0.5 * std::abs(area);
}

// Why an object's own UVs cannot serve as a lightmap layout, or "" when they can: they
// must lie in [0,1]², cover some area, and not overlap. Overlap is measured on a grid of
// kGrid² cells: a cell centre inside more than one UV triangle (a shared edge or corner
// counts once: the test is strict inside an inset of 1e-6) is overlapped; more than 0.5% of
// the covered cells (authored UVs that touch along seams give none) means the UVs overlap.
std::string inputUvProblem(const Scene& scene, const Object& obj) {
    constexpr int kGrid = 512;
    std::vector<uint8_t> hits(size_t(kGrid) * kGrid, 0);
    size_t covered = 0, overlapped = 0;
    // Indices first, all of them: a bad one is an error whatever else the UVs are.
    for (size_t f = 0; f < obj.faces.size(); ++f)
        for (int k = 0; k < obj.faces[f].count; ++k)
            if (obj.faces[f].uv[k] >= obj.uvs.size())
                throw Error(scene.path + ": object " + obj.name + " face " + std::to_string(f) + " uses UV index " +
                            std::to_string(obj.faces[f].uv[k]) + " of " + std::to_string(obj.uvs.size()));
    for (size_t f = 0; f < obj.faces.size(); ++f) {
        const Face& face = obj.faces[f];
        for (int k = 0; k < face.count; ++k) {
            const Vec2 t = obj.uvs[face.uv[k]];
            if (!(t.u >= 0 && t.u <= 1 && t.v >= 0 && t.v <= 1))
                return "face " + std::to_string(f) + " has UV (" + std::to_string(t.u) + ", " +
                       std::to_string(t.v) + ") outside [0,1]";
        }
        for (int k = 1; k + 1 < face.count; ++k) {
            Tri2 t;
            const int idx[3] = {0, k, k + 1};
            for (int j = 0; j < 3; ++j) {
                const Vec2 uv = obj.uvs[face.uv[idx[j]]];
                t.p[j] = {uv.u * kGrid, uv.v * kGrid};
            }
            double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
            for (const Vec2& q : t.p) {
                x0 = std::min(x0, q.u); x1 = std::max(x1, q.u);
                y0 = std::min(y0, q.v); y1 = std::max(y1, q.v);
            }
            for (int y = std::max(0, int(y0)); y <= std::min(kGrid - 1, int(y1)); ++y)
                for (int x = std::max(0, int(x0)); x <= std::min(kGrid - 1, int(x1)); ++x) {
                    double l[3];
                    if (!barycentric(t, {x + 0.5, y + 0.5}, l)) continue;
                    if (!(l[0] > 1e-6 && l[1] > 1e-6 && l[2] > 1e-6)) continue;
                    uint8_t& h = hits[size_t(y) * kGrid + size_t(x)];
                    if (h == 0) ++covered;
                    else if (h == 1) ++overlapped;
                    h = uint8_t(std::min(2, h + 1));
                }
        }
    }
    if (covered == 0) return "they cover no area";
    if (double(overlapped) > 0.005 * double(covered))
        return "they overlap on " + std::to_string(int(std::lround(100.0 * double(overlapped) / double(covered)))) +
               "% of the area they cover";
    return {};
}

std::string lower(std::string s) {
    for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

}  // namespace

void LightmapOptions::validate() const {
    auto bad = [](const std::string& field, const std::string& value, const std::string& why) {
        throw Error("lightmap options: " + field + " = " + value + " " + why);
    };
    if (!(texelsPerUnit >= 0) || !std::isfinite(texelsPerUnit))
        bad("texels_per_unit", std::to_string(texelsPerUnit), "must be a finite number >= 0");
    if (maxSize < 8 || maxSize > kMaxAtlas)
        bad("lightmap_size", std::to_string(maxSize), "is outside 8..16384");
    if (padding < 1 || padding > 64) bad("padding", std::to_string(padding), "is outside 1..64");
    if (dilation < 0 || dilation > 256)
        bad("dilation", std::to_string(dilation), "is outside 0..256");
    if (colorSpace.empty()) bad("color_space", "\"\"", "is empty");
    if (atlasSize < 64 || atlasSize > kMaxAtlas || (atlasSize & (atlasSize - 1)) != 0)
        bad("atlas_size", std::to_string(atlasSize), "is not a power of two in 64..16384");
    if (!(targetTexels >= 1000) || !std::isfinite(targetTexels))
        bad("target_texels", std::to_string(targetTexels), "must be a finite number >= 1000");
}

LightmapUvs lightmapUvs(const Scene& scene, uint32_t object, const LightmapOptions& options) {
    options.validate();
    std::optional<LightmapUvs> uvs = detail::lightmapUvsFitting(scene, object, options, options.texelsPerUnit, 0);
    return std::move(*uvs);
}

namespace detail {

std::optional<LightmapUvs> lightmapUvsFitting(const Scene& scene, uint32_t object,
                                              const LightmapOptions& options, double texelsPerUnit,
                                              int maxSide) {
    const Object& obj = scene.objects.at(object);
    const bool bounded = maxSide > 0;
    LightmapUvs out;
    out.faceUv.resize(obj.faces.size());
    const std::string unusable = obj.uvs.empty() ? std::string() : inputUvProblem(scene, obj);
    if (!unusable.empty())
        out.warning = "object '" + obj.name + "': its UVs are not used for the lightmap (" + unusable +
                      "); charts are generated";
    if (!obj.uvs.empty() && unusable.empty()) {
        out.fromInput = true;
        double area3 = 0, areaUv = 0;
        for (size_t f = 0; f < obj.faces.size(); ++f) {
            const Face& face = obj.faces[f];
            for (int k = 0; k < face.count; ++k) out.faceUv[f][k] = obj.uvs[face.uv[k]];  // indices checked above
            area3 += faceArea(obj, face);
            const auto& t = out.faceUv[f];
            for (int k = 1; k + 1 < face.count; ++k)
                areaUv += 0.5 * std::abs((t[k].u - t[0].u) * (t[k + 1].v - t[0].v) -
                                         (t[k + 1].u - t[0].u) * (t[k].v - t[0].v));
        }
        int size = options.maxSize;
        if (texelsPerUnit > 0 && areaUv > 0) {
            const double s = std::ceil(texelsPerUnit * std::sqrt(area3 / areaUv));
            if (bounded && s > maxSide) return std::nullopt;
            if (s > kMaxAtlas)
                throw Error("lightmap of " + obj.name + ": " + std::to_string(s) +
                            " texels wide at texels_per_unit " +
                            std::to_string(texelsPerUnit) + " exceeds 16384");
            size = std::max(8, int(s));
        }
        out.width = out.height = size;
        out.charts = 1;
        return out;
    }

    const std::vector<Chart> charts = segmentCharts(obj);
    out.charts = int(charts.size());
    if (charts.empty()) {
        out.width = out.height = 8;
        return out;
    }
    auto itemsAt = [&](double density) {
        std::vector<PackItem> items;
        items.reserve(charts.size());
        for (const Chart& c : charts) items.push_back(chartItem(c, density, options.padding));
        return items;
    };
    // The rectangle a packing covers, or false when some item found no place on page 0.
    auto covered = [](const std::vector<PackItem>& items, const std::vector<PackPlacement>& placed, int& w, int& h) {
        w = h = 0;
        for (size_t i = 0; i < items.size(); ++i) {
            if (placed[i].page != 0) return false;
            w = std::max(w, placed[i].x + (placed[i].rotated ? items[i].h : items[i].w));
            h = std::max(h, placed[i].y + (placed[i].rotated ? items[i].w : items[i].h));
        }
        return true;
    };
    double s = texelsPerUnit;
    int width = 0, height = 0;
    std::vector<PackPlacement> placement;
    if (s > 0) {
        // At a given density: the smallest rectangle among skyline packings into a few
        // widths around the square root of the charts' texels (rotations allowed).
        const std::vector<PackItem> items = itemsAt(s);
        double texels = 0;
        int narrowest = 1;
        for (const PackItem& i : items) {
            texels += double(i.w) * double(i.h);
            narrowest = std::max(narrowest, std::min(i.w, i.h));
        }
        const int limit = bounded ? std::min(maxSide, kMaxAtlas) : kMaxAtlas;
        double best = 1e300;
        for (double k : {1.0, 1.1, 1.25, 1.5, 2.0}) {
            const int w = std::min(limit, std::max(narrowest, int(std::ceil(std::sqrt(texels * k)))));
            const std::vector<PackPlacement> placed = packRects(items, w, limit, true);
            int pw = 0, ph = 0;
            if (!covered(items, placed, pw, ph)) continue;
            if (double(pw) * double(ph) < best) {
                best = double(pw) * double(ph);
                width = pw;
                height = ph;
                placement = placed;
            }
        }
        if (placement.empty()) {
            if (bounded) return std::nullopt;
            throw Error("lightmap of " + obj.name + ": its " + std::to_string(charts.size()) +
                        " charts do not fit 16384 x 16384 texels at texels_per_unit " + std::to_string(s) +
                        "; lower --texel-density");
        }
    } else {
        // Largest density whose packing fits maxSize × maxSize (bisection; whether the
        // packing fits is monotone enough in s for this to converge to a fitting density).
        const int m = options.maxSize;
        double widest = 0;
        for (const Chart& c : charts) widest = std::max(widest, std::max(c.umax - c.umin, c.vmax - c.vmin));
        double lo = 0, hi = (m - 1 - 2 * options.padding) / std::max(widest, 1e-300);
        if (!(hi > 0))
            throw Error("lightmap of " + obj.name + ": lightmap_size " + std::to_string(m) +
                        " leaves no room inside the padding");
        for (int it = 0; it < 40; ++it) {
            const double mid = 0.5 * (lo + hi);
            const std::vector<PackItem> items = itemsAt(mid);
            int pw = 0, ph = 0;
            (covered(items, packRects(items, m, m, true), pw, ph) ? lo : hi) = mid;
        }
        s = lo;
        const std::vector<PackItem> items = itemsAt(s);
        placement = packRects(items, m, m, true);
        if (!(s > 0) || !covered(items, placement, width, height))
            throw Error("lightmap of " + obj.name + ": " + std::to_string(charts.size()) +
                        " charts do not fit lightmap_size " + std::to_string(m) +
                        " with padding " + std::to_string(options.padding));
    }
    out.width = width;
    out.height = height;
    for (size_t ci = 0; ci < charts.size(); ++ci)
        for (uint32_t f : charts[ci].faces)
            for (int k = 0; k < obj.faces[f].count; ++k) {
                const Vec2 t = chartTexel(charts[ci], placement[ci], obj.positions[obj.faces[f].v[k]], s, options.padding);
                out.faceUv[f][k] = {t.u / width, 1.0 - t.v / height};
            }
    return out;
}

}  // namespace detail

std::vector<std::string> lightmapFileStems(const Scene& scene) {
    std::vector<std::string> stems;
    std::set<std::string> used;
    for (size_t i = 0; i < scene.objects.size(); ++i) {
        std::string s;
        for (char c : scene.objects[i].name) {
            const bool ok = std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' ||
                            (c == '.' && !s.empty());
            s.push_back(ok ? c : '_');
        }
        if (s.empty()) s = "object";
        if (used.count(lower(s))) s += "_" + std::to_string(i);
        while (used.count(lower(s))) s += "_";
        used.insert(lower(s));
        stems.push_back(s);
    }
    return stems;
}

ElementField makeIncidentSh1Field(const Scene& scene, const Solution& solution,
                                  const ReconstructOptions& options) {
    if (solution.incidentSh1.size() != solution.elements.size())
        throw Error("lightmaps: --directional sh1 needs the solver's incident SH per element "
                    "(the solution has " + std::to_string(solution.incidentSh1.size()) +
                    " entries for " + std::to_string(solution.elements.size()) + " elements)");
    std::vector<double> values;
    values.reserve(solution.elements.size() * 12);
    for (const auto& sh : solution.incidentSh1)
        for (const Rgb& c : sh) {
            values.push_back(c.r);
            values.push_back(c.g);
            values.push_back(c.b);
        }
    return ElementField(scene, solution, values, 12, false, options);
}

LightmapTexels lightmapTexels(const Scene& scene, uint32_t object, const LightmapOptions& options) {
    return lightmapTexels(scene, object, lightmapUvs(scene, object, options));
}

LightmapTexels lightmapTexels(const Scene& scene, uint32_t object, const LightmapUvs& uvs) {
    const Object& obj = scene.objects.at(object);
    LightmapTexels lm;
    lm.uvs = uvs;
    const int W = lm.uvs.width, H = lm.uvs.height;
    lm.width = W;
    lm.height = H;
    const size_t nt = size_t(W) * size_t(H);
    lm.face.assign(nt, LightmapTexels::kNoFace);
    lm.point.assign(nt, Vec3{});
    lm.area.assign(nt, 0.0f);
    lm.state.assign(nt, TexelState::Empty);

    // Sample point per texel: face and world point; inside samples (distance 0) win over
    // edge samples, nearer edge samples over farther ones.
    std::vector<double> distance(nt, 1e300);
    const double edgeReach = 0.5 * std::sqrt(2.0) + 1e-9;
    for (uint32_t f = 0; f < obj.faces.size(); ++f) {
        const Face& face = obj.faces[f];
        for (int k = 1; k + 1 < face.count; ++k) {
            const int idx[3] = {0, k, k + 1};
            Tri2 t;
            Vec3 p[3];
            for (int j = 0; j < 3; ++j) {
                const Vec2 uv = lm.uvs.faceUv[f][idx[j]];
                t.p[j] = {uv.u * W, (1.0 - uv.v) * H};
                p[j] = obj.positions[face.v[idx[j]]];
            }
            const double area2 = std::abs((t.p[1].u - t.p[0].u) * (t.p[2].v - t.p[0].v) -
                                          (t.p[2].u - t.p[0].u) * (t.p[1].v - t.p[0].v)) * 0.5;
            if (!(area2 > 0)) continue;
            const double area3 = 0.5 * length(cross(p[1] - p[0], p[2] - p[0]));
            const double perTexel = area3 / area2;
            double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
            for (const Vec2& q : t.p) {
                x0 = std::min(x0, q.u); x1 = std::max(x1, q.u);
                y0 = std::min(y0, q.v); y1 = std::max(y1, q.v);
            }
            const int ix0 = std::max(0, int(std::floor(x0 - 1))), ix1 = std::min(W - 1, int(std::ceil(x1 + 1)));
            const int iy0 = std::max(0, int(std::floor(y0 - 1))), iy1 = std::min(H - 1, int(std::ceil(y1 + 1)));
            // Edge lines with unit normals pointing inside: a texel centre that is not inside
            // (by the barycentric test closestOnTriangle starts with) and lies farther than
            // edgeReach outside one of these lines is farther than that from every point of
            // the triangle, so closestOnTriangle would reject it too: it is skipped without
            // the edge distances (the margin covers rounding).
            const double orient = (t.p[1].u - t.p[0].u) * (t.p[2].v - t.p[0].v) -
                                  (t.p[2].u - t.p[0].u) * (t.p[1].v - t.p[0].v);
            double nu[3], nv[3], off[3];
            for (int k = 0; k < 3; ++k) {
                const Vec2 a = t.p[k], b = t.p[(k + 1) % 3];
                const double ex = b.u - a.u, ey = b.v - a.v;
                const double len = std::sqrt(ex * ex + ey * ey);
                const double sgn = orient > 0 ? 1.0 : -1.0;
                nu[k] = len > 0 ? -sgn * ey / len : 0;
                nv[k] = len > 0 ? sgn * ex / len : 0;
                off[k] = nu[k] * a.u + nv[k] * a.v;
            }
            const double rejectBeyond = edgeReach + 1e-6;
            for (int y = iy0; y <= iy1; ++y)
                for (int x = ix0; x <= ix1; ++x) {
                    const size_t i = size_t(y) * size_t(W) + size_t(x);
                    const Vec2 c{x + 0.5, y + 0.5};
                    double l[3];
                    double d = 0;
                    if (!(barycentric(t, c, l) && l[0] >= 0 && l[1] >= 0 && l[2] >= 0)) {
                        if (nu[0] * c.u + nv[0] * c.v - off[0] < -rejectBeyond ||
                            nu[1] * c.u + nv[1] * c.v - off[1] < -rejectBeyond ||
                            nu[2] * c.u + nv[2] * c.v - off[2] < -rejectBeyond)
                            continue;
                        d = closestOnTriangle(t, c, l);
                        if (d > edgeReach) continue;
                    }
                    lm.area[i] += float(coverage(t, x, y) * perTexel);
                    if (d >= distance[i]) continue;
                    lm.face[i] = f;
                    lm.point[i] = p[0] * l[0] + p[1] * l[1] + p[2] * l[2];
                    distance[i] = d;
                    lm.state[i] = d == 0 ? TexelState::Covered : TexelState::Edge;
                }
        }
    }
    return lm;
}

Lightmap bakeLightmap(const Scene& scene, const RadiosityField& field,
                      const ElementField* sh1Field, uint32_t object,
                      const LightmapOptions& options, const FinalGather* gather, double gatherTexels,
                      const LightmapUvs* uvs) {
    const Object& obj = scene.objects.at(object);
    LightmapTexels texels = uvs ? lightmapTexels(scene, object, *uvs) : lightmapTexels(scene, object, options);
    Lightmap lm;
    const int W = texels.width, H = texels.height;
    lm.width = W;
    lm.height = H;
    const size_t nt = size_t(W) * size_t(H);
    lm.radiance.assign(nt * 3, 0.0f);
    if (sh1Field) lm.sh1.assign(nt * 12, 0.0f);
    lm.texelArea = std::move(texels.area);
    lm.state = std::move(texels.state);
    lm.uvs = std::move(texels.uvs);
    // Each texel's share of a full gather's budget: all of it unless the object has more
    // texels than gatherTexels, then in proportion, down to kLeastShare (a few shadow rays
    // and one indirect ray: such texels are far smaller than the leaves whose light they show).
    double share = 1;
    if (gather && gatherTexels > 0) {
        size_t sampled = 0;
        for (uint32_t f : texels.face) sampled += f != LightmapTexels::kNoFace ? 1 : 0;
        constexpr double kLeastShare = 1.0 / 64;
        if (double(sampled) > gatherTexels) share = std::max(kLeastShare, gatherTexels / double(sampled));
    }

    tbb::parallel_for(tbb::blocked_range<int>(0, H), [&](const tbb::blocked_range<int>& rows) {
        for (int y = rows.begin(); y < rows.end(); ++y)
            for (int x = 0; x < W; ++x) {
                const size_t i = size_t(y) * size_t(W) + size_t(x);
                const uint32_t face = texels.face[i];
                if (face == LightmapTexels::kNoFace) continue;
                const Vec3& point = texels.point[i];
                const Vec2 param = rootParamFromWorld(obj, obj.faces[face], point);
                ElementLocation loc;
                if (!field.field().locate(object, face, param, loc)) continue;
                const Rgb b =
                    (gather ? gather->radiosity(GatherPoint{loc.element, loc.local, point},
                                                gather->pointKey(FinalGather::kTexels, object, i), share)
                            : field.radiosityAtElement(loc.element, loc.local)) *
                    kInvPi;
                lm.radiance[i * 3 + 0] = float(b.r);
                lm.radiance[i * 3 + 1] = float(b.g);
                lm.radiance[i * 3 + 2] = float(b.b);
                if (sh1Field) {
                    double sh[12];
                    sh1Field->evaluate(loc.element, loc.local, sh);
                    for (int c = 0; c < 12; ++c) lm.sh1[i * 12 + size_t(c)] = float(sh[c]);
                }
            }
    });

    // Dilation: each round fills empty texels next to filled ones with their mean.
    const size_t shn = sh1Field ? 12 : 0;
    for (int round = 0; round < options.dilation; ++round) {
        std::vector<size_t> fill;
        std::vector<float> values;
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) {
                const size_t i = size_t(y) * size_t(W) + size_t(x);
                if (lm.state[i] != TexelState::Empty) continue;
                float acc[15] = {0};
                int n = 0;
                for (int dy = -1; dy <= 1; ++dy)
                    for (int dx = -1; dx <= 1; ++dx) {
                        const int xx = x + dx, yy = y + dy;
                        if ((dx == 0 && dy == 0) || xx < 0 || yy < 0 || xx >= W || yy >= H) continue;
                        const size_t j = size_t(yy) * size_t(W) + size_t(xx);
                        if (lm.state[j] == TexelState::Empty) continue;
                        for (int c = 0; c < 3; ++c) acc[c] += lm.radiance[j * 3 + size_t(c)];
                        for (size_t c = 0; c < shn; ++c) acc[3 + c] += lm.sh1[j * 12 + c];
                        ++n;
                    }
                if (n == 0) continue;
                fill.push_back(i);
                for (size_t c = 0; c < 3 + shn; ++c) values.push_back(acc[c] / float(n));
            }
        if (fill.empty()) break;
        for (size_t k = 0; k < fill.size(); ++k) {
            const size_t i = fill[k];
            const float* v = &values[k * (3 + shn)];
            for (int c = 0; c < 3; ++c) lm.radiance[i * 3 + size_t(c)] = v[c];
            for (size_t c = 0; c < shn; ++c) lm.sh1[i * 12 + c] = v[3 + c];
            lm.state[i] = TexelState::Dilated;
        }
    }
    return lm;
}

namespace detail {

std::vector<std::string> writeLightmapFiles(const OutputStage& stage, const Lightmap& lm, bool sh1,
                                            const LightmapColor& color, const std::string& stem,
                                            const LightmapOptions& options) {
    std::vector<std::string> written;
    const size_t nt = size_t(lm.width) * size_t(lm.height);
    std::vector<ExrChannel> channels;
    const char* names[3] = {"R", "G", "B"};
    {
        std::vector<float> rgb = lm.radiance;
        color.toOutput(rgb.data(), nt);
        for (int c = 0; c < 3; ++c) {
            ExrChannel ch{names[c], std::vector<float>(nt)};
            for (size_t i = 0; i < nt; ++i) ch.values[i] = rgb[i * 3 + size_t(c)];
            channels.push_back(std::move(ch));
        }
    }
    if (sh1) {
        const char* layers[4] = {"sh.Y00", "sh.Y1m1", "sh.Y10", "sh.Y11"};
        std::vector<float> coeff(nt * 3);
        for (int k = 0; k < 4; ++k) {
            for (size_t i = 0; i < nt; ++i)
                for (int c = 0; c < 3; ++c) coeff[i * 3 + size_t(c)] = lm.sh1[i * 12 + size_t(k * 3 + c)];
            color.toOutput(coeff.data(), nt);
            for (int c = 0; c < 3; ++c) {
                ExrChannel ch{std::string(layers[k]) + "." + names[c], std::vector<float>(nt)};
                for (size_t i = 0; i < nt; ++i) ch.values[i] = coeff[i * 3 + size_t(c)];
                channels.push_back(std::move(ch));
            }
        }
    }
    const std::string rel = "lightmaps/" + stem + ".exr";
    writeExrChannels(stage.path(rel), lm.width, lm.height, channels, options.halfFloat,
                     color.chromaticities());
    written.push_back(rel);
    channels.clear();
    if (options.preview) {
        std::vector<uint8_t> png(nt * 3);
        color.toDisplay8(lm.radiance.data(), nt, png.data());
        const std::string prel = "lightmaps/" + stem + ".png";
        writePngRgb8(stage.path(prel), lm.width, lm.height, png);
        written.push_back(prel);
    }
    return written;
}

void forEachInOrder(size_t begin, size_t end, const std::function<void(size_t)>& job) {
    std::vector<std::exception_ptr> errors(end - begin);
    std::atomic<size_t> firstError{end};
    tbb::parallel_for(tbb::blocked_range<size_t>(begin, end, 1), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t k = r.begin(); k < r.end(); ++k) {
            if (k > firstError.load()) continue;
            try {
                tbb::this_task_arena::isolate([&] { job(k); });
            } catch (...) {
                errors[k - begin] = std::current_exception();
                size_t current = firstError.load();
                while (k < current && !firstError.compare_exchange_weak(current, k)) {
                }
            }
        }
    });
    if (firstError.load() < end) std::rethrow_exception(errors[firstError.load() - begin]);
}

std::vector<double> gatherTexelBudgets(const Scene& scene, const FinalGather* gather) {
    // The final gather's budget: full gathers for about kGatherTexels texels in the scene,
    // shared by the objects in proportion to their area (a scene of many small objects, each
    // with a lightmap of lightmap_size², would otherwise gather ~70 rays for each of tens of
    // millions of texels).
    constexpr double kGatherTexels = 4e6;
    std::vector<double> budget(scene.objects.size(), 0);
    if (!gather) return budget;
    double totalArea = 0;
    for (uint32_t o = 0; o < scene.objects.size(); ++o) {
        for (const Face& f : scene.objects[o].faces) budget[o] += faceArea(scene.objects[o], f);
        totalArea += budget[o];
    }
    for (double& b : budget) b = totalArea > 0 ? kGatherTexels * b / totalArea : 0;
    return budget;
}

size_t sampledTexels(const Lightmap& lm) {
    size_t n = 0;
    for (TexelState t : lm.state) n += t == TexelState::Covered || t == TexelState::Edge ? 1 : 0;
    return n;
}

}  // namespace detail

std::vector<std::string> writeLightmaps(const OutputStage& stage, const Scene& scene,
                                        const Solution& solution, const LightmapOptions& options,
                                        const RadiosityField* sharedField, const FinalGather* gather,
                                        LightmapStats* statsOut) {
    options.validate();
    LightmapStats ownStats;
    LightmapStats& stats = statsOut ? *statsOut : ownStats;
    const LightmapColor color(options);
    if (gather) sharedField = &gather->field();
    std::optional<RadiosityField> ownField;
    if (!sharedField) ownField.emplace(scene, solution, options.reconstruct);
    const RadiosityField& field = sharedField ? *sharedField : *ownField;
    std::optional<ElementField> shField;
    if (options.directionalSh1) shField.emplace(makeIncidentSh1Field(scene, solution, options.reconstruct));
    const ElementField* sh = shField ? &*shField : nullptr;
    if (options.layout == LightmapLayout::Atlas)
        return detail::writeAtlasLightmaps(stage, scene, options, field, sh, gather, color, stats);

    std::vector<bool> hasLeaves(scene.objects.size(), false);
    for (const SolutionElement& e : solution.elements)
        if (e.object < hasLeaves.size()) hasLeaves[e.object] = true;
    const std::vector<std::string> stems = lightmapFileStems(scene);
    std::vector<uint32_t> objects;
    for (uint32_t o = 0; o < scene.objects.size(); ++o)
        if (hasLeaves[o]) objects.push_back(o);
    if (objects.empty()) return {};
    (void)stage.path("lightmaps/" + stems[objects.front()] + ".exr");  // creates lightmaps/ once

    // Objects go in batches: each batch is baked, then written, one task per object (the
    // bake parallelises over rows inside it), so that at most a batch of lightmaps is in
    // memory and the bake's time (the final gather, when there is one) is told apart from
    // the encoding's. Isolation keeps a thread waiting inside one object's bake from picking
    // up another whole object. Failures: the error of the first failing object (in object
    // order) is rethrown, whatever the scheduling; batches after a failure do not run.
    std::vector<std::vector<std::string>> perObject(objects.size());
    const std::vector<double> budget = detail::gatherTexelBudgets(scene, gather);
    // Twice the worker threads: enough to keep them busy, few lightmaps in memory at once.
    const size_t kBatch = 2 * size_t(std::max(1, tbb::this_task_arena::max_concurrency()));
    std::vector<Lightmap> baked(std::min(kBatch, objects.size()));
    std::vector<size_t> texels(objects.size(), 0), charts(objects.size(), 0), fileTexels(objects.size(), 0);
    for (size_t begin = 0; begin < objects.size(); begin += kBatch) {
        const size_t end = std::min(objects.size(), begin + kBatch);
        const auto t0 = std::chrono::steady_clock::now();
        detail::forEachInOrder(begin, end, [&](size_t k) {
            baked[k - begin] = bakeLightmap(scene, field, sh, objects[k], options, gather, budget[objects[k]]);
            const Lightmap& lm = baked[k - begin];
            texels[k] = detail::sampledTexels(lm);
            charts[k] = size_t(lm.uvs.charts);
            fileTexels[k] = size_t(lm.width) * size_t(lm.height);
        });
        const auto t1 = std::chrono::steady_clock::now();
        detail::forEachInOrder(begin, end, [&](size_t k) {
            const Lightmap& lm = baked[k - begin];
            perObject[k] = detail::writeLightmapFiles(stage, lm, sh != nullptr, color, stems[objects[k]], options);
            baked[k - begin] = Lightmap();
        });
        const auto t2 = std::chrono::steady_clock::now();
        for (size_t k = begin; k < end; ++k) {
            stats.texels += texels[k];
            stats.charts += charts[k];
            stats.fileTexels += fileTexels[k];
            ++stats.files;
        }
        stats.bakeSeconds += std::chrono::duration<double>(t1 - t0).count();
        stats.writeSeconds += std::chrono::duration<double>(t2 - t1).count();
    }
    std::vector<std::string> written;
    for (const auto& files : perObject) written.insert(written.end(), files.begin(), files.end());
    return written;
}

}  // namespace dirclust::io
