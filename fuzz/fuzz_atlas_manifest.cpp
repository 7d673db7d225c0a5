// libFuzzer target: io::parseAtlasManifest (lightmaps/atlas.json, read back by `reference
// --lightmaps` and `compare`) on arbitrary bytes. A dirclust::Error is the expected answer to
// bad input; anything else escapes so that libFuzzer records the input.
#include <cstddef>
#include <cstdint>
#include <string>

#include "dirclust/error.h"
#include "dirclust/io/lightmap.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    try {
        const dirclust::io::AtlasManifest m =
            dirclust::io::parseAtlasManifest(std::string(reinterpret_cast<const char*>(data), size), "atlas.json");
        // What the readers rely on: every object's rectangle inside an existing page.
        for (const auto& o : m.objects)
            if (size_t(o.page) >= m.pages.size() || o.x + o.width > m.pages[size_t(o.page)].width ||
                o.y + o.height > m.pages[size_t(o.page)].height)
                __builtin_trap();
    } catch (const dirclust::Error&) {
    }
    return 0;
}
