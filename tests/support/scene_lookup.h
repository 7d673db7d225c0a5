// Finding objects and materials of a loaded scene by name, and approximate comparisons of
// points and colours, for the importer and exporter tests.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <stdexcept>
#include <string>

#include "dirclust/scene.h"
#include "support/files.h"

namespace dirclust::test {

/// The object called `name`; throws std::runtime_error when there is none.
inline const Object& objectNamed(const Scene& s, const std::string& name) {
    for (const Object& o : s.objects)
        if (o.name == name) return o;
    throw std::runtime_error("no object " + name);
}
inline const Material& materialOf(const Scene& s, const std::string& object) {
    return s.materials.at(objectNamed(s, object).material);
}

inline void expectNear(const Vec3& a, const Vec3& b, double tol, const std::string& what) {
    EXPECT_NEAR(a.x, b.x, tol) << what;
    EXPECT_NEAR(a.y, b.y, tol) << what;
    EXPECT_NEAR(a.z, b.z, tol) << what;
}
inline void expectNear(const Rgb& a, const Rgb& b, double tol, const std::string& what) {
    EXPECT_NEAR(a.r, b.r, tol) << what;
    EXPECT_NEAR(a.g, b.g, tol) << what;
    EXPECT_NEAR(a.b, b.b, tol) << what;
}

/// Writes `text` as `name` in this test program's temporary folder and returns the path.
inline std::filesystem::path tempFile(const std::string& name, const std::string& text) {
    const auto dir = std::filesystem::path(testing::TempDir()) / "dirclust_usd_test";
    std::filesystem::create_directories(dir);
    const auto path = dir / name;
    writeFile(path, text);
    return path;
}

}  // namespace dirclust::test
