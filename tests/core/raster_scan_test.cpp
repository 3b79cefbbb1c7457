#include <gtest/gtest.h>

#include "deflash/synthetic/raster_scan.hpp"

namespace deflash::synthetic {
namespace {

TEST(RasterScan, IsOrganizedValidAndDeterministic) {
  RasterScanOptions options;
  options.points_per_profile = 200;
  options.profiles = 100;
  options.add_intensity = true;
  const PointCloud a = raster_scan(options);
  ASSERT_TRUE(a.organized());
  EXPECT_NO_THROW(validate(a, "raster"));
  // The hole and the dropouts leave cells empty, but most of the grid has a return.
  EXPECT_LT(a.size(), a.grid.cell_count());
  EXPECT_GT(a.size(), a.grid.cell_count() * 9 / 10);
  const PointCloud b = raster_scan(options);
  EXPECT_EQ(a.points, b.points);
  options.seed = 2;
  EXPECT_NE(a.points, raster_scan(options).points);
}

TEST(RasterScan, ShuffledKeepsThePointsButNotTheGrid) {
  RasterScanOptions options;
  options.points_per_profile = 50;
  options.profiles = 40;
  options.add_intensity = true;
  const PointCloud organized = raster_scan(options);
  const PointCloud unordered = shuffled_unordered(organized, 7);
  EXPECT_FALSE(unordered.organized());
  EXPECT_NO_THROW(validate(unordered, "unordered"));
  EXPECT_EQ(unordered.size(), organized.size());
  EXPECT_NE(unordered.points, organized.points);
}

}  // namespace
}  // namespace deflash::synthetic
