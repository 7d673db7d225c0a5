// Linear RGB images in OpenEXR files (render.exr of `reference`, images read by `compare`).
// No colour management: values are written and read as they are (the scene's linear
// working space). Row 0 is the top row; pixels are interleaved RGB, row-major.
#pragma once

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace dirclust::io {

struct ExrRgbImage {
    int width = 0;
    int height = 0;
    std::vector<float> rgb;  ///< width·height·3 values
};

/// Writes an RGB scanline EXR (ZIP compression, Rec.709 chromaticities, the default working
/// space) with channels R, G, B as 16-bit half
/// (`halfFloat` true) or 32-bit float. rgb.size() must be width·height·3 (InternalError
/// otherwise). Throws dirclust::Error naming the file when OpenEXR fails. Writes `path`
/// directly; stage it with OutputStage for atomic outputs.
void writeExrRgb(const std::filesystem::path& path, int width, int height,
                 const std::vector<float>& rgb, bool halfFloat);

/// Reads channels R, G, B of an EXR file (any pixel type, converted to float) over its
/// data window. Throws dirclust::Error naming the file when it cannot be read or lacks one
/// of the channels.
ExrRgbImage readExrRgb(const std::filesystem::path& path);

/// Reads the channel `name` of an EXR file (any pixel type, converted to float) over its
/// data window: width·height values, row-major, row 0 at the top (the layout of one channel
/// of readExrRgb). Returns an empty vector when the file has no such channel. Throws
/// dirclust::Error naming the file when it cannot be read.
std::vector<float> readExrChannel(const std::filesystem::path& path, const std::string& name);

/// The chromaticities attribute of an EXR file (rx, ry, gx, gy, bx, by, wx, wy), nullopt when
/// it has none. Throws dirclust::Error naming the file when it cannot be read.
std::optional<std::array<float, 8>> readExrChromaticities(const std::filesystem::path& path);

}  // namespace dirclust::io
