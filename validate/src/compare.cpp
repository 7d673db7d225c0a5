#include "dirclust/validate/compare.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "dirclust/error.h"
#include "dirclust/io/exr_image.h"
#include "dirclust/io/lightmap.h"

namespace dirclust::validate {

namespace {

double norm2(const Rgb& c) { return c.r * c.r + c.g * c.g + c.b * c.b; }

double ratioRms(double numerator, double denominator) {
    if (denominator > 0) return std::sqrt(numerator / denominator);
    return numerator > 0 ? std::numeric_limits<double>::quiet_NaN() : 0.0;
}

std::string rowName(const std::string& file, const io::FacesCsvRow& row) {
    return file + " line " + std::to_string(row.line) + " (" + row.object + ", face " +
           std::to_string(row.face) + ")";
}

ReportSummary readReport(const std::filesystem::path& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error(path.string() + ": cannot read");
    nlohmann::json doc;
    try {
        doc = nlohmann::json::parse(in);
    } catch (const nlohmann::json::exception& e) {
        throw Error(path.string() + ": not valid JSON: " + e.what());
    }
    if (!doc.is_object()) throw Error(path.string() + ": top level is not an object");
    ReportSummary s;
    if (doc.contains("method") && doc["method"].is_string())
        s.method = doc["method"];
    else if (doc.contains("clustering") && doc["clustering"].is_string())
        s.method = doc["clustering"];
    if (doc.contains("timing_s") && doc["timing_s"].is_object() &&
        doc["timing_s"].contains("total") && doc["timing_s"]["total"].is_number())
        s.totalSeconds = doc["timing_s"]["total"].get<double>();
    return s;
}

nlohmann::json number(double v) {
    return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

nlohmann::json rgb(const Rgb& c) {
    return nlohmann::json::array({number(c.r), number(c.g), number(c.b)});
}

// Weighted sums behind an ErrorEstimate; sums of disjoint element sets add.
struct ErrorSums {
    size_t count = 0;
    double errorB = 0, referenceB = 0;   // Σ w|A − B|², Σ w|B|²
    double errorM = 0, referenceM = 0;   // Σ w|A − m|², Σ w|m|², m = (B + C)/2
    double difference = 0;               // Σ w|B − C|²
    bool two = false;                    // a second reference was given

    void add(const std::vector<float>& a, const std::vector<float>& b,
             const std::vector<float>* c, const std::vector<float>& weights, int channels) {
        DC_CHECK(channels > 0);
        DC_CHECK_EQ(a.size(), b.size());
        if (c) DC_CHECK_EQ(c->size(), b.size());
        const size_t n = b.size() / size_t(channels);
        DC_CHECK_EQ(n * size_t(channels), b.size());
        if (!weights.empty()) DC_CHECK_EQ(weights.size(), n);
        two = c != nullptr;
        for (size_t i = 0; i < n; ++i) {
            const double w = weights.empty() ? 1.0 : double(weights[i]);
            if (!(w > 0)) continue;
            ++count;
            for (size_t k = i * size_t(channels); k < (i + 1) * size_t(channels); ++k) {
                const double va = a[k], vb = b[k];
                errorB += w * (va - vb) * (va - vb);
                referenceB += w * vb * vb;
                if (!c) continue;
                const double vc = (*c)[k], m = 0.5 * (vb + vc);
                errorM += w * (va - m) * (va - m);
                referenceM += w * m * m;
                difference += w * (vb - vc) * (vb - vc);
            }
        }
    }
    void add(const ErrorSums& o) {
        count += o.count;
        errorB += o.errorB;
        referenceB += o.referenceB;
        errorM += o.errorM;
        referenceM += o.referenceM;
        difference += o.difference;
        two = two || o.two;
    }
    ErrorEstimate estimate() const {
        ErrorEstimate e;
        e.count = count;
        e.relativeRms = ratioRms(errorB, referenceB);
        if (two) {
            // The mean's noise variance is σ²/2 with σ² = Σ w|B − C|² / (2 Σ w).
            const double noise = 0.25 * difference;
            e.measured = ratioRms(errorM, referenceM);
            e.referenceNoise = ratioRms(noise, referenceM);
            e.noiseRemoved = ratioRms(std::max(0.0, errorM - noise), referenceM);
        }
        return e;
    }
};

std::string size(const io::ExrRgbImage& image) {
    return std::to_string(image.width) + "x" + std::to_string(image.height);
}

std::string chromaticityText(const std::array<float, 8>& c) {
    std::ostringstream s;
    s << "R " << c[0] << "," << c[1] << " G " << c[2] << "," << c[3] << " B " << c[4] << ","
      << c[5] << " W " << c[6] << "," << c[7];
    return s.str();
}

/// What a reference lightmap's report.json entry says of it: "objects"
/// [{"file": "lightmaps/NAME.exr", "emitter": bool, "index": n}] (reference --lightmaps).
struct ReferenceEntry {
    std::optional<bool> emitter;
    std::optional<uint32_t> index;  ///< Scene::objects entry
};

std::map<std::string, ReferenceEntry> referenceEntries(const std::filesystem::path& reportPath) {
    std::map<std::string, ReferenceEntry> flags;
    std::ifstream in(reportPath, std::ios::binary);
    if (!in) return flags;
    nlohmann::json doc;
    try {
        doc = nlohmann::json::parse(in);
    } catch (const nlohmann::json::exception&) {
        return flags;  // readReport has reported it already
    }
    if (!doc.is_object() || !doc.contains("objects") || !doc["objects"].is_array()) return flags;
    for (const nlohmann::json& o : doc["objects"]) {
        if (!o.is_object() || !o.contains("file") || !o["file"].is_string()) continue;
        ReferenceEntry& e = flags[std::filesystem::path(o["file"].get<std::string>()).filename().string()];
        if (o.contains("emitter") && o["emitter"].is_boolean()) e.emitter = o["emitter"].get<bool>();
        if (o.contains("index") && o["index"].is_number_unsigned()) e.index = o["index"].get<uint32_t>();
    }
    return flags;
}

/// The rectangle of a solve's atlas page that holds one object's lightmap.
io::ExrRgbImage cropPage(const io::ExrRgbImage& page, const io::AtlasManifest::Object& o) {
    io::ExrRgbImage out;
    out.width = o.width;
    out.height = o.height;
    out.rgb.resize(size_t(o.width) * size_t(o.height) * 3);
    for (int y = 0; y < o.height; ++y)
        std::copy_n(page.rgb.begin() + ptrdiff_t((size_t(o.y + y) * size_t(page.width) + size_t(o.x)) * 3),
                    size_t(o.width) * 3, out.rgb.begin() + ptrdiff_t(size_t(y) * size_t(o.width) * 3));
    return out;
}

std::vector<std::string> exrFiles(const std::filesystem::path& dir) {
    std::vector<std::string> names;
    if (!std::filesystem::is_directory(dir)) return names;
    for (const auto& entry : std::filesystem::directory_iterator(dir))
        if (entry.is_regular_file() && entry.path().extension() == ".exr")
            names.push_back(entry.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
}

std::optional<LightmapComparison> compareLightmaps(const std::filesystem::path& a,
                                                   const std::filesystem::path& b,
                                                   const std::filesystem::path& c) {
    const std::filesystem::path dirA = a / "lightmaps", dirB = b / "lightmaps",
                                dirC = c / "lightmaps";
    const std::vector<std::string> names = exrFiles(dirB);
    // B holds reference lightmaps when its EXRs carry the texel areas; a solve's do not.
    std::vector<std::vector<float>> areas;
    size_t withArea = 0;
    for (const std::string& name : names) {
        areas.push_back(io::readExrChannel(dirB / name, "area"));
        if (!areas.back().empty()) ++withArea;
    }
    if (withArea == 0) return std::nullopt;
    for (size_t k = 0; k < names.size(); ++k)
        if (areas[k].empty())
            throw Error((dirB / names[k]).string() + ": EXR image has no channel 'area', while " +
                        std::to_string(withArea) + " other lightmaps in " + dirB.string() +
                        " have one (a reference lightmap holds its texel areas)");
    const std::map<std::string, ReferenceEntry> entries = referenceEntries(b / "report.json");
    // A solve with an atlas (lightmaps/atlas.json) holds each object's lightmap in a
    // rectangle of a page: the reference's object index finds it there.
    const std::filesystem::path manifestPath = dirA / "atlas.json";
    std::optional<io::AtlasManifest> manifest;
    if (std::filesystem::exists(manifestPath)) manifest = io::readAtlasManifest(manifestPath);
    std::map<std::string, io::ExrRgbImage> pages;

    LightmapComparison result;
    ErrorSums all, others;
    bool knowEmitters = true;
    for (size_t k = 0; k < names.size(); ++k) {
        std::filesystem::path fileA = dirA / names[k];
        const std::filesystem::path fileB = dirB / names[k], fileC = dirC / names[k];
        const auto entry = entries.find(names[k]);
        const io::AtlasManifest::Object* rect = nullptr;
        if (manifest) {
            if (entry == entries.end() || !entry->second.index)
                throw Error(fileB.string() + ": " + (b / "report.json").string() +
                            " gives no object index for it, which " + manifestPath.string() +
                            " needs (make the reference again with this version of reference --lightmaps)");
            for (const io::AtlasManifest::Object& o : manifest->objects)
                if (o.index == *entry->second.index) rect = &o;
            if (!rect)
                throw Error(fileB.string() + " has no counterpart: " + manifestPath.string() +
                            " has no object with index " + std::to_string(*entry->second.index));
            fileA = a / manifest->pages[size_t(rect->page)].file;
        }
        if (!std::filesystem::exists(fileA))
            throw Error(fileB.string() + " has no counterpart: " + fileA.string() +
                        " does not exist");
        if (!c.empty() && !std::filesystem::exists(fileC))
            throw Error(fileB.string() + " has no counterpart in the second reference: " +
                        fileC.string() + " does not exist");
        io::ExrRgbImage ia;
        if (rect) {
            auto page = pages.find(fileA.string());
            if (page == pages.end()) page = pages.emplace(fileA.string(), io::readExrRgb(fileA)).first;
            const io::ExrRgbImage& pa = page->second;
            if (pa.width != manifest->pages[size_t(rect->page)].width ||
                pa.height != manifest->pages[size_t(rect->page)].height)
                throw Error(fileA.string() + " is " + size(pa) + " but " + manifestPath.string() + " says " +
                            std::to_string(manifest->pages[size_t(rect->page)].width) + "x" +
                            std::to_string(manifest->pages[size_t(rect->page)].height));
            ia = cropPage(pa, *rect);
        } else {
            ia = io::readExrRgb(fileA);
        }
        const io::ExrRgbImage ib = io::readExrRgb(fileB);
        std::optional<io::ExrRgbImage> ic;
        if (!c.empty()) ic = io::readExrRgb(fileC);
        if (ia.width != ib.width || ia.height != ib.height)
            throw Error(fileA.string() + " is " + size(ia) + " but " + fileB.string() + " is " +
                        size(ib) + " (was the reference made from this solve's directory?)");
        if (ic && (ic->width != ib.width || ic->height != ib.height))
            throw Error(fileC.string() + " is " + size(*ic) + " but " + fileB.string() + " is " +
                        size(ib));
        DC_CHECK_EQ(areas[k].size(), size_t(ib.width) * size_t(ib.height));
        // Texel values are compared as stored, so both must be in one colour space.
        const auto ca = io::readExrChromaticities(fileA), cb = io::readExrChromaticities(fileB);
        if (ca && cb)
            for (int i = 0; i < 8; ++i)
                if (std::abs((*ca)[size_t(i)] - (*cb)[size_t(i)]) > 1e-4f)
                    throw Error(fileA.string() + " has chromaticities " + chromaticityText(*ca) +
                                " but " + fileB.string() + " has " + chromaticityText(*cb) +
                                ": the lightmaps are in different colour spaces (solve with "
                                "--color-space lin_rec709 to compare with a reference)");
        ErrorSums sums;
        sums.add(ia.rgb, ib.rgb, ic ? &ic->rgb : nullptr, areas[k], 3);
        LightmapObjectComparison object;
        object.name = std::filesystem::path(names[k]).stem().string();
        object.error = sums.estimate();
        if (entry == entries.end() || !entry->second.emitter) {
            knowEmitters = false;
        } else {
            object.emitter = *entry->second.emitter;
            if (!object.emitter) others.add(sums);
        }
        all.add(sums);
        result.objects.push_back(object);
    }
    result.all = all.estimate();
    if (knowEmitters) result.allButEmitters = others.estimate();
    const std::set<std::string> inB(names.begin(), names.end());
    if (!manifest)
        for (const std::string& name : exrFiles(dirA))
            if (!inB.count(name))
                result.notInReference.push_back(std::filesystem::path(name).stem().string());
    return result;
}

nlohmann::json estimateJson(const ErrorEstimate& e, const char* countKey) {
    nlohmann::json j;
    j[countKey] = e.count;
    j["rel_rms"] = e.count > 0 ? number(e.relativeRms) : nlohmann::json(nullptr);
    if (e.measured) {
        const bool any = e.count > 0;
        j["rel_rms_measured"] = any ? number(*e.measured) : nlohmann::json(nullptr);
        j["reference_noise_rel_rms"] = any ? number(*e.referenceNoise) : nlohmann::json(nullptr);
        j["rel_rms_noise_removed"] = any ? number(*e.noiseRemoved) : nlohmann::json(nullptr);
    }
    return j;
}

}  // namespace

ErrorEstimate estimateError(const std::vector<float>& a, const std::vector<float>& b,
                            const std::vector<float>* c, const std::vector<float>& weights,
                            int channels) {
    ErrorSums sums;
    sums.add(a, b, c, weights, channels);
    return sums.estimate();
}

ImageComparison compareImages(const io::ExrRgbImage& a, const std::vector<float>& regionOfA,
                              const io::ExrRgbImage& b, const io::ExrRgbImage* c,
                              const std::string& nameA, const std::string& nameB,
                              const std::string& nameC) {
    if (a.width != b.width || a.height != b.height)
        throw Error(nameA + " is " + size(a) + " but " + nameB + " is " + size(b));
    if (c && (c->width != b.width || c->height != b.height))
        throw Error(nameC + " is " + size(*c) + " but " + nameB + " is " + size(b));
    const std::vector<float>* rgbC = c ? &c->rgb : nullptr;
    ImageComparison result;
    result.width = a.width;
    result.height = a.height;
    result.all = estimateError(a.rgb, b.rgb, rgbC, {}, 3);
    result.regions.push_back({"all", result.all});
    if (regionOfA.empty()) return result;

    const size_t width = size_t(a.width), height = size_t(a.height), pixels = width * height;
    if (regionOfA.size() != pixels)
        throw Error(nameA + ": channel 'region' has " + std::to_string(regionOfA.size()) +
                    " values for " + size(a) + " pixels");
    std::vector<uint8_t> code(pixels);
    for (size_t i = 0; i < pixels; ++i) {
        const float v = regionOfA[i];
        const double rounded = std::round(double(v));
        if (!std::isfinite(v) || std::abs(double(v) - rounded) > 1e-3 || rounded < 0 ||
            rounded > 3) {
            std::ostringstream value;
            value << v;
            throw Error(nameA + ": channel 'region' has value " + value.str() + " at pixel (" +
                        std::to_string(i % width) + ", " + std::to_string(i / width) +
                        "); the codes are 0 smooth, 1 geometric edge, 2 penumbra, 3 emitter");
        }
        code[i] = uint8_t(rounded);
    }
    // Pixels of an emitter and within 2 px (Euclidean, pixel centres) of one.
    std::vector<uint8_t> nearEmitter(pixels, 0);
    constexpr int kReach = 2;
    for (size_t y = 0; y < height; ++y)
        for (size_t x = 0; x < width; ++x) {
            if (code[y * width + x] != uint8_t(RegionCode::Emitter)) continue;
            for (int dy = -kReach; dy <= kReach; ++dy)
                for (int dx = -kReach; dx <= kReach; ++dx) {
                    if (dx * dx + dy * dy > kReach * kReach) continue;
                    const long xx = long(x) + dx, yy = long(y) + dy;
                    if (xx < 0 || yy < 0 || xx >= long(width) || yy >= long(height)) continue;
                    nearEmitter[size_t(yy) * width + size_t(xx)] = 1;
                }
        }
    const std::pair<const char*, int> regions[] = {{"smooth", 0},
                                                   {"edges", 1},
                                                   {"penumbrae", 2},
                                                   {"emitters", 3},
                                                   {"all_but_emitters", -1}};
    std::vector<float> weights(pixels);
    for (const auto& [name, wanted] : regions) {
        for (size_t i = 0; i < pixels; ++i)
            weights[i] = wanted >= 0 ? float(code[i] == wanted) : float(!nearEmitter[i]);
        result.regions.push_back({name, estimateError(a.rgb, b.rgb, rgbC, weights, 3)});
    }
    return result;
}

CompareResult compareFaces(const io::FacesCsv& a, const io::FacesCsv& b, const std::string& nameA,
                           const std::string& nameB) {
    const size_t common = std::min(a.rows.size(), b.rows.size());
    for (size_t i = 0; i < common; ++i) {
        const io::FacesCsvRow& ra = a.rows[i];
        const io::FacesCsvRow& rb = b.rows[i];
        if (ra.object != rb.object || ra.face != rb.face)
            throw Error("face lists differ at row " + std::to_string(i + 1) + ": " +
                        rowName(nameA, ra) + " vs " + rowName(nameB, rb));
        const double scale = std::max(std::abs(ra.area), std::abs(rb.area));
        if (std::abs(ra.area - rb.area) > 1e-6 * scale)
            throw Error("face lists differ at row " + std::to_string(i + 1) + ": " +
                        rowName(nameA, ra) + " has area " + std::to_string(ra.area) + ", " +
                        rowName(nameB, rb) + " has area " + std::to_string(rb.area));
    }
    if (a.rows.size() != b.rows.size()) {
        const bool aLonger = a.rows.size() > b.rows.size();
        const io::FacesCsvRow& extra = aLonger ? a.rows[common] : b.rows[common];
        throw Error("face lists differ at row " + std::to_string(common + 1) + ": " +
                    rowName(aLonger ? nameA : nameB, extra) + " has no counterpart in " +
                    (aLonger ? nameB : nameA) + " (" + std::to_string(a.rows.size()) + " vs " +
                    std::to_string(b.rows.size()) + " rows)");
    }

    CompareResult result;
    result.faces = common;
    struct Sums {
        double error = 0, reference = 0, area = 0;
        size_t faces = 0;
    };
    Sums total;
    double noise = 0;
    std::vector<Sums> perObject;
    std::map<std::string, size_t> objectIndex;
    for (size_t i = 0; i < common; ++i) {
        const io::FacesCsvRow& ra = a.rows[i];
        const io::FacesCsvRow& rb = b.rows[i];
        auto [it, inserted] = objectIndex.emplace(rb.object, perObject.size());
        if (inserted) {
            perObject.emplace_back();
            result.objects.push_back({rb.object, 0, 0, 0});
        }
        const double area = rb.area;
        const double error = area * norm2(ra.radiosity - rb.radiosity);
        const double reference = area * norm2(rb.radiosity);
        for (Sums* s : {&total, &perObject[it->second]}) {
            s->error += error;
            s->reference += reference;
            s->area += area;
            ++s->faces;
        }
        noise += area * norm2(rb.stdError);
        if (area > 0 && norm2(rb.radiosity) > 0) {
            const double rel = std::sqrt(norm2(ra.radiosity - rb.radiosity) / norm2(rb.radiosity));
            if (!result.worstFace || rel > result.worstFace->relativeError)
                result.worstFace =
                    FaceComparison{rb.object, rb.face, rel, ra.radiosity, rb.radiosity};
        }
    }
    result.relativeRms = ratioRms(total.error, total.reference);
    if (b.hasStdError) result.referenceNoise = ratioRms(noise, total.reference);
    for (size_t o = 0; o < perObject.size(); ++o) {
        result.objects[o].area = perObject[o].area;
        result.objects[o].faces = perObject[o].faces;
        result.objects[o].relativeRms = ratioRms(perObject[o].error, perObject[o].reference);
    }
    return result;
}

CompareResult compareDirectories(const std::filesystem::path& a, const std::filesystem::path& b,
                                 const std::filesystem::path& c) {
    namespace fs = std::filesystem;
    for (const auto& dir : {a, b})
        if (!fs::is_directory(dir)) throw Error(dir.string() + ": not a directory");
    if (!c.empty() && !fs::is_directory(c))
        throw Error(c.string() + ": not a directory (--reference2)");
    const fs::path facesA = a / "faces.csv", facesB = b / "faces.csv";
    const fs::path imageA = a / "render.exr", imageB = b / "render.exr", imageC = c / "render.exr";
    CompareResult result;
    // A lightmap or image reference alone has no faces.csv; then no faces are compared.
    const bool facesInB =
        fs::exists(facesB) || !(fs::exists(imageB) || fs::is_directory(b / "lightmaps"));
    if (facesInB) {
        result = compareFaces(io::readFacesCsv(facesA), io::readFacesCsv(facesB), facesA.string(),
                              facesB.string());
    } else {
        result.relativeRms = std::numeric_limits<double>::quiet_NaN();
    }
    if (fs::exists(a / "report.json")) result.reportA = readReport(a / "report.json");
    if (fs::exists(b / "report.json")) result.reportB = readReport(b / "report.json");
    if (fs::exists(imageA) && fs::exists(imageB)) {
        if (!c.empty() && !fs::exists(imageC))
            throw Error(imageC.string() + ": missing (the second reference must hold an image, "
                                          "as " + imageB.string() + " exists)");
        const io::ExrRgbImage ia = io::readExrRgb(imageA);
        const io::ExrRgbImage ib = io::readExrRgb(imageB);
        std::optional<io::ExrRgbImage> ic;
        if (!c.empty()) ic = io::readExrRgb(imageC);
        result.image = compareImages(ia, io::readExrChannel(imageA, "region"), ib,
                                     ic ? &*ic : nullptr, imageA.string(), imageB.string(),
                                     imageC.string());
        result.imageRelativeRms = result.image->all.relativeRms;
        result.imageWidth = ia.width;
        result.imageHeight = ia.height;
    }
    result.lightmaps = compareLightmaps(a, b, c);
    return result;
}

std::string compareJson(const CompareResult& r, const std::string& dirA, const std::string& dirB,
                        const std::string& dirC) {
    nlohmann::json doc;
    doc["a"] = dirA;
    doc["b"] = dirB;
    if (!dirC.empty()) doc["c"] = dirC;
    doc["faces"] = r.faces;
    doc["rel_rms"] = number(r.relativeRms);
    doc["reference_noise_rel_rms"] = r.referenceNoise ? number(*r.referenceNoise) : nullptr;
    if (r.worstFace)
        doc["max_face_rel_error"] = {{"object", r.worstFace->object},
                                     {"face", r.worstFace->face},
                                     {"rel_error", number(r.worstFace->relativeError)},
                                     {"radiosity", rgb(r.worstFace->radiosity)},
                                     {"reference", rgb(r.worstFace->referenceRadiosity)}};
    else
        doc["max_face_rel_error"] = nullptr;
    doc["objects"] = nlohmann::json::array();
    for (const ObjectComparison& o : r.objects)
        doc["objects"].push_back({{"name", o.name},
                                  {"area", number(o.area)},
                                  {"faces", o.faces},
                                  {"rel_rms", number(o.relativeRms)}});
    if (r.imageRelativeRms) {
        doc["image"] = {{"width", r.imageWidth},
                        {"height", r.imageHeight},
                        {"rel_rms", number(*r.imageRelativeRms)}};
        if (r.image) {
            const nlohmann::json all = estimateJson(r.image->all, "pixels");
            for (const char* key :
                 {"rel_rms_measured", "reference_noise_rel_rms", "rel_rms_noise_removed"})
                if (all.contains(key)) doc["image"][key] = all[key];
            nlohmann::json regions = nlohmann::json::object();
            for (const RegionComparison& region : r.image->regions)
                regions[region.name] = estimateJson(region.error, "pixels");
            doc["image"]["regions"] = regions;
        }
    } else {
        doc["image"] = nullptr;
    }
    if (r.lightmaps) {
        nlohmann::json lm = estimateJson(r.lightmaps->all, "texels");
        lm["all_but_emitters"] = r.lightmaps->allButEmitters
                                     ? estimateJson(*r.lightmaps->allButEmitters, "texels")
                                     : nlohmann::json(nullptr);
        lm["objects"] = nlohmann::json::array();
        for (const LightmapObjectComparison& o : r.lightmaps->objects) {
            nlohmann::json j = estimateJson(o.error, "texels");
            j["name"] = o.name;
            j["emitter"] = o.emitter;
            lm["objects"].push_back(j);
        }
        lm["not_in_reference"] = r.lightmaps->notInReference;
        doc["lightmaps"] = lm;
    } else {
        doc["lightmaps"] = nullptr;
    }
    auto summary = [](const std::optional<ReportSummary>& s) -> nlohmann::json {
        if (!s) return nullptr;
        return {{"method", s->method},
                {"timing_total_s",
                 s->totalSeconds ? number(*s->totalSeconds) : nlohmann::json(nullptr)}};
    };
    doc["reports"] = {{"a", summary(r.reportA)}, {"b", summary(r.reportB)}};
    return doc.dump(2) + "\n";
}

}  // namespace dirclust::validate
