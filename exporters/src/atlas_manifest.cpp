// lightmaps/atlas.json read back (lightmap.h, AtlasManifest). Its own file, with no
// dependency beyond JSON, so that the fuzz target (fuzz/fuzz_atlas_manifest.cpp) builds it alone.
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>

#include "dirclust/error.h"
#include "dirclust/io/lightmap.h"

namespace dirclust::io {

AtlasManifest parseAtlasManifest(const std::string& text, const std::string& name) {
    nlohmann::json doc;
    try {
        doc = nlohmann::json::parse(text);
    } catch (const nlohmann::json::exception& e) {
        throw Error(name + ": not JSON (" + e.what() + ")");
    }
    auto fail = [&](const std::string& key, const nlohmann::json& v, const std::string& why) {
        throw Error(name + ": " + key + " = " + v.dump() + " " + why);
    };
    if (!doc.is_object() || doc.value("format", nlohmann::json()) != "dirclust-atlas/1")
        fail("format", doc.is_object() ? doc.value("format", nlohmann::json()) : doc, "is not \"dirclust-atlas/1\"");
    auto integer = [&](const nlohmann::json& o, const std::string& where, const char* key, int lo) {
        const nlohmann::json v = o.is_object() && o.contains(key) ? o[key] : nlohmann::json();
        if (!v.is_number_integer() || v.get<int64_t>() < lo || v.get<int64_t>() > (1 << 28))
            fail(where + "." + key, v, "is not an integer in " + std::to_string(lo) + "..268435456");
        return int(v.get<int64_t>());
    };
    AtlasManifest m;
    if (!doc.contains("pages") || !doc["pages"].is_array()) fail("pages", doc.value("pages", nlohmann::json()), "is not an array");
    if (!doc.contains("objects") || !doc["objects"].is_array())
        fail("objects", doc.value("objects", nlohmann::json()), "is not an array");
    for (size_t i = 0; i < doc["pages"].size(); ++i) {
        const nlohmann::json& p = doc["pages"][i];
        const std::string where = "pages[" + std::to_string(i) + "]";
        AtlasManifest::Page page;
        if (!p.is_object() || !p.contains("file") || !p["file"].is_string())
            fail(where + ".file", p.is_object() ? p.value("file", nlohmann::json()) : p, "is not a string");
        page.file = p["file"].get<std::string>();
        page.width = integer(p, where, "width", 1);
        page.height = integer(p, where, "height", 1);
        m.pages.push_back(page);
    }
    for (size_t i = 0; i < doc["objects"].size(); ++i) {
        const nlohmann::json& o = doc["objects"][i];
        const std::string where = "objects[" + std::to_string(i) + "]";
        AtlasManifest::Object obj;
        if (!o.is_object() || !o.contains("name") || !o["name"].is_string())
            fail(where + ".name", o.is_object() ? o.value("name", nlohmann::json()) : o, "is not a string");
        obj.name = o["name"].get<std::string>();
        obj.index = uint32_t(integer(o, where, "index", 0));
        obj.page = integer(o, where, "page", 0);
        obj.x = integer(o, where, "x", 0);
        obj.y = integer(o, where, "y", 0);
        obj.width = integer(o, where, "width", 1);
        obj.height = integer(o, where, "height", 1);
        if (size_t(obj.page) >= m.pages.size())
            fail(where + ".page", o["page"], "is not one of the " + std::to_string(m.pages.size()) + " pages");
        const AtlasManifest::Page& page = m.pages[size_t(obj.page)];
        if (obj.x + obj.width > page.width || obj.y + obj.height > page.height)
            fail(where, nlohmann::json::array({obj.x, obj.y, obj.width, obj.height}),
                 "(x, y, width, height) reaches outside its page of " + std::to_string(page.width) + "x" +
                     std::to_string(page.height));
        m.objects.push_back(obj);
    }
    return m;
}

AtlasManifest readAtlasManifest(const std::filesystem::path& file) {
    std::ifstream in(file, std::ios::binary);
    if (!in) throw Error(file.string() + ": cannot open the atlas manifest");
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    return parseAtlasManifest(text, file.string());
}

}  // namespace dirclust::io
