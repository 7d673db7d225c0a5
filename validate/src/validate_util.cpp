// Small pieces of `validate`: number formatting, faces tables, external programs, base64,
// and the log-log curve arithmetic behind the speed-up figures.
#include <fcntl.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

#include "dirclust/error.h"
#include "validate_internal.h"

extern char** environ;

namespace dirclust::validate {

std::string formatNumber(double value) {
    if (std::isnan(value)) return "nan";
    if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "%.4g", value);
    return buffer;
}

std::string joinNumbers(const std::vector<double>& values) {
    std::string s;
    for (size_t i = 0; i < values.size(); ++i) s += (i ? ", " : "") + formatNumber(values[i]);
    return s;
}

nlohmann::ordered_json jsonNumber(double value) {
    return std::isfinite(value) ? nlohmann::ordered_json(value) : nlohmann::ordered_json(nullptr);
}

nlohmann::ordered_json jsonNumber(const std::optional<double>& value) {
    return value ? jsonNumber(*value) : nlohmann::ordered_json(nullptr);
}

io::FacesCsv facesTable(const Scene& scene, const std::vector<std::vector<Rgb>>& radiosity,
                        const std::vector<std::vector<double>>& area,
                        const std::vector<std::vector<Rgb>>* stdError) {
    DC_CHECK_EQ(radiosity.size(), scene.objects.size());
    DC_CHECK_EQ(area.size(), scene.objects.size());
    io::FacesCsv table;
    table.hasStdError = stdError != nullptr;
    for (size_t o = 0; o < scene.objects.size(); ++o) {
        DC_CHECK_EQ(radiosity[o].size(), size_t(scene.objects[o].polygonCount));
        DC_CHECK_EQ(area[o].size(), size_t(scene.objects[o].polygonCount));
        for (uint32_t p = 0; p < scene.objects[o].polygonCount; ++p) {
            io::FacesCsvRow row;
            row.object = scene.objects[o].name;
            row.face = p;
            row.area = area[o][p];
            row.radiosity = radiosity[o][p];
            if (stdError) row.stdError = (*stdError)[o][p];
            row.line = table.rows.size() + 2;
            table.rows.push_back(row);
        }
    }
    return table;
}

// ------------------------------------------------------------------------------------------

std::string findExecutable(const std::string& name) {
    if (name.empty()) return {};
    if (name.find('/') != std::string::npos)
        return ::access(name.c_str(), X_OK) == 0 ? name : std::string();
    const char* path = std::getenv("PATH");
    std::stringstream dirs(path ? path : "/usr/local/bin:/usr/bin:/bin");
    std::string dir;
    while (std::getline(dirs, dir, ':')) {
        if (dir.empty()) continue;
        const std::string candidate = dir + "/" + name;
        struct stat st {};
        if (::stat(candidate.c_str(), &st) == 0 && S_ISREG(st.st_mode) &&
            ::access(candidate.c_str(), X_OK) == 0)
            return candidate;
    }
    return {};
}

ProcessResult runProcess(const std::vector<std::string>& argv,
                         const std::filesystem::path& workingDirectory,
                         const std::filesystem::path& logFile) {
    DC_CHECK(!argv.empty());
    std::vector<char*> args;
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);

    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
    const std::string log = std::filesystem::absolute(logFile).string();
    posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    posix_spawn_file_actions_adddup2(&actions, 1, 2);
    const std::string cwd = workingDirectory.string();
    posix_spawn_file_actions_addchdir_np(&actions, cwd.c_str());

    const auto t0 = std::chrono::steady_clock::now();
    pid_t pid = 0;
    const int rc = posix_spawn(&pid, argv[0].c_str(), &actions, nullptr, args.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    if (rc != 0) throw Error(argv[0] + ": cannot start: " + std::strerror(rc));
    int status = 0;
    while (::waitpid(pid, &status, 0) < 0) {
        if (errno != EINTR)
            throw Error(argv[0] + ": waiting for it failed: " + std::strerror(errno));
    }
    ProcessResult result;
    result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (WIFEXITED(status))
        result.exitStatus = WEXITSTATUS(status);
    else if (WIFSIGNALED(status))
        result.exitStatus = 128 + WTERMSIG(status);
    return result;
}

std::string readFileBytes(const std::filesystem::path& file) {
    std::ifstream in(file, std::ios::binary);
    if (!in) throw Error(file.string() + ": cannot read");
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

std::string base64(const std::string& bytes) {
    static const char* alphabet =
        "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    out.reserve((bytes.size() + 2) / 3 * 4);
    size_t i = 0;
    for (; i + 2 < bytes.size(); i += 3) {
        const uint32_t v = uint32_t(uint8_t(bytes[i])) << 16 |
                           uint32_t(uint8_t(bytes[i + 1])) << 8 | uint32_t(uint8_t(bytes[i + 2]));
        for (int k = 3; k >= 0; --k) out.push_back(alphabet[(v >> (6 * k)) & 63]);
    }
    const size_t rest = bytes.size() - i;
    if (rest > 0) {
        uint32_t v = uint32_t(uint8_t(bytes[i])) << 16;
        if (rest == 2) v |= uint32_t(uint8_t(bytes[i + 1])) << 8;
        out.push_back(alphabet[(v >> 18) & 63]);
        out.push_back(alphabet[(v >> 12) & 63]);
        out.push_back(rest == 2 ? alphabet[(v >> 6) & 63] : '=');
        out.push_back('=');
    }
    return out;
}

// ------------------------------------------------------------------------------------------

std::optional<double> interpolateLogLog(std::vector<std::pair<double, double>> points, double x,
                                        bool* extrapolated) {
    if (extrapolated) *extrapolated = false;
    points.erase(std::remove_if(points.begin(), points.end(),
                                [](const auto& p) {
                                    return !(p.first > 0 && p.second > 0 &&
                                             std::isfinite(p.first) && std::isfinite(p.second));
                                }),
                 points.end());
    if (points.size() < 2 || !(x > 0) || !std::isfinite(x)) return std::nullopt;
    std::sort(points.begin(), points.end());
    const double lx = std::log(x);
    // Inside the range: piecewise linear in log-log between the bracketing points.
    if (x >= points.front().first && x <= points.back().first) {
        for (size_t i = 0; i + 1 < points.size(); ++i) {
            const double x0 = std::log(points[i].first), x1 = std::log(points[i + 1].first);
            if (lx < x0 || lx > x1) continue;
            const double y0 = std::log(points[i].second), y1 = std::log(points[i + 1].second);
            const double t = x1 > x0 ? (lx - x0) / (x1 - x0) : 0;
            return std::exp(y0 + t * (y1 - y0));
        }
    }
    // Outside: the least-squares line through all points, anchored at the nearest end.
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (const auto& p : points) {
        const double u = std::log(p.first), v = std::log(p.second);
        sx += u;
        sy += v;
        sxx += u * u;
        sxy += u * v;
    }
    const double n = double(points.size());
    const double denominator = n * sxx - sx * sx;
    if (!(std::abs(denominator) > 0)) return std::nullopt;
    const double slope = (n * sxy - sx * sy) / denominator;
    const auto& anchor = x < points.front().first ? points.front() : points.back();
    if (extrapolated) *extrapolated = true;
    return std::exp(std::log(anchor.second) + slope * (lx - std::log(anchor.first)));
}

EqualErrorRatio equalErrorRatio(const CurvePoint& solver, const std::vector<CurvePoint>& other) {
    EqualErrorRatio r;
    // Time as a function of error: a curve whose error does not fall with time (noise at the
    // floor) gives no meaningful inverse, so keep only points where error decreases.
    std::vector<CurvePoint> sorted = other;
    std::sort(sorted.begin(), sorted.end(),
              [](const CurvePoint& a, const CurvePoint& b) { return a.seconds < b.seconds; });
    std::vector<std::pair<double, double>> timeOfError, errorOfTime;
    double lastError = std::numeric_limits<double>::infinity();
    for (const CurvePoint& p : sorted) {
        errorOfTime.push_back({p.seconds, p.error});
        if (p.error < lastError) {
            timeOfError.push_back({p.error, p.seconds});
            lastError = p.error;
        }
    }
    if (solver.seconds > 0 && solver.error > 0) {
        r.otherSeconds = interpolateLogLog(timeOfError, solver.error, &r.speedupExtrapolated);
        if (r.otherSeconds) r.speedup = *r.otherSeconds / solver.seconds;
        r.otherError = interpolateLogLog(errorOfTime, solver.seconds, &r.errorExtrapolated);
        if (r.otherError) r.equalTimeErrorRatio = *r.otherError / solver.error;
    }
    return r;
}

}  // namespace dirclust::validate
