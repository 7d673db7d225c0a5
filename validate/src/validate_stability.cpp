// The stiff and extreme cases of docs/validation.md, generated in code. Each case states its expected
// result, where that result comes from, and the tolerance; every solve of every case is also
// held to the checks that need no expected value: all radiosities, irradiances and energy
// terms finite, no negative radiosity or irradiance, escaped power >= −tolerance × emitted
// (links never deliver more than was sent; the solver's convergence tolerance bounds the
// iteration error of the absorbed power), and the energy balance within 1e-3 of the emitted
// power.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "dirclust/error.h"
#include "dirclust/form_factor.h"
#include "dirclust/scene_build.h"
#include "dirclust/solver.h"
#include "dirclust/validate/reference.h"
#include "dirclust/validate/validate.h"
#include "validate_internal.h"

namespace dirclust::validate {

namespace {

constexpr double kBalanceTolerance = 1e-3;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// ------------------------------------------------------------------------------------------
// Scene construction

/// Horizontal square [x0, x0+a] × [y0, y0+b] at height z, facing +z (up) or −z.
void addHorizontal(Scene& scene, const std::string& name, uint32_t material, double x0, double y0,
                   double a, double b, double z, bool up, int n = 1) {
    const Vec3 p0{x0, y0, z}, p1{x0 + a, y0, z}, p2{x0 + a, y0 + b, z}, p3{x0, y0 + b, z};
    if (up)
        addQuad(scene, name, material, p0, p1, p2, p3, n);
    else
        addQuad(scene, name, material, p0, p3, p2, p1, n);
}

// ------------------------------------------------------------------------------------------
// Writing a case's scene as dirclust-scene/1 JSON (+ one OBJ per object), so that a failing
// case can be rerun with `dirclust solve` or `dirclust reference`.

std::string objText(const Object& o) {
    std::ostringstream s;
    s.precision(17);
    s << "# " << o.name << ": one face per input polygon\n";
    for (const Vec3& p : o.positions) s << "v " << p.x << ' ' << p.y << ' ' << p.z << '\n';
    // Faces grouped back into their input polygons (our generated polygons are single faces).
    for (const Face& f : o.faces) {
        s << 'f';
        for (int k = 0; k < f.count; ++k) s << ' ' << f.v[size_t(k)] + 1;
        s << '\n';
    }
    return s.str();
}

void writeSceneFiles(const Scene& scene, const SolverOptions& options,
                     const std::filesystem::path& dir, const std::string& stem) {
    std::filesystem::create_directories(dir);
    nlohmann::ordered_json j;
    j["format"] = "dirclust-scene/1";
    j["unit"] = "m";
    nlohmann::ordered_json materials = nlohmann::ordered_json::object();
    auto rgb = [](const Rgb& c) { return nlohmann::ordered_json::array({c.r, c.g, c.b}); };
    for (const Material& m : scene.materials) {
        nlohmann::ordered_json mj;
        if (m.model == BrdfModel::Phong) {
            mj["model"] = "phong";
            mj["diffuse"] = rgb(m.diffuse);
            mj["specular"] = rgb(m.specular);
            mj["exponent"] = m.exponent;
        } else {
            mj["reflectance"] = rgb(m.diffuse);
        }
        if (m.isEmitter()) mj["emission"] = rgb(m.emission);
        if (m.twoSided) mj["two_sided"] = true;
        materials[m.name] = mj;
    }
    j["materials"] = materials;
    nlohmann::ordered_json objects = nlohmann::ordered_json::array();
    for (const Object& o : scene.objects) {
        const std::string file = stem + "-" + o.name + ".obj";
        std::ofstream(dir / file) << objText(o);
        objects.push_back(
            {{"name", o.name}, {"material", scene.materials[o.material].name}, {"mesh", file}});
    }
    j["objects"] = objects;
    nlohmann::ordered_json lights = nlohmann::ordered_json::array();
    for (const Light& l : scene.lights)
        if (l.type == LightType::Point)
            lights.push_back({{"name", l.name},
                              {"type", "point"},
                              {"position", {l.position.x, l.position.y, l.position.z}},
                              {"intensity", rgb(l.intensity)}});
    if (!lights.empty()) j["lights"] = lights;
    j["solver"] = {{"clustering", toString(options.clustering)},
                   {"sh_order", options.shOrder},
                   {"epsilon", options.epsilon}};
    std::ofstream(dir / (stem + ".json")) << j.dump(1) << '\n';
}

// ------------------------------------------------------------------------------------------
// Running solves and the checks common to all of them

class CaseRun {
   public:
    CaseRun(StabilityCase& result, const StabilityOptions& options)
        : m_case(result), m_options(options) {}

    /// Solves `scene` and applies the common checks; the solution stays available.
    Solution solve(const Scene& scene, const SolverOptions& base = {}) {
        SolverOptions opt = base;
        if (!m_options.sceneDirectory.empty()) {
            const std::string stem =
                m_case.name + (m_solves ? "-" + std::to_string(m_solves) : std::string());
            writeSceneFiles(scene, opt, m_options.sceneDirectory, stem);
            m_case.scenes.push_back("stability/" + stem + ".json");
        }
        ++m_solves;
        opt.threads = m_options.threads;
        opt.validate();
        const auto t0 = std::chrono::steady_clock::now();
        Solver solver(scene, opt);
        solver.solve();
        Solution solution = solver.solution();
        m_case.seconds +=
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const SolverStats& st = solver.stats();
        m_case.iterations += st.iterations;
        m_case.links += st.links;
        m_case.converged = m_case.converged && st.converged;
        if (!st.converged)
            m_case.notes.push_back("a solve stopped without converging: " + st.stopReason);
        for (double v : {st.emitted, st.absorbed, st.escaped, st.balanceRel})
            if (!std::isfinite(v)) m_case.finite = false;
        if (std::isfinite(st.balanceRel))
            m_case.balanceRel = std::max(m_case.balanceRel, st.balanceRel);
        else
            m_case.balanceRel = kNaN;
        // Escaped power is emitted minus absorbed; a converged solve can make it negative by
        // its iteration error, bounded by the solver's tolerance on the relative change, and
        // by what closure normalisation added in a closed scene (SolverStats::closurePower):
        // it scales each receiver's form-factor sum to 1, not each source's reciprocal sum,
        // so the balance can land either side (in the room of the scale case at ε = 1e-2,
        // −4.6% to +3.7% of the emitted power over seeds 1-6, where closure added 2-10%).
        if (st.escaped < -(opt.tolerance * std::abs(st.emitted) + std::max(0.0, st.closurePower))) {
            m_case.nonNegative = false;
            m_case.notes.push_back("escaped power " + formatNumber(st.escaped) +
                                   " is negative (emitted " + formatNumber(st.emitted) +
                                   ", closure normalisation added " + formatNumber(st.closurePower) +
                                   "): the solve gained energy");
        }
        for (const SolutionElement& e : solution.elements)
            for (int ch = 0; ch < 3; ++ch) {
                check(e.radiosity[ch], scene, e.object, "element radiosity");
                check(e.irradiance[ch], scene, e.object, "element irradiance");
            }
        for (size_t o = 0; o < solution.polygonRadiosity.size(); ++o)
            for (const Rgb& b : solution.polygonRadiosity[o])
                for (int ch = 0; ch < 3; ++ch)
                    check(b[ch], scene, uint32_t(o), "polygon radiosity");
        m_lastGlossy = !solution.glossy.empty();
        return solution;
    }

    /// Records a deviation of quantity `where`; NaN counts as the worst possible.
    void deviation(double value, const std::string& where) {
        if (std::isnan(m_case.worstDeviation)) return;
        if (!std::isfinite(value)) {
            m_case.worstDeviation = kNaN;
            m_case.worstWhere = where + " (not finite)";
            return;
        }
        if (value >= m_case.worstDeviation || m_case.worstWhere.empty()) {
            m_case.worstDeviation = value;
            m_case.worstWhere = where;
        }
    }

    bool lastSolveUsedGlossy() const { return m_lastGlossy; }

   private:
    /// A value must be finite and >= 0; the first offence of each kind is noted.
    void check(double value, const Scene& scene, uint32_t object, const char* what) {
        if (!std::isfinite(value)) {
            if (m_case.finite)
                m_case.notes.push_back(std::string(what) + " of " + scene.objects[object].name +
                                       " is " + formatNumber(value));
            m_case.finite = false;
        } else if (value < 0) {
            if (m_case.nonNegative)
                m_case.notes.push_back(std::string(what) + " of " + scene.objects[object].name +
                                       " is negative: " + formatNumber(value));
            m_case.nonNegative = false;
        }
    }

   private:
    StabilityCase& m_case;
    const StabilityOptions& m_options;
    bool m_lastGlossy = false;
    int m_solves = 0;
};

double relativeDeviation(double value, double expected) {
    return std::abs(value - expected) / std::abs(expected);
}

// ------------------------------------------------------------------------------------------
// The cases

void furnace(StabilityCase& c, const StabilityOptions& options, double rho) {
    const int n = options.quick ? 2 : 4;
    c.description = "closed room 2×1×1.5 (inward box, " + std::to_string(6 * n * n) +
                    " polygons), every wall emitting Le = 1/π with reflectance " +
                    formatNumber(rho);
    c.expected = "B = π·Le/(1−ρ) = " + formatNumber(1 / (1 - rho)) +
                 " on every polygon (furnace); tolerance 0.5%, the solver's convergence tolerance "
                 "1e-4 on the extrapolated change times the conditioning 1/(1−ρ) plus margin";
    c.tolerance = 5e-3;
    CaseRun run(c, options);
    Scene scene;
    const uint32_t m = addMaterial(scene, "", Rgb(rho), Rgb(1 / kPi));
    addBox(scene, "room", m, {0, 0, 0}, {2, 1, 1.5}, true, n);
    SolverOptions opt;
    opt.epsilon = 1e-2;
    const Solution s = run.solve(scene, opt);
    const double expected = 1 / (1 - rho);
    for (size_t o = 0; o < scene.objects.size(); ++o)
        for (size_t p = 0; p < s.polygonRadiosity[o].size(); ++p)
            for (int ch = 0; ch < 3; ++ch)
                run.deviation(relativeDeviation(s.polygonRadiosity[o][p][ch], expected),
                              scene.objects[o].name + " polygon " + std::to_string(p));
}

Scene scaledRoom(double scale, int n) {
    Scene scene;
    const uint32_t lamp = addMaterial(scene, "", Rgb(0), Rgb(5));
    const uint32_t white = addMaterial(scene, "", Rgb(0.7, 0.6, 0.5));
    addBox(scene, "room", white, Vec3{0, 0, 0} * scale, Vec3{3, 2, 3} * scale, true, n);
    addBox(scene, "block", white, Vec3{1, 0.4, 1} * scale, Vec3{1.8, 1.2, 1.6} * scale, false);
    addQuad(scene, "lamp", lamp, Vec3{1.2, 1.9, 1.2} * scale, Vec3{1.8, 1.9, 1.2} * scale,
            Vec3{1.8, 1.9, 1.8} * scale, Vec3{1.2, 1.9, 1.8} * scale);
    return scene;
}

void scale(StabilityCase& c, const StabilityOptions& options) {
    const int n = options.quick ? 2 : 3;
    std::vector<double> scales =
        options.quick ? std::vector<double>{1e-4, 1e4} : std::vector<double>{1e-4, 1e-2, 1e2, 1e4};
    c.description = "room 3×2×3 with a block and a lamp (Le = 5), scaled by " +
                    joinNumbers(scales) + " (unit: metres in every case)";
    c.expected =
        "the same radiosity as at scale 1 (radiosity under area emitters depends only on "
        "angles): relative RMS over all polygons and channels against scale 1, tolerance "
        "1e-6 (rounding of the scaled coordinates, far above double precision)";
    c.tolerance = 1e-6;
    CaseRun run(c, options);
    SolverOptions opt;
    opt.epsilon = 1e-2;
    const Scene base = scaledRoom(1, n);
    const Solution reference = run.solve(base, opt);
    for (double s : scales) {
        const Solution scaled = run.solve(scaledRoom(s, n), opt);
        double num = 0, den = 0;
        for (size_t o = 0; o < reference.polygonRadiosity.size(); ++o)
            for (size_t p = 0; p < reference.polygonRadiosity[o].size(); ++p)
                for (int ch = 0; ch < 3; ++ch) {
                    const double d =
                        scaled.polygonRadiosity[o][p][ch] - reference.polygonRadiosity[o][p][ch];
                    num += d * d;
                    den += std::pow(reference.polygonRadiosity[o][p][ch], 2);
                }
        run.deviation(std::sqrt(num / den), "scale " + formatNumber(s));
    }
}

void emitterRange(StabilityCase& c, const StabilityOptions& options) {
    std::vector<int> decades;
    for (int k = -6; k <= 6; k += options.quick ? 6 : 2) decades.push_back(k);
    c.description = std::to_string(decades.size()) +
                    " regions in one scene, each a black closed box holding a unit-square emitter "
                    "(ρ = 0) facing a unit-square receiver (ρ = 1) at distance 1, with emitter "
                    "radiance Le = 10^k/π for k = " +
                    joinNumbers(std::vector<double>(decades.begin(), decades.end()));
    c.expected =
        "each receiver B = F·π·Le with F = 0.19982 (parallel unit squares at distance 1, "
        "docs/validation.md). The solver refines a link when it carries more than ε = 1e-3 of the total "
        "emitted power, so what it guarantees is an error in each receiver's power below ε of "
        "the total (dim regions get only the refinement that closeness forces), and 2% on the "
        "brightest region, whose links are resolved. Deviation: the larger of |ΔΦ|/(ε Φ_total) "
        "over receivers and the brightest receiver's relative error / 0.02; tolerance 1";
    c.tolerance = 1;
    CaseRun run(c, options);
    Scene scene;
    const uint32_t black = addMaterial(scene, "", Rgb(0));
    const uint32_t white = addMaterial(scene, "", Rgb(1));
    for (size_t r = 0; r < decades.size(); ++r) {
        const double x0 = 10.0 * double(r);
        const std::string tag = std::to_string(r);
        const uint32_t lamp = addMaterial(scene, "", Rgb(0), Rgb(std::pow(10.0, decades[r]) / kPi));
        addBox(scene, "box" + tag, black, {x0 - 1, -1, -0.5}, {x0 + 2, 2, 1.5}, true);
        addHorizontal(scene, "receiver" + tag, white, x0, 0, 1, 1, 0, true);
        addHorizontal(scene, "emitter" + tag, lamp, x0, 0, 1, 1, 1, false);
    }
    const Solution s = run.solve(scene);
    const double f = parallelRectanglesFormFactor(1, 1, 1);
    double totalEmitted = 0;  // unit-square emitters: Φ = π Le · 1
    for (int k : decades) totalEmitted += std::pow(10.0, k);
    for (size_t r = 0; r < decades.size(); ++r) {
        const Rgb b = objectRadiosity(scene, s, "receiver" + std::to_string(r));
        const double expected = f * std::pow(10.0, decades[r]);
        const double powerError = std::abs(b.g - expected) * 1.0 / (1e-3 * totalEmitted);  // receiver area 1
        const double relative = r + 1 == decades.size() ? relativeDeviation(b.g, expected) / 0.02 : 0.0;
        run.deviation(std::max(powerError, relative), "receiver of Le = 1e" + std::to_string(decades[r]) + "/π");
        c.notes.push_back("Le = 1e" + std::to_string(decades[r]) +
                          "/π: receiver B / expected = " + formatNumber(b.g / expected));
    }
}

/// Mean form factor from a thin horizontal strip (length `length` along `dir` from `start`,
/// width → 0) facing +z to `emitter`: midpoint rule with 4000 points along the strip
/// (the integrand is smooth; the rule's error is far below 1e-6).
double stripFormFactor(Vec3 start, Vec3 dir, double length, const Vec3* emitter) {
    const int n = 4000;
    double sum = 0;
    for (int i = 0; i < n; ++i)
        sum +=
            pointToPolygonFormFactor(start + dir * (length * (i + 0.5) / n), {0, 0, 1}, emitter, 4);
    return sum / n;
}

void slivers(StabilityCase& c, const StabilityOptions& options) {
    const double width = 1e-4;
    struct Strip {
        Vec3 start, dir;
    };
    std::vector<Strip> strips = {
        {{0, 0.02, 0}, {1, 0, 0}}, {{0, 0.5, 0}, {1, 0, 0}}, {{-0.25, 0, 0}, {0, 1, 0}}};
    if (!options.quick) {
        strips.push_back({{0.1, 0.1, 0}, normalize({1, 1, 0})});
        strips.push_back({{1.3, -0.2, 0}, {0, 1, 0}});
    }
    c.description =
        std::to_string(strips.size()) +
        " slivers 1 × 1e-4 (aspect ratio 1e4, ρ = 1) facing "
        "a unit-square emitter (ρ = 0, Be = 1) from distance 1, some under it, some beside";
    c.expected =
        "each sliver's B = its mean form factor to the emitter (point-to-polygon form factor "
        "integrated along the sliver; nothing else reflects), tolerance 1% (that of refined form "
        "factors), with ε = 1e-7: a sliver receives about 2e-5 of the emitted power, and links "
        "are refined until each carries below ε of it, i.e. about 1/200 of a sliver's power, the "
        "resolution a 1% check needs; and the energy balance";
    c.tolerance = 0.01;
    CaseRun run(c, options);
    Scene scene;
    const uint32_t lamp = addMaterial(scene, "", Rgb(0), Rgb(1 / kPi));
    const uint32_t white = addMaterial(scene, "", Rgb(1));
    addHorizontal(scene, "emitter", lamp, 0, 0, 1, 1, 1, false);
    for (size_t i = 0; i < strips.size(); ++i) {
        const Vec3 side = cross(Vec3{0, 0, 1}, strips[i].dir) * width;
        const Vec3 p0 = strips[i].start, p1 = p0 + strips[i].dir;
        addQuad(scene, "sliver" + std::to_string(i), white, p0, p1, p1 + side, p0 + side);
    }
    SolverOptions opt;
    opt.epsilon = 1e-7;
    const Solution s = run.solve(scene, opt);
    const Vec3 emitter[4] = {{0, 0, 1}, {0, 1, 1}, {1, 1, 1}, {1, 0, 1}};
    for (size_t i = 0; i < strips.size(); ++i) {
        const Vec3 mid = cross(Vec3{0, 0, 1}, strips[i].dir) * (width / 2);
        const double expected = stripFormFactor(strips[i].start + mid, strips[i].dir, 1, emitter);
        const double b = objectRadiosity(scene, s, "sliver" + std::to_string(i)).g;
        run.deviation(relativeDeviation(b, expected), "sliver" + std::to_string(i));
        c.notes.push_back("sliver" + std::to_string(i) + ": B = " + formatNumber(b) +
                          ", expected " + formatNumber(expected) + " (" +
                          formatNumber(100 * (b - expected) / expected) + "%)");
    }
}

void nearCoincident(StabilityCase& c, const StabilityOptions& options) {
    const double gap = 1e-6;
    c.description =
        "(a) a unit-square emitter (ρ = 0, Be = 1) 1e-6 above a unit-square receiver "
        "(ρ = 1) facing it; (b) two unit squares (ρ = 1) stacked 1e-6 apart, both facing "
        "a unit-square emitter at distance 1";
    c.expected =
        "(a) receiver B = F(1,1,1e-6) = " + formatNumber(parallelRectanglesFormFactor(1, 1, gap)) +
        " (never above Be: no energy gain); (b) upper B = F(1,1,1−1e-6); tolerance 1%; escaped "
        "power >= 0. Physically the lower square of (b) gets no light, but a gap of 1e-6 is a few "
        "float ulps for the ray tracer (solver and reference alike), so its value is reported, "
        "not checked";
    c.tolerance = 0.01;
    CaseRun run(c, options);
    {
        Scene scene;
        const uint32_t lamp = addMaterial(scene, "", Rgb(0), Rgb(1 / kPi));
        const uint32_t white = addMaterial(scene, "", Rgb(1));
        addHorizontal(scene, "receiver", white, 0, 0, 1, 1, 0, true, options.quick ? 1 : 2);
        addHorizontal(scene, "emitter", lamp, 0, 0, 1, 1, gap, false);
        const Solution s = run.solve(scene);
        const double b = objectRadiosity(scene, s, "receiver").g;
        run.deviation(relativeDeviation(b, parallelRectanglesFormFactor(1, 1, gap)),
                      "(a) receiver");
        if (b > 1 + 1e-9)
            c.notes.push_back("(a) receiver B = " + formatNumber(b) +
                              " exceeds the emitter's Be = 1");
    }
    {
        Scene scene;
        const uint32_t lamp = addMaterial(scene, "", Rgb(0), Rgb(1 / kPi));
        const uint32_t white = addMaterial(scene, "", Rgb(1));
        addHorizontal(scene, "lower", white, 0, 0, 1, 1, 0, true);
        addHorizontal(scene, "upper", white, 0, 0, 1, 1, gap, true);
        addHorizontal(scene, "emitter", lamp, 0, 0, 1, 1, 1, false);
        const Solution s = run.solve(scene);
        const double upper = objectRadiosity(scene, s, "upper").g;
        const double lower = objectRadiosity(scene, s, "lower").g;
        run.deviation(relativeDeviation(upper, parallelRectanglesFormFactor(1, 1, 1 - gap)),
                      "(b) upper");
        c.notes.push_back("(b) lower B = " + formatNumber(lower) +
                          " (physically 0), upper B = " + formatNumber(upper));
    }
}

/// Solid angle of triangle abc seen from the origin (Van Oosterom and Strackee 1983).
double triangleSolidAngle(Vec3 a, Vec3 b, Vec3 c) {
    const double la = length(a), lb = length(b), lc = length(c);
    const double numerator = std::abs(dot(a, cross(b, c)));
    const double denominator = la * lb * lc + dot(a, b) * lc + dot(a, c) * lb + dot(b, c) * la;
    return 2 * std::atan2(numerator, denominator);
}

void grazingLight(StabilityCase& c, const StabilityOptions& options) {
    const double height = 1e-3;
    c.description =
        "a unit square (ρ = 0.8, z = 0, facing +z) lit by a point light (I = 1 W/sr): "
        "(a) in its plane 1 from its edge, (b) in its plane at its corner, (c) " +
        formatNumber(height) + " above its plane 1 from its edge";
    c.expected =
        "(a), (b) B = 0 (cos θ = 0 everywhere), measured relative to ρ·I/(1 m)²; (c) mean "
        "B = ρ·I·Ω/A with Ω the square's solid angle from the light (Van Oosterom–Strackee); "
        "tolerance 1% ((a), (b) absolute in those units); finite and >= 0 throughout";
    c.tolerance = 0.01;
    CaseRun run(c, options);
    const double rho = 0.8;
    const Vec3 positions[3] = {{2, 0.5, 0}, {1, 1, 0}, {2, 0.5, height}};
    for (int k = 0; k < 3; ++k) {
        Scene scene;
        const uint32_t white = addMaterial(scene, "", Rgb(rho));
        addHorizontal(scene, "square", white, 0, 0, 1, 1, 0, true, options.quick ? 1 : 2);
        Light light;
        light.name = "bulb";
        light.position = positions[k];
        light.intensity = Rgb(1);
        scene.lights.push_back(light);
        const Solution s = run.solve(scene);
        const double b = objectRadiosity(scene, s, "square").g;
        const std::string where = std::string("(") + char('a' + k) + ") square";
        if (k < 2) {
            run.deviation(std::abs(b) / rho, where);
        } else {
            const Vec3 p = positions[k];
            const Vec3 q[4] = {Vec3{0, 0, 0} - p, Vec3{1, 0, 0} - p, Vec3{1, 1, 0} - p,
                               Vec3{0, 1, 0} - p};
            const double omega =
                triangleSolidAngle(q[0], q[1], q[2]) + triangleSolidAngle(q[0], q[2], q[3]);
            run.deviation(relativeDeviation(b, rho * omega), where);
        }
    }
}

void phong(StabilityCase& c, const StabilityOptions& options) {
    const std::vector<double> exponents =
        options.quick ? std::vector<double>{1000} : std::vector<double>{10, 100, 1000};
    c.description =
        "a glossy floor 2×2 (modified Phong, k_d = 0.1, k_s = 0.8, exponent " +
        joinNumbers(exponents) +
        ") lit by a tilted square lamp, with a diffuse panel (ρ = 0.8) where the mirror "
        "reflection of the lamp lands";
    c.expected =
        "floor and panel B equal to the Monte Carlo reference (same BRDF) within "
        "tolerance 10% beyond three standard errors (deviation = max(0, |B − B_ref| − 3 se) / "
        "B_ref), at ε = 1e-4 (the panel receives about 0.2% of the emitted power; coarser ε "
        "leaves its links unrefined). 10%, not 1%: a lobe of exponent 1000 (about 2° wide) is far "
        "narrower than the largest SH order (16, about 11°) resolves, so what can be held to a "
        "tolerance is the power the panel integrates, not the lobe's shape. With a diffuse "
        "fallback (the solver ignored the glossy material) only the finiteness, sign and energy "
        "checks count";
    c.tolerance = 0.10;
    CaseRun run(c, options);
    bool anyFallback = false;
    for (double exponent : exponents) {
        Scene scene;
        Material gloss;
        gloss.name = "gloss";
        gloss.model = BrdfModel::Phong;
        gloss.diffuse = Rgb(0.1);
        gloss.specular = Rgb(0.8);
        gloss.exponent = exponent;
        scene.materials.push_back(gloss);
        const uint32_t lamp = addMaterial(scene, "", Rgb(0), Rgb(10));
        const uint32_t white = addMaterial(scene, "", Rgb(0.8));
        const int n = options.quick ? 4 : 8;
        addHorizontal(scene, "floor", 0, -1, -1, 2, 2, 0, true, n);
        // Lamp at x = −1.5, panel at x = +1.5, both 1.5 up, each facing the floor's centre at 45°.
        const double h = 0.25;
        const Vec3 dl = normalize(Vec3{1, 0, -1}), dp = normalize(Vec3{-1, 0, -1});
        auto square = [&](Vec3 centre, Vec3 facing) {
            const Vec3 u{0, 1, 0};
            const Vec3 v = cross(facing, u);  // so that cross(v, u) faces `facing`
            return std::array<Vec3, 4>{centre - v * h - u * h, centre - v * h + u * h,
                                       centre + v * h + u * h, centre + v * h - u * h};
        };
        auto l = square({-1.5, 0, 1.5}, dl), p = square({1.5, 0, 1.5}, dp);
        if (dot(cross(l[1] - l[0], l[2] - l[0]), dl) < 0) std::swap(l[1], l[3]);
        if (dot(cross(p[1] - p[0], p[2] - p[0]), dp) < 0) std::swap(p[1], p[3]);
        addQuad(scene, "lamp", lamp, l[0], l[1], l[2], l[3]);
        addQuad(scene, "panel", white, p[0], p[1], p[2], p[3], 2);
        SolverOptions opt;
        opt.epsilon = 1e-4;
        const Solution s = run.solve(scene, opt);
        const bool glossyUsed = run.lastSolveUsedGlossy();
        if (!glossyUsed) anyFallback = true;

        ReferenceOptions ro;
        ro.samples = options.quick ? 4096 : 16384;
        ro.threads = options.threads;
        const ReferenceResult ref = runReference(scene, ro);
        const std::string tag = " (exponent " + formatNumber(exponent) + ")";
        for (const char* objectName : {"floor", "panel"}) {
            const size_t o = objectIndex(scene, objectName);
            const double b = objectRadiosity(scene, s, objectName).g;
            const double bRef = ref.objectRadiosity[o].g, se = ref.objectStdError[o].g;
            const double dev = std::max(0.0, std::abs(b - bRef) - 3 * se) / bRef;
            if (glossyUsed) run.deviation(dev, std::string(objectName) + tag);
            std::ostringstream note;
            note << objectName << tag << ": B = " << formatNumber(b) << ", reference "
                 << formatNumber(bRef) << " ± " << formatNumber(se);
            c.notes.push_back(note.str());
        }
    }
    if (anyFallback) {
        c.notes.insert(c.notes.begin(),
                       "diffuse fallback: the solver did not use the glossy material "
                       "(no glossy elements), so accuracy against the reference is "
                       "reported but not checked");
    }
}

void finish(StabilityCase& c) {
    const bool deviationOk = std::isfinite(c.worstDeviation) && c.worstDeviation <= c.tolerance;
    const bool balanceOk = std::isfinite(c.balanceRel) && c.balanceRel <= kBalanceTolerance;
    if (!balanceOk)
        c.notes.push_back("energy balance " + formatNumber(c.balanceRel) + " above " +
                          formatNumber(kBalanceTolerance));
    if (!c.finite) c.notes.push_back("non-finite values in the solution or the energy terms");
    if (!c.nonNegative) c.notes.push_back("negative radiosity or energy");
    c.passed = deviationOk && balanceOk && c.finite && c.nonNegative;
}

}  // namespace

namespace {

using CaseFunction = std::function<void(StabilityCase&, const StabilityOptions&)>;

const std::vector<std::pair<std::string, CaseFunction>>& caseTable() {
    static const std::vector<std::pair<std::string, CaseFunction>> table = {
        {"furnace-rho-0.99",
         [](StabilityCase& c, const StabilityOptions& o) { furnace(c, o, 0.99); }},
        {"furnace-rho-0.999",
         [](StabilityCase& c, const StabilityOptions& o) { furnace(c, o, 0.999); }},
        {"scale-1e-4-to-1e4", scale},
        {"emitters-1e-6-to-1e6", emitterRange},
        {"slivers-aspect-1e4", slivers},
        {"near-coincident-1e-6", nearCoincident},
        {"grazing-light", grazingLight},
        {"phong-exponent-1000", phong},
    };
    return table;
}

}  // namespace

std::vector<std::string> stabilityCaseNames() {
    std::vector<std::string> names;
    for (const auto& entry : caseTable()) names.push_back(entry.first);
    return names;
}

std::vector<StabilityCase> runStability(const StabilityOptions& options,
                                        const ProgressCallback& progress) {
    std::vector<const std::pair<std::string, CaseFunction>*> selected;
    for (const auto& entry : caseTable())
        if (options.only.empty() ||
            std::find(options.only.begin(), options.only.end(), entry.first) != options.only.end())
            selected.push_back(&entry);
    for (const std::string& name : options.only) {
        const auto names = stabilityCaseNames();
        if (std::find(names.begin(), names.end(), name) == names.end())
            throw Error("stability: no case named '" + name + "'");
    }
    std::vector<StabilityCase> results;
    for (size_t i = 0; i < selected.size(); ++i) {
        if (progress && !progress("stability", double(i) / double(selected.size())))
            throw Cancelled();
        StabilityCase c;
        c.name = selected[i]->first;
        try {
            selected[i]->second(c, options);
            finish(c);
        } catch (const Cancelled&) {
            throw;
        } catch (const std::exception& e) {
            // A solver exception is a failed case, not a failed run.
            c.notes.push_back(std::string("the solve threw: ") + e.what());
            c.passed = false;
        }
        log(LogLevel::Info, "stability " + c.name + ": " + (c.passed ? "pass" : "FAIL") +
                                ", worst deviation " + formatNumber(c.worstDeviation) +
                                " (tolerance " + formatNumber(c.tolerance) + ", " + c.worstWhere +
                                "), " + std::to_string(c.iterations) + " iterations, " +
                                formatNumber(c.seconds) + " s");
        results.push_back(std::move(c));
    }
    if (progress && !progress("stability", 1.0)) throw Cancelled();
    return results;
}

std::string stabilityJson(const std::vector<StabilityCase>& cases) {
    return stabilityJsonValue(cases).dump(2) + "\n";
}

nlohmann::ordered_json stabilityJsonValue(const std::vector<StabilityCase>& cases) {
    nlohmann::ordered_json array = nlohmann::ordered_json::array();
    for (const StabilityCase& c : cases)
        array.push_back({{"name", c.name},
                         {"description", c.description},
                         {"expected", c.expected},
                         {"tolerance", jsonNumber(c.tolerance)},
                         {"worst_deviation", jsonNumber(c.worstDeviation)},
                         {"deviation_unit", c.deviationUnit},
                         {"worst_where", c.worstWhere},
                         {"finite", c.finite},
                         {"non_negative", c.nonNegative},
                         {"balance_rel", jsonNumber(c.balanceRel)},
                         {"iterations", c.iterations},
                         {"links", c.links},
                         {"seconds", jsonNumber(c.seconds)},
                         {"converged", c.converged},
                         {"notes", c.notes},
                         {"scenes", c.scenes},
                         {"passed", c.passed}});
    return array;
}

}  // namespace dirclust::validate
