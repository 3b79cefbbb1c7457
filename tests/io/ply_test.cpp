#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "deflash/io/point_cloud_io.hpp"
#include "io_test_support.hpp"

namespace deflash::io {
namespace {

using test::Bytes;
using test::ScratchDir;

const char* format_name(PlyFormat format) {
  switch (format) {
    case PlyFormat::Ascii:
      return "Ascii";
    case PlyFormat::BinaryLittleEndian:
      return "BinaryLittleEndian";
    case PlyFormat::BinaryBigEndian:
      return "BinaryBigEndian";
  }
  return "?";
}

// Writes PLY element data the way another tool would, independent of the library's writer: one value at a
// time, as ascii words or as bytes in the chosen order.
class PlyData {
 public:
  explicit PlyData(PlyFormat format) : format_(format) {}

  PlyData& value(const std::string& type, double v) {
    if (format_ == PlyFormat::Ascii) {
      separate();
      if (type == "float" || type == "double" || type == "float32" || type == "float64") {
        char buffer[64];
        std::snprintf(buffer, sizeof buffer, "%.17g", v);
        text_ += buffer;
      } else {
        text_ += std::to_string(static_cast<long long>(v));
      }
      return *this;
    }
    const bool big = format_ == PlyFormat::BinaryBigEndian;
    if (type == "char" || type == "int8")
      bytes_.put(static_cast<std::int8_t>(v), big);
    else if (type == "uchar" || type == "uint8")
      bytes_.put(static_cast<std::uint8_t>(v), big);
    else if (type == "short" || type == "int16")
      bytes_.put(static_cast<std::int16_t>(v), big);
    else if (type == "ushort" || type == "uint16")
      bytes_.put(static_cast<std::uint16_t>(v), big);
    else if (type == "int" || type == "int32")
      bytes_.put(static_cast<std::int32_t>(v), big);
    else if (type == "uint" || type == "uint32")
      bytes_.put(static_cast<std::uint32_t>(v), big);
    else if (type == "float" || type == "float32")
      bytes_.put(static_cast<float>(v), big);
    else if (type == "double" || type == "float64")
      bytes_.put(v, big);
    else
      ADD_FAILURE() << "test uses unknown type " << type;
    return *this;
  }

  PlyData& list(const std::string& count_type, const std::string& item_type, const std::vector<double>& items) {
    value(count_type, static_cast<double>(items.size()));
    for (double item : items) value(item_type, item);
    return *this;
  }

  PlyData& end_row() {
    if (format_ == PlyFormat::Ascii) {
      text_ += '\n';
      row_started_ = false;
    }
    return *this;
  }

  std::string str() const { return format_ == PlyFormat::Ascii ? text_ : bytes_.str(); }

 private:
  void separate() {
    if (row_started_) text_ += ' ';
    row_started_ = true;
  }

  PlyFormat format_;
  std::string text_;
  Bytes bytes_;
  bool row_started_ = false;
};

std::string format_line(PlyFormat format) {
  switch (format) {
    case PlyFormat::Ascii:
      return "format ascii 1.0\n";
    case PlyFormat::BinaryLittleEndian:
      return "format binary_little_endian 1.0\n";
    case PlyFormat::BinaryBigEndian:
      return "format binary_big_endian 1.0\n";
  }
  return {};
}

class PlyFormats : public ::testing::TestWithParam<PlyFormat> {};

INSTANTIATE_TEST_SUITE_P(AllEncodings, PlyFormats,
                         ::testing::Values(PlyFormat::Ascii, PlyFormat::BinaryLittleEndian, PlyFormat::BinaryBigEndian),
                         [](const auto& param_info) { return std::string(format_name(param_info.param)); });

TEST_P(PlyFormats, RoundTripKeepsPointsAttributesAndUnits) {
  ScratchDir dir;
  const PointCloud cloud = test::sample_cloud();
  write_ply(cloud, dir.file("cloud.ply"), GetParam());
  const ReadResult read = read_ply(dir.file("cloud.ply"));
  test::expect_same_cloud(cloud, read.cloud);
  EXPECT_EQ(read.non_finite_dropped, 0u);
  EXPECT_TRUE(read.triangles.empty());
  EXPECT_TRUE(read.skipped_properties.empty());
  EXPECT_TRUE(read.cloud.frame_id.empty());
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"cloud.ply"});  // no temporary file left behind
}

TEST_P(PlyFormats, RoundTripMeshKeepsTriangles) {
  ScratchDir dir;
  const PointCloud cloud = test::sample_cloud();
  const std::vector<Triangle> triangles = {{0, 1, 2}, {2, 1, 3}, {3, 0, 2}};
  write_ply(cloud, triangles, dir.file("mesh.ply"), GetParam());
  const ReadResult read = read_ply(dir.file("mesh.ply"));
  test::expect_same_cloud(cloud, read.cloud);
  EXPECT_EQ(read.triangles, triangles);
}

// PLY has no grid: the points survive, the grid does not (documented).
TEST_P(PlyFormats, OrganizedCloudIsWrittenAsPlainPoints) {
  ScratchDir dir;
  PointCloud organized = test::sample_cloud();
  organized.grid = {3, 2, {0, 1, 3, 5}};
  write_ply(organized, dir.file("grid.ply"), GetParam());
  const ReadResult read = read_ply(dir.file("grid.ply"));
  EXPECT_EQ(read.cloud.points, organized.points);
  EXPECT_FALSE(read.cloud.organized());
}

TEST_P(PlyFormats, RoundTripOfAnEmptyCloud) {
  ScratchDir dir;
  write_ply(PointCloud{}, dir.file("empty.ply"), GetParam());
  const ReadResult read = read_ply(dir.file("empty.ply"));
  EXPECT_TRUE(read.cloud.empty());
  EXPECT_TRUE(read.cloud.attributes.empty());
}

// Other elements and list properties before, between and after the vertices are skipped, whatever the
// encoding; vertex lists and 32-bit integers are skipped and reported, 8/16-bit integers kept.
TEST_P(PlyFormats, ExtraElementsAndListsAreSkipped) {
  const PlyFormat format = GetParam();
  std::string header = "ply\n" + format_line(format) +
                       "comment made by hand\n"
                       "element material 2\n"
                       "property uchar id\n"
                       "property list uint short name_codes\n"
                       "property float shininess\n"
                       "element vertex 3\n"
                       "property float x\n"
                       "property list int uint8 neighbours\n"
                       "property float y\n"
                       "property int32 label\n"
                       "property float z\n"
                       "property double quality\n"
                       "property char offset\n"
                       "property ushort amplitude\n"
                       "element face 2\n"
                       "property uchar flags\n"
                       "property list uchar uint vertex_indices\n"
                       "property list uchar float texcoord\n"
                       "element edge 2\n"
                       "property int vertex1\n"
                       "property list ushort char label\n"
                       "property int vertex2\n"
                       "end_header\n";
  PlyData data(format);
  data.value("uchar", 7).list("uint", "short", {-3, 4, 5}).value("float", 0.5).end_row();
  data.value("uchar", 8).list("uint", "short", {}).value("float", 0.25).end_row();
  data.value("float", 1)
      .list("int", "uint8", {1, 2})
      .value("float", 2)
      .value("int32", 100000)
      .value("float", 3)
      .value("double", 0.125)
      .value("char", -5)
      .value("ushort", 65535)
      .end_row();
  data.value("float", 4)
      .list("int", "uint8", {})
      .value("float", 5)
      .value("int32", -1)
      .value("float", 6)
      .value("double", 0.5)
      .value("char", 127)
      .value("ushort", 0)
      .end_row();
  data.value("float", 7)
      .list("int", "uint8", {0, 1, 2, 3})
      .value("float", 8)
      .value("int32", 2)
      .value("float", 9)
      .value("double", -2.5)
      .value("char", -128)
      .value("ushort", 1234)
      .end_row();
  data.value("uchar", 1).list("uchar", "uint", {0, 1, 2}).list("uchar", "float", {0.5, 0.5, 1, 1, 0, 0}).end_row();
  data.value("uchar", 2).list("uchar", "uint", {2, 1, 0}).list("uchar", "float", {}).end_row();
  data.value("int", 0).list("ushort", "char", {65, 66}).value("int", 1).end_row();
  data.value("int", 1).list("ushort", "char", {}).value("int", 2).end_row();

  ScratchDir dir;
  test::write_bytes(dir.file("extra.ply"), header + data.str());
  const ReadResult read = read_ply(dir.file("extra.ply"));

  ASSERT_EQ(read.cloud.size(), 3u);
  EXPECT_EQ(read.cloud.points[0], (Point3f{1, 2, 3}));
  EXPECT_EQ(read.cloud.points[1], (Point3f{4, 5, 6}));
  EXPECT_EQ(read.cloud.points[2], (Point3f{7, 8, 9}));
  ASSERT_EQ(read.cloud.attributes.size(), 3u);
  EXPECT_EQ(read.cloud.attributes[0].name, "quality");
  EXPECT_EQ(read.cloud.attributes[0].values, (std::vector<float>{0.125f, 0.5f, -2.5f}));
  EXPECT_EQ(read.cloud.attributes[1].name, "offset");
  EXPECT_EQ(read.cloud.attributes[1].values, (std::vector<float>{-5, 127, -128}));
  EXPECT_EQ(read.cloud.attributes[2].name, "amplitude");
  EXPECT_EQ(read.cloud.attributes[2].values, (std::vector<float>{65535, 0, 1234}));
  for (const auto& attribute : read.cloud.attributes) EXPECT_EQ(attribute.unit, "");
  EXPECT_EQ(read.skipped_properties, (std::vector<std::string>{"neighbours", "label"}));
  EXPECT_EQ(read.triangles, (std::vector<Triangle>{{0, 1, 2}, {2, 1, 0}}));
}

// Quads and pentagons are fanned from their first corner; a NaN vertex is dropped, later vertices move
// down, and the faces that used the dropped vertex disappear.
TEST_P(PlyFormats, PolygonsAreFanTriangulatedAndRemappedAroundANanVertex) {
  const PlyFormat format = GetParam();
  const std::string header = "ply\n" + format_line(format) +
                             "element vertex 6\n"
                             "property float x\nproperty float y\nproperty float z\n"
                             "element face 3\n"
                             "property list uchar int vertex_indices\n"
                             "end_header\n";
  const double nan = std::numeric_limits<double>::quiet_NaN();
  PlyData data(format);
  const double coordinates[6][3] = {{0, 0, 0}, {1, 0, 0}, {nan, 1, 0}, {1, 1, 0}, {0, 1, 0}, {0, 2, 0}};
  for (const auto& xyz : coordinates)
    data.value("float", xyz[0]).value("float", xyz[1]).value("float", xyz[2]).end_row();
  data.list("uchar", "int", {0, 1, 3, 4}).end_row();
  data.list("uchar", "int", {1, 2, 3}).end_row();
  data.list("uchar", "int", {0, 1, 3, 4, 5}).end_row();

  ScratchDir dir;
  std::string bytes = header + data.str();
  if (format == PlyFormat::Ascii) {
    // snprintf spells NaN "nan" or "-nan"; both must read as NaN.
    EXPECT_NE(bytes.find("nan"), std::string::npos);
  }
  test::write_bytes(dir.file("mesh.ply"), bytes);
  const ReadResult read = read_ply(dir.file("mesh.ply"));

  EXPECT_EQ(read.non_finite_dropped, 1u);
  ASSERT_EQ(read.cloud.size(), 5u);
  EXPECT_EQ(read.cloud.points[2], (Point3f{1, 1, 0}));  // former vertex 3
  // Old numbering 0 1 3 4 5 becomes 0 1 2 3 4; the triangle 1-2-3 touched the NaN vertex.
  EXPECT_EQ(read.triangles, (std::vector<Triangle>{{0, 1, 2}, {0, 2, 3}, {0, 1, 2}, {0, 2, 3}, {0, 3, 4}}));
}

TEST_P(PlyFormats, NonFinitePointsAreDroppedAndCountedButNanAttributesKept) {
  const PlyFormat format = GetParam();
  const std::string header = "ply\n" + format_line(format) +
                             "element vertex 6\n"
                             "property double x\nproperty double y\nproperty double z\nproperty float quality\n"
                             "end_header\n";
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  PlyData data(format);
  auto vertex = [&](double x, double y, double z, double q) {
    data.value("double", x).value("double", y).value("double", z).value("float", q).end_row();
  };
  vertex(1, 2, 3, 0.5);
  vertex(nan, 2, 3, 0.5);
  vertex(1, inf, 3, 0.5);
  vertex(1, 2, -inf, 0.5);
  vertex(1e300, 2, 3, 0.5);  // beyond float: infinite once stored as float
  vertex(4, 5, 6, nan);      // a finite point whose attribute is unknown stays
  ScratchDir dir;
  test::write_bytes(dir.file("nan.ply"), header + data.str());
  const ReadResult read = read_ply(dir.file("nan.ply"));
  EXPECT_EQ(read.non_finite_dropped, 4u);
  ASSERT_EQ(read.cloud.size(), 2u);
  EXPECT_EQ(read.cloud.points[0], (Point3f{1, 2, 3}));
  EXPECT_EQ(read.cloud.points[1], (Point3f{4, 5, 6}));
  EXPECT_EQ(read.cloud.attributes[0].values[0], 0.5f);
  EXPECT_TRUE(std::isnan(read.cloud.attributes[0].values[1]));
}

TEST_P(PlyFormats, TruncatedDataNamesTheElementAndHowFarItGot) {
  const PlyFormat format = GetParam();
  ScratchDir dir;
  PointCloud cloud;
  for (int i = 0; i < 10; ++i) cloud.points.push_back({float(i), float(i) + 0.5f, 1.0f});
  write_ply(cloud, dir.file("full.ply"), format);
  std::string bytes = test::read_bytes(dir.file("full.ply"));
  // Cut inside the fifth vertex: four complete ones remain.
  const std::size_t data_start = bytes.find("end_header\n") + 11;
  std::size_t cut = data_start;
  if (format == PlyFormat::Ascii) {
    for (int line = 0; line < 4; ++line) cut = bytes.find('\n', cut) + 1;
  } else {
    cut += 4 * 12 + 5;
  }
  test::write_bytes(dir.file("scan.ply"), bytes.substr(0, cut));
  EXPECT_ERROR(read_ply(dir.file("scan.ply")),
               "scan.ply: ", "header declares 10 vertices but the data ends after 4 of them");
}

TEST_P(PlyFormats, LyingVertexCountFailsWithoutReservingForIt) {
  const PlyFormat format = GetParam();
  PlyData data(format);
  for (int i = 0; i < 3; ++i) data.value("float", i).value("float", i).value("float", i).end_row();
  ScratchDir dir;
  test::write_bytes(dir.file("liar.ply"), "ply\n" + format_line(format) +
                                              "element vertex 4000000000\n"
                                              "property float x\nproperty float y\nproperty float z\n"
                                              "end_header\n" +
                                              data.str());
  EXPECT_ERROR(read_ply(dir.file("liar.ply")),
               "liar.ply: ", "header declares 4000000000 vertices but the data ends after 3 of them");
}

TEST_P(PlyFormats, LyingListLengthIsReportedAsMissingData) {
  const PlyFormat format = GetParam();
  PlyData data(format);
  for (int i = 0; i < 3; ++i) data.value("float", i).value("float", i).value("float", i).end_row();
  data.value("uint", 4000000000.0).value("uint", 0).value("uint", 1).value("uint", 2).end_row();
  ScratchDir dir;
  test::write_bytes(dir.file("faces.ply"), "ply\n" + format_line(format) +
                                               "element vertex 3\n"
                                               "property float x\nproperty float y\nproperty float z\n"
                                               "element face 1\nproperty list uint uint vertex_indices\n"
                                               "end_header\n" +
                                               data.str());
  if (format == PlyFormat::Ascii)
    EXPECT_ERROR(read_ply(dir.file("faces.ply")),
                 "faces.ply: line 13: face 0 is missing item 3 of list 'vertex_indices'");
  else
    EXPECT_ERROR(read_ply(dir.file("faces.ply")),
                 "faces.ply: ", "header declares 1 face but the data ends after 0 of them");
}

TEST_P(PlyFormats, FaceIndexOutOfRangeIsAnError) {
  const PlyFormat format = GetParam();
  PlyData data(format);
  for (int i = 0; i < 3; ++i) data.value("float", i).value("float", i).value("float", i).end_row();
  data.list("uchar", "int", {0, 1, 2}).end_row();
  data.list("uchar", "int", {0, 7, 2}).end_row();
  ScratchDir dir;
  test::write_bytes(dir.file("mesh.ply"), "ply\n" + format_line(format) +
                                              "element vertex 3\n"
                                              "property float x\nproperty float y\nproperty float z\n"
                                              "element face 2\nproperty list uchar int vertex_indices\n"
                                              "end_header\n" +
                                              data.str());
  EXPECT_ERROR(read_ply(dir.file("mesh.ply")),
               "mesh.ply: ", "face 1 refers to vertex 7, but the header declares 3 vertices");
}

TEST(Ply, HandBuiltBigEndianFileWithEveryScalarType) {
  // Every byte written explicitly, most significant first, so the reader is checked against the format
  // rather than against our own writer.
  Bytes file;
  file.text(
      "ply\n"
      "format binary_big_endian 1.0\n"
      "comment scanner: hand-made\n"
      "obj_info big-endian test\n"
      "element vertex 2\n"
      "property float64 x\n"
      "property float32 y\n"
      "property double z\n"
      "property int8 a\n"
      "property uint8 b\n"
      "property int16 c\n"
      "property uint16 d\n"
      "property int e\n"
      "property uint f\n"
      "property float g\n"
      "element face 1\n"
      "property list ushort uint32 vertex_indices\n"
      "end_header\n");
  file.big(1.5)
      .big(-2.0f)
      .big(1e-3)
      .big(std::int8_t(-100))
      .big(std::uint8_t(200))
      .big(std::int16_t(-30000))
      .big(std::uint16_t(60000))
      .big(std::int32_t(-7))
      .big(std::uint32_t(3000000000u))
      .big(0.75f);
  file.big(-0.5)
      .big(4.0f)
      .big(8.0)
      .big(std::int8_t(1))
      .big(std::uint8_t(2))
      .big(std::int16_t(3))
      .big(std::uint16_t(4))
      .big(std::int32_t(5))
      .big(std::uint32_t(6))
      .big(7.0f);
  file.big(std::uint16_t(4)).big(std::uint32_t(0)).big(std::uint32_t(1)).big(std::uint32_t(1)).big(std::uint32_t(0));

  ScratchDir dir;
  test::write_bytes(dir.file("big.ply"), file.str());
  const ReadResult read = read_ply(dir.file("big.ply"));
  ASSERT_EQ(read.cloud.size(), 2u);
  EXPECT_EQ(read.cloud.points[0], (Point3f{1.5f, -2.0f, 1e-3f}));
  EXPECT_EQ(read.cloud.points[1], (Point3f{-0.5f, 4.0f, 8.0f}));
  std::vector<std::string> names;
  for (const auto& attribute : read.cloud.attributes) names.push_back(attribute.name);
  EXPECT_EQ(names, (std::vector<std::string>{"a", "b", "c", "d", "g"}));
  EXPECT_EQ(read.cloud.find_attribute("a")->values, (std::vector<float>{-100, 1}));
  EXPECT_EQ(read.cloud.find_attribute("b")->values, (std::vector<float>{200, 2}));
  EXPECT_EQ(read.cloud.find_attribute("c")->values, (std::vector<float>{-30000, 3}));
  EXPECT_EQ(read.cloud.find_attribute("d")->values, (std::vector<float>{60000, 4}));
  EXPECT_EQ(read.cloud.find_attribute("g")->values, (std::vector<float>{0.75f, 7.0f}));
  EXPECT_EQ(read.skipped_properties, (std::vector<std::string>{"e", "f"}));
  EXPECT_EQ(read.triangles, (std::vector<Triangle>{{0, 1, 1}, {0, 1, 0}}));
}

TEST(Ply, CrlfLineEndingsCommentsAndUnitComments) {
  ScratchDir dir;
  test::write_bytes(dir.file("crlf.ply"),
                    "ply\r\n"
                    "format ascii 1.0\r\n"
                    "comment unit height mm\r\n"
                    "comment unit speed mm / s\r\n"
                    "obj_info from a Windows tool\r\n"
                    "element vertex 2\r\n"
                    "property float x\r\nproperty float y\r\nproperty float z\r\n"
                    "property float height\r\nproperty float speed\r\n"
                    "end_header\r\n"
                    "1 2 3 0.5 10\r\n"
                    "\r\n"
                    "+4 5e0 6.000 -0.5 20\r\n");
  const ReadResult read = read_ply(dir.file("crlf.ply"));
  ASSERT_EQ(read.cloud.size(), 2u);
  EXPECT_EQ(read.cloud.points[1], (Point3f{4, 5, 6}));
  EXPECT_EQ(read.cloud.find_attribute("height")->unit, "mm");
  EXPECT_EQ(read.cloud.find_attribute("speed")->unit, "mm / s");
  EXPECT_EQ(read.cloud.find_attribute("height")->values, (std::vector<float>{0.5f, -0.5f}));
}

// The data of a binary file begins right after the LF ending "end_header": data bytes that look like
// line breaks or blanks must not be taken for the end of the header.
TEST(Ply, BinaryHeaderWithCrlfStartsDataAfterTheLineFeed) {
  Bytes file;
  file.text(
      "ply\r\nformat binary_little_endian 1.0\r\nelement vertex 1\r\n"
      "property uchar a\r\nproperty uchar b\r\nproperty uchar c\r\n"
      "property float x\r\nproperty float y\r\nproperty float z\r\nend_header\r\n");
  file.little(std::uint8_t('\r')).little(std::uint8_t('\n')).little(std::uint8_t(' '));
  file.little(13.0f).little(10.0f).little(-1.0f);
  ScratchDir dir;
  test::write_bytes(dir.file("crlf.ply"), file.str());
  const ReadResult read = read_ply(dir.file("crlf.ply"));
  ASSERT_EQ(read.cloud.size(), 1u);
  EXPECT_EQ(read.cloud.points[0], (Point3f{13, 10, -1}));
  EXPECT_EQ(read.cloud.find_attribute("a")->values, std::vector<float>{13});
  EXPECT_EQ(read.cloud.find_attribute("b")->values, std::vector<float>{10});
  EXPECT_EQ(read.cloud.find_attribute("c")->values, std::vector<float>{32});
}

std::string ascii_ply(const std::string& vertex_properties, const std::string& rows) {
  return "ply\nformat ascii 1.0\nelement vertex 2\n" + vertex_properties + "end_header\n" + rows;
}

const std::string xyz_properties = "property float x\nproperty float y\nproperty float z\n";

TEST(PlyErrors, MissingFileNamesTheFileAndTheReason) {
  ScratchDir dir;
  EXPECT_ERROR(read_ply(dir.file("nowhere.ply")), "nowhere.ply: cannot open file: No such file or directory");
}

TEST(PlyErrors, DirectoryIsNotAFile) {
  ScratchDir dir;
  std::filesystem::create_directory(dir.file("folder.ply"));
  EXPECT_ERROR(read_ply(dir.file("folder.ply")), "folder.ply: cannot read file: it is a directory");
}

TEST(PlyErrors, GarbageAndEmptyFilesAreNotPly) {
  ScratchDir dir;
  test::write_bytes(dir.file("x.ply"), std::string("\x89PNG\r\n\x1a\n\0\0\0\rIHDR", 16));
  EXPECT_ERROR(read_ply(dir.file("x.ply")), "x.ply: not a PLY file (missing 'ply' magic)");
  test::write_bytes(dir.file("empty.ply"), "");
  EXPECT_ERROR(read_ply(dir.file("empty.ply")), "empty.ply: not a PLY file (missing 'ply' magic)");
  test::write_bytes(dir.file("plyx.ply"), "plyx\nformat ascii 1.0\n");
  EXPECT_ERROR(read_ply(dir.file("plyx.ply")), "plyx.ply: not a PLY file (missing 'ply' magic)");
}

TEST(PlyErrors, HeaderProblemsAreNamedWithTheirLine) {
  ScratchDir dir;
  const auto file = dir.file("a.ply");
  test::write_bytes(file, "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n");
  EXPECT_ERROR(read_ply(file), "a.ply: PLY header has no 'end_header' line");
  test::write_bytes(file, "ply\nelement vertex 1\nproperty float x\nend_header\n");
  EXPECT_ERROR(read_ply(file), "a.ply: PLY header has no 'format' line");
  test::write_bytes(file, "ply\nformat binary_middle_endian 1.0\nend_header\n");
  EXPECT_ERROR(read_ply(file), "a.ply: line 2: unknown PLY format 'binary_middle_endian'");
  test::write_bytes(file, "ply\nformat ascii 2.0\nend_header\n");
  EXPECT_ERROR(read_ply(file), "a.ply: line 2: unsupported PLY version '2.0'");
  test::write_bytes(file, "ply\nformat ascii 1.0\nelement vertex 2\nproperty float16 x\nend_header\n");
  EXPECT_ERROR(read_ply(file), "a.ply: line 4: unknown property type 'float16' for property 'x'");
  test::write_bytes(file, "ply\nformat ascii 1.0\nelement vertex 2\nproperty list float int idx\nend_header\n");
  EXPECT_ERROR(read_ply(file), "a.ply: line 4: list count type 'float' of property 'idx' is not an integer type");
  test::write_bytes(file, "ply\nformat ascii 1.0\nproperty float x\nend_header\n");
  EXPECT_ERROR(read_ply(file), "a.ply: line 3: property declared before any element");
  test::write_bytes(file, "ply\nformat ascii 1.0\nelement vertex -5\nend_header\n");
  EXPECT_ERROR(read_ply(file), "a.ply: line 3: element 'vertex' has count '-5', not a non-negative integer");
  test::write_bytes(file, "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float x\nend_header\n");
  EXPECT_ERROR(read_ply(file), "a.ply: line 5: element 'vertex' declares property 'x' twice");
  test::write_bytes(file, "ply\nformat ascii 1.0\nelement vertex 2\nbogus line\nend_header\n");
  EXPECT_ERROR(read_ply(file), "a.ply: line 4: unexpected PLY header line 'bogus line'");
  test::write_bytes(file, "ply\nformat ascii 1.0\nelement vertex 5000000000\n" + xyz_properties + "end_header\n");
  EXPECT_ERROR(read_ply(file), "a.ply: header declares 5000000000 vertices; at most 4294967295 are supported");
  test::write_bytes(file,
                    "ply\nformat ascii 1.0\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n");
  EXPECT_ERROR(read_ply(file), "a.ply: PLY header has no 'vertex' element");
}

TEST(PlyErrors, CoordinatesMustBeFloatingPointScalars) {
  ScratchDir dir;
  const auto file = dir.file("a.ply");
  test::write_bytes(file, ascii_ply("property float x\nproperty float y\n", "1 2\n3 4\n"));
  EXPECT_ERROR(read_ply(file), "a.ply: vertex element has no 'z' property");
  test::write_bytes(file, ascii_ply("property int x\nproperty float y\nproperty float z\n", "1 2 3\n3 4 5\n"));
  EXPECT_ERROR(read_ply(file), "a.ply: vertex property 'x' is of type int; x, y and z must be float or double");
  test::write_bytes(file, ascii_ply("property float x\nproperty list uchar float y\nproperty float z\n", ""));
  EXPECT_ERROR(read_ply(file), "a.ply: vertex property 'y' is a list; x, y and z must be float or double");
}

TEST(PlyErrors, BadAsciiValuesNameLinePropertyAndVertex) {
  ScratchDir dir;
  const auto file = dir.file("scan.ply");
  test::write_bytes(file, ascii_ply(xyz_properties, "1 2 3\n4 abc 6\n"));
  EXPECT_ERROR(read_ply(file), "scan.ply: line 9: 'abc' is not a number (property y of vertex 1)");
  test::write_bytes(file, ascii_ply(xyz_properties, "1 2 3\n4 5\n"));
  EXPECT_ERROR(read_ply(file), "scan.ply: line 9: vertex 1 is missing property 'z'");
  test::write_bytes(file, ascii_ply(xyz_properties, "1 2 3 4\n4 5 6\n"));
  EXPECT_ERROR(read_ply(file),
               "scan.ply: line 8: vertex 0 has more values than the header declares ('4' is left over)");
  test::write_bytes(file, ascii_ply(xyz_properties + "property uchar red\n", "1 2 3 255\n4 5 6 256\n"));
  EXPECT_ERROR(read_ply(file), "scan.ply: line 10: '256' is out of range for uchar (property red of vertex 1)");
  test::write_bytes(file, ascii_ply(xyz_properties + "property short s\n", "1 2 3 1.5\n4 5 6 2\n"));
  EXPECT_ERROR(read_ply(file), "scan.ply: line 9: '1.5' is not an integer (property s of vertex 0)");
  test::write_bytes(file, ascii_ply(xyz_properties + "property list uchar int n\n", "1 2 3 -1\n4 5 6 0\n"));
  EXPECT_ERROR(read_ply(file), "scan.ply: line 9: '-1' is out of range for uchar (length of list n of vertex 0)");
  test::write_bytes(file, ascii_ply(xyz_properties, "1 2 3\n"));
  EXPECT_ERROR(read_ply(file), "scan.ply: header declares 2 vertices but the data ends after 1 of them");
}

TEST(PlyErrors, MalformedFacesAreNamed) {
  ScratchDir dir;
  const auto file = dir.file("mesh.ply");
  const std::string head = "ply\nformat ascii 1.0\nelement vertex 3\n" + xyz_properties +
                           "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n";
  test::write_bytes(file, head + "2 0 1\n");
  EXPECT_ERROR(read_ply(file), "mesh.ply: line 13: face 0 has 2 vertex indices; a face needs at least 3");
  test::write_bytes(file, head + "3 0 -1 2\n");
  EXPECT_ERROR(read_ply(file), "mesh.ply: line 13: face 0 refers to vertex -1, but the header declares 3 vertices");
  test::write_bytes(file, "ply\nformat ascii 1.0\nelement vertex 3\n" + xyz_properties +
                              "element face 1\nproperty list uchar float vertex_indices\nend_header\n");
  EXPECT_ERROR(read_ply(file),
               "mesh.ply: face property 'vertex_indices' must be a list of integers, but it is a list of float");
}

TEST(PlyErrors, NegativeBinaryListLength) {
  Bytes file;
  file.text("ply\nformat binary_little_endian 1.0\nelement vertex 1\n" + xyz_properties +
            "element face 1\nproperty list char int vertex_indices\nend_header\n");
  file.little(0.0f).little(0.0f).little(0.0f).little(std::int8_t(-3));
  ScratchDir dir;
  test::write_bytes(dir.file("neg.ply"), file.str());
  EXPECT_ERROR(read_ply(dir.file("neg.ply")), "neg.ply: byte ",
               "face 0 has a negative length (-3) for list 'vertex_indices'");
}

TEST(PlyErrors, TruncatedExtraElementIsNamed) {
  Bytes file;
  file.text("ply\nformat binary_little_endian 1.0\nelement vertex 1\n" + xyz_properties +
            "element edge 3\nproperty int a\nproperty int b\nend_header\n");
  file.little(0.0f).little(0.0f).little(0.0f).little(1).little(2).little(3);
  ScratchDir dir;
  test::write_bytes(dir.file("edges.ply"), file.str());
  EXPECT_ERROR(read_ply(dir.file("edges.ply")),
               "edges.ply: header declares 3 'edge' elements but the data ends after 1 of them");
}

TEST(PlyWrite, RejectsWhatCannotBeWrittenAndLeavesNoFile) {
  ScratchDir dir;
  const auto file = dir.file("out.ply");
  PointCloud cloud = test::sample_cloud();
  EXPECT_ERROR(write_ply(cloud, {{0, 1, 4}}, file),
               "out.ply: triangle 0 refers to point 4, but the cloud has 4 points");

  PointCloud nan_cloud = cloud;
  nan_cloud.points[1].y = std::nanf("");
  EXPECT_ERROR(write_ply(nan_cloud, file), "out.ply: point 1 is not finite");

  PointCloud bad_name = cloud;
  bad_name.attributes[0].name = "flash height";
  EXPECT_ERROR(write_ply(bad_name, file), "out.ply: cannot write attribute 'flash height' to PLY");
  bad_name.attributes[0].name = "z";
  EXPECT_ERROR(write_ply(bad_name, file),
               "out.ply: cannot write attribute 'z' to PLY: the name is taken by a coordinate");
  bad_name.attributes[0].name = "intensity";
  EXPECT_ERROR(write_ply(bad_name, file), "another attribute has the same name");
  PointCloud bad_unit = cloud;
  bad_unit.attributes[0].unit = "mm\nend_header";
  EXPECT_ERROR(write_ply(bad_unit, file), "out.ply: cannot write attribute 'height' to PLY: its unit");

  EXPECT_TRUE(dir.entries().empty());
}

}  // namespace
}  // namespace deflash::io
