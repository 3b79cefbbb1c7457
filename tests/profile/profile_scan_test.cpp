#include "deflash/profile/profile_scan.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <functional>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "deflash/core/error.hpp"
#include "deflash/io/point_cloud_io.hpp"
#include "scratch_dir.hpp"

namespace deflash::profile {
namespace {

using deflash::testing::ScratchDir;

// A height grid: cell (row, column) at x = x0 + column * xp, y = y0 + row * yp; missing(row, column) leaves
// the cell out.
ProfileScan make_grid_scan(std::uint32_t width, std::uint32_t height, const std::function<float(int, int)>& z_mm,
                           const std::function<bool(int, int)>& missing = {}) {
  ProfileScan scan;
  scan.metadata.x_pitch_mm = 0.05;
  scan.metadata.y_pitch_mm = 0.2;
  scan.metadata.scan_speed_mm_s = 100;
  scan.metadata.profile_rate_hz = 500;
  scan.metadata.point_rate_hz = 640000;
  scan.metadata.scanner = "LJ-X8080 #1234: test";
  scan.cloud.frame_id = "scan";
  scan.cloud.grid.width = width;
  scan.cloud.grid.height = height;
  for (std::uint32_t row = 0; row < height; ++row)
    for (std::uint32_t column = 0; column < width; ++column) {
      if (missing && missing(int(row), int(column))) continue;
      scan.cloud.points.push_back({static_cast<float>(-12.5 + column * 0.05), static_cast<float>(40.0 + row * 0.2),
                                   z_mm(int(row), int(column))});
      scan.cloud.grid.cell.push_back(row * width + column);
    }
  return scan;
}

float wavy_z(int row, int column) {
  return static_cast<float>(12.0 + 3.0 * std::sin(row * 0.07) + 0.01 * column + 0.5 * std::cos(column * 0.3));
}

bool a_few_holes(int row, int column) { return (row * 7 + column * 3) % 11 == 0 || (row == 4 && column > 10); }

void write_text(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

std::string error_of(const std::function<void()>& action) {
  try {
    action();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

const char* kCsvDescriptor =
    "format: deflash.profile-scan/1\n"
    "data: grid.csv\n"
    "x_pitch_mm: 0.1\n"
    "y_pitch_mm: 0.5\n";

struct EncodingCase {
  GridEncoding encoding;
  const char* data_name;
  double z_tolerance_mm;
};

std::string encoding_name(const ::testing::TestParamInfo<EncodingCase>& info) {
  switch (info.param.encoding) {
    case GridEncoding::pcd: return "pcd";
    case GridEncoding::csv: return "csv";
    case GridEncoding::png16: return "png16";
    case GridEncoding::tiff16: return "tiff16";
  }
  return "unknown";
}

class RoundTrip : public ::testing::TestWithParam<EncodingCase> {};

TEST_P(RoundTrip, KeepsGridValuesMissingCellsAndMetadata) {
  const EncodingCase param = GetParam();
  ScratchDir dir;
  const ProfileScan original = make_grid_scan(37, 23, wavy_z, a_few_holes);
  const HeightGridScale scale{0.001, 5.0};
  write_profile_scan(original, dir.file("scan.yaml"), param.encoding, scale);
  EXPECT_EQ(dir.entries(), (std::vector<std::string>{param.data_name, "scan.yaml"}));

  const ProfileScan read = read_profile_scan(dir.file("scan.yaml"));
  EXPECT_EQ(read.cloud.frame_id, "scan");
  EXPECT_EQ(read.cloud.grid.width, 37u);
  EXPECT_EQ(read.cloud.grid.height, 23u);
  ASSERT_EQ(read.cloud.grid.cell, original.cloud.grid.cell);  // the same cells present, the same missing
  for (std::size_t i = 0; i < original.cloud.size(); ++i) {
    EXPECT_NEAR(read.cloud.points[i].x, original.cloud.points[i].x, 1e-4) << i;
    EXPECT_NEAR(read.cloud.points[i].y, original.cloud.points[i].y, 1e-4) << i;
    if (param.z_tolerance_mm == 0)
      ASSERT_EQ(read.cloud.points[i].z, original.cloud.points[i].z) << i;
    else
      ASSERT_NEAR(read.cloud.points[i].z, original.cloud.points[i].z, param.z_tolerance_mm) << i;
  }
  EXPECT_DOUBLE_EQ(read.metadata.x_pitch_mm, 0.05);
  EXPECT_DOUBLE_EQ(read.metadata.y_pitch_mm, 0.2);
  EXPECT_DOUBLE_EQ(read.metadata.scan_speed_mm_s, 100);
  EXPECT_DOUBLE_EQ(read.metadata.profile_rate_hz, 500);
  EXPECT_DOUBLE_EQ(read.metadata.point_rate_hz, 640000);
  EXPECT_EQ(read.metadata.scanner, "LJ-X8080 #1234: test");
  EXPECT_TRUE(read.empty_profiles.empty());
}

// png/tiff: z quantised to the scale, so within half a count (plus float rounding of z near 15 mm).
INSTANTIATE_TEST_SUITE_P(Encodings, RoundTrip,
                         ::testing::Values(EncodingCase{GridEncoding::pcd, "scan.pcd", 0},
                                           EncodingCase{GridEncoding::csv, "scan.csv", 0},
                                           EncodingCase{GridEncoding::png16, "scan.png", 0.0005 + 2e-6},
                                           EncodingCase{GridEncoding::tiff16, "scan.tiff", 0.0005 + 2e-6}),
                         encoding_name);

TEST(ProfileScan, OrganizedPcdReadDirectlyDerivesPitchesFromTheGrid) {
  ScratchDir dir;
  ProfileScan original = make_grid_scan(30, 12, wavy_z, a_few_holes);
  io::write_pcd(original.cloud, dir.file("direct.pcd"));
  const ProfileScan read = read_profile_scan(dir.file("direct.pcd"));
  EXPECT_EQ(read.cloud.grid.cell, original.cloud.grid.cell);
  EXPECT_NEAR(read.metadata.x_pitch_mm, 0.05, 1e-5);
  EXPECT_NEAR(read.metadata.y_pitch_mm, 0.2, 1e-5);
}

TEST(ProfileScan, UnorganizedPcdIsAnError) {
  ScratchDir dir;
  PointCloud cloud;
  cloud.points = {{0, 0, 1}, {1, 0, 1}, {0, 1, 1}};
  io::write_pcd(cloud, dir.file("loose.pcd"));
  const std::string message = error_of([&] { read_profile_scan(dir.file("loose.pcd")); });
  EXPECT_NE(message.find("loose.pcd"), std::string::npos) << message;
  EXPECT_NE(message.find("not an organized PCD"), std::string::npos) << message;
}

TEST(ProfileScan, CsvSeparatorsCommentsAndMissingValues) {
  ScratchDir dir;
  write_text(dir.file("scan.yaml"), std::string(kCsvDescriptor) + "x_origin_mm: 10\ny_origin_mm: -2\n");
  write_text(dir.file("grid.csv"),
             "# exported by the scanner\n"
             "1.5;2.5;;4\r\n"
             "5;nan;NaN;8\r\n"
             "\n"
             "9; 10 ;+11;-12e-1\r\n");
  const ProfileScan scan = read_profile_scan(dir.file("scan.yaml"));
  EXPECT_EQ(scan.cloud.grid.width, 4u);
  EXPECT_EQ(scan.cloud.grid.height, 3u);
  EXPECT_EQ(scan.cloud.grid.cell, (std::vector<std::uint32_t>{0, 1, 3, 4, 7, 8, 9, 10, 11}));
  ASSERT_EQ(scan.cloud.size(), 9u);
  EXPECT_FLOAT_EQ(scan.cloud.points[2].z, 4.0f);
  EXPECT_FLOAT_EQ(scan.cloud.points[8].z, -1.2f);
  EXPECT_FLOAT_EQ(scan.cloud.points[2].x, 10.3f);   // column 3
  EXPECT_FLOAT_EQ(scan.cloud.points[8].y, -1.0f);   // row 2
}

TEST(ProfileScan, CsvTabSeparated) {
  ScratchDir dir;
  write_text(dir.file("scan.yaml"), kCsvDescriptor);
  write_text(dir.file("grid.csv"), "1\t2\t3\n4\t\t6\n");
  const ProfileScan scan = read_profile_scan(dir.file("scan.yaml"));
  EXPECT_EQ(scan.cloud.grid.cell, (std::vector<std::uint32_t>{0, 1, 2, 3, 5}));
}

TEST(ProfileScan, CsvShortProfileNamesLineAndBothCounts) {
  ScratchDir dir;
  write_text(dir.file("scan.yaml"), kCsvDescriptor);
  write_text(dir.file("grid.csv"), "# header\n1,2,3,4,5\n1,2,3,4\n");
  const std::string message = error_of([&] { read_profile_scan(dir.file("scan.yaml")); });
  EXPECT_NE(message.find("grid.csv:3:"), std::string::npos) << message;
  EXPECT_NE(message.find("4 values, the first profile has 5"), std::string::npos) << message;
}

TEST(ProfileScan, CsvNonNumericNamesLineAndColumn) {
  ScratchDir dir;
  write_text(dir.file("scan.yaml"), kCsvDescriptor);
  write_text(dir.file("grid.csv"), "1,2,3\n4,x5,6\n");
  const std::string message = error_of([&] { read_profile_scan(dir.file("scan.yaml")); });
  EXPECT_NE(message.find("grid.csv:2:3:"), std::string::npos) << message;
  EXPECT_NE(message.find("'x5' is not a number"), std::string::npos) << message;
}

TEST(ProfileScan, DescriptorDimensionsMustMatchTheData) {
  ScratchDir dir;
  write_text(dir.file("scan.yaml"), std::string(kCsvDescriptor) + "width: 4\nheight: 2\n");
  write_text(dir.file("grid.csv"), "1,2,3\n4,5,6\n");
  const std::string message = error_of([&] { read_profile_scan(dir.file("scan.yaml")); });
  EXPECT_NE(message.find("scan.yaml"), std::string::npos) << message;
  EXPECT_NE(message.find("descriptor says 4 x 2 (points per profile x profiles), data has 3 x 2"), std::string::npos)
      << message;
}

TEST(ProfileScan, AllMissingIsAnError) {
  ScratchDir dir;
  write_text(dir.file("scan.yaml"), kCsvDescriptor);
  write_text(dir.file("grid.csv"), "nan,nan\n,\nNaN,nan\n");
  const std::string message = error_of([&] { read_profile_scan(dir.file("scan.yaml")); });
  EXPECT_NE(message.find("no valid point in any of the 3 profiles"), std::string::npos) << message;
}

TEST(ProfileScan, TooManyEmptyProfilesIsAnError) {
  ScratchDir dir;
  ProfileScan scan = make_grid_scan(8, 10, wavy_z, [](int row, int) { return row >= 3 && row < 9; });
  write_profile_scan(scan, dir.file("scan.yaml"), GridEncoding::csv);
  const std::string message = error_of([&] { read_profile_scan(dir.file("scan.yaml")); });
  EXPECT_NE(message.find("6 of 10 profiles"), std::string::npos) << message;
  EXPECT_NE(message.find("rows 3, 4, 5, 6, 7, 8"), std::string::npos) << message;
  // A looser limit accepts the same scan.
  ProfileReadOptions options;
  options.max_empty_profile_fraction = 0.6;
  EXPECT_EQ(read_profile_scan(dir.file("scan.yaml"), options).empty_profiles.size(), 6u);
}

TEST(ProfileScan, AFewEmptyProfilesAreListed) {
  ScratchDir dir;
  ProfileScan scan = make_grid_scan(8, 10, wavy_z, [](int row, int) { return row == 2 || row == 3 || row == 7; });
  write_profile_scan(scan, dir.file("scan.yaml"), GridEncoding::png16, {0.001, 0});
  const ProfileScan read = read_profile_scan(dir.file("scan.yaml"));
  EXPECT_EQ(read.empty_profiles, (std::vector<std::uint32_t>{2, 3, 7}));
  EXPECT_EQ(read.cloud.grid.height, 10u);
}

TEST(ProfileScan, UnknownDescriptorKeyIsAnError) {
  ScratchDir dir;
  write_text(dir.file("scan.yaml"), std::string(kCsvDescriptor) + "y_pich_mm: 0.5\n");
  write_text(dir.file("grid.csv"), "1,2\n3,4\n");
  const std::string message = error_of([&] { read_profile_scan(dir.file("scan.yaml")); });
  EXPECT_NE(message.find("unknown key y_pich_mm"), std::string::npos) << message;
}

TEST(ProfileScan, WrongFormatIsAnError) {
  ScratchDir dir;
  write_text(dir.file("scan.yaml"), "format: deflash.profile-scan/2\ndata: grid.csv\nx_pitch_mm: 1\ny_pitch_mm: 1\n");
  write_text(dir.file("grid.csv"), "1,2\n3,4\n");
  const std::string message = error_of([&] { read_profile_scan(dir.file("scan.yaml")); });
  EXPECT_NE(message.find("deflash.profile-scan/2"), std::string::npos) << message;
  EXPECT_NE(message.find("expected 'deflash.profile-scan/1'"), std::string::npos) << message;
}

TEST(ProfileScan, YPitchFromScanSpeedAndProfileRate) {
  ScratchDir dir;
  write_text(dir.file("scan.yaml"),
             "format: deflash.profile-scan/1\ndata: grid.csv\nx_pitch_mm: 0.1\nscan_speed_mm_s: 150\n"
             "profile_rate_hz: 1000\n");
  write_text(dir.file("grid.csv"), "1,2\n3,4\n");
  const ProfileScan scan = read_profile_scan(dir.file("scan.yaml"));
  EXPECT_DOUBLE_EQ(scan.metadata.y_pitch_mm, 0.15);
  EXPECT_FLOAT_EQ(scan.cloud.points[2].y, 0.15f);
}

TEST(ProfileScan, PitchDisagreeingWithSpeedAndRateIsAnError) {
  ScratchDir dir;
  write_text(dir.file("scan.yaml"),
             "format: deflash.profile-scan/1\ndata: grid.csv\nx_pitch_mm: 0.1\ny_pitch_mm: 0.16\n"
             "scan_speed_mm_s: 150\nprofile_rate_hz: 1000\n");
  write_text(dir.file("grid.csv"), "1,2\n3,4\n");
  const std::string message = error_of([&] { read_profile_scan(dir.file("scan.yaml")); });
  EXPECT_NE(message.find("y_pitch_mm 0.16 disagrees"), std::string::npos) << message;
}

TEST(ProfileScan, HeightGridWithoutPitchIsAnError) {
  ScratchDir dir;
  write_text(dir.file("scan.yaml"), "format: deflash.profile-scan/1\ndata: grid.csv\nx_pitch_mm: 0.1\n");
  write_text(dir.file("grid.csv"), "1,2\n3,4\n");
  const std::string message = error_of([&] { read_profile_scan(dir.file("scan.yaml")); });
  EXPECT_NE(message.find("y_pitch_mm: missing"), std::string::npos) << message;
}

TEST(ProfileScan, EightBitPngIsAnError) {
  ScratchDir dir;
  const cv::Mat image(4, 5, CV_8UC1, cv::Scalar(100));
  ASSERT_TRUE(cv::imwrite(dir.file("grid.png").string(), image));
  write_text(dir.file("scan.yaml"),
             "format: deflash.profile-scan/1\ndata: grid.png\nx_pitch_mm: 0.1\ny_pitch_mm: 0.1\n"
             "z_scale_mm_per_count: 0.001\nz_offset_mm: 0\n");
  const std::string message = error_of([&] { read_profile_scan(dir.file("scan.yaml")); });
  EXPECT_NE(message.find("grid.png"), std::string::npos) << message;
  EXPECT_NE(message.find("8-bit"), std::string::npos) << message;
  EXPECT_NE(message.find("a height grid needs 16-bit single channel"), std::string::npos) << message;
}

TEST(ProfileScan, ImageInvalidCountMarksMissingCells) {
  ScratchDir dir;
  cv::Mat image(2, 3, CV_16UC1, cv::Scalar(1000));
  image.at<std::uint16_t>(1, 2) = 65535;
  ASSERT_TRUE(cv::imwrite(dir.file("grid.png").string(), image));
  write_text(dir.file("scan.yaml"),
             "format: deflash.profile-scan/1\ndata: grid.png\nx_pitch_mm: 0.1\ny_pitch_mm: 0.1\n"
             "z_scale_mm_per_count: 0.002\nz_offset_mm: -1\ninvalid_count: 65535\n");
  const ProfileScan scan = read_profile_scan(dir.file("scan.yaml"));
  EXPECT_EQ(scan.cloud.grid.cell, (std::vector<std::uint32_t>{0, 1, 2, 3, 4}));
  EXPECT_FLOAT_EQ(scan.cloud.points[0].z, 1.0f);  // 1000 * 0.002 - 1
}

TEST(ProfileScan, CsvWithoutDescriptorIsAnError) {
  ScratchDir dir;
  write_text(dir.file("grid.csv"), "1,2\n3,4\n");
  const std::string message = error_of([&] { read_profile_scan(dir.file("grid.csv")); });
  EXPECT_NE(message.find("grid.csv"), std::string::npos) << message;
  EXPECT_NE(message.find("descriptor"), std::string::npos) << message;
  EXPECT_NE(message.find("format: deflash.profile-scan/1"), std::string::npos) << message;
}

TEST(ProfileScan, PngOutOfRangeNamesValueAndUsableRange) {
  ScratchDir dir;
  const ProfileScan scan = make_grid_scan(5, 4, [](int row, int column) { return row == 2 && column == 3 ? 70.0f : 1.0f; });
  const std::string message =
      error_of([&] { write_profile_scan(scan, dir.file("scan.yaml"), GridEncoding::png16, {0.001, 0}); });
  EXPECT_NE(message.find("row 2, column 3"), std::string::npos) << message;
  EXPECT_NE(message.find("z 70 mm"), std::string::npos) << message;
  EXPECT_NE(message.find("usable z range is 0.001 .. 65.535 mm"), std::string::npos) << message;
  EXPECT_TRUE(dir.entries().empty());  // nothing half-written
}

TEST(ProfileScan, OffGridCloudCannotBeAHeightGrid) {
  ScratchDir dir;
  ProfileScan scan = make_grid_scan(5, 4, wavy_z);
  scan.cloud.points[7].x += 0.01f;  // row 1, column 2
  const std::string message = error_of([&] { write_profile_scan(scan, dir.file("scan.yaml"), GridEncoding::csv); });
  EXPECT_NE(message.find("cell (row 1, column 2)"), std::string::npos) << message;
  // pcd keeps any organized cloud.
  write_profile_scan(scan, dir.file("scan.yaml"), GridEncoding::pcd);
  EXPECT_FLOAT_EQ(read_profile_scan(dir.file("scan.yaml")).cloud.points[7].x, scan.cloud.points[7].x);
}

TEST(ProfileScan, CheckRejectsUnorganizedAndBadMetadata) {
  ProfileScan scan = make_grid_scan(5, 4, wavy_z);
  EXPECT_NO_THROW(check_profile_scan(scan, "scan A"));
  ProfileScan bad_rate = scan;
  bad_rate.metadata.profile_rate_hz = -1;
  EXPECT_NE(error_of([&] { check_profile_scan(bad_rate, "scan A"); }).find("scan A: profile_rate_hz"),
            std::string::npos);
  ProfileScan loose = scan;
  loose.cloud.grid = {};
  EXPECT_NE(error_of([&] { check_profile_scan(loose, "scan A"); }).find("scan A: the cloud is not organized"),
            std::string::npos);
}

}  // namespace
}  // namespace deflash::profile
