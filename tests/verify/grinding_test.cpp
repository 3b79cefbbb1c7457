// The grinding simulator against the truth computed from the exact casting surface.
#include <gtest/gtest.h>

#include <cmath>

#include "deflash/core/error.hpp"
#include "fixture.hpp"

namespace deflash::synthetic {
namespace {

using testing::grind_fixture;

// Exact signed distance of every post-grind point to the nominal body (post frame -> part frame).
std::vector<double> exact_heights(const GrindResult& g, const CastingSurface& surface) {
  const Eigen::Matrix4d T = geometry::inverse_rigid(g.T_reference_to_post);
  std::vector<double> d(g.scan.size());
  for (std::size_t i = 0; i < d.size(); ++i)
    d[i] = surface.signed_distance_mm(geometry::to_eigen(geometry::apply(T, g.scan.points[i])));
  return d;
}

TEST(Grinding, FullPassesLeaveTheNominalSurfaceWithFreshNoise) {
  const auto& f = grind_fixture();
  ASSERT_TRUE(f.job.ok()) << f.job.report.failure;
  GrindOptions options;  // what the fixture's perfect grind used
  options.T_scan_to_post = testing::refixtured();
  const GrindResult& g = f.perfect;
  EXPECT_GT(g.flash_top_mm, 0.5);  // there was flash to grind
  EXPECT_EQ(g.passes_needed, int(std::ceil(g.flash_top_mm / 0.5)));
  const std::vector<double> d = exact_heights(g, *f.surface);
  std::size_t band = 0, was_flash = 0;
  double sum2 = 0;
  for (std::size_t i = 0; i < d.size(); ++i) {
    if (g.s_mm[i] < 0) {
      // Outside the wheel's reach: the same point, moved with the part.
      const Point3f expected = geometry::apply(options.T_scan_to_post, f.casting.scan.points[i]);
      ASSERT_NEAR(g.scan.points[i].x, expected.x, 1e-4);
      continue;
    }
    ++band;
    was_flash += f.casting.is_flash[i];
    EXPECT_EQ(g.residual_mm[i], 0.0f);
    EXPECT_EQ(g.gouge_mm[i], 0.0f);
    ASSERT_LT(std::abs(d[i]), 6 * options.noise_sigma_mm) << "point " << i;
    sum2 += d[i] * d[i];
  }
  EXPECT_GT(was_flash, 1000u);
  // Fresh noise: its spread along the normal is the configured sigma.
  EXPECT_NEAR(std::sqrt(sum2 / double(band)), options.noise_sigma_mm, 0.003);
}

TEST(Grinding, PassesUnderGroundSpansAndAGougeLeaveExactlyWhatTheyShould) {
  const auto& f = grind_fixture();
  ASSERT_TRUE(f.job.ok()) << f.job.report.failure;
  GrindOptions options;
  options.tool.passes_run = 1;
  options.tool.depth_per_pass_mm = 0.5;
  const GrindResult one = grind(f.casting.scan, *f.surface, f.casting.T_reference_to_scan, f.path, options);
  // One pass: the level is half a millimetre under the top of the flash, everywhere along the path.
  const double level = one.flash_top_mm - 0.5;
  float top = 0;
  for (std::size_t i = 0; i < one.residual_mm.size(); ++i) top = std::max(top, one.residual_mm[i]);
  EXPECT_NEAR(top, level, 1e-5);

  options.tool.passes_run = -1;
  options.under_ground = {{40, 60, 0.25}};
  options.gouge = Gouge{120, 0.2, 2};
  options.noise_sigma_mm = 0;
  const GrindResult g = grind(f.casting.scan, *f.surface, f.casting.T_reference_to_scan, f.path, options);
  const std::vector<double> d = exact_heights(g, *f.surface);
  float span_top = 0, gouge_top = 0;
  for (std::size_t i = 0; i < d.size(); ++i) {
    if (g.s_mm[i] < 0) continue;
    const double s = g.s_mm[i];
    // The truth is where the points are (no noise here): height = residual - gouge.
    ASSERT_NEAR(d[i], double(g.residual_mm[i]) - double(g.gouge_mm[i]), 2e-3) << "point " << i << " at s " << s;
    if (s < 40 || s >= 60) EXPECT_EQ(g.residual_mm[i], 0.0f) << "s " << s;
    else span_top = std::max(span_top, g.residual_mm[i]);
    if (g.gouge_mm[i] > 0) {
      // The wheel's circle: sqrt(2 R g) = 3.2 mm either side of its lowest point at most.
      EXPECT_LE(std::abs(s - 120), std::sqrt(2 * 25 * 0.2) + 1e-3);
      gouge_top = std::max(gouge_top, g.gouge_mm[i]);
    }
  }
  EXPECT_NEAR(span_top, 0.25, 1e-5);
  EXPECT_NEAR(gouge_top, 0.2, 0.01);
}

TEST(Grinding, RejectsInvalidTools) {
  const auto& f = grind_fixture();
  GrindOptions options;
  options.tool.depth_per_pass_mm = 0;
  EXPECT_THROW(grind(f.casting.scan, *f.surface, f.casting.T_reference_to_scan, f.path, options), Error);
}

}  // namespace
}  // namespace deflash::synthetic
