#include "dirclust/io/exr_image.h"

#include <Imath/half.h>
#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfOutputFile.h>
#include <ImfStandardAttributes.h>

#include <exception>
#include <string>

#include "dirclust/error.h"

namespace dirclust::io {

namespace {
const char* const kChannels[3] = {"R", "G", "B"};
}

void writeExrRgb(const std::filesystem::path& path, int width, int height,
                 const std::vector<float>& rgb, bool halfFloat) {
    DC_CHECK(width > 0 && height > 0);
    DC_CHECK_EQ(rgb.size(), size_t(width) * size_t(height) * 3);
    try {
        Imf::Header header(width, height);
        header.compression() = Imf::ZIP_COMPRESSION;
        Imf::addChromaticities(header, Imf::Chromaticities());  // Rec.709 primaries, D65
        const Imf::PixelType type = halfFloat ? Imf::HALF : Imf::FLOAT;
        for (const char* c : kChannels) header.channels().insert(c, Imf::Channel(type));
        // OpenEXR converts pixel types when reading but not when writing: give it halves.
        std::vector<::half> halves;
        if (halfFloat) halves.assign(rgb.begin(), rgb.end());
        char* base = halfFloat ? reinterpret_cast<char*>(halves.data())
                               : reinterpret_cast<char*>(const_cast<float*>(rgb.data()));
        const size_t valueSize = halfFloat ? sizeof(::half) : sizeof(float);
        const size_t xStride = 3 * valueSize;
        const size_t yStride = xStride * size_t(width);
        Imf::FrameBuffer frame;
        for (int c = 0; c < 3; ++c)
            frame.insert(kChannels[c],
                         Imf::Slice(type, base + size_t(c) * valueSize, xStride, yStride));
        Imf::OutputFile file(path.c_str(), header);
        file.setFrameBuffer(frame);
        file.writePixels(height);
    } catch (const std::exception& e) {
        throw Error(path.string() + ": cannot write EXR image: " + e.what());
    }
}

ExrRgbImage readExrRgb(const std::filesystem::path& path) {
    ExrRgbImage image;
    try {
        Imf::InputFile file(path.c_str());
        const Imath::Box2i window = file.header().dataWindow();
        image.width = window.max.x - window.min.x + 1;
        image.height = window.max.y - window.min.y + 1;
        for (const char* c : kChannels)
            if (!file.header().channels().findChannel(c))
                throw Error(path.string() + ": EXR image has no channel '" + c + "'");
        image.rgb.assign(size_t(image.width) * size_t(image.height) * 3, 0.0f);
        Imf::FrameBuffer frame;
        const size_t xStride = 3 * sizeof(float);
        const size_t yStride = xStride * size_t(image.width);
        for (int c = 0; c < 3; ++c)
            frame.insert(kChannels[c], Imf::Slice::Make(Imf::FLOAT, image.rgb.data() + c, window,
                                                        xStride, yStride));
        file.setFrameBuffer(frame);
        file.readPixels(window.min.y, window.max.y);
    } catch (const Error&) {
        throw;
    } catch (const std::exception& e) {
        throw Error(path.string() + ": cannot read EXR image: " + e.what());
    }
    return image;
}

std::vector<float> readExrChannel(const std::filesystem::path& path, const std::string& name) {
    std::vector<float> values;
    try {
        Imf::InputFile file(path.c_str());
        if (!file.header().channels().findChannel(name)) return values;
        const Imath::Box2i window = file.header().dataWindow();
        const size_t width = size_t(window.max.x - window.min.x + 1);
        const size_t height = size_t(window.max.y - window.min.y + 1);
        values.assign(width * height, 0.0f);
        Imf::FrameBuffer frame;
        frame.insert(name, Imf::Slice::Make(Imf::FLOAT, values.data(), window, sizeof(float),
                                            sizeof(float) * width));
        file.setFrameBuffer(frame);
        file.readPixels(window.min.y, window.max.y);
    } catch (const std::exception& e) {
        throw Error(path.string() + ": cannot read channel '" + name + "' of EXR image: " +
                    e.what());
    }
    return values;
}

std::optional<std::array<float, 8>> readExrChromaticities(const std::filesystem::path& path) {
    try {
        Imf::InputFile file(path.c_str());
        if (!Imf::hasChromaticities(file.header())) return std::nullopt;
        const Imf::Chromaticities& c = Imf::chromaticities(file.header());
        return std::array<float, 8>{c.red.x,  c.red.y,  c.green.x, c.green.y,
                                    c.blue.x, c.blue.y, c.white.x, c.white.y};
    } catch (const std::exception& e) {
        throw Error(path.string() + ": cannot read EXR header: " + e.what());
    }
}

}  // namespace dirclust::io
