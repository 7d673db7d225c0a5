// Image arithmetic of `validate`: the pixel mask and the error metric of docs/format.md, and display PNGs.
#include <algorithm>
#include <cmath>
#include <limits>

#include "dirclust/error.h"
#include "dirclust/io/lightmap.h"
#include "validate_internal.h"

namespace dirclust::validate {

std::vector<uint8_t> usablePixels(const std::vector<uint8_t>& emitterMask, int width, int height,
                                  int radius) {
    const size_t n = size_t(width) * size_t(height);
    if (emitterMask.size() != n)
        throw InternalError("usablePixels: mask has " + std::to_string(emitterMask.size()) +
                            " entries for " + std::to_string(width) + "x" + std::to_string(height));
    // Separable dilation of the emitter mask by a (2r+1)² square: rows, then columns.
    std::vector<uint8_t> rows(n, 0), usable(n, 1);
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) {
            if (!emitterMask[size_t(y) * size_t(width) + size_t(x)]) continue;
            for (int dx = -radius; dx <= radius; ++dx) {
                const int xx = x + dx;
                if (xx >= 0 && xx < width) rows[size_t(y) * size_t(width) + size_t(xx)] = 1;
            }
        }
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) {
            if (!rows[size_t(y) * size_t(width) + size_t(x)]) continue;
            for (int dy = -radius; dy <= radius; ++dy) {
                const int yy = y + dy;
                if (yy >= 0 && yy < height) usable[size_t(yy) * size_t(width) + size_t(x)] = 0;
            }
        }
    return usable;
}

double maskedRelativeRms(const std::vector<float>& a, const std::vector<float>& b,
                         const std::vector<uint8_t>& usable) {
    if (a.size() != b.size() || a.size() != usable.size() * 3)
        throw InternalError("maskedRelativeRms: image sizes differ (" + std::to_string(a.size()) +
                            ", " + std::to_string(b.size()) + " values, mask " +
                            std::to_string(usable.size()) + ")");
    double error = 0, reference = 0;
    for (size_t p = 0; p < usable.size(); ++p) {
        if (!usable[p]) continue;
        for (size_t c = 0; c < 3; ++c) {
            const double d = double(a[3 * p + c]) - double(b[3 * p + c]);
            error += d * d;
            reference += double(b[3 * p + c]) * double(b[3 * p + c]);
        }
    }
    if (reference > 0) return std::sqrt(error / reference);
    return error > 0 ? std::numeric_limits<double>::quiet_NaN() : 0.0;
}

double displayScale(const std::vector<float>& rgb, const std::vector<uint8_t>& usable) {
    std::vector<double> luminance;
    luminance.reserve(rgb.size() / 3);
    for (size_t p = 0; p < rgb.size() / 3; ++p) {
        if (!usable.empty() && !usable[p]) continue;
        const double y = 0.2126 * rgb[3 * p] + 0.7152 * rgb[3 * p + 1] + 0.0722 * rgb[3 * p + 2];
        if (std::isfinite(y)) luminance.push_back(y);
    }
    if (luminance.empty()) return 1;
    const size_t k = std::min(luminance.size() - 1, size_t(0.99 * double(luminance.size())));
    std::nth_element(luminance.begin(), luminance.begin() + long(k), luminance.end());
    const double p99 = luminance[k];
    return p99 > 0 ? 0.8 / p99 : 1.0;
}

std::vector<uint8_t> toneMap(const std::vector<float>& rgb, double scale) {
    std::vector<uint8_t> out(rgb.size());
    for (size_t i = 0; i < rgb.size(); ++i) {
        double v = double(rgb[i]) * scale;
        if (!std::isfinite(v) || v < 0) v = 0;
        v = std::min(v, 1.0);
        // sRGB transfer function.
        const double encoded = v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1 / 2.4) - 0.055;
        out[i] = uint8_t(std::lround(encoded * 255));
    }
    return out;
}

void writePng(const std::filesystem::path& file, int width, int height,
              const std::vector<uint8_t>& rgb) {
    io::writePngRgb8(file, width, height, rgb);
}

std::vector<uint8_t> sideBySide(const std::vector<std::vector<uint8_t>>& images, int width,
                                int height, int gap, int& outWidth) {
    const int count = int(images.size());
    outWidth = count * width + std::max(0, count - 1) * gap;
    std::vector<uint8_t> out(size_t(outWidth) * size_t(height) * 3, 128);
    for (int i = 0; i < count; ++i) {
        DC_CHECK_EQ(images[size_t(i)].size(), size_t(width) * size_t(height) * 3);
        const int x0 = i * (width + gap);
        for (int y = 0; y < height; ++y)
            std::copy_n(images[size_t(i)].begin() + long(size_t(y) * size_t(width) * 3),
                        size_t(width) * 3,
                        out.begin() + long((size_t(y) * size_t(outWidth) + size_t(x0)) * 3));
    }
    return out;
}

}  // namespace dirclust::validate
