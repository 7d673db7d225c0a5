#include "dirclust/io/ply.h"

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/PolyMesh_ArrayKernelT.hh>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <array>

#include "solution_fixtures.h"

namespace dirclust {
namespace {

struct ReadTraits : public OpenMesh::DefaultTraits {
    typedef OpenMesh::Vec4f Color;
    VertexAttributes(OpenMesh::Attributes::Color);
};
using ReadMesh = OpenMesh::PolyMesh_ArrayKernelT<ReadTraits>;

TEST(Ply, RoundTripsVerticesAndRadianceColours) {
    const test::RoomScene room = test::makeRoom();
    const auto file = std::filesystem::temp_directory_path() / "dirclust_ply_test.ply";
    io::writePly(file, room.scene, room.solution);
    ReadMesh mesh;
    OpenMesh::IO::Options opt = OpenMesh::IO::Options::VertexColor;
    opt += OpenMesh::IO::Options::ColorFloat;
    ASSERT_TRUE(OpenMesh::IO::read_mesh(mesh, file.string(), opt));
    // OpenMesh's PLY reader quantises float colours to 8 bits, so the colours are read
    // from the binary file directly (x y z red green blue, float32 little-endian).
    std::vector<std::array<float, 6>> records;
    {
        std::ifstream in(file, std::ios::binary);
        std::string line, header;
        while (std::getline(in, line) && line != "end_header") header += line + "\n";
        ASSERT_NE(header.find("format binary_little_endian"), std::string::npos) << header;
        ASSERT_NE(header.find("property float x\nproperty float y\nproperty float z\n"
                              "property float red\nproperty float green\nproperty float blue\n"),
                  std::string::npos) << header;
        records.resize(mesh.n_vertices());
        in.read(reinterpret_cast<char*>(records.data()), std::streamsize(records.size() * 24));
        ASSERT_TRUE(in);
    }
    std::filesystem::remove(file);
    EXPECT_TRUE(opt.vertex_has_color());
    // Expected: distinct (object, corner position, value) over all leaf corners.
    const RadiosityField field(room.scene, room.solution);
    std::map<std::tuple<uint32_t, double, double, double, double>, Rgb> expected;
    for (uint32_t i = 0; i < room.solution.elements.size(); ++i) {
        const SolutionElement& e = room.solution.elements[i];
        for (int k = 0; k < e.count; ++k) {
            const Rgb l = field.cornerRadiosity(i, k) * kInvPi;
            expected[{e.object, e.corners[k].x, e.corners[k].y, e.corners[k].z, l.r}] = l;
        }
    }
    EXPECT_EQ(mesh.n_vertices(), expected.size());
    EXPECT_EQ(mesh.n_faces(), room.solution.elements.size());
    // Every vertex colour is the radiance of some leaf corner at that position.
    for (const auto& r : records) {
        const float p[3] = {r[0], r[1], r[2]};
        const float c[3] = {r[3], r[4], r[5]};
        bool found = false;
        for (const auto& [key, l] : expected)
            if (std::abs(std::get<1>(key) - p[0]) < 1e-6 && std::abs(std::get<2>(key) - p[1]) < 1e-6 &&
                std::abs(std::get<3>(key) - p[2]) < 1e-6 && std::abs(l.r - c[0]) < 1e-6 * (1 + l.r) &&
                std::abs(l.g - c[1]) < 1e-6 * (1 + l.g) && std::abs(l.b - c[2]) < 1e-6 * (1 + l.b))
                found = true;
        ASSERT_TRUE(found) << "vertex at " << p[0] << "," << p[1] << "," << p[2] << " colour " << c[0];
    }
}

}  // namespace
}  // namespace dirclust
