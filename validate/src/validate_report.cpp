// The outputs of `validate`: validation.json, the CSV tables, gnuplot plots and the
// self-contained report.html (every image a base64 data: URI; no scripts, no external
// files).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "dirclust/error.h"
#include "validate_internal.h"

namespace dirclust::validate {

namespace {

namespace fs = std::filesystem;

void writeText(const fs::path& file, const std::string& text) {
    fs::create_directories(file.parent_path());
    std::ofstream out(file, std::ios::binary);
    out << text;
    out.close();
    if (!out) throw Error(file.string() + ": write failed");
}

std::string csvNumber(double v) {
    if (!std::isfinite(v)) return "";
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "%.9g", v);
    return buffer;
}

std::string csvNumber(const std::optional<double>& v) { return v ? csvNumber(*v) : std::string(); }

std::string htmlEscape(const std::string& s) {
    std::string out;
    for (char c : s) {
        switch (c) {
            case '&':
                out += "&amp;";
                break;
            case '<':
                out += "&lt;";
                break;
            case '>':
                out += "&gt;";
                break;
            case '"':
                out += "&quot;";
                break;
            default:
                out.push_back(c);
        }
    }
    return out;
}

std::string modeLabel(const SweepRow& r) {
    std::string label = r.clustering;
    if (r.clustering == "directional") label += " L=" + std::to_string(r.shOrder);
    if (!r.defaultGather) label += ", " + r.gather + " gather";
    return label;
}

/// A file-name-safe form of the mode label.
std::string modeKey(const SweepRow& r) {
    std::string key = r.clustering;
    if (r.clustering == "directional") key += "_L" + std::to_string(r.shOrder);
    if (!r.defaultGather) key += "_" + r.gather;
    return key;
}

// ------------------------------------------------------------------------------------------
// Figures

struct Figures {
    int defaultIndex = -1;
    EqualErrorRatio faces;  ///< solver vs Monte Carlo, face metric
    EqualErrorRatio image;  ///< solver vs Monte Carlo, image metric
    bool haveImage = false;
    /// POV-Ray radiosity against the solver's image curve (roles swapped: POV-Ray is the
    /// point, the solver's ε sweep the curve), inverted to read as the solver's speed-up.
    std::optional<double> povSeconds, povError;
    std::optional<double>
        povSpeedupAtPovError;  ///< POV-Ray time / solver time to reach POV-Ray's error
    bool povSpeedupExtrapolated = false;
    std::optional<double>
        povErrorRatioAtPovTime;  ///< POV-Ray error / solver error at POV-Ray's time
    bool povErrorExtrapolated = false;
    std::optional<double>
        povTimeRatioAtDefault;  ///< POV-Ray time / solver default (solve + render)
    std::optional<double> povErrorRatioAtDefault;  ///< POV-Ray error / solver default image error
};

Figures computeFigures(const ValidationData& data) {
    Figures f;
    f.defaultIndex = defaultRow(data);
    if (f.defaultIndex < 0) return f;
    const SweepRow& def = data.sweep[size_t(f.defaultIndex)];
    std::vector<CurvePoint> mc;
    for (const CurveRow& r : data.curve) mc.push_back({r.seconds, r.relativeRms});
    f.faces = equalErrorRatio({def.seconds, def.relativeRms}, mc);
    if (def.imageRelativeRms && def.imageSeconds) {
        f.haveImage = true;
        std::vector<CurvePoint> mcImage;
        for (const CurveRow& r : data.imageCurve) mcImage.push_back({r.seconds, r.relativeRms});
        f.image = equalErrorRatio({*def.imageSeconds, *def.imageRelativeRms}, mcImage);
        std::vector<CurvePoint> solverImage;
        for (const SweepRow& r : data.sweep)
            if (!r.skipped && modeKey(r) == modeKey(def) && r.imageRelativeRms && r.imageSeconds)
                solverImage.push_back({*r.imageSeconds, *r.imageRelativeRms});
        for (const PovRow& p : data.povray) {
            if (p.name != "physical" || !p.ran || !p.relativeRmsVsReference) continue;
            f.povSeconds = p.seconds;
            f.povError = *p.relativeRmsVsReference;
            const EqualErrorRatio swapped =
                equalErrorRatio({p.seconds, *p.relativeRmsVsReference}, solverImage);
            if (swapped.speedup && *swapped.speedup > 0)
                f.povSpeedupAtPovError = 1 / *swapped.speedup;
            f.povSpeedupExtrapolated = swapped.speedupExtrapolated;
            if (swapped.equalTimeErrorRatio && *swapped.equalTimeErrorRatio > 0)
                f.povErrorRatioAtPovTime = 1 / *swapped.equalTimeErrorRatio;
            f.povErrorExtrapolated = swapped.errorExtrapolated;
            if (*def.imageSeconds > 0) f.povTimeRatioAtDefault = p.seconds / *def.imageSeconds;
            if (*def.imageRelativeRms > 0)
                f.povErrorRatioAtDefault = *p.relativeRmsVsReference / *def.imageRelativeRms;
        }
    }
    return f;
}

nlohmann::ordered_json ratioJson(const EqualErrorRatio& r, const char* other) {
    nlohmann::ordered_json j;
    j["equal_error_speedup"] = jsonNumber(r.speedup);
    j[std::string(other) + "_seconds_at_solver_error"] = jsonNumber(r.otherSeconds);
    j["speedup_extrapolated"] = r.speedupExtrapolated;
    j["equal_time_error_ratio"] = jsonNumber(r.equalTimeErrorRatio);
    j[std::string(other) + "_error_at_solver_time"] = jsonNumber(r.otherError);
    j["error_extrapolated"] = r.errorExtrapolated;
    return j;
}

// ------------------------------------------------------------------------------------------
// Tables

std::string sweepCsv(const ValidationData& data) {
    std::ostringstream s;
    s << "clustering,sh_order,gather,epsilon,default,skipped,seconds,repeats,links,cluster_links,"
         "elements,solver_bytes,"
         "iterations,residual,error_estimate,converged,budget_exhausted,rel_rms,max_face_rel_error,"
         "resolvable,"
         "image_rel_rms,image_seconds,image_resolvable\n";
    for (const SweepRow& r : data.sweep) {
        s << r.clustering << ',' << r.shOrder << ',' << r.gather << ',' << csvNumber(r.epsilon)
          << ',' << int(r.isDefault) << ',' << int(r.skipped) << ',';
        if (r.skipped) {
            s << ",,,,,,,,,,,,,,,,\n";
            continue;
        }
        s << csvNumber(r.seconds) << ',' << r.repeats << ',' << r.links << ',' << r.clusterLinks
          << ',' << r.elements << ',' << r.solverBytes << ',' << r.iterations << ','
          << csvNumber(r.residual) << ',' << csvNumber(r.errorEstimate) << ',' << int(r.converged)
          << ',' << int(r.budgetExhausted) << ',' << csvNumber(r.relativeRms) << ','
          << csvNumber(r.maxFaceRelativeError) << ',' << int(r.resolvable) << ','
          << csvNumber(r.imageRelativeRms) << ',' << csvNumber(r.imageSeconds) << ','
          << (r.imageRelativeRms ? std::to_string(int(r.imageResolvable)) : std::string()) << '\n';
    }
    return s.str();
}

std::string curveCsv(const std::vector<CurveRow>& rows, const char* samplesName) {
    std::ostringstream s;
    s << samplesName << ",seed,seconds,repeats,rel_rms,own_noise_rel_rms,resolvable\n";
    for (const CurveRow& r : rows)
        s << r.samples << ',' << r.seed << ',' << csvNumber(r.seconds) << ',' << r.repeats << ','
          << csvNumber(r.relativeRms) << ',' << csvNumber(r.ownNoise) << ',' << int(r.resolvable)
          << '\n';
    return s.str();
}

// ------------------------------------------------------------------------------------------
// Plots

struct Series {
    std::string title;
    std::string file;  ///< .dat, relative to plots/
    std::string style;
    std::vector<std::pair<double, double>> points;
};

std::string gnuplotString(const std::string& s) {
    std::string out = "'";
    for (char c : s) {
        if (c == '\'')
            out += "''";
        else
            out.push_back(c);
    }
    return out + "'";
}

/// Writes the data and script of one log-log plot into plotsDir and runs gnuplot there.
/// Returns an empty string on success, otherwise why the plot is missing.
std::string plot(const fs::path& plotsDir, const std::string& name, const std::string& title,
                 const std::string& xlabel, const std::string& ylabel,
                 const std::vector<Series>& series,
                 const std::vector<std::pair<double, std::string>>& levels,
                 const std::string& gnuplot, const std::string& terminal,
                 std::vector<std::string>& files) {
    std::ostringstream script;
    script << "# " << title << " (written by dirclust validate; run: gnuplot " << name << ".gp)\n";
    script << "set terminal " << terminal << " size 900,720\n";
    script << "set output '" << name << ".png'\n";
    script << "set title " << gnuplotString(title) << "\n";
    script << "set xlabel " << gnuplotString(xlabel) << "\nset ylabel " << gnuplotString(ylabel)
           << "\n";
    script << "set logscale xy\nset grid xtics ytics mxtics mytics lc rgb '#dddddd'\n";
    script << "set key below box\nset format x '%g'\nset format y '%g'\nset mxtics 10\nset mytics "
              "10\n";
    std::vector<std::string> clauses;
    bool anyData = false;
    for (const Series& s : series) {
        std::vector<std::pair<double, double>> pts;
        for (const auto& p : s.points)
            if (p.first > 0 && p.second > 0 && std::isfinite(p.first) && std::isfinite(p.second))
                pts.push_back(p);
        if (pts.empty()) continue;
        anyData = true;
        std::ostringstream dat;
        dat << "# x y\n";
        for (const auto& p : pts) dat << csvNumber(p.first) << ' ' << csvNumber(p.second) << '\n';
        writeText(plotsDir / s.file, dat.str());
        files.push_back("plots/" + s.file);
        clauses.push_back(gnuplotString(s.file) + " using 1:2 " + s.style + " title " +
                          gnuplotString(s.title));
    }
    for (const auto& [value, label] : levels)
        if (value > 0 && std::isfinite(value))
            clauses.push_back(csvNumber(value) + " with lines dt 3 lc rgb '#888888' title " +
                              gnuplotString(label));
    if (!anyData) return "no data points to plot";
    script << "plot ";
    for (size_t i = 0; i < clauses.size(); ++i) script << (i ? ", \\\n     " : "") << clauses[i];
    script << "\n";
    writeText(plotsDir / (name + ".gp"), script.str());
    files.push_back("plots/" + name + ".gp");
    if (gnuplot.empty())
        return "gnuplot not found on PATH (the script plots/" + name + ".gp is kept)";
    const ProcessResult r =
        runProcess({gnuplot, name + ".gp"}, plotsDir, plotsDir / (name + ".log"));
    if (r.exitStatus != 0 || !fs::exists(plotsDir / (name + ".png")))
        return "gnuplot failed (exit status " + std::to_string(r.exitStatus) + "; see plots/" +
               name + ".log)";
    fs::remove(plotsDir / (name + ".log"));
    files.push_back("plots/" + name + ".png");
    return {};
}

const char* kPalette[] = {"#1f77b4", "#2ca02c", "#9467bd", "#17becf",
                          "#ff7f0e", "#8c564b", "#e377c2"};

void makePlots(ValidationData& data, const Figures& fig, const fs::path& dir,
               const std::string& gnuplotName) {
    if (data.sweep.empty()) return;
    const fs::path plotsDir = dir / "plots";
    fs::create_directories(plotsDir);
    std::string gnuplot = gnuplotName.empty() ? std::string() : findExecutable(gnuplotName);
    std::string terminal = "pngcairo enhanced font 'Sans,10'";
    if (!gnuplot.empty()) {
        const ProcessResult probe =
            runProcess({gnuplot, "-e", "set terminal pngcairo"}, plotsDir, plotsDir / "probe.log");
        if (probe.exitStatus != 0) terminal = "png";
        fs::remove(plotsDir / "probe.log");
    }

    // Series per mode, in sweep order.
    std::vector<std::string> keys;
    for (const SweepRow& r : data.sweep)
        if (std::find(keys.begin(), keys.end(), modeKey(r)) == keys.end())
            keys.push_back(modeKey(r));
    std::vector<Series> faces, links;
    for (size_t k = 0; k < keys.size(); ++k) {
        Series s, l;
        const std::string color = kPalette[k % (sizeof kPalette / sizeof *kPalette)];
        s.style = l.style = "with linespoints lw 2 pt 7 lc rgb '" + color + "'";
        s.file = "solver_" + keys[k] + ".dat";
        l.file = "links_" + keys[k] + ".dat";
        for (const SweepRow& r : data.sweep) {
            if (modeKey(r) != keys[k] || r.skipped) continue;
            s.title = l.title = "dirclust " + modeLabel(r);
            s.points.push_back({r.seconds, r.relativeRms});
            l.points.push_back({r.epsilon, double(r.links)});
        }
        faces.push_back(s);
        links.push_back(l);
    }
    if (!data.curve.empty()) {
        Series mc;
        mc.title = "Monte Carlo reference (16… samples/polygon)";
        mc.file = "monte_carlo.dat";
        mc.style = "with linespoints lw 2 dt 2 pt 5 lc rgb '#d62728'";
        for (const CurveRow& r : data.curve) mc.points.push_back({r.seconds, r.relativeRms});
        faces.push_back(mc);
    }
    if (fig.defaultIndex >= 0) {
        const SweepRow& d = data.sweep[size_t(fig.defaultIndex)];
        Series def;
        def.title = "default settings (" + modeLabel(d) + ", ε=" + formatNumber(d.epsilon) + ")";
        def.file = "solver_default.dat";
        def.style = "with points pt 6 ps 3 lw 2 lc rgb '#000000'";
        def.points.push_back({d.seconds, d.relativeRms});
        faces.push_back(def);
    }
    std::vector<std::pair<double, std::string>> levels = {
        {data.noiseFactor * data.referenceNoise,
         formatNumber(data.noiseFactor) + " × reference noise (errors below are not resolved)"}};
    std::string why = plot(
        plotsDir, "error_vs_time",
        "Error against time: " + fs::path(data.scenePath).parent_path().filename().string(),
        "time (s)", "relative RMS error over faces", faces, levels, gnuplot, terminal, data.files);
    if (why.empty())
        data.plots.push_back(
            {"Face error against time (log-log): the solver per clustering mode over ε, "
             "and the Monte Carlo reference over samples per polygon",
             "plots/error_vs_time.png"});
    else
        data.notes.push_back("plot error_vs_time not available: " + why);

    if (fig.haveImage) {
        std::vector<Series> image;
        const SweepRow& d = data.sweep[size_t(fig.defaultIndex)];
        Series s;
        s.title = "dirclust " + modeLabel(d) + " over ε (solve + render)";
        s.file = "solver_image.dat";
        s.style = "with linespoints lw 2 pt 7 lc rgb '#1f77b4'";
        for (const SweepRow& r : data.sweep)
            if (!r.skipped && modeKey(r) == modeKey(d) && r.imageRelativeRms && r.imageSeconds)
                s.points.push_back({*r.imageSeconds, *r.imageRelativeRms});
        image.push_back(s);
        Series mc;
        mc.title = "Monte Carlo image (spp)";
        mc.file = "monte_carlo_image.dat";
        mc.style = "with linespoints lw 2 dt 2 pt 5 lc rgb '#d62728'";
        for (const CurveRow& r : data.imageCurve) mc.points.push_back({r.seconds, r.relativeRms});
        image.push_back(mc);
        for (const PovRow& p : data.povray) {
            if (!p.ran || !p.relativeRmsVsReference) continue;
            Series pov;
            pov.title = p.name == "physical"
                            ? "POV-Ray radiosity (scene\\_physical.pov)"
                            : "POV-Ray, solution baked (scene.pov; exporter check)";
            if (terminal == "png")
                pov.title = p.name == "physical" ? "POV-Ray radiosity" : "POV-Ray baked solution";
            pov.file = "povray_" + p.name + ".dat";
            pov.style = p.name == "physical" ? "with points pt 9 ps 2.5 lc rgb '#ff7f0e'"
                                             : "with points pt 11 ps 2 lc rgb '#8c564b'";
            pov.points.push_back({p.seconds, *p.relativeRmsVsReference});
            image.push_back(pov);
        }
        std::vector<std::pair<double, std::string>> imageLevels = {
            {data.noiseFactor * data.referenceImageNoise,
             formatNumber(data.noiseFactor) + " × reference image noise"}};
        why = plot(plotsDir, "image_error_vs_time",
                   "Image error against time (" + std::to_string(data.width) + "x" +
                       std::to_string(data.height) + ", pixels away from emitters)",
                   "time (s)", "relative RMS error over pixels", image, imageLevels, gnuplot,
                   terminal, data.files);
        if (why.empty())
            data.plots.push_back(
                {"Image error against time (log-log): the solver (solve + render) over ε, "
                 "Monte Carlo images over samples per pixel, and POV-Ray",
                 "plots/image_error_vs_time.png"});
        else
            data.notes.push_back("plot image_error_vs_time not available: " + why);
    }

    why = plot(plotsDir, "links_vs_epsilon", "Links against ε", "ε (refinement threshold)", "links",
               links, {}, gnuplot, terminal, data.files);
    if (why.empty())
        data.plots.push_back({"Links against ε per clustering mode", "plots/links_vs_epsilon.png"});
    else
        data.notes.push_back("plot links_vs_epsilon not available: " + why);
}

// ------------------------------------------------------------------------------------------
// HTML

std::string dataUri(const fs::path& png) {
    return "data:image/png;base64," + base64(readFileBytes(png));
}

std::string cell(const std::string& s) { return "<td>" + htmlEscape(s) + "</td>"; }
std::string num(double v) { return "<td class=n>" + htmlEscape(formatNumber(v)) + "</td>"; }
std::string num(const std::optional<double>& v) { return v ? num(*v) : "<td class=n>–</td>"; }

std::string ratioSentence(const EqualErrorRatio& r, const std::string& metric,
                          bool solverResolvable) {
    std::ostringstream s;
    if (r.speedup) {
        s << "Equal-error speed-up (" << metric << "): <b>" << formatNumber(*r.speedup)
          << "×</b> (Monte Carlo needs " << formatNumber(*r.otherSeconds)
          << " s to reach the solver's error"
          << (r.speedupExtrapolated ? ", extrapolated beyond the measured curve" : "") << ")";
        if (!solverResolvable)
            s << "; the solver's error is below the reference's resolution, so this is a lower "
                 "bound";
        s << ". ";
    } else {
        s << "Equal-error speed-up (" << metric
          << "): not available (too few Monte Carlo points). ";
    }
    if (r.equalTimeErrorRatio)
        s << "Equal-time error ratio: <b>" << formatNumber(*r.equalTimeErrorRatio)
          << "</b> (Monte Carlo's error at the "
          << "solver's time over the solver's error"
          << (r.errorExtrapolated ? ", extrapolated" : "") << ").";
    return s.str();
}

std::string reportHtml(const ValidationData& data, const Figures& fig, const fs::path& dir) {
    std::ostringstream h;
    h << "<!DOCTYPE html>\n<html lang=en><head><meta charset=utf-8><title>dirclust validation: "
      << htmlEscape(data.scenePath.empty() ? std::string("stability") : data.scenePath)
      << "</title>\n<style>\n"
      << "body{font-family:sans-serif;margin:24px;max-width:1400px;color:#222}"
      << "table{border-collapse:collapse;margin:8px 0 16px}td,th{border:1px solid #ccc;padding:3px "
         "7px;font-size:13px}"
      << "th{background:#f0f0f0}td.n{text-align:right;font-variant-numeric:tabular-nums}"
      << ".row{display:flex;flex-wrap:wrap;gap:12px}.row "
         "figure{margin:0}figcaption{font-size:12px;max-width:300px}"
      << ".pass{color:#070;font-weight:bold}.fail{color:#b00;font-weight:bold}.dim{color:#888}"
      << "img.px{image-rendering:pixelated}\n</style></head><body>\n";
    h << "<h1>dirclust validation</h1>\n";
    if (!data.scenePath.empty()) {
        h << "<p>Scene <code>" << htmlEscape(data.scenePath) << "</code>: " << data.polygons
          << " polygons, " << data.faces << " faces, " << data.objects << " objects, "
          << data.lights << " point lights." << (data.quick ? " Quick run." : "") << "</p>\n";
        h << "<p>Reference: Monte Carlo, " << data.referenceSamples << " samples per polygon, "
          << formatNumber(data.referenceSeconds) << " s; its own relative noise "
          << formatNumber(data.referenceNoise) << ", so errors below "
          << formatNumber(data.noiseFactor * data.referenceNoise) << " ("
          << formatNumber(data.noiseFactor)
          << "× the noise) are marked <span class=dim>unresolved</span>.</p>\n";
        h << "<h2>Summary</h2>\n";
        if (fig.defaultIndex >= 0) {
            const SweepRow& d = data.sweep[size_t(fig.defaultIndex)];
            h << "<p>Solver at its default settings (" << htmlEscape(modeLabel(d))
              << ", ε = " << formatNumber(d.epsilon) << "): face error <b>"
              << formatNumber(d.relativeRms) << "</b>" << (d.resolvable ? "" : " (unresolved)")
              << " in " << formatNumber(d.seconds) << " s, " << d.links << " links.</p>\n<ul>\n";
            h << "<li>" << ratioSentence(fig.faces, "faces", d.resolvable) << "</li>\n";
            if (fig.haveImage)
                h << "<li>" << ratioSentence(fig.image, "image", d.imageResolvable)
                  << " (image error " << formatNumber(*d.imageRelativeRms) << " in "
                  << formatNumber(*d.imageSeconds) << " s, solve + render)</li>\n";
            if (fig.povError) {
                h << "<li>POV-Ray radiosity: image error " << formatNumber(*fig.povError) << " in "
                  << formatNumber(*fig.povSeconds) << " s. ";
                if (fig.povSpeedupAtPovError)
                    h << "The solver reaches that error <b>"
                      << formatNumber(*fig.povSpeedupAtPovError) << "×</b> faster"
                      << (fig.povSpeedupExtrapolated ? " (extrapolated)" : "") << ". ";
                else
                    h << "The solver's ε sweep gives no equal-error point. ";
                if (fig.povTimeRatioAtDefault && fig.povErrorRatioAtDefault)
                    h << "At its default settings the solver is "
                      << formatNumber(*fig.povTimeRatioAtDefault) << "× faster with "
                      << formatNumber(1 / *fig.povErrorRatioAtDefault) << "× POV-Ray's error.";
                h << "</li>\n";
            } else {
                h << "<li>POV-Ray: "
                  << htmlEscape(data.povrayReason.empty() ? "no result" : data.povrayReason)
                  << "</li>\n";
            }
            h << "</ul>\n";
        }
        if (!data.plots.empty()) {
            h << "<h2>Error against time</h2>\n<div class=row>\n";
            for (const auto& [caption, file] : data.plots)
                h << "<figure><img src=\"" << dataUri(dir / file) << "\" alt=\"" << htmlEscape(file)
                  << "\" width=720>"
                  << "<figcaption style='max-width:720px'>" << htmlEscape(caption)
                  << "</figcaption></figure>\n";
            h << "</div>\n";
        }
        if (!data.images.empty()) {
            h << "<h2>Images</h2>\n<p>" << data.width << "×" << data.height
              << ", one exposure for all (0.8 at the reference's 99th luminance percentile), sRGB. "
                 "Errors are over the "
              << data.usablePixels
              << " pixels that show no emitter and lie more than two pixels from one.</p>\n"
              << "<div class=row>\n";
            const int shown = std::max(256, std::min(400, data.width));
            for (const auto& [caption, file] : data.images)
                h << "<figure><img class=px src=\"" << dataUri(dir / file) << "\" alt=\""
                  << htmlEscape(file) << "\" width=" << shown << "><figcaption>"
                  << htmlEscape(caption) << "</figcaption></figure>\n";
            h << "</div>\n";
        } else if (!data.imagesReason.empty()) {
            h << "<h2>Images</h2>\n<p>Not available: " << htmlEscape(data.imagesReason)
              << ".</p>\n";
        }

        h << "<h2>Sweep</h2>\n<table><tr><th>clustering</th><th>ε</th><th>time "
             "(s)</th><th>links</th><th>cluster links</th>"
          << "<th>elements</th><th>solver memory (MB)</th><th>iterations</th><th>error "
             "estimate</th><th>face error</th>"
          << "<th>max face error</th><th>image error</th></tr>\n";
        for (const SweepRow& r : data.sweep) {
            h << "<tr" << (r.isDefault ? " style='font-weight:bold'" : "") << ">"
              << cell(modeLabel(r)) << num(r.epsilon);
            if (r.skipped) {
                h << "<td colspan=10 class=dim>skipped (a coarser ε exhausted the time "
                     "budget)</td></tr>\n";
                continue;
            }
            h << num(r.seconds) << "<td class=n>" << r.links << "</td><td class=n>"
              << r.clusterLinks << "</td><td class=n>" << r.elements << "</td>"
              << num(double(r.solverBytes) / 1e6) << "<td class=n>" << r.iterations << "</td>"
              << num(r.errorEstimate) << "<td class='n" << (r.resolvable ? "" : " dim") << "'>"
              << formatNumber(r.relativeRms) << (r.resolvable ? "" : " (unresolved)") << "</td>"
              << num(r.maxFaceRelativeError);
            if (r.imageRelativeRms)
                h << "<td class='n" << (r.imageResolvable ? "" : " dim") << "'>"
                  << formatNumber(*r.imageRelativeRms) << (r.imageResolvable ? "" : " (unresolved)")
                  << "</td>";
            else
                h << "<td class=n>–</td>";
            h << "</tr>\n";
        }
        h << "</table>\n";

        h << "<h2>Monte Carlo reference against "
             "time</h2>\n<table><tr><th>samples/polygon</th><th>time (s)</th>"
          << "<th>face error vs reference</th><th>own noise (from its standard errors)</th></tr>\n";
        for (const CurveRow& r : data.curve)
            h << "<tr><td class=n>" << r.samples << "</td>" << num(r.seconds) << "<td class='n"
              << (r.resolvable ? "" : " dim") << "'>" << formatNumber(r.relativeRms)
              << (r.resolvable ? "" : " (unresolved)") << "</td>" << num(r.ownNoise) << "</tr>\n";
        h << "</table>\n";
        if (!data.imageCurve.empty()) {
            h << "<p>Images: the reference is the mean of two " << data.referenceSpp
              << "-spp renders (" << formatNumber(data.referenceImageSeconds)
              << " s), relative noise " << formatNumber(data.referenceImageNoise)
              << " (from their difference).</p>\n<table><tr><th>spp</th><th>time (s)</th><th>image "
                 "error</th></tr>\n";
            for (const CurveRow& r : data.imageCurve)
                h << "<tr><td class=n>" << r.samples << "</td>" << num(r.seconds) << "<td class='n"
                  << (r.resolvable ? "" : " dim") << "'>" << formatNumber(r.relativeRms)
                  << (r.resolvable ? "" : " (unresolved)") << "</td></tr>\n";
            h << "</table>\n";
        }

        h << "<h2>POV-Ray cross-check</h2>\n";
        if (data.povray.empty()) {
            h << "<p>" << htmlEscape(data.povrayReason.empty() ? "not run" : data.povrayReason)
              << ".</p>\n";
        } else {
            h << "<p>" << htmlEscape(data.povrayExecutable) << "; "
              << htmlEscape(data.povraySettings) << ".</p>\n"
              << "<table><tr><th>scene</th><th>status</th><th>time (s)</th><th>error vs reference "
                 "image</th>"
              << "<th>error vs solver image</th></tr>\n";
            for (const PovRow& p : data.povray)
                h << "<tr>" << cell(p.file) << cell(p.status) << num(p.seconds)
                  << num(p.relativeRmsVsReference) << num(p.relativeRmsVsSolver) << "</tr>\n";
            h << "</table>\n<p>scene.pov against the solver's image checks the exporter (the same "
                 "solution through POV-Ray); "
                 "scene_physical.pov against the reference is POV-Ray's own global "
                 "illumination.</p>\n";
        }
    }

    if (data.stabilityRun) {
        const size_t passed =
            size_t(std::count_if(data.stability.begin(), data.stability.end(),
                                 [](const StabilityCase& c) { return c.passed; }));
        h << "<h2>Stability</h2>\n<p>" << passed << " of " << data.stability.size()
          << " cases passed" << (data.quick ? " (reduced sizes)" : "") << ".</p>\n"
          << "<table><tr><th>case</th><th>result</th><th>worst "
             "deviation</th><th>tolerance</th><th>where</th>"
          << "<th>balance</th><th>iterations</th><th>time "
             "(s)</th><th>expected</th><th>notes</th></tr>\n";
        for (const StabilityCase& c : data.stability) {
            std::string notes;
            for (const std::string& n : c.notes) notes += (notes.empty() ? "" : "; ") + n;
            h << "<tr><td><b>" << htmlEscape(c.name) << "</b><br><span class=dim>"
              << htmlEscape(c.description)
              << "</span></td><td class=" << (c.passed ? "pass>pass" : "fail>FAIL") << "</td>"
              << num(c.worstDeviation) << num(c.tolerance) << cell(c.worstWhere)
              << num(c.balanceRel) << "<td class=n>" << c.iterations << "</td>" << num(c.seconds)
              << cell(c.expected) << cell(notes) << "</tr>\n";
        }
        h << "</table>\n";
    }

    if (!data.notes.empty()) {
        h << "<h2>Notes</h2>\n<ul>\n";
        for (const std::string& n : data.notes) h << "<li>" << htmlEscape(n) << "</li>\n";
        h << "</ul>\n";
    }
    h << "<p class=dim>How to read this report: docs/validation.md. Raw numbers: validation.json, "
         "sweep.csv, "
         "reference_convergence.csv, image_convergence.csv.</p>\n</body></html>\n";
    return h.str();
}

}  // namespace

std::string writeValidationReport(ValidationData& data, const fs::path& dir,
                                  const std::string& gnuplotExecutable) {
    const Figures fig = computeFigures(data);
    const bool scene = !data.scenePath.empty();
    if (scene) {
        writeText(dir / "sweep.csv", sweepCsv(data));
        writeText(dir / "reference_convergence.csv", curveCsv(data.curve, "samples_per_polygon"));
        data.files.push_back("sweep.csv");
        data.files.push_back("reference_convergence.csv");
        if (!data.imageCurve.empty()) {
            writeText(dir / "image_convergence.csv", curveCsv(data.imageCurve, "spp"));
            data.files.push_back("image_convergence.csv");
        }
        makePlots(data, fig, dir, gnuplotExecutable);
    }
    if (data.stabilityRun) {
        writeText(dir / "stability.json", stabilityJson(data.stability));
        data.files.push_back("stability.json");
    }

    nlohmann::ordered_json j;
    j["format"] = "dirclust-validation/1";
    j["scene"] = scene ? nlohmann::ordered_json(data.scenePath) : nlohmann::ordered_json(nullptr);
    j["quick"] = data.quick;
    if (scene) {
        j["input"] = {{"polygons", data.polygons},
                      {"faces", data.faces},
                      {"objects", data.objects},
                      {"lights", data.lights}};
        nlohmann::ordered_json modes = data.modes;
        j["settings"] = {{"epsilons", data.epsilons},
                         {"sh_orders", data.shOrders},
                         {"clustering_modes", modes},
                         {"noise_factor", data.noiseFactor},
                         {"run_time_budget_s", data.runTimeBudget},
                         {"threads", data.threads}};
        j["memory"] = {{"process_peak_rss_bytes", data.peakRssBytes},
                       {"note", "per run: sweep[].solver_bytes (all runs share this process)"}};
        j["reference"] = {{"samples_per_polygon", data.referenceSamples},
                          {"seed", data.referenceSeed},
                          {"seconds", jsonNumber(data.referenceSeconds)},
                          {"noise_rel_rms", jsonNumber(data.referenceNoise)},
                          {"max_rel_se", jsonNumber(data.referenceMaxRelSe)},
                          {"resolution_limit", jsonNumber(data.noiseFactor * data.referenceNoise)},
                          {"dir", "reference"}};
        nlohmann::ordered_json sweep = nlohmann::ordered_json::array();
        for (const SweepRow& r : data.sweep) {
            nlohmann::ordered_json row = {{"clustering", r.clustering}, {"sh_order", r.shOrder},
                                          {"gather", r.gather},         {"epsilon", r.epsilon},
                                          {"default", r.isDefault},     {"skipped", r.skipped}};
            if (!r.skipped) {
                row["seconds"] = jsonNumber(r.seconds);
                row["repeats"] = r.repeats;
                row["links"] = r.links;
                row["cluster_links"] = r.clusterLinks;
                row["elements"] = r.elements;
                row["solver_bytes"] = r.solverBytes;
                row["iterations"] = r.iterations;
                row["residual"] = jsonNumber(r.residual);
                row["error_estimate"] = jsonNumber(r.errorEstimate);
                row["converged"] = r.converged;
                row["budget_exhausted"] = r.budgetExhausted;
                row["rel_rms"] = jsonNumber(r.relativeRms);
                row["max_face_rel_error"] = jsonNumber(r.maxFaceRelativeError);
                row["resolvable"] = r.resolvable;
                row["image_rel_rms"] = jsonNumber(r.imageRelativeRms);
                row["image_rel_rms_measured"] = jsonNumber(r.imageRelativeRmsMeasured);
                row["image_seconds"] = jsonNumber(r.imageSeconds);
                row["image_resolvable"] =
                    r.imageRelativeRms ? nlohmann::ordered_json(r.imageResolvable) : nullptr;
            }
            sweep.push_back(row);
        }
        j["sweep"] = sweep;
        auto curveJson = [](const std::vector<CurveRow>& rows, const char* samplesName) {
            nlohmann::ordered_json a = nlohmann::ordered_json::array();
            for (const CurveRow& r : rows)
                a.push_back({{samplesName, r.samples},
                             {"seed", r.seed},
                             {"seconds", jsonNumber(r.seconds)},
                             {"repeats", r.repeats},
                             {"rel_rms", jsonNumber(r.relativeRms)},
                             {"own_noise_rel_rms", jsonNumber(r.ownNoise)},
                             {"resolvable", r.resolvable}});
            return a;
        };
        j["reference_convergence"] = curveJson(data.curve, "samples_per_polygon");
        nlohmann::ordered_json images;
        images["available"] = data.imagesAvailable;
        if (!data.imagesAvailable)
            images["reason"] = data.imagesReason;
        else {
            images["width"] = data.width;
            images["height"] = data.height;
            images["usable_pixels"] = data.usablePixels;
            images["reference"] = {
                {"spp_per_image", data.referenceSpp},
                {"images", 2},
                {"seconds", jsonNumber(data.referenceImageSeconds)},
                {"noise_rel_rms", jsonNumber(data.referenceImageNoise)},
                {"resolution_limit", jsonNumber(data.noiseFactor * data.referenceImageNoise)}};
            images["convergence"] = curveJson(data.imageCurve, "spp");
            nlohmann::ordered_json files = nlohmann::ordered_json::array();
            for (const auto& [caption, file] : data.images)
                files.push_back({{"caption", caption}, {"file", file}});
            images["files"] = files;
        }
        j["images"] = images;
        nlohmann::ordered_json pov;
        pov["available"] = data.povrayAvailable;
        if (!data.povrayReason.empty()) pov["reason"] = data.povrayReason;
        if (data.povrayAvailable) {
            pov["executable"] = data.povrayExecutable;
            pov["settings"] = data.povraySettings;
            nlohmann::ordered_json runs = nlohmann::ordered_json::array();
            for (const PovRow& p : data.povray)
                runs.push_back({{"name", p.name},
                                {"file", p.file},
                                {"ran", p.ran},
                                {"status", p.status},
                                {"seconds", jsonNumber(p.seconds)},
                                {"rel_rms_vs_reference", jsonNumber(p.relativeRmsVsReference)},
                                {"rel_rms_vs_solver", jsonNumber(p.relativeRmsVsSolver)},
                                {"resolvable", p.resolvable},
                                {"image", p.image}});
            pov["runs"] = runs;
        }
        j["povray"] = pov;
        nlohmann::ordered_json figures;
        if (fig.defaultIndex >= 0) {
            const SweepRow& d = data.sweep[size_t(fig.defaultIndex)];
            figures["solver_default"] = {{"clustering", d.clustering},
                                         {"sh_order", d.shOrder},
                                         {"epsilon", d.epsilon},
                                         {"seconds", jsonNumber(d.seconds)},
                                         {"rel_rms", jsonNumber(d.relativeRms)},
                                         {"resolvable", d.resolvable},
                                         {"image_seconds", jsonNumber(d.imageSeconds)},
                                         {"image_rel_rms", jsonNumber(d.imageRelativeRms)}};
            figures["vs_monte_carlo_faces"] = ratioJson(fig.faces, "monte_carlo");
            figures["vs_monte_carlo_image"] =
                fig.haveImage ? ratioJson(fig.image, "monte_carlo") : nullptr;
            if (fig.povError)
                figures["vs_povray"] = {
                    {"povray_seconds", jsonNumber(fig.povSeconds)},
                    {"povray_image_rel_rms", jsonNumber(fig.povError)},
                    {"equal_error_speedup", jsonNumber(fig.povSpeedupAtPovError)},
                    {"speedup_extrapolated", fig.povSpeedupExtrapolated},
                    {"equal_time_error_ratio", jsonNumber(fig.povErrorRatioAtPovTime)},
                    {"error_extrapolated", fig.povErrorExtrapolated},
                    {"time_ratio_at_default", jsonNumber(fig.povTimeRatioAtDefault)},
                    {"error_ratio_at_default", jsonNumber(fig.povErrorRatioAtDefault)}};
            else
                figures["vs_povray"] = nullptr;
        }
        j["figures"] = figures;
        nlohmann::ordered_json plots = nlohmann::ordered_json::array();
        for (const auto& [caption, file] : data.plots)
            plots.push_back({{"caption", caption}, {"file", file}});
        j["plots"] = plots;
    }
    if (data.stabilityRun) {
        j["stability"] = {{"passed", std::all_of(data.stability.begin(), data.stability.end(),
                                                 [](const StabilityCase& c) { return c.passed; })},
                          {"cases", stabilityJsonValue(data.stability)}};
    } else {
        j["stability"] = nullptr;
    }
    j["notes"] = data.notes;
    data.files.push_back("report.html");
    data.files.push_back("validation.json");
    j["files"] = data.files;

    writeText(dir / "report.html", reportHtml(data, fig, dir));
    const std::string text = j.dump(2) + "\n";
    writeText(dir / "validation.json", text);
    return text;
}

}  // namespace dirclust::validate
