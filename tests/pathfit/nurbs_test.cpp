// B-spline evaluation against an independent de Boor evaluator, interpolation, seam continuity, rational
// curves against the exact circle, validation against known distances.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "deflash/core/error.hpp"
#include "deflash/pathfit/nurbs.hpp"
#include "deflash/pathfit/validation.hpp"

namespace deflash::pathfit {
namespace {

// de Boor's algorithm on the raw knots/control points, as any standard evaluator (e.g. scipy's BSpline)
// does it on [knots[p], knots[n+1]]: no wrapping, no knowledge of "closed".
Eigen::Vector3d de_boor(const Nurbs& c, double t) {
  const int p = c.degree;
  const std::size_t n = c.control_points.size() - 1;
  std::size_t k = static_cast<std::size_t>(p);
  while (k < n && c.knots[k + 1] <= t) ++k;
  std::vector<Eigen::Vector4d> d(static_cast<std::size_t>(p) + 1);
  for (int j = 0; j <= p; ++j) {
    const std::size_t i = k - static_cast<std::size_t>(p) + static_cast<std::size_t>(j);
    d[static_cast<std::size_t>(j)] << c.weights[i] * c.control_points[i], c.weights[i];
  }
  for (int r = 1; r <= p; ++r)
    for (int j = p; j >= r; --j) {
      const std::size_t i = k - static_cast<std::size_t>(p) + static_cast<std::size_t>(j);
      const double alpha = (t - c.knots[i]) / (c.knots[i + static_cast<std::size_t>(p - r) + 1] - c.knots[i]);
      d[static_cast<std::size_t>(j)] = (1 - alpha) * d[static_cast<std::size_t>(j - 1)] + alpha * d[static_cast<std::size_t>(j)];
    }
  return d[static_cast<std::size_t>(p)].head<3>() / d[static_cast<std::size_t>(p)].w();
}

// Points on a wobbly closed space curve, unevenly spaced.
std::vector<Eigen::Vector3d> wobbly_loop(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> jitter(-0.3, 0.3);
  std::vector<Eigen::Vector3d> q;
  for (std::size_t i = 0; i < n; ++i) {
    const double a = 2 * M_PI * (static_cast<double>(i) + jitter(rng)) / static_cast<double>(n);
    q.emplace_back(50 * std::cos(a) + 5 * std::cos(3 * a), 30 * std::sin(a), 2 * std::sin(2 * a));
  }
  return q;
}

TEST(Interpolation, ClosedPassesThroughPointsAndMatchesDeBoor) {
  const auto q = wobbly_loop(60, 1);
  std::vector<double> t;
  const Nurbs c = interpolate_cubic(q, true, &t);
  check(c);
  EXPECT_TRUE(c.closed);
  ASSERT_EQ(t.size(), q.size());
  EXPECT_EQ(c.control_points.size(), q.size() + 3);
  EXPECT_EQ(c.knots.size(), c.control_points.size() + 4);
  for (std::size_t k = 0; k < q.size(); ++k) {
    EXPECT_LT((c.evaluate(t[k]) - q[k]).norm(), 1e-9) << k;
    EXPECT_LT((de_boor(c, t[k]) - q[k]).norm(), 1e-9) << k;
  }
  for (int i = 0; i <= 997; ++i) {
    const double u = c.domain_begin + (c.domain_end - c.domain_begin) * i / 997.0 * (1 - 1e-12);
    EXPECT_LT((c.evaluate(u) - de_boor(c, u)).norm(), 1e-9) << u;
  }
  // Wrapping: one period further is the same point.
  EXPECT_LT((c.evaluate(0.3 + 2.0) - c.evaluate(0.3)).norm(), 1e-9);
  EXPECT_LT((c.evaluate(-0.7) - c.evaluate(0.3)).norm(), 1e-9);
}

TEST(Interpolation, ClosedIsC2AcrossTheSeam) {
  const auto q = wobbly_loop(40, 2);
  const Nurbs c = interpolate_cubic(q, true);
  // Left limit at the domain end (last span) vs right limit at the domain begin (first span), both from
  // the raw representation: the seam must not be a corner or a curvature jump.
  const double eps = 1e-9;
  const auto right = c.derivatives(c.domain_begin, 3);
  const auto left = c.derivatives(c.domain_end - eps, 3);
  EXPECT_LT((right[0] - left[0]).norm(), 1e-6);
  EXPECT_LT((right[1] - left[1]).norm(), 1e-5 * right[1].norm());
  EXPECT_LT((right[2] - left[2]).norm(), 1e-5 * right[2].norm());
  // The third derivative does jump somewhere (it is a cubic spline, not a polynomial): a real check.
  EXPECT_GT((right[3] - left[3]).norm(), 1e-3);
  // Derivatives against central differences of de Boor at an interior parameter.
  const double u = 0.37, h = 1e-5;
  const auto d = c.derivatives(u, 2);
  const Eigen::Vector3d fd1 = (de_boor(c, u + h) - de_boor(c, u - h)) / (2 * h);
  const Eigen::Vector3d fd2 = (de_boor(c, u + h) - 2 * de_boor(c, u) + de_boor(c, u - h)) / (h * h);
  EXPECT_LT((d[1] - fd1).norm(), 1e-5 * d[1].norm());
  EXPECT_LT((d[2] - fd2).norm(), 1e-3 * d[2].norm());
}

TEST(Interpolation, OpenIsClampedThroughPointsWithAveragedKnots) {
  auto q = wobbly_loop(30, 3);
  q.resize(20);  // an open arc
  std::vector<double> t;
  const Nurbs c = interpolate_cubic(q, false, &t);
  check(c);
  EXPECT_EQ(c.control_points.size(), q.size());
  EXPECT_LT((c.control_points.front() - q.front()).norm(), 1e-9);
  EXPECT_LT((c.control_points.back() - q.back()).norm(), 1e-9);
  EXPECT_DOUBLE_EQ(t.front(), 0.0);
  EXPECT_DOUBLE_EQ(t.back(), 1.0);
  for (std::size_t j = 1; j + 3 < q.size(); ++j)
    EXPECT_NEAR(c.knots[j + 3], (t[j] + t[j + 1] + t[j + 2]) / 3, 1e-15);  // NURBS Book eq. 9.8
  for (std::size_t k = 0; k < q.size(); ++k) {
    EXPECT_LT((c.evaluate(t[k]) - q[k]).norm(), 1e-9) << k;
    if (k + 1 < q.size()) {
      EXPECT_LT((de_boor(c, t[k]) - q[k]).norm(), 1e-9) << k;
    }
  }
  // Clamped: t outside the domain gives the end points.
  EXPECT_LT((c.evaluate(-1) - q.front()).norm(), 1e-9);
  EXPECT_LT((c.evaluate(2) - q.back()).norm(), 1e-9);
}

TEST(Interpolation, ErrorFallsWithTheFourthPowerOfTheSpacing) {
  // Closed ellipse through N and 2N evenly spaced points: a C2 cubic interpolant's error is O(h^4).
  auto max_error = [](int n) {
    std::vector<Eigen::Vector3d> q, probes;
    for (int i = 0; i < n; ++i) {
      const double a = 2 * M_PI * i / n;
      q.emplace_back(40 * std::cos(a), 20 * std::sin(a), 0);
    }
    for (int i = 0; i < 1000; ++i) {
      const double a = 2 * M_PI * (i + 0.5) / 1000;
      probes.emplace_back(40 * std::cos(a), 20 * std::sin(a), 0);
    }
    return validate_path(interpolate_cubic(q, true), probes).e_max_mm;
  };
  const double coarse = max_error(24), fine = max_error(48);
  EXPECT_LT(coarse, 0.1);
  EXPECT_GT(coarse / fine, 10.0);  // 16 asymptotically
}

TEST(Interpolation, RejectsBadInput) {
  std::vector<Eigen::Vector3d> three = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}};
  EXPECT_THROW(interpolate_cubic(three, false), Error);
  EXPECT_THROW(interpolate_cubic(three, true), Error);
  std::vector<Eigen::Vector3d> dup = {{0, 0, 0}, {1, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  EXPECT_THROW(interpolate_cubic(dup, true), Error);
  std::vector<Eigen::Vector3d> nan = {{0, 0, 0}, {1, 0, 0}, {NAN, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  EXPECT_THROW(interpolate_cubic(nan, false), Error);
  // A repeated closing point is accepted and dropped.
  std::vector<Eigen::Vector3d> loop = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 0}};
  std::vector<double> t;
  EXPECT_EQ(interpolate_cubic(loop, true, &t).control_points.size(), 7u);
  EXPECT_EQ(t.size(), 4u);
}

// Full circle of radius R as a rational quadratic (9 control points, weights 1, sqrt2/2, ...).
Nurbs circle(double R) {
  Nurbs c;
  c.degree = 2;
  c.knots = {0, 0, 0, 0.25, 0.25, 0.5, 0.5, 0.75, 0.75, 1, 1, 1};
  const double w = std::sqrt(0.5);
  const double xy[9][2] = {{1, 0}, {1, 1}, {0, 1}, {-1, 1}, {-1, 0}, {-1, -1}, {0, -1}, {1, -1}, {1, 0}};
  for (int i = 0; i < 9; ++i) {
    c.control_points.emplace_back(R * xy[i][0], R * xy[i][1], 0);
    c.weights.push_back(i % 2 ? w : 1.0);
  }
  c.closed = false;
  c.domain_begin = 0;
  c.domain_end = 1;
  return c;
}

TEST(Rational, CircleIsExactAndDerivativesAreTangent) {
  const Nurbs c = circle(25);
  check(c);
  for (int i = 0; i <= 200; ++i) {
    const double t = i / 200.0;
    const auto d = c.derivatives(t, 2);
    EXPECT_NEAR(d[0].norm(), 25, 1e-12) << t;
    EXPECT_LT((d[0] - de_boor(c, std::min(t, 1 - 1e-14))).norm(), 1e-9);
    EXPECT_NEAR(d[0].dot(d[1]), 0, 1e-9 * d[1].norm()) << t;  // tangent perpendicular to the radius
    // |C|^2 = R^2 differentiated twice: C.C'' + |C'|^2 = 0.
    EXPECT_NEAR(d[0].dot(d[2]) + d[1].squaredNorm(), 0, 1e-7 * d[1].squaredNorm()) << t;
  }
}

TEST(Validation, NewtonFindsExactDistancesToACircle) {
  const Nurbs c = circle(25);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> angle(0, 2 * M_PI), offset(-3, 3), height(-1, 1);
  std::vector<Eigen::Vector3d> points;
  std::vector<double> truth;
  for (int i = 0; i < 300; ++i) {
    const double a = angle(rng), dr = offset(rng), z = height(rng);
    points.emplace_back((25 + dr) * std::cos(a), (25 + dr) * std::sin(a), z);
    truth.push_back(std::hypot(dr, z));
  }
  const Validation v = validate_path(c, points);
  double avg = 0, rms = 0, mx = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    EXPECT_NEAR(v.errors_mm[i], truth[i], 1e-9) << i;
    EXPECT_NEAR((v.closest_points[i] - c.evaluate(v.parameters[i])).norm(), 0, 1e-12);
    avg += truth[i];
    rms += truth[i] * truth[i];
    mx = std::max(mx, truth[i]);
  }
  EXPECT_NEAR(v.e_avg_mm, avg / 300, 1e-9);
  EXPECT_NEAR(v.e_rms_mm, std::sqrt(rms / 300), 1e-9);
  EXPECT_NEAR(v.e_max_mm, mx, 1e-9);
  EXPECT_EQ(v.unconverged, 0u);
}

TEST(Validation, ClosedCurveRecoversParametersAcrossTheSeam) {
  const Nurbs c = interpolate_cubic(wobbly_loop(50, 4), true);
  std::vector<Eigen::Vector3d> points;
  std::vector<double> params = {0.0, 1e-7, 0.999999, 0.5, 0.123, 0.9999999999};
  for (const double t : params) points.push_back(c.evaluate(t));
  const Validation v = validate_path(c, points);
  for (std::size_t i = 0; i < params.size(); ++i) {
    EXPECT_LT(v.errors_mm[i], 1e-8) << i;
    double dt = std::abs(v.parameters[i] - params[i]);
    dt = std::min(dt, 1 - dt);  // wrapped
    EXPECT_LT(dt, 1e-6) << i;
  }
  EXPECT_THROW(validate_path(c, {}), Error);
}

TEST(Nurbs, CheckNamesBrokenInvariants) {
  Nurbs c = circle(1);
  c.weights[3] = 0;
  EXPECT_THROW(check(c), Error);
  c = circle(1);
  c.knots.pop_back();
  EXPECT_THROW(check(c), Error);
  c = circle(1);
  c.knots[4] = 0.1;  // decreasing
  EXPECT_THROW(check(c), Error);
  c = interpolate_cubic(wobbly_loop(10, 1), true);
  c.control_points.back().x() += 1;  // wrap broken
  EXPECT_THROW(check(c), Error);
}

}  // namespace
}  // namespace deflash::pathfit
