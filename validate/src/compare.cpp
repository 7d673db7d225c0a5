#include "dirclust/validate/compare.h"

#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "dirclust/error.h"
#include "dirclust/io/exr_image.h"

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

}  // namespace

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

CompareResult compareDirectories(const std::filesystem::path& a, const std::filesystem::path& b) {
    for (const auto& dir : {a, b})
        if (!std::filesystem::is_directory(dir)) throw Error(dir.string() + ": not a directory");
    const std::filesystem::path facesA = a / "faces.csv", facesB = b / "faces.csv";
    CompareResult result = compareFaces(io::readFacesCsv(facesA), io::readFacesCsv(facesB),
                                        facesA.string(), facesB.string());
    if (std::filesystem::exists(a / "report.json")) result.reportA = readReport(a / "report.json");
    if (std::filesystem::exists(b / "report.json")) result.reportB = readReport(b / "report.json");
    const std::filesystem::path imageA = a / "render.exr", imageB = b / "render.exr";
    if (std::filesystem::exists(imageA) && std::filesystem::exists(imageB)) {
        const io::ExrRgbImage ia = io::readExrRgb(imageA);
        const io::ExrRgbImage ib = io::readExrRgb(imageB);
        if (ia.width != ib.width || ia.height != ib.height)
            throw Error(imageA.string() + " is " + std::to_string(ia.width) + "x" +
                        std::to_string(ia.height) + " but " + imageB.string() + " is " +
                        std::to_string(ib.width) + "x" + std::to_string(ib.height));
        double error = 0, reference = 0;
        for (size_t i = 0; i < ia.rgb.size(); ++i) {
            const double d = double(ia.rgb[i]) - double(ib.rgb[i]);
            error += d * d;
            reference += double(ib.rgb[i]) * double(ib.rgb[i]);
        }
        result.imageRelativeRms = ratioRms(error, reference);
        result.imageWidth = ia.width;
        result.imageHeight = ia.height;
    }
    return result;
}

std::string compareJson(const CompareResult& r, const std::string& dirA, const std::string& dirB) {
    nlohmann::json doc;
    doc["a"] = dirA;
    doc["b"] = dirB;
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
    if (r.imageRelativeRms)
        doc["image"] = {{"width", r.imageWidth},
                        {"height", r.imageHeight},
                        {"rel_rms", number(*r.imageRelativeRms)}};
    else
        doc["image"] = nullptr;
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
