// The height-map PNG: colours where the points are, size limits, determinism, errors.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <fstream>
#include <iterator>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "deflash/core/error.hpp"
#include "deflash/segmentation/height_map.hpp"
#include "scratch_dir.hpp"

namespace deflash::segmentation {
namespace {

std::string bytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

// A 40 x 20 mm body plate (0.25 mm grid) with a 10 x 2 mm flash strip whose height rises to 1 mm.
void plate(std::vector<Point3f>& points, std::vector<PointClass>& classes, std::vector<float>& heights) {
  for (int j = 0; j <= 80; ++j)
    for (int i = 0; i <= 160; ++i) {
      const float x = float(i) * 0.25f, y = float(j) * 0.25f;
      points.push_back({x, y, 0.f});
      const bool flash = x >= 5 && x <= 15 && y >= 2 && y <= 4;
      classes.push_back(flash ? PointClass::Flash : PointClass::Body);
      heights.push_back(flash ? (x - 5) / 10 : 0.f);
    }
}

TEST(HeightMap, DrawsBodyGreyAndFlashByHeight) {
  testing::ScratchDir dir;
  std::vector<Point3f> points;
  std::vector<PointClass> classes;
  std::vector<float> heights;
  plate(points, classes, heights);
  points.push_back({500.f, 500.f, 0.f});  // an outlier far away: must not widen the picture
  classes.push_back(PointClass::Outlier);
  heights.push_back(3.f);
  const auto file = dir.file("map.png");
  const ImageProjection projection = projection_along(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ());
  EXPECT_NEAR(projection.u.cross(projection.v).z(), 1.0, 1e-12);
  const HeightMapImage info = write_height_map_png(file.string(), points, classes, heights, projection, 0.1);
  EXPECT_DOUBLE_EQ(info.mm_per_pixel, 0.1);
  const cv::Mat image = cv::imread(file.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(image.empty());
  EXPECT_EQ(image.cols, info.width_px);
  EXPECT_EQ(image.rows, info.height_px);
  EXPECT_LT(image.cols, 1000);  // 40 mm at 0.1 mm/px plus legend; the outlier at 500 mm is not drawn
  // Colour of the highest flash (x = 15 mm) is the top of the scale; the body is light grey.
  cv::Mat top(1, 1, CV_8UC1, cv::Scalar(255)), top_colour;
  cv::applyColorMap(top, top_colour, cv::COLORMAP_VIRIDIS);
  std::size_t top_pixels = 0, grey_pixels = 0;
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x) {
      const cv::Vec3b c = image.at<cv::Vec3b>(y, x);
      top_pixels += c == top_colour.at<cv::Vec3b>(0);
      grey_pixels += c == cv::Vec3b(200, 200, 200);
    }
  EXPECT_GT(top_pixels, 20u);     // the strip's high end and the top of the colour bar
  EXPECT_GT(grey_pixels, 50000u);  // most of the 400 x 200 px plate
  // Deterministic: the same bytes again.
  const auto again = dir.file("again.png");
  write_height_map_png(again.string(), points, classes, heights, projection, 0.1);
  EXPECT_EQ(bytes(file), bytes(again));
}

TEST(HeightMap, LimitsTheImageSize) {
  testing::ScratchDir dir;
  const std::vector<Point3f> points = {{0, 0, 0}, {1000, 0, 0}, {0, 600, 0}, {500, 300, 0}};
  const std::vector<PointClass> classes = {PointClass::Body, PointClass::Body, PointClass::Body, PointClass::Flash};
  const std::vector<float> heights = {0, 0, 0, 0.5f};
  const auto file = dir.file("big.png");
  const HeightMapImage info = write_height_map_png(file.string(), points, classes, heights, ImageProjection{}, 0.1);
  EXPECT_LE(info.width_px, 2000);
  EXPECT_LE(info.height_px, 2000);
  EXPECT_GT(info.mm_per_pixel, 0.5);
  const cv::Mat image = cv::imread(file.string());
  EXPECT_EQ(image.cols, info.width_px);
  // Nothing drawn at all still gives a picture with its legend.
  const HeightMapImage empty = write_height_map_png(dir.file("empty.png").string(), {}, {}, {}, ImageProjection{}, 0.1);
  EXPECT_GT(empty.width_px, 0);
}

TEST(HeightMap, RejectsBadArguments) {
  testing::ScratchDir dir;
  const std::string path = dir.file("x.png").string();
  const std::vector<Point3f> points(3);
  const std::vector<PointClass> classes(3, PointClass::Body);
  const std::vector<float> heights(3, 0.f);
  EXPECT_THROW(write_height_map_png(path, points, classes, std::vector<float>(2), {}, 0.1), Error);
  EXPECT_THROW(write_height_map_png(path, points, classes, heights, {}, 0.0), Error);
  ImageProjection skew;
  skew.v = Eigen::Vector3d(1, 1, 0).normalized();
  EXPECT_THROW(write_height_map_png(path, points, classes, heights, skew, 0.1), Error);
  EXPECT_THROW(write_height_map_png((dir.path() / "missing" / "x.png").string(), points, classes, heights, {}, 0.1),
               Error);
  EXPECT_THROW(projection_along(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()), Error);
}

}  // namespace
}  // namespace deflash::segmentation
