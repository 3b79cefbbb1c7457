#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "deflash/io/point_cloud_io.hpp"
#include "deflash/synthetic/raster_scan.hpp"
#include "io_test_support.hpp"

namespace deflash::io {
namespace {

using test::Bytes;
using test::ScratchDir;

const char* format_name(PcdFormat format) {
  switch (format) {
    case PcdFormat::Ascii:
      return "Ascii";
    case PcdFormat::Binary:
      return "Binary";
    case PcdFormat::BinaryCompressed:
      return "BinaryCompressed";
  }
  return "?";
}

// An LZF stream of literal runs only (control byte n-1, then n <= 32 bytes): valid LZF a decoder must
// accept, built without any compressor.
std::string lzf_literals(const std::string& raw) {
  std::string out;
  for (std::size_t at = 0; at < raw.size(); at += 32) {
    const std::size_t run = std::min<std::size_t>(32, raw.size() - at);
    out += static_cast<char>(run - 1);
    out += raw.substr(at, run);
  }
  return out;
}

// An organized scan with dropouts and a hole, plus a second attribute with a unit.
PointCloud organized_scan() {
  synthetic::RasterScanOptions options;
  options.points_per_profile = 40;
  options.profiles = 30;
  options.dropout_fraction = 0.05f;
  options.add_intensity = true;
  PointCloud cloud = synthetic::raster_scan(options);
  PointAttribute height{"height", "mm", {}};
  for (const auto& p : cloud.points) height.values.push_back(p.z * 0.5f);
  cloud.attributes.push_back(height);
  cloud.frame_id.clear();
  return cloud;
}

class PcdFormats : public ::testing::TestWithParam<PcdFormat> {};

INSTANTIATE_TEST_SUITE_P(AllEncodings, PcdFormats,
                         ::testing::Values(PcdFormat::Ascii, PcdFormat::Binary, PcdFormat::BinaryCompressed),
                         [](const auto& param_info) { return std::string(format_name(param_info.param)); });

TEST_P(PcdFormats, RoundTripOfAnUnorderedCloud) {
  ScratchDir dir;
  const PointCloud cloud = test::sample_cloud();
  write_pcd(cloud, dir.file("cloud.pcd"), GetParam());
  const ReadResult read = read_pcd(dir.file("cloud.pcd"));
  test::expect_same_cloud(cloud, read.cloud);
  EXPECT_EQ(read.non_finite_dropped, 0u);
  EXPECT_TRUE(read.skipped_properties.empty());
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"cloud.pcd"});
}

TEST_P(PcdFormats, RoundTripOfAnOrganizedCloudKeepsTheGridExactly) {
  ScratchDir dir;
  const PointCloud cloud = organized_scan();
  ASSERT_TRUE(cloud.organized());
  const std::size_t missing = cloud.grid.cell_count() - cloud.size();
  ASSERT_GT(missing, 0u);
  write_pcd(cloud, dir.file("scan.pcd"), GetParam());

  const std::string bytes = test::read_bytes(dir.file("scan.pcd"));
  EXPECT_NE(bytes.find("\nWIDTH 40\nHEIGHT 30\n"), std::string::npos);
  EXPECT_NE(bytes.find("\nPOINTS 1200\n"), std::string::npos);

  const ReadResult read = read_pcd(dir.file("scan.pcd"));
  test::expect_same_cloud(cloud, read.cloud);
  EXPECT_EQ(read.non_finite_dropped, missing);  // the NaN cells
  EXPECT_NO_THROW(validate(read.cloud, "read back"));
}

TEST_P(PcdFormats, EmptyCloudRoundTrip) {
  ScratchDir dir;
  write_pcd(PointCloud{}, dir.file("empty.pcd"), GetParam());
  const ReadResult read = read_pcd(dir.file("empty.pcd"));
  EXPECT_TRUE(read.cloud.empty());
  EXPECT_FALSE(read.cloud.organized());
}

TEST_P(PcdFormats, TruncatedDataIsNamed) {
  ScratchDir dir;
  PointCloud cloud;
  for (int i = 0; i < 10; ++i) cloud.points.push_back({float(i), 1, 2});
  write_pcd(cloud, dir.file("full.pcd"), GetParam());
  const std::string bytes = test::read_bytes(dir.file("full.pcd"));
  std::size_t cut = bytes.find("DATA ");
  cut = bytes.find('\n', cut) + 1;
  if (GetParam() == PcdFormat::Ascii)
    for (int line = 0; line < 6; ++line) cut = bytes.find('\n', cut) + 1;
  else if (GetParam() == PcdFormat::Binary)
    cut += 6 * 12 + 7;
  else
    cut += 8 + 20;  // inside the compressed block
  test::write_bytes(dir.file("part.pcd"), bytes.substr(0, cut));
  if (GetParam() == PcdFormat::BinaryCompressed)
    EXPECT_ERROR(read_pcd(dir.file("part.pcd")), "part.pcd: binary_compressed sizes inconsistent: the block claims ",
                 "compressed bytes, but only 20 follow the header");
  else
    EXPECT_ERROR(read_pcd(dir.file("part.pcd")),
                 "part.pcd: header declares 10 points but the data ends after 6 of them");
}

// HEIGHT 1 means unordered in PCD, so a one-row grid comes back as plain points (documented).
TEST(Pcd, OneRowGridReadsBackUnordered) {
  ScratchDir dir;
  PointCloud row;
  row.points = {{0, 0, 1}, {2, 0, 1}};
  row.grid = {4, 1, {0, 2}};
  write_pcd(row, dir.file("row.pcd"));
  const ReadResult read = read_pcd(dir.file("row.pcd"));
  EXPECT_EQ(read.cloud.points, row.points);
  EXPECT_FALSE(read.cloud.organized());
  EXPECT_EQ(read.non_finite_dropped, 2u);
}

TEST(Pcd, AsciiWithMixedTypesPaddingAndPackedColour) {
  ScratchDir dir;
  test::write_bytes(dir.file("mixed.pcd"),
                    "# .PCD v0.7 - Point Cloud Data file format\n"
                    "VERSION 0.7\n"
                    "FIELDS x y z intensity ring label rgb normal _ curvature\n"
                    "SIZE 4 4 8 2 1 4 4 4 1 8\n"
                    "TYPE F F F U I I F F U F\n"
                    "COUNT 1 1 1 1 1 1 1 3 4 1\n"
                    "WIDTH 3\n"
                    "HEIGHT 1\n"
                    "VIEWPOINT 0 0 0 1 0 0 0\n"
                    "POINTS 3\n"
                    "DATA ascii\n"
                    "1 2 3 65535 -128 100000 4.2108e+06 0 0 1 0 0 0 0 0.5\n"
                    "nan 2 3 1 1 1 0 0 0 1 0 0 0 0 0.25\n"
                    "4 5 6 0 127 -7 4.2108e+06 1 0 0 0 0 0 0 nan\n");
  const ReadResult read = read_pcd(dir.file("mixed.pcd"));
  EXPECT_EQ(read.non_finite_dropped, 1u);
  ASSERT_EQ(read.cloud.size(), 2u);
  EXPECT_FALSE(read.cloud.organized());
  EXPECT_EQ(read.cloud.points[0], (Point3f{1, 2, 3}));
  EXPECT_EQ(read.cloud.points[1], (Point3f{4, 5, 6}));
  std::vector<std::string> names;
  for (const auto& attribute : read.cloud.attributes) names.push_back(attribute.name);
  EXPECT_EQ(names, (std::vector<std::string>{"intensity", "ring", "curvature"}));
  EXPECT_EQ(read.cloud.find_attribute("intensity")->values, (std::vector<float>{65535, 0}));
  EXPECT_EQ(read.cloud.find_attribute("ring")->values, (std::vector<float>{-128, 127}));
  EXPECT_EQ(read.cloud.find_attribute("curvature")->values[0], 0.5f);
  EXPECT_TRUE(std::isnan(read.cloud.find_attribute("curvature")->values[1]));
  EXPECT_EQ(read.skipped_properties, (std::vector<std::string>{"label", "rgb", "normal"}));
}

TEST(Pcd, HandBuiltBinaryWithDoubleCoordinatesAndPadding) {
  Bytes file;
  file.text(
      "VERSION .7\nFIELDS x y z _ quality\nSIZE 8 8 8 1 2\nTYPE F F F U I\nCOUNT 1 1 1 3 1\n"
      "WIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA binary\n");
  file.little(1.25).little(-2.5).little(1e10).little(std::uint8_t(9)).little(std::uint8_t(9)).little(std::uint8_t(9));
  file.little(std::int16_t(-300));
  file.little(0.0).little(0.0).little(-1.0).text("abc").little(std::int16_t(300));
  ScratchDir dir;
  test::write_bytes(dir.file("double.pcd"), file.str());
  const ReadResult read = read_pcd(dir.file("double.pcd"));
  ASSERT_EQ(read.cloud.size(), 2u);
  EXPECT_EQ(read.cloud.points[0], (Point3f{1.25f, -2.5f, 1e10f}));
  EXPECT_EQ(read.cloud.points[1], (Point3f{0, 0, -1}));
  EXPECT_EQ(read.cloud.find_attribute("quality")->values, (std::vector<float>{-300, 300}));
  EXPECT_TRUE(read.skipped_properties.empty());  // padding is not a property anyone lost
}

// PCL's binary_compressed layout: the sizes, then LZF of all x, then all y, then all z, ...
TEST(Pcd, HandBuiltBinaryCompressedOrganizedCloud) {
  Bytes fields;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (float x : {0.0f, 1.0f, nan, 1.0f}) fields.little(x);
  for (float y : {0.0f, 0.0f, nan, 1.0f}) fields.little(y);
  for (float z : {5.0f, 6.0f, nan, 7.0f}) fields.little(z);
  for (int v : {10, 20, 30, 40}) fields.little(static_cast<std::uint8_t>(v));
  const std::string compressed = lzf_literals(fields.str());
  Bytes file;
  file.text(
      "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z v\nSIZE 4 4 4 1\nTYPE F F F U\n"
      "COUNT 1 1 1 1\nWIDTH 2\nHEIGHT 2\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 4\nDATA binary_compressed\n");
  file.little(static_cast<std::uint32_t>(compressed.size())).little(static_cast<std::uint32_t>(fields.str().size()));
  file.text(compressed);
  ScratchDir dir;
  test::write_bytes(dir.file("organized.pcd"), file.str());
  const ReadResult read = read_pcd(dir.file("organized.pcd"));
  EXPECT_EQ(read.non_finite_dropped, 1u);
  ASSERT_EQ(read.cloud.size(), 3u);
  EXPECT_EQ(read.cloud.points[2], (Point3f{1, 1, 7}));
  EXPECT_EQ(read.cloud.grid.width, 2u);
  EXPECT_EQ(read.cloud.grid.height, 2u);
  EXPECT_EQ(read.cloud.grid.cell, (std::vector<std::uint32_t>{0, 1, 3}));
  EXPECT_EQ(read.cloud.find_attribute("v")->values, (std::vector<float>{10, 20, 40}));
}

TEST(Pcd, OldHeaderVariantsAndCrlf) {
  ScratchDir dir;
  // 0.5: COLUMNS instead of FIELDS, no TYPE, COUNT, WIDTH or HEIGHT.
  test::write_bytes(dir.file("old.pcd"),
                    "VERSION .5\nCOLUMNS x y z i\nSIZE 4 4 4 4\nPOINTS 2\nDATA ascii\n1 2 3 4\n5 6 7 8\n");
  ReadResult read = read_pcd(dir.file("old.pcd"));
  ASSERT_EQ(read.cloud.size(), 2u);
  EXPECT_EQ(read.cloud.points[1], (Point3f{5, 6, 7}));
  EXPECT_EQ(read.cloud.find_attribute("i")->values, (std::vector<float>{4, 8}));

  test::write_bytes(dir.file("crlf.pcd"),
                    "# unit h mm\r\nVERSION 0.7\r\nFIELDS x y z h\r\nSIZE 4 4 4 4\r\nTYPE F F F F\r\nCOUNT 1 1 1 1\r\n"
                    "WIDTH 1\r\nHEIGHT 1\r\nVIEWPOINT 0 0 0 1 0 0 0\r\nPOINTS 1\r\nDATA ascii\r\n1 2 3 4\r\n");
  read = read_pcd(dir.file("crlf.pcd"));
  ASSERT_EQ(read.cloud.size(), 1u);
  EXPECT_EQ(read.cloud.find_attribute("h")->unit, "mm");
  EXPECT_EQ(read.cloud.find_attribute("h")->values, std::vector<float>{4});
}

std::string header(const std::string& fields_sizes_types, const std::string& dimensions, const std::string& data) {
  return "VERSION 0.7\n" + fields_sizes_types + dimensions + "VIEWPOINT 0 0 0 1 0 0 0\nDATA " + data + "\n";
}

const std::string xyz = "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n";

TEST(PcdErrors, BadNumberInAsciiNamesLineFieldAndPoint) {
  ScratchDir dir;
  // Ten header lines: point 3 is on line 14.
  test::write_bytes(dir.file("y.pcd"),
                    header(xyz, "WIDTH 5\nHEIGHT 1\nPOINTS 5\n", "ascii") + "0 0 0\n1 1 1\n2 2 2\n3 abc 3\n4 4 4\n");
  EXPECT_ERROR(read_pcd(dir.file("y.pcd")), "y.pcd: line 14: 'abc' is not a number (field y of point 3)");
  test::write_bytes(dir.file("y.pcd"), header(xyz, "WIDTH 2\nHEIGHT 1\nPOINTS 2\n", "ascii") + "0 0 0\n1 1\n");
  EXPECT_ERROR(read_pcd(dir.file("y.pcd")), "y.pcd: line 12: point 1 has 2 values, but FIELDS, COUNT declare 3");
  test::write_bytes(dir.file("y.pcd"), header(xyz, "WIDTH 2\nHEIGHT 1\nPOINTS 2\n", "ascii") + "0 0 0 0\n1 1 1\n");
  EXPECT_ERROR(read_pcd(dir.file("y.pcd")), "y.pcd: line 11: point 0 has more than the 3 values FIELDS, COUNT declare");
  test::write_bytes(dir.file("y.pcd"), header(xyz, "WIDTH 3\nHEIGHT 1\nPOINTS 3\n", "ascii") + "0 0 0\n1 1 1\n");
  EXPECT_ERROR(read_pcd(dir.file("y.pcd")), "y.pcd: header declares 3 points but the data ends after 2 of them");
  test::write_bytes(dir.file("y.pcd"), header("FIELDS x y z n\nSIZE 4 4 4 1\nTYPE F F F U\nCOUNT 1 1 1 1\n",
                                              "WIDTH 1\nHEIGHT 1\nPOINTS 1\n", "ascii") +
                                           "0 0 0 300\n");
  EXPECT_ERROR(read_pcd(dir.file("y.pcd")),
               "y.pcd: line 11: '300' is out of range for TYPE U SIZE 1 COUNT 1 (field n of point 0)");
}

TEST(PcdErrors, PointsMustEqualWidthTimesHeight) {
  ScratchDir dir;
  test::write_bytes(dir.file("grid.pcd"), header(xyz, "WIDTH 10\nHEIGHT 9\nPOINTS 100\n", "binary"));
  EXPECT_ERROR(read_pcd(dir.file("grid.pcd")), "grid.pcd: POINTS 100 does not equal WIDTH x HEIGHT = 10 x 9 = 90");
}

TEST(PcdErrors, FieldDeclarationProblemsAreNamed) {
  ScratchDir dir;
  const auto file = dir.file("part.pcd");
  const std::string dims = "WIDTH 1\nHEIGHT 1\nPOINTS 1\n";
  test::write_bytes(file, header("FIELDS x y z\nSIZE 4 4 4\nTYPE Q F F\nCOUNT 1 1 1\n", dims, "ascii"));
  EXPECT_ERROR(read_pcd(file), "part.pcd: unknown TYPE 'Q' for field 'x'");
  test::write_bytes(file, header("FIELDS x y\nSIZE 4 4\nTYPE F F\nCOUNT 1 1\n", dims, "ascii"));
  EXPECT_ERROR(read_pcd(file), "part.pcd: no field 'z' (FIELDS x y)");
  test::write_bytes(file, header("FIELDS x y z\nSIZE 4 4 4\nTYPE U F F\nCOUNT 1 1 1\n", dims, "ascii"));
  EXPECT_ERROR(read_pcd(file),
               "part.pcd: field 'x' must be TYPE F, SIZE 4 or 8, COUNT 1 (found TYPE U SIZE 4 COUNT 1)");
  test::write_bytes(file, header("FIELDS x y z\nSIZE 4 4 2\nTYPE F F F\nCOUNT 1 1 1\n", dims, "ascii"));
  EXPECT_ERROR(read_pcd(file), "part.pcd: unsupported SIZE 2 for TYPE F field 'z' (4 or 8 expected)");
  test::write_bytes(file, header("FIELDS x y z\nSIZE 4 4\nTYPE F F F\nCOUNT 1 1 1\n", dims, "ascii"));
  EXPECT_ERROR(read_pcd(file), "part.pcd: SIZE has 2 entries for 3 FIELDS");
  test::write_bytes(file, header("FIELDS x y z x\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\n", dims, "ascii"));
  EXPECT_ERROR(read_pcd(file), "part.pcd: field 'x' appears twice in FIELDS");
  test::write_bytes(file, header("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 0 1\n", dims, "ascii"));
  EXPECT_ERROR(read_pcd(file), "part.pcd: COUNT '0' of field 'y' is not a positive integer");
  test::write_bytes(file, header("FIELDS x y z\nSIZE 4 4 4\nCOUNT 1 1 1\n", dims, "ascii"));
  EXPECT_ERROR(read_pcd(file), "part.pcd: PCD header has no TYPE line");
}

TEST(PcdErrors, HeaderLineProblemsAreNamed) {
  ScratchDir dir;
  const auto file = dir.file("h.pcd");
  test::write_bytes(file, "VERSION 0.7\n" + xyz + "WIDTH 1\nHEIGHT 1\nPOINTS 1\n");
  EXPECT_ERROR(read_pcd(file), "h.pcd: PCD header has no DATA line");
  test::write_bytes(file, "VERSION 0.7\n" + xyz + "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA zipped\n");
  EXPECT_ERROR(read_pcd(file), "h.pcd: line 9: unknown DATA 'zipped' (expected ascii, binary or binary_compressed)");
  test::write_bytes(file, "VERSION 0.9\n");
  EXPECT_ERROR(read_pcd(file), "h.pcd: line 1: unsupported PCD VERSION '0.9'");
  test::write_bytes(file, "VERSION 0.7\nFIELDS x y z\nCOLOUR blue\n");
  EXPECT_ERROR(read_pcd(file), "h.pcd: line 3: unknown PCD header keyword 'COLOUR'");
  test::write_bytes(file, "VERSION 0.7\n" + xyz + "WIDTH -1\n");
  EXPECT_ERROR(read_pcd(file), "h.pcd: line 6: WIDTH '-1' is not a non-negative integer");
  test::write_bytes(file, "VERSION 0.7\n" + xyz + "VIEWPOINT 0 0 0 1\n");
  EXPECT_ERROR(read_pcd(file), "h.pcd: line 6: VIEWPOINT needs 7 numbers (tx ty tz qw qx qy qz), found 4");
  test::write_bytes(file, "VERSION 0.7\n" + xyz + "DATA ascii\n");
  EXPECT_ERROR(read_pcd(file), "h.pcd: PCD header has neither WIDTH nor POINTS");
}

TEST(PcdErrors, MissingGarbageAndEmptyFiles) {
  ScratchDir dir;
  EXPECT_ERROR(read_pcd(dir.file("gone.pcd")), "gone.pcd: cannot open file: No such file or directory");
  test::write_bytes(dir.file("garbage.pcd"), std::string("\x7f"
                                                         "ELF\x02\x01\x01\0\0\0\0\0\0\0\0\0\x03\0>\0",
                                                         20));
  EXPECT_ERROR(read_pcd(dir.file("garbage.pcd")), "garbage.pcd: not a PCD file (line 1, '?ELF");
  test::write_bytes(dir.file("empty.pcd"), "");
  EXPECT_ERROR(read_pcd(dir.file("empty.pcd")), "empty.pcd: not a PCD file (the file is empty)");
  test::write_bytes(dir.file("comments.pcd"), "# just a comment\n\n");
  EXPECT_ERROR(read_pcd(dir.file("comments.pcd")), "comments.pcd: not a PCD file (no header keywords)");
}

TEST(PcdErrors, LyingBinaryPointCountFailsBeforeReserving) {
  ScratchDir dir;
  Bytes file;
  file.text(header(xyz, "WIDTH 100000\nHEIGHT 100000\nPOINTS 10000000000\n", "binary"));
  file.little(1.0f).little(2.0f).little(3.0f);
  test::write_bytes(dir.file("liar.pcd"), file.str());
  EXPECT_ERROR(read_pcd(dir.file("liar.pcd")),
               "liar.pcd: organized cloud of 10000000000 cells is larger than a Grid can index");
  Bytes unordered;
  unordered.text(header(xyz, "WIDTH 10000000000\nHEIGHT 1\nPOINTS 10000000000\n", "binary"));
  unordered.little(1.0f).little(2.0f).little(3.0f);
  test::write_bytes(dir.file("liar.pcd"), unordered.str());
  EXPECT_ERROR(read_pcd(dir.file("liar.pcd")),
               "liar.pcd: header declares 10000000000 points but the data ends after 1 of them");
}

class CompressedFile {
 public:
  // A valid binary_compressed file of 4 points (x y z), split so tests can lie about any part.
  CompressedFile() {
    for (int i = 0; i < 12; ++i) raw_.little(static_cast<float>(i));
    block_ = lzf_literals(raw_.str());
  }
  std::string bytes(std::uint32_t compressed_size, std::uint32_t uncompressed_size, const std::string& block) const {
    Bytes file;
    file.text(header(xyz, "WIDTH 4\nHEIGHT 1\nPOINTS 4\n", "binary_compressed"));
    file.little(compressed_size).little(uncompressed_size).text(block);
    return file.str();
  }
  std::string valid() const { return bytes(std::uint32_t(block_.size()), 48, block_); }
  const std::string& block() const { return block_; }

 private:
  Bytes raw_;
  std::string block_;
};

TEST(PcdErrors, CorruptedLzfBlock) {
  ScratchDir dir;
  const CompressedFile compressed;
  test::write_bytes(dir.file("ok.pcd"), compressed.valid());
  // Field-major: x of all points is 0 1 2 3, y 4 5 6 7, z 8 9 10 11.
  EXPECT_EQ(read_pcd(dir.file("ok.pcd")).cloud.points[3], (Point3f{3, 7, 11}));

  // A back reference before the start of the output is impossible in valid LZF.
  std::string corrupt = compressed.block();
  corrupt[0] = static_cast<char>(0xE0);
  corrupt[1] = static_cast<char>(0xFF);
  corrupt[2] = static_cast<char>(0xFF);
  test::write_bytes(dir.file("bad.pcd"), compressed.bytes(std::uint32_t(corrupt.size()), 48, corrupt));
  EXPECT_ERROR(read_pcd(dir.file("bad.pcd")), "bad.pcd: binary_compressed data is corrupt (LZF decompression failed)");

  // A literal run cut short: the stream decodes to fewer bytes than it promised.
  const std::string shortened = compressed.block().substr(0, 33);
  test::write_bytes(dir.file("short.pcd"), compressed.bytes(std::uint32_t(shortened.size()), 48, shortened));
  EXPECT_ERROR(read_pcd(dir.file("short.pcd")),
               "short.pcd: binary_compressed data is corrupt (LZF decompression gave 32 of 48 bytes)");
}

TEST(PcdErrors, InconsistentCompressedSizes) {
  ScratchDir dir;
  const CompressedFile compressed;
  const auto size = std::uint32_t(compressed.block().size());
  test::write_bytes(dir.file("c.pcd"), compressed.bytes(size, 47, compressed.block()));
  EXPECT_ERROR(read_pcd(dir.file("c.pcd")),
               "c.pcd: binary_compressed sizes inconsistent: the block holds 47 bytes uncompressed, but 4 points of 12 "
               "bytes need 48");
  test::write_bytes(dir.file("c.pcd"), compressed.bytes(size + 100, 48, compressed.block()));
  EXPECT_ERROR(read_pcd(dir.file("c.pcd")), "c.pcd: binary_compressed sizes inconsistent: the block claims " +
                                                std::to_string(size + 100) + " compressed bytes, but only " +
                                                std::to_string(size) + " follow the header");
  test::write_bytes(dir.file("c.pcd"), compressed.bytes(0, 48, ""));
  EXPECT_ERROR(read_pcd(dir.file("c.pcd")),
               "c.pcd: binary_compressed sizes inconsistent: 0 compressed bytes cannot expand to 48");
  test::write_bytes(dir.file("c.pcd"),
                    compressed.valid().substr(0, compressed.valid().size() - compressed.block().size() - 5));
  EXPECT_ERROR(
      read_pcd(dir.file("c.pcd")),
      "c.pcd: binary_compressed sizes inconsistent: the data ends before the compressed and uncompressed sizes");

  // 100 million points claimed by a tiny file: rejected from the sizes, nothing allocated for them.
  Bytes huge;
  huge.text(header(xyz, "WIDTH 100000000\nHEIGHT 1\nPOINTS 100000000\n", "binary_compressed"));
  huge.little(std::uint32_t(4))
      .little(std::uint32_t(1200000000))
      .text(
          "\x03"
          "abcd");
  test::write_bytes(dir.file("huge.pcd"), huge.str());
  EXPECT_ERROR(read_pcd(dir.file("huge.pcd")),
               "huge.pcd: binary_compressed sizes inconsistent: 4 compressed bytes cannot expand to 1200000000");
}

TEST(PcdWrite, RejectsReservedAndDuplicateNames) {
  ScratchDir dir;
  PointCloud cloud = test::sample_cloud();
  cloud.attributes[0].name = "rgb";
  EXPECT_ERROR(write_pcd(cloud, dir.file("out.pcd")),
               "out.pcd: cannot write attribute 'rgb' to PCD: readers take that name for something else");
  cloud.attributes[0].name = "";
  EXPECT_ERROR(write_pcd(cloud, dir.file("out.pcd")), "out.pcd: an attribute has no name");
  EXPECT_TRUE(dir.entries().empty());
}

}  // namespace
}  // namespace deflash::io
