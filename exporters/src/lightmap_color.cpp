// Colour management of lightmaps through OpenColorIO 2.1.
#include <OpenColorIO/OpenColorIO.h>

#include <cmath>
#include <cstdlib>

#include "dirclust/error.h"
#include "dirclust/io/lightmap.h"
#include "dirclust/log.h"

namespace OCIO = OCIO_NAMESPACE;

namespace dirclust::io {

namespace {

std::string lower(std::string s) {
    for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

using Mat3 = std::array<std::array<double, 3>, 3>;

Mat3 inverse(const Mat3& m) {
    const double det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
                       m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
                       m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    Mat3 r{};
    r[0][0] = (m[1][1] * m[2][2] - m[1][2] * m[2][1]) / det;
    r[0][1] = (m[0][2] * m[2][1] - m[0][1] * m[2][2]) / det;
    r[0][2] = (m[0][1] * m[1][2] - m[0][2] * m[1][1]) / det;
    r[1][0] = (m[1][2] * m[2][0] - m[1][0] * m[2][2]) / det;
    r[1][1] = (m[0][0] * m[2][2] - m[0][2] * m[2][0]) / det;
    r[1][2] = (m[0][2] * m[1][0] - m[0][0] * m[1][2]) / det;
    r[2][0] = (m[1][0] * m[2][1] - m[1][1] * m[2][0]) / det;
    r[2][1] = (m[0][1] * m[2][0] - m[0][0] * m[2][1]) / det;
    r[2][2] = (m[0][0] * m[1][1] - m[0][1] * m[1][0]) / det;
    return r;
}

Mat3 mul(const Mat3& a, const Mat3& b) {
    Mat3 r{};
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            for (int k = 0; k < 3; ++k) r[i][j] += a[i][k] * b[k][j];
    return r;
}

// RGB -> XYZ of a space given by its chromaticities (white scaled to Y = 1).
Mat3 rgbToXyz(const std::array<float, 8>& c) {
    Mat3 p{};
    for (int k = 0; k < 3; ++k) {
        const double x = c[size_t(2 * k)], y = c[size_t(2 * k + 1)];
        p[0][k] = x / y;
        p[1][k] = 1;
        p[2][k] = (1 - x - y) / y;
    }
    const double wx = c[6], wy = c[7];
    const double w[3] = {wx / wy, 1, (1 - wx - wy) / wy};
    const Mat3 pi = inverse(p);
    double s[3] = {0, 0, 0};
    for (int i = 0; i < 3; ++i)
        for (int k = 0; k < 3; ++k) s[i] += pi[i][k] * w[k];
    for (int i = 0; i < 3; ++i)
        for (int k = 0; k < 3; ++k) p[i][k] *= s[k];
    return p;
}

}  // namespace

std::optional<std::array<float, 8>> knownChromaticities(const std::string& name) {
    const std::string n = lower(name);
    if (n == "lin_rec709" || n == "lin_srgb" || n == "srgb" || n == "srgb_display" ||
        n == "linear rec.709 (srgb)")
        return std::array<float, 8>{0.64f, 0.33f, 0.30f, 0.60f, 0.15f, 0.06f, 0.3127f, 0.3290f};
    if (n == "acescg" || n == "aces - acescg")
        return std::array<float, 8>{0.713f, 0.293f, 0.165f, 0.830f, 0.128f, 0.044f, 0.32168f, 0.33767f};
    if (n == "aces2065-1" || n == "aces - aces2065-1")
        return std::array<float, 8>{0.7347f, 0.2653f, 0.0f, 1.0f, 0.0001f, -0.0770f, 0.32168f, 0.33767f};
    if (n == "lin_p3d65")
        return std::array<float, 8>{0.680f, 0.320f, 0.265f, 0.690f, 0.150f, 0.060f, 0.3127f, 0.3290f};
    if (n == "lin_rec2020")
        return std::array<float, 8>{0.708f, 0.292f, 0.170f, 0.797f, 0.131f, 0.046f, 0.3127f, 0.3290f};
    if (n == "lin_xyz_d65")
        return std::array<float, 8>{1.0f, 0.0f, 0.0f, 1.0f, 0.0f, 0.0f, 1.0f / 3, 1.0f / 3};
    return std::nullopt;
}

struct LightmapColor::Impl {
    OCIO::ConstConfigRcPtr config;
    OCIO::ConstCPUProcessorRcPtr toOutput;
    OCIO::ConstCPUProcessorRcPtr toDisplay;
};

LightmapColor::LightmapColor(const LightmapOptions& options) : m_impl(new Impl) {
    std::string configPath = options.ocioConfig;
    const char* env = std::getenv("OCIO");
    if (configPath.empty() && env && *env) {
        configPath = env;
        m_configName = std::string("$OCIO=") + env;
    } else if (configPath.empty()) {
        configPath = std::string(DIRCLUST_OCIO_CONFIG_DIR) + "/config.ocio";
        m_configName = configPath;
    } else {
        m_configName = configPath;
    }
    try {
        m_impl->config = OCIO::Config::CreateFromFile(configPath.c_str());
        const auto& cfg = m_impl->config;
        for (const std::string* space : {&options.workingSpace, &options.colorSpace})
            if (!cfg->getColorSpace(space->c_str()))
                throw Error("OCIO config " + m_configName + ": no colour space \"" + *space +
                            "\" (color_space must name a space of the config)");
        m_impl->toOutput = cfg->getProcessor(options.workingSpace.c_str(), options.colorSpace.c_str())
                               ->getDefaultCPUProcessor();
        if (options.preview) {
            auto dvt = OCIO::DisplayViewTransform::Create();
            dvt->setSrc(options.workingSpace.c_str());
            dvt->setDisplay(options.previewDisplay.c_str());
            dvt->setView(options.previewView.c_str());
            m_impl->toDisplay = cfg->getProcessor(dvt)->getDefaultCPUProcessor();
        }
    } catch (const OCIO::Exception& e) {
        delete m_impl;
        m_impl = nullptr;
        throw Error("OCIO config " + m_configName + ": " + e.what() + " (converting \"" +
                    options.workingSpace + "\" to \"" + options.colorSpace + "\")");
    } catch (...) {
        delete m_impl;
        m_impl = nullptr;
        throw;
    }

    // Lightmaps hold scene-linear values: the conversion must be a 3x3 matrix.
    Mat3 m{};
    for (int k = 0; k < 3; ++k) {
        float e[3] = {0, 0, 0};
        e[k] = 1;
        m_impl->toOutput->applyRGB(e);
        for (int i = 0; i < 3; ++i) m[size_t(i)][size_t(k)] = e[i];
    }
    const float probes[3][3] = {{0.2f, 0.5f, 0.9f}, {3.0f, 0.01f, 0.4f}, {0.001f, 0.002f, 0.0005f}};
    for (const auto& p : probes) {
        float v[3] = {p[0], p[1], p[2]};
        m_impl->toOutput->applyRGB(v);
        for (int i = 0; i < 3; ++i) {
            const double expect = m[size_t(i)][0] * p[0] + m[size_t(i)][1] * p[1] + m[size_t(i)][2] * p[2];
            if (!(std::abs(v[i] - expect) <= 1e-4 * (std::abs(expect) + 1e-3 * std::max(p[0], std::max(p[1], p[2]))))) {
                const std::string name = options.colorSpace;
                delete m_impl;
                m_impl = nullptr;
                throw Error("color_space \"" + name + "\" in OCIO config " + m_configName +
                            " is not scene-linear; lightmaps hold linear radiance");
            }
        }
    }
    if (auto known = knownChromaticities(options.colorSpace)) {
        m_chromaticities = *known;
    } else {
        // Derive from the working space: output RGB->XYZ = workingRGB->XYZ · M^-1.
        auto working = knownChromaticities(options.workingSpace);
        if (!working) {
            delete m_impl;
            m_impl = nullptr;
            throw Error("lightmaps: working space \"" + options.workingSpace +
                        "\" has no known chromaticities");
        }
        const Mat3 x = mul(rgbToXyz(*working), inverse(m));
        for (int k = 0; k < 3; ++k) {
            const double s = x[0][size_t(k)] + x[1][size_t(k)] + x[2][size_t(k)];
            m_chromaticities[size_t(2 * k)] = float(x[0][size_t(k)] / s);
            m_chromaticities[size_t(2 * k + 1)] = float(x[1][size_t(k)] / s);
        }
        double w[3];
        for (int i = 0; i < 3; ++i) w[i] = x[size_t(i)][0] + x[size_t(i)][1] + x[size_t(i)][2];
        m_chromaticities[6] = float(w[0] / (w[0] + w[1] + w[2]));
        m_chromaticities[7] = float(w[1] / (w[0] + w[1] + w[2]));
        log(LogLevel::Info, "lightmaps: chromaticities of \"" + options.colorSpace +
                                "\" derived from its transform (white-point adapted)");
    }
}

LightmapColor::~LightmapColor() { delete m_impl; }

void LightmapColor::toOutput(float* rgb, size_t pixels) const {
    OCIO::PackedImageDesc desc(rgb, long(pixels), 1, 3);
    m_impl->toOutput->apply(desc);
}

void LightmapColor::toDisplay8(const float* rgb, size_t pixels, uint8_t* out) const {
    if (!m_impl->toDisplay) throw InternalError("LightmapColor: preview was not enabled");
    std::vector<float> v(rgb, rgb + pixels * 3);
    OCIO::PackedImageDesc desc(v.data(), long(pixels), 1, 3);
    m_impl->toDisplay->apply(desc);
    for (size_t i = 0; i < pixels * 3; ++i) {
        const float x = std::isfinite(v[i]) ? std::clamp(v[i], 0.0f, 1.0f) : 0.0f;
        out[i] = uint8_t(std::lround(x * 255.0f));
    }
}

}  // namespace dirclust::io
