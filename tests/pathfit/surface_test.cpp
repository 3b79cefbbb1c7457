// Tensor-product B-spline surfaces: exact reproduction of polynomial surfaces, fits of a smooth surface
// with and without noise and with a hole in the data, normals, closest-point parameters, errors.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "deflash/core/error.hpp"
#include "deflash/pathfit/bspline_surface.hpp"

namespace deflash::pathfit {
namespace {

constexpr double kWidthMm = 60, kHeightMm = 40;  // patch: x = 60 u, y = 40 v

struct Height {
  double (*f)(double x, double y);
  double (*fx)(double x, double y);
  double (*fy)(double x, double y);
};

const Height kBilinear{[](double x, double y) { return 1 + 0.02 * x - 0.03 * y + 0.001 * x * y; },
                       [](double, double y) { return 0.02 + 0.001 * y; },
                       [](double x, double) { return -0.03 + 0.001 * x; }};
const Height kBiquadratic{
    [](double x, double y) { return 0.01 * x * x + 0.005 * x * y - 0.002 * y * y + 1e-5 * x * x * y * y; },
    [](double x, double y) { return 0.02 * x + 0.005 * y + 2e-5 * x * y * y; },
    [](double x, double y) { return 0.005 * x - 0.004 * y + 2e-5 * x * x * y; }};
// Curved, not in any spline space: the fit can only approximate it.
const Height kWavy{
    [](double x, double y) { return 0.01 * x * x + 0.005 * x * y + 2 * std::sin(x / 15) * std::cos(y / 12); },
    [](double x, double y) { return 0.02 * x + 0.005 * y + 2 / 15.0 * std::cos(x / 15) * std::cos(y / 12); },
    [](double x, double y) { return 0.005 * x - 2 / 12.0 * std::sin(x / 15) * std::sin(y / 12); }};

Eigen::Vector3d truth(const Height& h, double u, double v) {
  const double x = kWidthMm * u, y = kHeightMm * v;
  return {x, y, h.f(x, y)};
}

struct Samples {
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector2d> uv;
};

// Random parameters in [0, 1]^2 (corners included), optionally without a disc and with z noise.
Samples sample(const Height& h, std::size_t n, unsigned seed, double noise_mm = 0, double hole_radius_mm = 0) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0, 1);
  std::normal_distribution<double> gauss(0, noise_mm > 0 ? noise_mm : 1);
  Samples s;
  for (const Eigen::Vector2d& c : {Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 0), Eigen::Vector2d(0, 1), Eigen::Vector2d(1, 1)}) {
    s.uv.push_back(c);
    s.points.push_back(truth(h, c.x(), c.y()));
  }
  while (s.points.size() < n) {
    const Eigen::Vector2d uv(unit(rng), unit(rng));
    Eigen::Vector3d p = truth(h, uv.x(), uv.y());
    if (hole_radius_mm > 0 && std::hypot(p.x() - 30, p.y() - 20) < hole_radius_mm) continue;
    if (noise_mm > 0) p.z() += gauss(rng);
    s.uv.push_back(uv);
    s.points.push_back(p);
  }
  return s;
}

// Largest distance to the truth on a grid over [margin, 1 - margin]^2.
double max_deviation_from_truth(const BsplineSurface& s, const Height& h, int grid = 61, double margin = 0) {
  double worst = 0;
  for (int i = 0; i < grid; ++i)
    for (int j = 0; j < grid; ++j) {
      const double u = margin + (1 - 2 * margin) * i / (grid - 1.0), v = margin + (1 - 2 * margin) * j / (grid - 1.0);
      worst = std::max(worst, (s.evaluate(u, v) - truth(h, u, v)).norm());
    }
  return worst;
}

TEST(Surface, ReproducesBilinearAndBiquadraticExactly) {
  for (const Height* h : {&kBilinear, &kBiquadratic}) {
    for (const int degree : {2, 3}) {
      const Samples s = sample(*h, 3000, 7);
      SurfaceFitOptions options;
      options.degree_u = options.degree_v = degree;
      options.control_points_u = 8;
      options.control_points_v = 6;
      options.smoothing = 0;  // the exact solution must not be pulled by the penalty
      const SurfaceFit fit = fit_surface(s.points, s.uv, options);
      check(fit.surface);
      EXPECT_EQ(fit.point_count, s.points.size());
      EXPECT_LT(fit.rmsd_mm, 1e-9);
      EXPECT_LT(fit.max_error_mm, 1e-8);
      EXPECT_LT(max_deviation_from_truth(fit.surface, *h), 1e-8);
    }
  }
}

TEST(Surface, DefaultSmoothingDoesNotMeasurablyBias) {
  const Samples s = sample(kBiquadratic, 20000, 8);
  const SurfaceFit fit = fit_surface(s.points, s.uv);
  EXPECT_LT(fit.rmsd_mm, 1e-4);
  EXPECT_LT(max_deviation_from_truth(fit.surface, kBiquadratic), 5e-4);
}

TEST(Surface, FitsASmoothCurvedSurface) {
  const Samples s = sample(kWavy, 20000, 9);
  const SurfaceFit fit = fit_surface(s.points, s.uv);
  EXPECT_EQ(fit.surface.count_u, 12);
  EXPECT_EQ(fit.surface.count_v, 12);
  EXPECT_LT(fit.rmsd_mm, 0.002);
  EXPECT_LT(max_deviation_from_truth(fit.surface, kWavy), 0.01);
  EXPECT_GE(fit.max_error_mm, fit.rmsd_mm);
}

TEST(Surface, NoisyDataGiveNoiseLevelResidualAndAccurateSurface) {
  const Samples s = sample(kWavy, 40000, 10, 0.02);
  const SurfaceFit fit = fit_surface(s.points, s.uv);
  EXPECT_GE(fit.rmsd_mm, 0.017);
  EXPECT_LE(fit.rmsd_mm, 0.021);
  // Within 0.01 mm everywhere but on the outermost 2 % (1.2 x 0.8 mm) of the patch: there the fit leans on
  // points from one side only and keeps more of the noise (up to ~0.018 mm over seeds, ~0.006 inside).
  EXPECT_LT(max_deviation_from_truth(fit.surface, kWavy, 61, 0.02), 0.01);
  EXPECT_LT(max_deviation_from_truth(fit.surface, kWavy), 0.03);
}

TEST(Surface, HoleInTheDataStaysCloseToTheTruth) {
  const double radius = 9;
  const Samples s = sample(kWavy, 20000, 11, 0, radius);
  const SurfaceFit fit = fit_surface(s.points, s.uv);
  EXPECT_LT(fit.rmsd_mm, 0.002);
  double worst = 0;
  int inside = 0;
  for (int i = 0; i <= 100; ++i)
    for (int j = 0; j <= 100; ++j) {
      const double u = i / 100.0, v = j / 100.0;
      if (std::hypot(kWidthMm * u - 30, kHeightMm * v - 20) >= radius) continue;
      ++inside;
      worst = std::max(worst, (fit.surface.evaluate(u, v) - truth(kWavy, u, v)).norm());
    }
  EXPECT_GT(inside, 100);
  EXPECT_LT(worst, 0.05);
}

TEST(Surface, NonRectangularRegionKeepsControlPointsBounded) {
  // Data only below the diagonal: the control points above it are set by the smoothing alone.
  Samples all = sample(kBiquadratic, 20000, 12), s;
  for (std::size_t i = 0; i < all.uv.size(); ++i)
    if (all.uv[i].x() + all.uv[i].y() <= 1.0) {
      s.uv.push_back(all.uv[i]);
      s.points.push_back(all.points[i]);
    }
  const SurfaceFit fit = fit_surface(s.points, s.uv);
  EXPECT_LT(fit.rmsd_mm, 0.002);
  for (const auto& p : fit.surface.control_points) EXPECT_LT(p.norm(), 500);
  SurfaceFitOptions unsmoothed;
  unsmoothed.smoothing = 0;
  EXPECT_THROW(fit_surface(s.points, s.uv, unsmoothed), Error);  // undetermined control points
}

TEST(Surface, DerivativesAndNormalMatchTheAnalyticSurface) {
  const Samples s = sample(kBiquadratic, 3000, 13);
  SurfaceFitOptions options;
  options.smoothing = 0;
  options.control_points_u = options.control_points_v = 7;
  const BsplineSurface surface = fit_surface(s.points, s.uv, options).surface;
  for (const double u : {0.0, 0.13, 0.5, 0.77, 1.0})
    for (const double v : {0.0, 0.31, 0.5, 0.9, 1.0}) {
      const double x = kWidthMm * u, y = kHeightMm * v;
      Eigen::Vector3d S, Su, Sv;
      surface.derivatives(u, v, S, Su, Sv);
      EXPECT_LT((S - truth(kBiquadratic, u, v)).norm(), 1e-8);
      EXPECT_LT((Su - Eigen::Vector3d(kWidthMm, 0, kWidthMm * kBiquadratic.fx(x, y))).norm(), 1e-7);
      EXPECT_LT((Sv - Eigen::Vector3d(0, kHeightMm, kHeightMm * kBiquadratic.fy(x, y))).norm(), 1e-7);
      const Eigen::Vector3d n = Eigen::Vector3d(-kBiquadratic.fx(x, y), -kBiquadratic.fy(x, y), 1).normalized();
      EXPECT_LT((surface.normal(u, v) - n).norm(), 1e-9);
    }
}

TEST(Surface, RationalEvaluationMatchesQuotientOfHomogeneousSums) {
  // One bilinear patch with unequal weights: S = sum w N N P / sum w N N, checked by hand, and the
  // derivatives by central differences.
  BsplineSurface s;
  s.degree_u = s.degree_v = 1;
  s.count_u = s.count_v = 2;
  s.knots_u = s.knots_v = {0, 0, 1, 1};
  s.control_points = {{0, 0, 0}, {10, 0, 1}, {0, 8, 2}, {10, 8, 5}};
  s.weights = {1, 2, 3, 0.5};
  check(s);
  const double u = 0.3, v = 0.6;
  const double b[4] = {(1 - u) * (1 - v), u * (1 - v), (1 - u) * v, u * v};
  Eigen::Vector3d A = Eigen::Vector3d::Zero();
  double W = 0;
  for (int i = 0; i < 4; ++i) {
    A += b[i] * s.weights[static_cast<std::size_t>(i)] * s.control_points[static_cast<std::size_t>(i)];
    W += b[i] * s.weights[static_cast<std::size_t>(i)];
  }
  EXPECT_LT((s.evaluate(u, v) - A / W).norm(), 1e-12);
  Eigen::Vector3d S, Su, Sv;
  s.derivatives(u, v, S, Su, Sv);
  const double h = 1e-6;
  EXPECT_LT((Su - (s.evaluate(u + h, v) - s.evaluate(u - h, v)) / (2 * h)).norm(), 1e-6);
  EXPECT_LT((Sv - (s.evaluate(u, v + h) - s.evaluate(u, v - h)) / (2 * h)).norm(), 1e-6);
  EXPECT_LT((s.evaluate(-1, 2) - s.evaluate(0, 1)).norm(), 1e-15);  // clamped into [0, 1]^2
}

TEST(Surface, ClosestParametersRecoverKnownParameters) {
  const Samples s = sample(kWavy, 20000, 14);
  const BsplineSurface surface = fit_surface(s.points, s.uv).surface;
  for (const Eigen::Vector2d& uv : {Eigen::Vector2d(0.3, 0.4), Eigen::Vector2d(0.71, 0.18), Eigen::Vector2d(0.5, 0.93)}) {
    // Off the surface along its normal (well inside the radius of curvature): the foot point is uv.
    const Eigen::Vector3d q = surface.evaluate(uv.x(), uv.y()) + 0.7 * surface.normal(uv.x(), uv.y());
    const Eigen::Vector2d found = closest_parameters(surface, q, uv + Eigen::Vector2d(0.06, -0.05));
    EXPECT_LT((found - uv).norm(), 1e-8) << uv.transpose();
    const Eigen::Vector2d on = closest_parameters(surface, surface.evaluate(uv.x(), uv.y()), {0.5, 0.5});
    EXPECT_LT((on - uv).norm(), 1e-8) << uv.transpose();
  }
  // Beyond the u = 1 edge: the closest point lies on that edge.
  const Eigen::Vector3d beyond = truth(kWavy, 1.0, 0.5) + Eigen::Vector3d(20, 0, 0);
  const Eigen::Vector2d edge = closest_parameters(surface, beyond, {0.8, 0.5});
  EXPECT_EQ(edge.x(), 1.0);
  EXPECT_GE(edge.y(), 0.0);
  EXPECT_LE(edge.y(), 1.0);
}

TEST(Surface, FitIsDeterministic) {
  const Samples s = sample(kWavy, 30000, 15, 0.02);
  const SurfaceFit a = fit_surface(s.points, s.uv), b = fit_surface(s.points, s.uv);
  EXPECT_EQ(a.surface.control_points, b.surface.control_points);
  EXPECT_EQ(a.rmsd_mm, b.rmsd_mm);
}

TEST(Surface, Errors) {
  const Samples s = sample(kWavy, 500, 16);
  auto uv = s.uv;
  uv.pop_back();
  EXPECT_THROW(fit_surface(s.points, uv), Error);
  uv = s.uv;
  uv[10].x() = 1.0000001;
  EXPECT_THROW(fit_surface(s.points, uv), Error);
  uv[10].x() = std::nan("");
  EXPECT_THROW(fit_surface(s.points, uv), Error);
  auto points = s.points;
  points[3].z() = std::numeric_limits<double>::infinity();
  EXPECT_THROW(fit_surface(points, s.uv), Error);
  SurfaceFitOptions o;
  o.control_points_u = o.control_points_v = 30;  // 900 control points > 500 points
  EXPECT_THROW(fit_surface(s.points, s.uv, o), Error);
  o = {};
  o.control_points_u = 3;
  EXPECT_THROW(validate(o), Error);
  o = {};
  o.degree_v = 0;
  EXPECT_THROW(validate(o), Error);
  o = {};
  o.smoothing = -1;
  EXPECT_THROW(validate(o), Error);
  EXPECT_THROW(fit_surface(s.points, s.uv, o), Error);
  EXPECT_NO_THROW(validate(SurfaceFitOptions{}));

  BsplineSurface good = fit_surface(s.points, s.uv).surface;
  check(good);
  BsplineSurface bad = good;
  bad.knots_u[0] = 0.1;
  EXPECT_THROW(check(bad), Error);
  bad = good;
  bad.knots_v.pop_back();
  EXPECT_THROW(check(bad), Error);
  bad = good;
  bad.weights[5] = 0;
  EXPECT_THROW(check(bad), Error);
  bad = good;
  bad.control_points.pop_back();
  EXPECT_THROW(check(bad), Error);
  EXPECT_THROW(closest_parameters(bad, {0, 0, 0}, {0.5, 0.5}), Error);
  EXPECT_THROW(closest_parameters(good, {0, 0, 0}, {std::nan(""), 0.5}), Error);
}

}  // namespace
}  // namespace deflash::pathfit
