// faces.csv: the writer's format, the reader, and their errors.
#include "dirclust/io/faces_csv.h"

#include <gtest/gtest.h>

#include <string>

#include "dirclust/error.h"

using namespace dirclust;

namespace {

Scene twoObjects() {
    Scene s;
    s.materials.push_back(Material{});
    Object a;
    a.name = "floor";
    a.polygonCount = 2;
    Object b;
    b.name = "odd, \"name\"";
    b.polygonCount = 1;
    s.objects = {a, b};
    return s;
}

std::string parseError(const std::string& text) {
    try {
        io::parseFacesCsv(text, "x.csv");
    } catch (const Error& e) {
        return e.what();
    }
    return "no error";
}

}  // namespace

TEST(FacesCsv, FormatIsDeterministicAndQuoted) {
    const Scene s = twoObjects();
    const std::vector<std::vector<Rgb>> radiosity = {{Rgb(1, 2, 3), Rgb(0.1, 1e-12, 123456789.5)},
                                                     {Rgb(0.5)}};
    const std::vector<std::vector<double>> area = {{1, 2.25}, {1.0 / 3}};
    EXPECT_EQ(io::formatFacesCsv(s, radiosity, area, nullptr),
              "object,face,area,r,g,b\n"
              "floor,0,1,1,2,3\n"
              "floor,1,2.25,0.1,1e-12,123456790\n"
              "\"odd, \"\"name\"\"\",0,0.333333333,0.5,0.5,0.5\n");
    const std::vector<std::vector<Rgb>> se = {{Rgb(0.01), Rgb(0)}, {Rgb(0.25, 0, 1)}};
    const std::string text = io::formatFacesCsv(s, radiosity, area, &se);
    EXPECT_EQ(text.substr(0, text.find('\n')), "object,face,area,r,g,b,se_r,se_g,se_b");

    const io::FacesCsv parsed = io::parseFacesCsv(text, "faces.csv");
    ASSERT_TRUE(parsed.hasStdError);
    ASSERT_EQ(parsed.rows.size(), 3u);
    EXPECT_EQ(parsed.rows[2].object, "odd, \"name\"");
    EXPECT_EQ(parsed.rows[2].line, 4u);
    EXPECT_EQ(parsed.rows[1].face, 1u);
    EXPECT_DOUBLE_EQ(parsed.rows[1].area, 2.25);
    EXPECT_DOUBLE_EQ(parsed.rows[1].radiosity.g, 1e-12);
    EXPECT_DOUBLE_EQ(parsed.rows[2].stdError.r, 0.25);
    EXPECT_NEAR(parsed.rows[2].area, 1.0 / 3, 1e-9);

    EXPECT_THROW(io::formatFacesCsv(s, {{Rgb()}, {Rgb()}}, area, nullptr), InternalError);
}

TEST(FacesCsv, ReaderErrorsNameLineColumnAndValue) {
    const std::string h = "object,face,area,r,g,b\n";
    EXPECT_NE(parseError("object,face,r,g,b\n").find("x.csv: line 1: header 'object,face,r,g,b'"),
              std::string::npos);
    EXPECT_NE(parseError(h + "a,0,1,1,1\n").find("x.csv: line 2: expected 6 columns, got 5"),
              std::string::npos);
    EXPECT_NE(parseError(h + "a,0,1,1,x1,1\n").find("x.csv: line 2: g = 'x1' is not a number"),
              std::string::npos);
    EXPECT_NE(parseError(h + "a,0,1,1,1,1\na,1,-2,1,1,1\n").find("line 3: area = '-2' is negative"),
              std::string::npos);
    EXPECT_NE(parseError(h + "a,0,1,nan,1,1\n").find("r = 'nan' is not finite"), std::string::npos);
    EXPECT_NE(parseError(h + "a,1.5,1,1,1,1\n").find("face = '1.5' is not a polygon index"),
              std::string::npos);
    EXPECT_NE(parseError(h + "\"a,0,1,1,1,1\n").find("line 2: unterminated quoted field"),
              std::string::npos);
    EXPECT_NE(parseError(h).find("no error"), std::string::npos);  // header only: no rows
    try {
        io::readFacesCsv("/nonexistent/faces.csv");
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("/nonexistent/faces.csv: cannot read"),
                  std::string::npos);
    }
}
