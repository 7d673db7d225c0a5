#include "dirclust/io/solution_io.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "dirclust/error.h"
#include "solution_fixtures.h"

namespace dirclust {
namespace {

void expectErrorContaining(const std::string& bytes, const std::string& needle) {
    try {
        io::deserializeSolution(bytes, "x/solution.bin");
        FAIL() << "no error for " << needle;
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("x/solution.bin"), std::string::npos) << e.what();
    }
}

TEST(SolutionIo, RoundTripsEveryField) {
    test::RoomScene room = test::makeRoom();
    Solution& s = room.solution;
    s.elements[3].glossy = 0;
    s.elements[3].irradiance = {1, 2, 3};
    GlossyIntensity g;
    g.order = 2;
    for (int i = 0; i < 9; ++i) g.coefficients.push_back({0.1 * i, -0.2 * i, 1e-300});
    s.glossy.push_back(g);
    s.incidentSh1.resize(s.elements.size());
    for (size_t i = 0; i < s.incidentSh1.size(); ++i)
        for (int k = 0; k < 4; ++k) s.incidentSh1[i][size_t(k)] = {double(i), -double(k), 0.5};
    const auto file = std::filesystem::temp_directory_path() / "dirclust_solution_io_test.bin";
    io::saveSolution(s, file);
    const Solution r = io::loadSolution(file);
    std::filesystem::remove(file);
    ASSERT_EQ(r.elements.size(), s.elements.size());
    for (size_t i = 0; i < s.elements.size(); ++i) {
        const SolutionElement &a = s.elements[i], &b = r.elements[i];
        EXPECT_EQ(a.object, b.object);
        EXPECT_EQ(a.face, b.face);
        EXPECT_EQ(a.count, b.count);
        for (int k = 0; k < 4; ++k) {
            EXPECT_EQ(a.corners[k], b.corners[k]);
            EXPECT_EQ(a.param[k].u, b.param[k].u);
            EXPECT_EQ(a.param[k].v, b.param[k].v);
        }
        EXPECT_EQ(a.normal, b.normal);
        EXPECT_EQ(a.area, b.area);
        for (int c = 0; c < 3; ++c) {
            EXPECT_EQ(a.radiosity[c], b.radiosity[c]);
            EXPECT_EQ(a.irradiance[c], b.irradiance[c]);
        }
        EXPECT_EQ(a.glossy, b.glossy);
    }
    EXPECT_EQ(r.faceElementBegin, s.faceElementBegin);
    EXPECT_EQ(r.polygonArea, s.polygonArea);
    ASSERT_EQ(r.polygonRadiosity.size(), s.polygonRadiosity.size());
    EXPECT_EQ(r.polygonRadiosity[2][0].g, s.polygonRadiosity[2][0].g);
    ASSERT_EQ(r.glossy.size(), 1u);
    EXPECT_EQ(r.glossy[0].order, 2);
    EXPECT_EQ(r.glossy[0].coefficients[8].b, 1e-300);
    ASSERT_EQ(r.incidentSh1.size(), s.incidentSh1.size());
    EXPECT_EQ(r.incidentSh1[7][3].r, 7.0);
    EXPECT_NO_THROW(io::checkSolutionMatchesScene(room.scene, r, "x"));
}

TEST(SolutionIo, RejectsBadFilesWithClearMessages) {
    const test::RoomScene room = test::makeRoom();
    const std::string good = io::serializeSolution(room.solution);
    expectErrorContaining("hello world, not a solution", "bad magic");
    std::string v = good;
    v[8] = 9;
    expectErrorContaining(v, "version 9 is not supported");
    expectErrorContaining(good.substr(0, good.size() / 2), "more than the file holds");
    expectErrorContaining(good.substr(0, good.size() - 3), "truncated");
    std::string huge = good;
    for (int i = 0; i < 8; ++i) huge[16 + size_t(i)] = char(0x7F);  // element count
    expectErrorContaining(huge, "more than the file holds");
    expectErrorContaining(good + "x", "trailing bytes");
    try {
        io::loadSolution("/nonexistent/dir/solution.bin");
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("/nonexistent/dir/solution.bin"), std::string::npos);
    }
}

TEST(SolutionIo, DetectsSolutionOfAnotherScene) {
    const test::RoomScene room = test::makeRoom();
    Scene small = room.scene;
    small.objects.resize(2);
    try {
        io::checkSolutionMatchesScene(small, room.solution, "d/solution.bin");
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("another scene"), std::string::npos) << e.what();
    }
}

}  // namespace
}  // namespace dirclust
