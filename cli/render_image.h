// render.exr as solve and render write it: linear RGB (float32, the working space's
// chromaticities) and a "region" channel with the PixelRegion code of each pixel (render.h),
// which `dirclust compare` uses to split the image error.
#pragma once

#include <filesystem>
#include <vector>

#include "dirclust/io/lightmap.h"
#include "dirclust/render.h"

namespace dirclust::cli {

inline void writeRenderExr(const std::filesystem::path& path, const Image& image, bool halfFloat) {
    const size_t n = size_t(image.width) * size_t(image.height);
    std::vector<io::ExrChannel> channels;
    const char* names[3] = {"R", "G", "B"};
    for (int c = 0; c < 3; ++c) {
        io::ExrChannel ch{names[c], std::vector<float>(n)};
        for (size_t i = 0; i < n; ++i) ch.values[i] = image.rgb[i * 3 + size_t(c)];
        channels.push_back(std::move(ch));
    }
    if (image.region.size() == n) {
        io::ExrChannel ch{"region", std::vector<float>(n)};
        for (size_t i = 0; i < n; ++i) ch.values[i] = float(image.region[i]);
        channels.push_back(std::move(ch));
    }
    io::writeExrChannels(path, image.width, image.height, channels, halfFloat, io::knownChromaticities("lin_rec709"));
}

}  // namespace dirclust::cli
