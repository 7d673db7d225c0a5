// EXR RGB images: round trip in float and half, and errors naming the file.
#include "dirclust/io/exr_image.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "dirclust/error.h"

using namespace dirclust;
namespace fs = std::filesystem;

TEST(ExrImage, RoundTrip) {
    const fs::path dir = fs::temp_directory_path() / ("dirclust_exr_" + std::to_string(::getpid()));
    fs::create_directories(dir);
    const int w = 3, h = 2;
    std::vector<float> rgb;
    for (int i = 0; i < w * h * 3; ++i) rgb.push_back(0.1f * float(i) + 1e-3f);
    io::writeExrRgb(dir / "f.exr", w, h, rgb, false);
    io::writeExrRgb(dir / "h.exr", w, h, rgb, true);
    const io::ExrRgbImage f = io::readExrRgb(dir / "f.exr");
    const io::ExrRgbImage half = io::readExrRgb(dir / "h.exr");
    ASSERT_EQ(f.width, w);
    ASSERT_EQ(f.height, h);
    ASSERT_EQ(half.rgb.size(), rgb.size());
    for (size_t i = 0; i < rgb.size(); ++i) {
        EXPECT_EQ(f.rgb[i], rgb[i]) << i;
        EXPECT_NEAR(half.rgb[i], rgb[i], rgb[i] * 0x1.0p-11) << i;  // half: 11 significant bits
    }
    try {
        io::readExrRgb(dir / "missing.exr");
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("missing.exr: cannot read EXR image"),
                  std::string::npos);
    }
    fs::remove_all(dir);
}
