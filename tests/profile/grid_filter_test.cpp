#include "deflash/profile/grid_filter.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <functional>
#include <random>
#include <string>

#include "deflash/core/error.hpp"

namespace deflash::profile {
namespace {

constexpr double kPitchMm = 0.1;
constexpr float kMissing = std::numeric_limits<float>::quiet_NaN();

// An organized cloud from z_mm(row, column); NaN leaves the cell missing. x, y on a 0.1 mm grid.
PointCloud make_grid(std::uint32_t width, std::uint32_t height, const std::function<float(int, int)>& z_mm) {
  PointCloud cloud;
  cloud.frame_id = "scan";
  cloud.grid.width = width;
  cloud.grid.height = height;
  for (std::uint32_t row = 0; row < height; ++row)
    for (std::uint32_t column = 0; column < width; ++column) {
      const float z = z_mm(int(row), int(column));
      if (std::isnan(z)) continue;
      cloud.points.push_back({float(column * kPitchMm), float(row * kPitchMm), z});
      cloud.grid.cell.push_back(row * width + column);
    }
  return cloud;
}

// z of the cell, NaN when missing.
float z_at(const PointCloud& cloud, int row, int column) {
  const auto cell = std::uint32_t(row) * cloud.grid.width + std::uint32_t(column);
  const auto it = std::lower_bound(cloud.grid.cell.begin(), cloud.grid.cell.end(), cell);
  if (it == cloud.grid.cell.end() || *it != cell) return kMissing;
  return cloud.points[std::size_t(it - cloud.grid.cell.begin())].z;
}

// Fixed per-cell noise, so that a cloud and its parts see the same samples.
std::vector<float> noise_table(std::size_t cells, double sigma_mm, unsigned seed) {
  std::mt19937 random(seed);
  std::normal_distribution<double> normal(0.0, sigma_mm);
  std::vector<float> noise(cells);
  for (float& n : noise) n = float(normal(random));
  return noise;
}

double tilted_plane_mm(int row, int column) { return 20.0 + 0.04 * column - 0.025 * row; }

TEST(GaussianFilter, NoiseDropsByTheTheoreticalFactor) {
  const int width = 300, height = 200;
  const double noise_mm = 0.02;
  const auto noise = noise_table(std::size_t(width) * height, noise_mm, 7);
  const PointCloud noisy = make_grid(width, height, [&](int r, int c) {
    return float(tilted_plane_mm(r, c) + noise[std::size_t(r) * width + c]);
  });
  GaussianFilterOptions options;
  options.sigma_cells = 1.5;
  const PointCloud smoothed = gaussian_filter(noisy, options);

  // Separable kernel of normalised weights w: each pass scales the noise variance by sum w^2 / (sum w)^2,
  // the two passes together scale the standard deviation by that same factor.
  const int radius = int(std::ceil(2.5 * options.sigma_cells));
  double sum = 0, sum_squares = 0;
  for (int k = -radius; k <= radius; ++k) {
    const double w = std::exp(-0.5 * k * k / (options.sigma_cells * options.sigma_cells));
    sum += w;
    sum_squares += w * w;
  }
  const double expected_factor = sum_squares / (sum * sum);

  // Interior only: full symmetric windows, where the theory holds exactly.
  double before = 0, after = 0;
  double count = 0;
  for (int r = radius; r < height - radius; ++r)
    for (int c = radius; c < width - radius; ++c) {
      const double truth = tilted_plane_mm(r, c);
      before += std::pow(z_at(noisy, r, c) - truth, 2);
      after += std::pow(z_at(smoothed, r, c) - truth, 2);
      ++count;
    }
  const double measured_factor = std::sqrt(after / count) / std::sqrt(before / count);
  EXPECT_NEAR(std::sqrt(before / count), noise_mm, 0.05 * noise_mm);
  EXPECT_NEAR(measured_factor, expected_factor, 0.15 * expected_factor)
      << "measured " << measured_factor << ", theory " << expected_factor;
}

TEST(GaussianFilter, NoBiasOnASlopeAtTheEdgeAndBesideAGap) {
  // Steep in both directions: a zeroth-order (plain normalised) average would pull edge cells by
  // ~0.2 mm towards the interior.
  const auto slope = [](int r, int c) { return 5.0 + 0.3 * c + 0.2 * r; };
  const PointCloud cloud = make_grid(60, 40, [&](int r, int c) {
    if (c >= 25 && c < 30) return kMissing;  // a 5-cell gap through every profile
    if (r >= 15 && r < 20 && c < 10) return kMissing;  // and one across the profiles
    return float(slope(r, c));
  });
  GaussianFilterOptions options;
  options.sigma_cells = 2;
  const PointCloud smoothed = gaussian_filter(cloud, options);
  ASSERT_EQ(smoothed.grid.cell, cloud.grid.cell);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const int r = int(cloud.grid.cell[i] / 60), c = int(cloud.grid.cell[i] % 60);
    ASSERT_NEAR(smoothed.points[i].z, slope(r, c), 2e-5) << "row " << r << ", column " << c;
  }
}

TEST(GaussianFilter, NothingSmearedAcrossALargeGap) {
  const int width = 50, height = 30;
  const auto noise = noise_table(std::size_t(width) * height, 0.02, 11);
  // Left of columns 20..23 (missing) the surface is at 0 mm, right of them 5 mm higher.
  const auto z = [&](int r, int c) {
    const float n = noise[std::size_t(r) * width + c];
    if (c >= 20 && c < 24) return kMissing;
    return c < 20 ? float(0.01 * c) + n : float(5.0 + 0.01 * c) + n;
  };
  const PointCloud both = make_grid(width, height, z);
  const PointCloud left = make_grid(width, height, [&](int r, int c) { return c < 20 ? z(r, c) : kMissing; });
  const PointCloud right = make_grid(width, height, [&](int r, int c) { return c >= 24 ? z(r, c) : kMissing; });

  GaussianFilterOptions options;
  options.sigma_cells = 2;  // radius 5: the kernel would reach over the 4-cell gap
  options.max_gap_cells = 2;
  const PointCloud both_smoothed = gaussian_filter(both, options);
  const PointCloud left_smoothed = gaussian_filter(left, options);
  const PointCloud right_smoothed = gaussian_filter(right, options);
  for (int r = 0; r < height; ++r)
    for (int c = 0; c < width; ++c) {
      if (c < 20) {
        ASSERT_FLOAT_EQ(z_at(both_smoothed, r, c), z_at(left_smoothed, r, c)) << r << ", " << c;
      } else if (c >= 24) {
        ASSERT_FLOAT_EQ(z_at(both_smoothed, r, c), z_at(right_smoothed, r, c)) << r << ", " << c;
      }
    }

  // The same kernel allowed to bridge the gap does pull the cells beside it: the comparison above means something.
  options.max_gap_cells = 4;
  const PointCloud bridged = gaussian_filter(both, options);
  EXPECT_GT(z_at(bridged, 10, 19) - z_at(left_smoothed, 10, 19), 0.1);
}

TEST(GaussianFilter, MaxStepKeepsAStepEdgeSharp) {
  const int width = 40, height = 20;
  const auto noise = noise_table(std::size_t(width) * height, 0.02, 5);
  const auto z = [&](int r, int c) {
    return float((c < 20 ? 0.0 : 5.0) + 0.01 * r + noise[std::size_t(r) * width + c]);
  };
  const PointCloud step = make_grid(width, height, z);
  const PointCloud low = make_grid(width, height, [&](int r, int c) { return c < 20 ? z(r, c) : kMissing; });
  const PointCloud high = make_grid(width, height, [&](int r, int c) { return c >= 20 ? z(r, c) : kMissing; });

  GaussianFilterOptions options;
  options.sigma_cells = 1.5;
  options.max_step_mm = 1.0;
  const PointCloud sharp = gaussian_filter(step, options);
  const PointCloud low_smoothed = gaussian_filter(low, options);
  const PointCloud high_smoothed = gaussian_filter(high, options);
  for (int r = 0; r < height; ++r)
    for (int c = 0; c < width; ++c) {
      const float expected = c < 20 ? z_at(low_smoothed, r, c) : z_at(high_smoothed, r, c);
      ASSERT_FLOAT_EQ(z_at(sharp, r, c), expected) << r << ", " << c;
    }

  options.max_step_mm = 0;
  const PointCloud blurred = gaussian_filter(step, options);
  EXPECT_GT(z_at(blurred, 10, 19), 1.0);  // without the limit the edge is smeared
  EXPECT_LT(z_at(blurred, 10, 20), 4.0);
}

TEST(GaussianFilter, MissingCellsStayMissingAndEverythingElseIsKept) {
  const auto noise = noise_table(30 * 20, 0.05, 3);
  PointCloud cloud = make_grid(30, 20, [&](int r, int c) {
    if ((r * 13 + c * 7) % 9 == 0) return kMissing;
    return float(1.0 + noise[std::size_t(r) * 30 + c]);
  });
  cloud.attributes.push_back({"intensity", "", std::vector<float>(cloud.size(), 0.5f)});
  const PointCloud smoothed = gaussian_filter(cloud);
  EXPECT_EQ(smoothed.frame_id, cloud.frame_id);
  EXPECT_EQ(smoothed.grid.width, cloud.grid.width);
  EXPECT_EQ(smoothed.grid.height, cloud.grid.height);
  EXPECT_EQ(smoothed.grid.cell, cloud.grid.cell);
  ASSERT_EQ(smoothed.attributes.size(), 1u);
  EXPECT_EQ(smoothed.attributes[0].values, cloud.attributes[0].values);
  std::size_t changed = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    EXPECT_EQ(smoothed.points[i].x, cloud.points[i].x);
    EXPECT_EQ(smoothed.points[i].y, cloud.points[i].y);
    if (smoothed.points[i].z != cloud.points[i].z) ++changed;
  }
  EXPECT_GT(changed, cloud.size() * 9 / 10);
}

TEST(GaussianFilter, LoneCellKeptAndAPairAveraged) {
  // Row 0: a lone cell; row 2: two neighbours; every other cell missing, with gaps of 2 rows between them.
  const PointCloud cloud = make_grid(9, 3, [](int r, int c) {
    if (r == 0 && c == 1) return 3.0f;
    if (r == 2 && c == 5) return 1.0f;
    if (r == 2 && c == 6) return 2.0f;
    return kMissing;
  });
  GaussianFilterOptions options;
  options.max_gap_cells = 0;
  const PointCloud smoothed = gaussian_filter(cloud, options);
  EXPECT_EQ(z_at(smoothed, 0, 1), 3.0f);
  // Weighted mean of the centre (weight 1) and its neighbour (weight exp(-1/2)).
  const double w = std::exp(-0.5);
  EXPECT_NEAR(z_at(smoothed, 2, 5), (1.0 + 2.0 * w) / (1.0 + w), 1e-6);
  EXPECT_NEAR(z_at(smoothed, 2, 6), (2.0 + 1.0 * w) / (1.0 + w), 1e-6);
}

std::string error_of(const GaussianFilterOptions& options) {
  try {
    validate(options);
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(GaussianFilter, InvalidOptionsAreErrors) {
  GaussianFilterOptions options;
  EXPECT_EQ(error_of(options), "(no error)");
  options.sigma_cells = 0;
  EXPECT_NE(error_of(options).find("sigma_cells is 0"), std::string::npos);
  options.sigma_cells = std::nan("");
  EXPECT_NE(error_of(options).find("sigma_cells"), std::string::npos);
  options = {};
  options.radius_cells = -1;
  EXPECT_NE(error_of(options).find("radius_cells is -1"), std::string::npos);
  options = {};
  options.max_gap_cells = -2;
  EXPECT_NE(error_of(options).find("max_gap_cells is -2"), std::string::npos);
  options = {};
  options.max_step_mm = -0.5;
  EXPECT_NE(error_of(options).find("max_step_mm is -0.5"), std::string::npos);

  options = {};
  options.sigma_cells = -1;
  const PointCloud cloud = make_grid(4, 4, [](int, int) { return 1.0f; });
  EXPECT_THROW(gaussian_filter(cloud, options), Error);
}

TEST(GaussianFilter, UnorganizedCloudIsAnError) {
  PointCloud cloud;
  cloud.points = {{0, 0, 0}, {1, 0, 0}};
  try {
    gaussian_filter(cloud);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("not organized"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace deflash::profile
