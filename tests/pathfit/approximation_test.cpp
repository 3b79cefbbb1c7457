// Least-squares curve approximation against a known smooth space curve: deviation, convergence with the
// number of control points, end-point interpolation, knot placement, errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "deflash/core/error.hpp"
#include "deflash/pathfit/nurbs.hpp"

namespace deflash::pathfit {
namespace {

// A conical helix (mm), densely and unevenly sampled.
Eigen::Vector3d helix(double s) { return {(30 + 5 * s) * std::cos(s), (20 + 5 * s) * std::sin(s), 8 * s}; }

std::vector<Eigen::Vector3d> helix_samples(std::size_t n) {
  std::vector<Eigen::Vector3d> q;
  for (std::size_t i = 0; i < n; ++i) {
    const double x = static_cast<double>(i) / static_cast<double>(n - 1);
    q.push_back(helix(2 * M_PI * (x + 0.05 * std::sin(2 * M_PI * x))));  // uneven spacing
  }
  return q;
}

double distance_to_polyline(const Eigen::Vector3d& p, const std::vector<Eigen::Vector3d>& line) {
  double best = 1e300;
  for (std::size_t i = 0; i + 1 < line.size(); ++i) {
    const Eigen::Vector3d d = line[i + 1] - line[i];
    const double s = std::clamp((p - line[i]).dot(d) / d.squaredNorm(), 0.0, 1.0);
    best = std::min(best, (line[i] + s * d - p).squaredNorm());
  }
  return std::sqrt(best);
}

// Largest distance from the true curve to the approximation and back (both as fine polylines, whose chord
// error is ~1e-5 mm here).
double hausdorff_to_truth(const Nurbs& c) {
  std::vector<Eigen::Vector3d> truth, fitted;
  for (int i = 0; i <= 3000; ++i) truth.push_back(helix(2 * M_PI * i / 3000.0));
  for (int i = 0; i <= 3000; ++i) fitted.push_back(c.evaluate(i / 3000.0));
  double worst = 0;
  for (const auto& p : truth) worst = std::max(worst, distance_to_polyline(p, fitted));
  for (const auto& p : fitted) worst = std::max(worst, distance_to_polyline(p, truth));
  return worst;
}

TEST(Approximation, DeviationSmallAndDecreasingWithControlCount) {
  const auto q = helix_samples(500);
  double previous = 1e300;
  for (const std::size_t count : {8u, 12u, 20u, 40u}) {
    std::vector<double> t;
    const Nurbs c = approximate(q, count, 3, &t);
    check(c);
    ASSERT_EQ(c.control_points.size(), count);
    ASSERT_EQ(t.size(), q.size());
    EXPECT_FALSE(c.closed);
    EXPECT_EQ(t.front(), 0.0);
    EXPECT_EQ(t.back(), 1.0);
    for (const double w : c.weights) EXPECT_EQ(w, 1.0);
    // End points are interpolated exactly (they are the first and last control points).
    EXPECT_LT((c.evaluate(0.0) - q.front()).norm(), 1e-12);
    EXPECT_LT((c.evaluate(1.0) - q.back()).norm(), 1e-12);
    double max_dev = 0;
    for (std::size_t k = 0; k < q.size(); ++k) max_dev = std::max(max_dev, (c.evaluate(t[k]) - q[k]).norm());
    EXPECT_LT(max_dev, previous) << count;
    previous = max_dev;
    if (count == 40) {
      EXPECT_LT(max_dev, 0.01);
      EXPECT_LT(hausdorff_to_truth(c), 0.01);
    }
  }
}

TEST(Approximation, EveryKnotSpanHoldsData) {
  const auto q = helix_samples(57);
  std::vector<double> t;
  const Nurbs c = approximate(q, 30, 3, &t);
  for (std::size_t i = 3; i < 30; ++i) {
    ASSERT_LT(c.knots[i], c.knots[i + 1]) << i;
    const bool has = std::any_of(t.begin(), t.end(), [&](double x) { return x >= c.knots[i] && x < c.knots[i + 1]; });
    EXPECT_TRUE(has) << "span " << i;
  }
}

TEST(Approximation, AsManyControlPointsAsPointsInterpolates) {
  const auto q = helix_samples(40);
  for (const int degree : {1, 2, 3, 5}) {
    std::vector<double> t;
    const Nurbs c = approximate(q, q.size(), degree, &t);
    check(c);
    for (std::size_t k = 0; k < q.size(); ++k) EXPECT_LT((c.evaluate(t[k]) - q[k]).norm(), 1e-8) << degree << " " << k;
  }
}

TEST(Approximation, ReproducesASplineOfTheSameSpace) {
  // Points on a straight line are reproduced exactly by any count (lines lie in every spline space).
  std::vector<Eigen::Vector3d> q;
  for (int i = 0; i < 30; ++i) q.emplace_back(1 + 2.0 * i, -3.0 * i, 0.5 * i);
  std::vector<double> t;
  const Nurbs c = approximate(q, 6, 3, &t);
  for (std::size_t k = 0; k < q.size(); ++k) EXPECT_LT((c.evaluate(t[k]) - q[k]).norm(), 1e-9);
}

TEST(Approximation, MinimalCountIsASingleBezierSegment) {
  const auto q = helix_samples(50);
  const Nurbs c = approximate(q, 4, 3);
  check(c);
  EXPECT_EQ(c.knots, (std::vector<double>{0, 0, 0, 0, 1, 1, 1, 1}));
  const Nurbs line = approximate(q, 2, 1);
  EXPECT_EQ(line.control_points.front(), q.front());
  EXPECT_EQ(line.control_points.back(), q.back());
}

TEST(Approximation, Errors) {
  const auto q = helix_samples(20);
  EXPECT_THROW(approximate({q[0], q[1], q[2]}, 3, 3), Error);  // fewer points than degree + 1
  EXPECT_THROW(approximate(q, 3, 3), Error);                    // count < degree + 1
  EXPECT_THROW(approximate(q, 21, 3), Error);                   // count > points
  EXPECT_THROW(approximate(q, 8, 0), Error);
  EXPECT_THROW(approximate(q, 12, 10), Error);
  auto dup = q;
  dup[5] = dup[4];
  EXPECT_THROW(approximate(dup, 8, 3), Error);
  auto nan = q;
  nan[3].x() = std::nan("");
  EXPECT_THROW(approximate(nan, 8, 3), Error);
}

}  // namespace
}  // namespace deflash::pathfit
