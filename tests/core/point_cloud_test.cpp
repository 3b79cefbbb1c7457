#include <gtest/gtest.h>

#include <cmath>

#include "deflash/core/error.hpp"
#include "deflash/core/point_cloud.hpp"

namespace deflash {
namespace {

PointCloud three_points() {
  PointCloud cloud;
  cloud.frame_id = "scan";
  cloud.points = {{0, 0, 0}, {1, 2, 3}, {-1, 5, 2}};
  return cloud;
}

TEST(PointCloud, BoundsAndExtent) {
  const Bounds3f b = bounds(three_points());
  EXPECT_EQ(b.min, (Point3f{-1, 0, 0}));
  EXPECT_EQ(b.max, (Point3f{1, 5, 3}));
  EXPECT_FLOAT_EQ(max_extent(b), 5.0f);
}

TEST(PointCloud, BoundsOfEmptyCloudIsAnError) { EXPECT_THROW(bounds(PointCloud{}), Error); }

TEST(PointCloud, ValidateNamesTheBrokenInvariant) {
  PointCloud cloud = three_points();
  EXPECT_NO_THROW(validate(cloud, "c"));

  cloud.attributes.push_back({"height", "mm", {1.0f, 2.0f}});
  try {
    validate(cloud, "scan.ply");
    FAIL() << "attribute size mismatch accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("scan.ply: attribute 'height' has 2 values for 3 points"), std::string::npos)
        << e.what();
  }

  cloud = three_points();
  cloud.grid = {2, 2, {0, 3, 2}};
  EXPECT_THROW(validate(cloud, "c"), Error);  // not increasing
  cloud.grid = {2, 2, {0, 1, 4}};
  EXPECT_THROW(validate(cloud, "c"), Error);  // outside the grid
  cloud.grid = {2, 2, {0, 1, 3}};
  EXPECT_NO_THROW(validate(cloud, "c"));

  cloud.points[1].y = std::nanf("");
  EXPECT_THROW(validate(cloud, "c"), Error);
}

TEST(PointCloud, OrderedDeviationFindsTheWorstPoint) {
  PointCloud expected = three_points();
  PointCloud actual = expected;
  actual.points[2].z += 0.004f;
  actual.points[1].x -= 0.003f;
  const PointDeviation d = ordered_deviation(expected, actual);
  EXPECT_NEAR(d.max_mm, 0.004, 1e-6);
  EXPECT_EQ(d.worst_index, 2u);
  EXPECT_NEAR(d.rms_mm, std::sqrt((0.004 * 0.004 + 0.003 * 0.003) / 3), 1e-6);

  actual.points.pop_back();
  EXPECT_THROW(ordered_deviation(expected, actual), Error);
  actual = expected;
  actual.grid = {3, 1, {0, 1, 2}};
  EXPECT_THROW(ordered_deviation(expected, actual), Error);
}

}  // namespace
}  // namespace deflash
