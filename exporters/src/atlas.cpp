// Scene-wide lightmap atlases: every object's charts in one rectangle, the rectangles packed
// into shared pages at one texel density (lightmap.h, AtlasLayout), baked and written page
// by page, with the manifest lightmaps/atlas.json.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <nlohmann/json.hpp>

#include "dirclust/error.h"
#include "dirclust/io/charts.h"
#include "dirclust/io/lightmap.h"
#include "dirclust/io/output_stage.h"
#include "lightmap_internal.h"

namespace dirclust::io {

namespace {

// The last page's side: what it holds, rounded up to a multiple of 4 (the block size of
// GPU texture compression).
int trimmedSide(int used) { return std::max(8, (used + 3) / 4 * 4); }

double objectArea(const Object& obj) {
    double a = 0;
    for (const Face& f : obj.faces) a += faceArea(obj, f);
    return a;
}

}  // namespace

std::vector<std::array<Vec2, 4>> AtlasLayout::pageUvs(uint32_t object) const {
    const AtlasEntry& e = objects.at(object);
    std::vector<std::array<Vec2, 4>> uv = e.uvs.faceUv;
    for (auto& face : uv)
        for (Vec2& t : face) t = {t.u * e.scale.u + e.offset.u, t.v * e.scale.v + e.offset.v};
    return uv;
}

AtlasLayout layoutAtlas(const Scene& scene, const LightmapOptions& options) {
    options.validate();
    AtlasLayout layout;
    const size_t n = scene.objects.size();
    layout.objects.resize(n);
    std::vector<double> area(n, 0);
    double total = 0;
    for (size_t o = 0; o < n; ++o) {
        area[o] = objectArea(scene.objects[o]);
        total += area[o];
    }
    if (!(total > 0)) return layout;
    layout.texelsPerUnit = options.texelsPerUnit > 0 ? options.texelsPerUnit : std::sqrt(options.targetTexels / total);
    const int page = options.atlasSize;

    // Each object's own layout at the atlas density, or at the largest density (tried in
    // steps of 0.9) whose rectangle fits a page. The first try starts below the density
    // when the object's area alone would fill more than 90% of a page (its charts, with
    // their padding, could not fit).
    // `padding` texels between neighbouring charts: each chart keeps half of them as its
    // own border (at least one texel, which bilinear filtering needs), filled by dilation.
    LightmapOptions chartOptions = options;
    chartOptions.padding = std::max(1, (options.padding + 1) / 2);
    std::vector<std::string> lowered(n);
    detail::forEachInOrder(0, n, [&](size_t o) {
        if (!(area[o] > 0)) return;
        AtlasEntry& e = layout.objects[o];
        double s = layout.texelsPerUnit;
        const double fill = area[o] * s * s / (double(page) * page);
        if (fill > 0.9) s *= std::sqrt(0.9 / fill);
        for (int tries = 0;; ++tries) {
            std::optional<LightmapUvs> uvs =
                detail::lightmapUvsFitting(scene, uint32_t(o), chartOptions, s, page);
            if (uvs) {
                e.uvs = std::move(*uvs);
                break;
            }
            if (tries == 40)
                throw Error("lightmap of " + scene.objects[o].name + ": its charts do not fit an atlas page of " +
                            std::to_string(page) + " texels even at " + std::to_string(s) +
                            " texels per unit; raise --atlas-size");
            s *= 0.9;
        }
        e.texelsPerUnit = s;
        e.lowered = s < layout.texelsPerUnit;
        if (e.lowered)
            lowered[o] = "object '" + scene.objects[o].name + "' does not fit an atlas page of " +
                         std::to_string(page) + " texels at " + std::to_string(layout.texelsPerUnit) +
                         " texels per unit; its lightmap has " + std::to_string(s);
    });
    for (size_t o = 0; o < n; ++o) {
        if (!layout.objects[o].uvs.warning.empty()) layout.warnings.push_back(layout.objects[o].uvs.warning);
        if (!lowered[o].empty()) layout.warnings.push_back(lowered[o]);
    }

    // Object rectangles into pages: skyline bottom-left (charts.h), larger first, without
    // rotation (an object's UV scale-offset cannot express one).
    std::vector<size_t> order;
    std::vector<PackItem> items;
    for (size_t o = 0; o < n; ++o)
        if (area[o] > 0) {
            order.push_back(o);
            items.push_back({layout.objects[o].uvs.width, layout.objects[o].uvs.height});
        }
    const std::vector<PackPlacement> placed = packRects(items, page, page, false);
    size_t pageCount = 0;
    for (const PackPlacement& p : placed) pageCount = std::max(pageCount, size_t(p.page + 1));
    std::vector<int> usedWidth(pageCount, 0), usedHeight(pageCount, 0);
    for (size_t k = 0; k < order.size(); ++k) {
        AtlasEntry& e = layout.objects[order[k]];
        DC_CHECK(placed[k].page >= 0);  // every rectangle fits a page (lowered above)
        e.page = placed[k].page;
        e.x = placed[k].x;
        e.y = placed[k].y;
        usedWidth[size_t(e.page)] = std::max(usedWidth[size_t(e.page)], e.x + e.uvs.width);
        usedHeight[size_t(e.page)] = std::max(usedHeight[size_t(e.page)], e.y + e.uvs.height);
    }
    for (size_t p = 0; p < pageCount; ++p) {
        AtlasPage ap;
        const bool last = p + 1 == pageCount;
        ap.width = last ? std::min(page, trimmedSide(usedWidth[p])) : page;
        ap.height = last ? std::min(page, trimmedSide(usedHeight[p])) : page;
        ap.file = "lightmaps/atlas" + std::to_string(p) + ".exr";
        layout.pages.push_back(ap);
    }
    for (AtlasEntry& e : layout.objects) {
        if (e.page < 0) continue;
        const AtlasPage& ap = layout.pages[size_t(e.page)];
        e.scale = {double(e.uvs.width) / ap.width, double(e.uvs.height) / ap.height};
        e.offset = {double(e.x) / ap.width, 1.0 - double(e.y + e.uvs.height) / ap.height};
    }
    return layout;
}

std::vector<LightmapBinding> lightmapBindings(const Scene& scene, const LightmapOptions& options,
                                              const std::vector<std::string>& files,
                                              const AtlasLayout& atlas) {
    std::vector<LightmapBinding> bindings(scene.objects.size());
    auto written = [&](const std::string& file) { return std::find(files.begin(), files.end(), file) != files.end(); };
    const std::vector<std::string> stems = atlas.pages.empty() ? lightmapFileStems(scene) : std::vector<std::string>();
    for (uint32_t o = 0; o < scene.objects.size(); ++o) {
        LightmapBinding& b = bindings[o];
        if (!atlas.pages.empty()) {
            const AtlasEntry& e = atlas.objects.at(o);
            if (e.page < 0 || !written(atlas.pages[size_t(e.page)].file)) continue;
            b.file = atlas.pages[size_t(e.page)].file;
            b.faceUvs = atlas.pageUvs(o);
        } else {
            const std::string file = "lightmaps/" + stems[o] + ".exr";
            if (!written(file)) continue;
            b.file = file;
            b.faceUvs = lightmapUvs(scene, o, options).faceUv;
        }
    }
    return bindings;
}

namespace detail {

std::vector<std::string> writeAtlasLightmaps(const OutputStage& stage, const Scene& scene,
                                             const LightmapOptions& options, const RadiosityField& field,
                                             const ElementField* sh1Field, const FinalGather* gather,
                                             const LightmapColor& color, LightmapStats& stats) {
    const auto t0 = std::chrono::steady_clock::now();
    stats.layout = layoutAtlas(scene, options);
    const AtlasLayout& layout = stats.layout;
    std::vector<uint32_t> objects;
    for (uint32_t o = 0; o < layout.objects.size(); ++o)
        if (layout.objects[o].page >= 0) objects.push_back(o);
    if (objects.empty()) return {};

    std::vector<Lightmap> pages(layout.pages.size());
    for (size_t p = 0; p < pages.size(); ++p) {
        Lightmap& lm = pages[p];
        lm.width = layout.pages[p].width;
        lm.height = layout.pages[p].height;
        const size_t nt = size_t(lm.width) * size_t(lm.height);
        lm.radiance.assign(nt * 3, 0.0f);
        if (sh1Field) lm.sh1.assign(nt * 12, 0.0f);
    }
    // Objects are baked in parallel and copied into their own rectangles: no two objects
    // write the same texel, so the pages do not depend on the scheduling.
    const std::vector<double> budget = gatherTexelBudgets(scene, gather);
    std::vector<size_t> texels(objects.size(), 0);
    forEachInOrder(0, objects.size(), [&](size_t k) {
        const uint32_t o = objects[k];
        const AtlasEntry& e = layout.objects[o];
        const Lightmap lm = bakeLightmap(scene, field, sh1Field, o, options, gather, budget[o], &e.uvs);
        texels[k] = sampledTexels(lm);
        Lightmap& page = pages[size_t(e.page)];
        for (int y = 0; y < lm.height; ++y) {
            const size_t src = size_t(y) * size_t(lm.width);
            const size_t dst = size_t(e.y + y) * size_t(page.width) + size_t(e.x);
            std::copy_n(lm.radiance.begin() + ptrdiff_t(src * 3), size_t(lm.width) * 3,
                        page.radiance.begin() + ptrdiff_t(dst * 3));
            if (sh1Field)
                std::copy_n(lm.sh1.begin() + ptrdiff_t(src * 12), size_t(lm.width) * 12,
                            page.sh1.begin() + ptrdiff_t(dst * 12));
        }
    });
    const auto t1 = std::chrono::steady_clock::now();

    (void)stage.path(layout.pages.front().file);  // creates lightmaps/ once
    std::vector<std::vector<std::string>> perPage(pages.size());
    forEachInOrder(0, pages.size(), [&](size_t p) {
        perPage[p] = writeLightmapFiles(stage, pages[p], sh1Field != nullptr, color, "atlas" + std::to_string(p), options);
        pages[p] = Lightmap();
    });

    nlohmann::json manifest;
    manifest["format"] = "dirclust-atlas/1";
    manifest["texels_per_unit"] = layout.texelsPerUnit;
    manifest["atlas_size"] = options.atlasSize;
    manifest["padding"] = options.padding;
    manifest["color_space"] = options.colorSpace;
    manifest["uv"] = "page uv = object uv * scale + offset; uv in [0,1], v up (v = 0 at the image's bottom row)";
    nlohmann::json pageList = nlohmann::json::array();
    std::vector<size_t> pageTexels(layout.pages.size(), 0), pageObjects(layout.pages.size(), 0);
    for (size_t k = 0; k < objects.size(); ++k) {
        pageTexels[size_t(layout.objects[objects[k]].page)] += texels[k];
        ++pageObjects[size_t(layout.objects[objects[k]].page)];
    }
    for (size_t p = 0; p < layout.pages.size(); ++p) {
        const AtlasPage& ap = layout.pages[p];
        nlohmann::json j = {{"file", ap.file}, {"width", ap.width}, {"height", ap.height},
                            {"objects", pageObjects[p]}, {"texels", pageTexels[p]}};
        if (options.preview) j["preview"] = perPage[p].back();
        pageList.push_back(j);
    }
    manifest["pages"] = pageList;
    nlohmann::json objectList = nlohmann::json::array();
    for (size_t k = 0; k < objects.size(); ++k) {
        const AtlasEntry& e = layout.objects[objects[k]];
        objectList.push_back({{"name", scene.objects[objects[k]].name},
                              {"index", objects[k]},
                              {"page", e.page},
                              {"x", e.x},
                              {"y", e.y},
                              {"width", e.uvs.width},
                              {"height", e.uvs.height},
                              {"scale", {e.scale.u, e.scale.v}},
                              {"offset", {e.offset.u, e.offset.v}},
                              {"texels_per_unit", e.texelsPerUnit},
                              {"lowered", e.lowered},
                              {"uv_source", e.uvs.fromInput ? "input" : "generated"},
                              {"charts", e.uvs.charts},
                              {"texels", texels[k]}});
        stats.charts += size_t(e.uvs.charts);
        stats.texels += texels[k];
    }
    manifest["objects"] = objectList;
    stage.writeText("lightmaps/atlas.json", manifest.dump(1) + "\n");
    const auto t2 = std::chrono::steady_clock::now();

    stats.bakeSeconds += std::chrono::duration<double>(t1 - t0).count();
    stats.writeSeconds += std::chrono::duration<double>(t2 - t1).count();
    std::vector<std::string> written;
    for (size_t p = 0; p < pages.size(); ++p) {
        written.insert(written.end(), perPage[p].begin(), perPage[p].end());
        stats.fileTexels += size_t(layout.pages[p].width) * size_t(layout.pages[p].height);
        ++stats.files;
    }
    written.push_back("lightmaps/atlas.json");
    return written;
}

}  // namespace detail

}  // namespace dirclust::io
