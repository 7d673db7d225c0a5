// EXR (OpenEXR Imf) and PNG writers used by lightmaps and `dirclust render`.
#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfChromaticities.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfStandardAttributes.h>
#include <Imath/half.h>

#include <fstream>

#include "dirclust/error.h"
#include "dirclust/io/lightmap.h"

namespace dirclust::io {

void writeExrChannels(const std::filesystem::path& file, int width, int height,
                      const std::vector<ExrChannel>& channels, bool halfFloat,
                      const std::optional<std::array<float, 8>>& chromaticities) {
    const size_t n = size_t(width) * size_t(height);
    for (const ExrChannel& c : channels)
        if (c.values.size() != n)
            throw InternalError("writeExrChannels: channel " + c.name + " has " +
                                std::to_string(c.values.size()) + " values for " +
                                std::to_string(width) + "x" + std::to_string(height));
    try {
        Imf::Header header(width, height);
        header.compression() = Imf::ZIP_COMPRESSION;
        if (chromaticities) {
            const auto& c = *chromaticities;
            Imf::addChromaticities(header, Imf::Chromaticities(Imath::V2f(c[0], c[1]),
                                                               Imath::V2f(c[2], c[3]),
                                                               Imath::V2f(c[4], c[5]),
                                                               Imath::V2f(c[6], c[7])));
        }
        const Imf::PixelType type = halfFloat ? Imf::HALF : Imf::FLOAT;
        std::vector<std::vector<half>> halves;
        Imf::FrameBuffer fb;
        halves.reserve(channels.size());
        for (const ExrChannel& c : channels) {
            header.channels().insert(c.name, Imf::Channel(type));
            if (halfFloat) {
                halves.emplace_back(n);
                for (size_t i = 0; i < n; ++i) halves.back()[i] = half(c.values[i]);
                fb.insert(c.name, Imf::Slice(type, reinterpret_cast<char*>(halves.back().data()),
                                             sizeof(half), sizeof(half) * size_t(width)));
            } else {
                fb.insert(c.name, Imf::Slice(type, reinterpret_cast<char*>(const_cast<float*>(c.values.data())),
                                             sizeof(float), sizeof(float) * size_t(width)));
            }
        }
        Imf::OutputFile out(file.c_str(), header);
        out.setFrameBuffer(fb);
        out.writePixels(height);
    } catch (const std::exception& e) {
        throw Error(file.string() + ": writing EXR failed: " + e.what());
    }
}

namespace {

uint32_t crc32(const uint8_t* data, size_t n, uint32_t crc = 0) {
    static uint32_t table[256];
    static bool init = [] {
        for (uint32_t i = 0; i < 256; ++i) {
            uint32_t c = i;
            for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
            table[i] = c;
        }
        return true;
    }();
    (void)init;
    crc = ~crc;
    for (size_t i = 0; i < n; ++i) crc = table[(crc ^ data[i]) & 0xFF] ^ (crc >> 8);
    return ~crc;
}

void be32(std::string& s, uint32_t v) {
    for (int i = 3; i >= 0; --i) s.push_back(char((v >> (8 * i)) & 0xFF));
}

void chunk(std::string& png, const char* type, const std::string& data) {
    be32(png, uint32_t(data.size()));
    std::string body(type, 4);
    body += data;
    png += body;
    be32(png, crc32(reinterpret_cast<const uint8_t*>(body.data()), body.size()));
}

}  // namespace

void writePngRgb8(const std::filesystem::path& file, int width, int height,
                  const std::vector<uint8_t>& rgb) {
    if (rgb.size() != size_t(width) * size_t(height) * 3)
        throw InternalError("writePngRgb8: pixel count does not match the size");
    std::string raw;
    raw.reserve(size_t(height) * (size_t(width) * 3 + 1));
    for (int y = 0; y < height; ++y) {
        raw.push_back(0);  // filter: none
        raw.append(reinterpret_cast<const char*>(rgb.data()) + size_t(y) * size_t(width) * 3,
                   size_t(width) * 3);
    }
    // zlib stream of stored (uncompressed) deflate blocks.
    std::string z;
    z.push_back(char(0x78));
    z.push_back(char(0x01));
    size_t pos = 0;
    do {
        const size_t len = std::min<size_t>(65535, raw.size() - pos);
        const bool last = pos + len == raw.size();
        z.push_back(char(last ? 1 : 0));
        z.push_back(char(len & 0xFF));
        z.push_back(char(len >> 8));
        z.push_back(char(~len & 0xFF));
        z.push_back(char((~len >> 8) & 0xFF));
        z.append(raw, pos, len);
        pos += len;
    } while (pos < raw.size());
    uint32_t a = 1, b = 0;
    for (unsigned char c : raw) {
        a = (a + c) % 65521;
        b = (b + a) % 65521;
    }
    be32(z, (b << 16) | a);

    std::string png("\x89PNG\r\n\x1a\n", 8);
    std::string ihdr;
    be32(ihdr, uint32_t(width));
    be32(ihdr, uint32_t(height));
    ihdr += std::string("\x08\x02\x00\x00\x00", 5);  // 8-bit RGB, deflate, no filter, no interlace
    chunk(png, "IHDR", ihdr);
    chunk(png, "IDAT", z);
    chunk(png, "IEND", "");
    std::ofstream out(file, std::ios::binary);
    out << png;
    out.close();
    if (!out) throw Error(file.string() + ": writing PNG failed");
}

}  // namespace dirclust::io
