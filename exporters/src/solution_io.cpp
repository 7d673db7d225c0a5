#include "dirclust/io/solution_io.h"

#include <cmath>
#include <cassert>
#include <cstring>
#include <fstream>
#include <sstream>

#include "dirclust/error.h"
#include "dirclust/io/output_stage.h"

namespace dirclust::io {

namespace {

constexpr char kMagic[8] = {'D', 'C', 'S', 'O', 'L', 'N', '\r', '\n'};
constexpr char kEnd[8] = {'D', 'C', 'S', 'O', 'L', 'E', 'N', 'D'};

class Writer {
public:
    void bytes(const void* p, size_t n) { m_out.append(static_cast<const char*>(p), n); }
    void u8(uint8_t v) { m_out.push_back(char(v)); }
    void u32(uint32_t v) {
        for (int i = 0; i < 4; ++i) m_out.push_back(char((v >> (8 * i)) & 0xFF));
    }
    void i32(int32_t v) { u32(uint32_t(v)); }
    void u64(uint64_t v) {
        for (int i = 0; i < 8; ++i) m_out.push_back(char((v >> (8 * i)) & 0xFF));
    }
    void f64(double v) {
        uint64_t bits;
        std::memcpy(&bits, &v, 8);
        u64(bits);
    }
    void vec3(const Vec3& v) { f64(v.x); f64(v.y); f64(v.z); }
    void rgb(const Rgb& v) { f64(v.r); f64(v.g); f64(v.b); }
    std::string& str() { return m_out; }
    void reserve(size_t n) { m_out.reserve(n); }

private:
    std::string m_out;
};

class Reader {
public:
    Reader(const std::string& bytes, const std::string& where) : m_b(bytes), m_where(where) {}
    void need(uint64_t n, const char* what) const {
        if (n > m_b.size() - m_pos)
            throw Error(m_where + ": truncated solution file (" + what + " needs " +
                        std::to_string(n) + " bytes at offset " + std::to_string(m_pos) +
                        ", " + std::to_string(m_b.size() - m_pos) + " left)");
    }
    uint8_t u8() {
        need(1, "byte");
        return uint8_t(m_b[m_pos++]);
    }
    uint32_t u32() {
        need(4, "u32");
        uint32_t v = 0;
        for (int i = 0; i < 4; ++i) v |= uint32_t(uint8_t(m_b[m_pos + size_t(i)])) << (8 * i);
        m_pos += 4;
        return v;
    }
    int32_t i32() { return int32_t(u32()); }
    uint64_t u64() {
        need(8, "u64");
        uint64_t v = 0;
        for (int i = 0; i < 8; ++i) v |= uint64_t(uint8_t(m_b[m_pos + size_t(i)])) << (8 * i);
        m_pos += 8;
        return v;
    }
    double f64() {
        const uint64_t bits = u64();
        double v;
        std::memcpy(&v, &bits, 8);
        return v;
    }
    Vec3 vec3() { const double x = f64(), y = f64(), z = f64(); return {x, y, z}; }
    Rgb rgb() { const double r = f64(), g = f64(), b = f64(); return {r, g, b}; }
    /// A count of records of `recordBytes` each that must fit in what is left.
    uint64_t count(uint64_t recordBytes, const char* section) {
        const uint64_t n = u64();
        if (recordBytes > 0 && n > (m_b.size() - m_pos) / recordBytes)
            throw Error(m_where + ": solution file section " + section + " claims " +
                        std::to_string(n) + " records, more than the file holds");
        return n;
    }
    void magic(const char* expected, const char* what) {
        need(8, what);
        if (std::memcmp(m_b.data() + m_pos, expected, 8) != 0)
            throw Error(m_where + ": " + what);
        m_pos += 8;
    }
    bool atEnd() const { return m_pos == m_b.size(); }

private:
    const std::string& m_b;
    std::string m_where;
    size_t m_pos = 0;
};

constexpr uint64_t kElementBytes = 4 + 4 + 1 + 12 * 8 + 8 * 8 + 3 * 8 + 8 + 3 * 8 + 3 * 8 + 4;

}  // namespace

std::string serializeSolution(const Solution& s) {
    // The exact size first: appending to a growing string would hold the old and the new
    // buffer at once (heaptrack: 47 MB of a 169 MB peak on a 64k-polygon solve).
    size_t size = 8 + 4 + 4 + 8 + s.elements.size() * kElementBytes + 8;
    for (const auto& v : s.faceElementBegin) size += 8 + 4 * v.size();
    size += 8;
    for (const auto& v : s.polygonRadiosity) size += 8 + 24 * v.size();
    size += 8;
    for (const auto& v : s.polygonArea) size += 8 + 8 * v.size();
    size += 8;
    for (const GlossyIntensity& g : s.glossy) size += 4 + 8 + 24 * g.coefficients.size();
    size += 8 + 96 * s.incidentSh1.size() + 8;
    Writer w;
    w.reserve(size);
    w.bytes(kMagic, 8);
    w.u32(kSolutionFormatVersion);
    w.u32(0);
    w.u64(s.elements.size());
    for (const SolutionElement& e : s.elements) {
        w.u32(e.object);
        w.u32(e.face);
        w.u8(e.count);
        for (const Vec3& c : e.corners) w.vec3(c);
        for (const Vec2& p : e.param) { w.f64(p.u); w.f64(p.v); }
        w.vec3(e.normal);
        w.f64(e.area);
        w.rgb(e.radiosity);
        w.rgb(e.irradiance);
        w.i32(e.glossy);
    }
    w.u64(s.faceElementBegin.size());
    for (const auto& v : s.faceElementBegin) {
        w.u64(v.size());
        for (uint32_t x : v) w.u32(x);
    }
    w.u64(s.polygonRadiosity.size());
    for (const auto& v : s.polygonRadiosity) {
        w.u64(v.size());
        for (const Rgb& x : v) w.rgb(x);
    }
    w.u64(s.polygonArea.size());
    for (const auto& v : s.polygonArea) {
        w.u64(v.size());
        for (double x : v) w.f64(x);
    }
    w.u64(s.glossy.size());
    for (const GlossyIntensity& g : s.glossy) {
        w.i32(g.order);
        w.u64(g.coefficients.size());
        for (const Rgb& c : g.coefficients) w.rgb(c);
    }
    w.u64(s.incidentSh1.size());
    for (const auto& sh : s.incidentSh1)
        for (const Rgb& c : sh) w.rgb(c);
    w.bytes(kEnd, 8);
    assert(w.str().size() == size);
    return std::move(w.str());
}

Solution deserializeSolution(const std::string& bytes, const std::string& where) {
    Reader r(bytes, where);
    r.magic(kMagic, "not a dirclust solution file (bad magic)");
    const uint32_t version = r.u32();
    if (version != kSolutionFormatVersion)
        throw Error(where + ": solution file version " + std::to_string(version) +
                    " is not supported (this build reads version " +
                    std::to_string(kSolutionFormatVersion) + ")");
    r.u32();
    Solution s;
    const uint64_t ne = r.count(kElementBytes, "elements");
    s.elements.resize(ne);
    for (uint64_t i = 0; i < ne; ++i) {
        SolutionElement& e = s.elements[i];
        e.object = r.u32();
        e.face = r.u32();
        e.count = r.u8();
        if (e.count != 3 && e.count != 4)
            throw Error(where + ": element " + std::to_string(i) + " has " +
                        std::to_string(e.count) + " corners (expected 3 or 4)");
        for (Vec3& c : e.corners) c = r.vec3();
        for (Vec2& p : e.param) { p.u = r.f64(); p.v = r.f64(); }
        e.normal = r.vec3();
        e.area = r.f64();
        e.radiosity = r.rgb();
        e.irradiance = r.rgb();
        e.glossy = r.i32();
    }
    const uint64_t nf = r.count(8, "faceElementBegin");
    s.faceElementBegin.resize(nf);
    for (auto& v : s.faceElementBegin) {
        v.resize(r.count(4, "faceElementBegin"));
        for (uint32_t& x : v) x = r.u32();
    }
    const uint64_t np = r.count(8, "polygonRadiosity");
    s.polygonRadiosity.resize(np);
    for (auto& v : s.polygonRadiosity) {
        v.resize(r.count(24, "polygonRadiosity"));
        for (Rgb& x : v) x = r.rgb();
    }
    const uint64_t na = r.count(8, "polygonArea");
    s.polygonArea.resize(na);
    for (auto& v : s.polygonArea) {
        v.resize(r.count(8, "polygonArea"));
        for (double& x : v) x = r.f64();
    }
    const uint64_t ng = r.count(12, "glossy");
    s.glossy.resize(ng);
    for (uint64_t i = 0; i < ng; ++i) {
        GlossyIntensity& g = s.glossy[i];
        g.order = r.i32();
        const uint64_t nc = r.count(24, "glossy coefficients");
        if (g.order < 0 || g.order > 64 || nc != uint64_t((g.order + 1) * (g.order + 1)))
            throw Error(where + ": glossy entry " + std::to_string(i) + " has order " +
                        std::to_string(g.order) + " and " + std::to_string(nc) +
                        " coefficients per channel (expected (order+1)^2)");
        g.coefficients.resize(nc);
        for (Rgb& c : g.coefficients) c = r.rgb();
    }
    const uint64_t nsh = r.count(12 * 8, "incidentSh1");
    s.incidentSh1.resize(nsh);
    for (auto& sh : s.incidentSh1)
        for (Rgb& c : sh) c = r.rgb();
    r.magic(kEnd, "solution file has no end marker (truncated or corrupt)");
    if (!r.atEnd()) throw Error(where + ": trailing bytes after the solution end marker");
    for (size_t i = 0; i < s.elements.size(); ++i)
        if (s.elements[i].glossy >= int64_t(s.glossy.size()) || s.elements[i].glossy < -1)
            throw Error(where + ": element " + std::to_string(i) + " refers to glossy entry " +
                        std::to_string(s.elements[i].glossy) + " of " +
                        std::to_string(s.glossy.size()));
    return s;
}

void saveSolution(const Solution& solution, const std::filesystem::path& file) {
    writeFileAtomic(file, serializeSolution(solution));
}

Solution loadSolution(const std::filesystem::path& file) {
    std::ifstream in(file, std::ios::binary);
    if (!in) throw Error(file.string() + ": cannot open solution file");
    std::ostringstream ss;
    ss << in.rdbuf();
    if (in.bad()) throw Error(file.string() + ": read failed");
    return deserializeSolution(ss.str(), file.string());
}

void checkSolutionMatchesScene(const Scene& scene, const Solution& solution,
                               const std::string& where) {
    for (size_t i = 0; i < solution.elements.size(); ++i) {
        const SolutionElement& e = solution.elements[i];
        if (e.object >= scene.objects.size() || e.face >= scene.objects[e.object].faces.size())
            throw Error(where + ": element " + std::to_string(i) + " refers to object " +
                        std::to_string(e.object) + " face " + std::to_string(e.face) +
                        ", which the scene " + scene.path + " does not have (solution of "
                        "another scene?)");
    }
    if (!solution.polygonRadiosity.empty() && solution.polygonRadiosity.size() != scene.objects.size())
        throw Error(where + ": per-polygon radiosity for " +
                    std::to_string(solution.polygonRadiosity.size()) + " objects, the scene " +
                    scene.path + " has " + std::to_string(scene.objects.size()));
    if (!solution.incidentSh1.empty() && solution.incidentSh1.size() != solution.elements.size())
        throw Error(where + ": incidentSh1 has " + std::to_string(solution.incidentSh1.size()) +
                    " entries for " + std::to_string(solution.elements.size()) + " elements");
}

}  // namespace dirclust::io
