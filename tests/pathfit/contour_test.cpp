// Body contour tracing on analytic outlines.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <Eigen/Geometry>

#include "deflash/core/error.hpp"
#include "deflash/pathfit/contour.hpp"

namespace deflash::pathfit {
namespace {

// A filled ellipse (semi-axes A, B) sampled on a grid with noise, tilted into the scan by R, t.
std::vector<Point3f> ellipse_disc(double A, double B, double spacing, const Eigen::Isometry3d& T, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, 0.02);
  std::vector<Point3f> out;
  for (double x = -A; x <= A; x += spacing)
    for (double y = -B; y <= B; y += spacing)
      if ((x * x) / (A * A) + (y * y) / (B * B) <= 1) {
        const Eigen::Vector3d p = T * Eigen::Vector3d(x + noise(rng), y + noise(rng), noise(rng));
        out.push_back({float(p.x()), float(p.y()), float(p.z())});
      }
  // The rim, as a scan of the part's side wall delivers it: points on the true boundary (every ~0.25 mm).
  const int rim = static_cast<int>(2 * M_PI * std::max(A, B) / spacing);
  for (int i = 0; i < rim; ++i) {
    const double a = 2 * M_PI * i / rim;
    const Eigen::Vector3d p = T * Eigen::Vector3d(A * std::cos(a) + noise(rng), B * std::sin(a) + noise(rng), noise(rng));
    out.push_back({float(p.x()), float(p.y()), float(p.z())});
  }
  return out;
}

// Distance of a point to the ellipse x^2/A^2 + y^2/B^2 = 1 (dense polygon; 0.2 um accurate here).
double ellipse_distance(double A, double B, const Eigen::Vector2d& q) {
  double best = 1e300;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * M_PI * i / n;
    best = std::min(best, (Eigen::Vector2d(A * std::cos(a), B * std::sin(a)) - q).norm());
  }
  return best;
}

TEST(Contour, EllipseOutlineInATiltedFrame) {
  const double A = 50, B = 30;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized())).toRotationMatrix();
  T.translation() = Eigen::Vector3d(100, -20, 300);
  const auto points = ellipse_disc(A, B, 0.25, T, 1);
  const ProjectionFrame frame = make_projection_frame(T.translation(), T.linear() * Eigen::Vector3d::UnitZ() * 3.0);
  check(frame);
  const Contour c = trace_body_contour(points, frame);
  ASSERT_GT(c.points_uv.size(), 500u);
  EXPECT_GT(c.area_mm2, 0);  // counter-clockwise
  EXPECT_NEAR(c.area_mm2, M_PI * A * B, 0.01 * M_PI * A * B);
  const double h = (A - B) * (A - B) / ((A + B) * (A + B));
  const double perimeter = M_PI * (A + B) * (1 + 3 * h / (10 + std::sqrt(4 - 3 * h)));  // Ramanujan
  EXPECT_NEAR(c.length_mm, perimeter, 0.005 * perimeter);
  EXPECT_NEAR(c.spacing_mm, 0.25, 0.01);
  // Even spacing.
  for (std::size_t i = 0; i < c.points_uv.size(); ++i)
    EXPECT_NEAR((c.points_uv[(i + 1) % c.points_uv.size()] - c.points_uv[i]).norm(), c.spacing_mm, 0.02) << i;
  // Back into the ellipse's own frame: (u, v) of the frame map to the plane of the ellipse.
  double sum = 0, worst = 0;
  std::size_t count = 0;
  for (std::size_t i = 0; i < c.points_uv.size(); i += 5) {
    const Eigen::Vector3d p = T.inverse() * frame.point(c.points_uv[i], 0);
    EXPECT_NEAR(p.z(), 0, 1e-9);
    const double d = ellipse_distance(A, B, p.head<2>());
    sum += d;
    worst = std::max(worst, d);
    ++count;
  }
  const double mean = sum / static_cast<double>(count);
  RecordProperty("raster_mean_error_mm", std::to_string(mean));
  std::printf("ellipse raster contour: mean %.4f mm, max %.4f mm (0.2 mm pixels)\n", mean, worst);
  EXPECT_LT(mean, 0.05);   // a quarter pixel
  EXPECT_LT(worst, 0.15);
  // Outward normals point away from the centre.
  const auto normals = outward_normals(c.points_uv);
  const Eigen::Vector2d centre = frame.project(T.translation());
  for (std::size_t i = 0; i < normals.size(); ++i) EXPECT_GT(normals[i].dot(c.points_uv[i] - centre), 0) << i;
}

TEST(Contour, HolesAndSpecksDoNotChangeTheOuterOutline) {
  // A ring (hole inside) plus a small speck outside: the outer outline is the ring's outside.
  auto points = ellipse_disc(30, 30, 0.25, Eigen::Isometry3d::Identity(), 2);
  std::vector<Point3f> kept;
  for (const auto& p : points)
    if (p.x * p.x + p.y * p.y > 15 * 15) kept.push_back(p);
  for (float x = 40; x < 41; x += 0.25f)
    for (float y = 0; y < 1; y += 0.25f) kept.push_back({x, y, 0.f});
  const Contour c = trace_body_contour(kept, make_projection_frame({0, 0, 0}, {0, 0, 1}));
  EXPECT_NEAR(c.area_mm2, M_PI * 900, 0.01 * M_PI * 900);  // the hole is not subtracted
  double mean = 0;
  for (const auto& q : c.points_uv) {
    EXPECT_NEAR(q.norm(), 30, 0.15);
    mean += std::abs(q.norm() - 30) / static_cast<double>(c.points_uv.size());
  }
  EXPECT_LT(mean, 0.1);
}

TEST(Contour, ClearErrorsWhenNoContourCanBeFound) {
  const ProjectionFrame frame = make_projection_frame({0, 0, 0}, {0, 0, 1});
  EXPECT_THROW(trace_body_contour({}, frame), Error);
  EXPECT_THROW(trace_body_contour(std::vector<Point3f>(50, Point3f{1, 2, 3}), frame), Error);
  const auto disc = ellipse_disc(20, 10, 0.25, Eigen::Isometry3d::Identity(), 3);
  // Raster cap.
  ContourOptions tiny;
  tiny.mm_per_pixel = 0.001;
  try {
    trace_body_contour(disc, frame, tiny);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("max_image_pixels"), std::string::npos) << e.what();
  }
  // Implausibly small outline.
  ContourOptions big_area;
  big_area.min_area_mm2 = 10000;
  EXPECT_THROW(trace_body_contour(disc, frame, big_area), Error);
  // Two equal pieces: no single outline holds the part.
  std::vector<Point3f> two = disc;
  for (const auto& p : disc) two.push_back({p.x + 100, p.y, p.z});
  try {
    trace_body_contour(two, frame);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("pieces"), std::string::npos) << e.what();
  }
  // Scattered points only (no closed area after closing): too small or no outline.
  std::mt19937 rng(4);
  std::uniform_real_distribution<float> u(-100, 100);
  std::vector<Point3f> dust;
  for (int i = 0; i < 500; ++i) dust.push_back({u(rng), u(rng), 0.f});
  EXPECT_THROW(trace_body_contour(dust, frame), Error);
  // Invalid options and frame.
  ContourOptions bad;
  bad.mm_per_pixel = 0;
  EXPECT_THROW(trace_body_contour(disc, frame, bad), Error);
  ProjectionFrame skew = frame;
  skew.v = Eigen::Vector3d(1, 1, 0).normalized();
  EXPECT_THROW(trace_body_contour(disc, skew, {}), Error);
  EXPECT_THROW(make_projection_frame({0, 0, 0}, {0, 0, 0}), Error);
}

}  // namespace
}  // namespace deflash::pathfit
