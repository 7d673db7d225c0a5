#include "dirclust/io/faces_csv.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "dirclust/error.h"

namespace dirclust::io {

namespace {

const char* const kHeader = "object,face,area,r,g,b";
const char* const kHeaderSe = "object,face,area,r,g,b,se_r,se_g,se_b";

void appendNumber(std::string& out, double value) {
    char buffer[40];
    std::snprintf(buffer, sizeof buffer, "%.9g", value);
    out += buffer;
}

void appendName(std::string& out, const std::string& name) {
    if (name.find_first_of(",\"\r\n") == std::string::npos) {
        out += name;
        return;
    }
    out += '"';
    for (char c : name) {
        if (c == '"') out += '"';
        out += c;
    }
    out += '"';
}

// Splits one record into fields, honouring "" quoting; `pos` advances past the record's
// line break. Quoted fields may hold line breaks; `line` counts them.
std::vector<std::string> splitRecord(const std::string& text, size_t& pos, size_t& line,
                                     const std::string& name) {
    std::vector<std::string> fields(1);
    bool quoted = false;
    const size_t startLine = line;
    while (pos < text.size()) {
        const char c = text[pos++];
        if (quoted) {
            if (c == '"') {
                if (pos < text.size() && text[pos] == '"') {
                    fields.back() += '"';
                    ++pos;
                } else {
                    quoted = false;
                }
            } else {
                if (c == '\n') ++line;
                fields.back() += c;
            }
        } else if (c == '"' && fields.back().empty()) {
            quoted = true;
        } else if (c == ',') {
            fields.emplace_back();
        } else if (c == '\n') {
            ++line;
            break;
        } else if (c != '\r') {
            fields.back() += c;
        }
    }
    if (quoted)
        throw Error(name + ": line " + std::to_string(startLine) + ": unterminated quoted field");
    return fields;
}

double parseNumber(const std::string& field, const std::string& name, size_t line,
                   const char* column) {
    const std::string where =
        name + ": line " + std::to_string(line) + ": " + column + " = '" + field + "'";
    if (field.empty()) throw Error(where + " is empty");
    char* end = nullptr;
    errno = 0;
    const double value = std::strtod(field.c_str(), &end);
    if (end != field.c_str() + field.size()) throw Error(where + " is not a number");
    if (!std::isfinite(value) || errno == ERANGE) throw Error(where + " is not finite");
    return value;
}

}  // namespace

std::string formatFacesCsv(const Scene& scene, const std::vector<std::vector<Rgb>>& radiosity,
                           const std::vector<std::vector<double>>& area,
                           const std::vector<std::vector<Rgb>>* stdError) {
    DC_CHECK_EQ(radiosity.size(), scene.objects.size());
    DC_CHECK_EQ(area.size(), scene.objects.size());
    if (stdError) DC_CHECK_EQ(stdError->size(), scene.objects.size());
    std::string out = stdError ? kHeaderSe : kHeader;
    out += '\n';
    for (size_t o = 0; o < scene.objects.size(); ++o) {
        const size_t polygons = scene.objects[o].polygonCount;
        DC_CHECK_EQ(radiosity[o].size(), polygons);
        DC_CHECK_EQ(area[o].size(), polygons);
        if (stdError) DC_CHECK_EQ((*stdError)[o].size(), polygons);
        for (size_t p = 0; p < polygons; ++p) {
            appendName(out, scene.objects[o].name);
            out += ',';
            out += std::to_string(p);
            out += ',';
            appendNumber(out, area[o][p]);
            for (int c = 0; c < 3; ++c) {
                out += ',';
                appendNumber(out, radiosity[o][p][c]);
            }
            if (stdError)
                for (int c = 0; c < 3; ++c) {
                    out += ',';
                    appendNumber(out, (*stdError)[o][p][c]);
                }
            out += '\n';
        }
    }
    return out;
}

FacesCsv parseFacesCsv(const std::string& text, const std::string& name) {
    FacesCsv table;
    size_t pos = 0, line = 1;
    std::vector<std::string> header = splitRecord(text, pos, line, name);
    std::string joined;
    for (size_t i = 0; i < header.size(); ++i) joined += (i ? "," : "") + header[i];
    if (joined == kHeaderSe)
        table.hasStdError = true;
    else if (joined != kHeader)
        throw Error(name + ": line 1: header '" + joined + "' is neither '" + kHeader + "' nor '" +
                    kHeaderSe + "'");
    const size_t columns = table.hasStdError ? 9 : 6;
    static const char* const kColumnNames[] = {"object", "face", "area", "r",   "g",
                                               "b",      "se_r", "se_g", "se_b"};
    while (pos < text.size()) {
        const size_t recordLine = line;
        std::vector<std::string> fields = splitRecord(text, pos, line, name);
        if (fields.size() == 1 && fields[0].empty()) continue;  // blank line
        if (fields.size() != columns)
            throw Error(name + ": line " + std::to_string(recordLine) + ": expected " +
                        std::to_string(columns) + " columns, got " + std::to_string(fields.size()));
        FacesCsvRow row;
        row.line = recordLine;
        row.object = fields[0];
        const double face = parseNumber(fields[1], name, recordLine, kColumnNames[1]);
        if (face < 0 || face != std::floor(face) || face > 4294967295.0)
            throw Error(name + ": line " + std::to_string(recordLine) + ": face = '" + fields[1] +
                        "' is not a polygon index");
        row.face = uint32_t(face);
        row.area = parseNumber(fields[2], name, recordLine, kColumnNames[2]);
        if (row.area < 0)
            throw Error(name + ": line " + std::to_string(recordLine) + ": area = '" + fields[2] +
                        "' is negative");
        for (int c = 0; c < 3; ++c)
            row.radiosity[c] =
                parseNumber(fields[size_t(3 + c)], name, recordLine, kColumnNames[3 + c]);
        if (table.hasStdError)
            for (int c = 0; c < 3; ++c)
                row.stdError[c] =
                    parseNumber(fields[size_t(6 + c)], name, recordLine, kColumnNames[6 + c]);
        table.rows.push_back(std::move(row));
    }
    return table;
}

FacesCsv readFacesCsv(const std::filesystem::path& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error(path.string() + ": cannot read faces table");
    std::ostringstream text;
    text << in.rdbuf();
    if (in.bad()) throw Error(path.string() + ": read failed");
    return parseFacesCsv(text.str(), path.string());
}

}  // namespace dirclust::io
