#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>

#include <Eigen/Eigenvalues>

#include "deflash/core/error.hpp"
#include "deflash/core/format.hpp"
#include "deflash/geometry/geometry.hpp"
#include "deflash/geometry/parallel.hpp"
#include "internal.hpp"

namespace deflash::registration::detail {
Spread principal_spread(const std::vector<Point3f>& points) {
  Spread spread;
  if (points.size() < 2) return spread;
  const Eigen::Vector3d origin = geometry::to_eigen(points[0]);
  struct Moments {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    Eigen::Matrix3d sum_sq = Eigen::Matrix3d::Zero();
  };
  const Moments m = geometry::parallel_reduce<Moments>(
      points.size(), Moments{},
      [&](std::size_t begin, std::size_t end) {
        Moments part;
        for (std::size_t i = begin; i < end; ++i) {
          const Eigen::Vector3d d = geometry::to_eigen(points[i]) - origin;
          part.sum += d;
          part.sum_sq += d * d.transpose();
        }
        return part;
      },
      [](Moments& total, const Moments& part) {
        total.sum += part.sum;
        total.sum_sq += part.sum_sq;
      });
  const double count = double(points.size());
  const Eigen::Vector3d mean = m.sum / count;
  const Eigen::Matrix3d covariance = m.sum_sq / count - mean * mean.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(covariance, Eigen::EigenvaluesOnly);
  const Eigen::Vector3d l = solver.eigenvalues().cwiseMax(0.0);
  spread.smallest_mm = std::sqrt(l(0));
  spread.middle_mm = std::sqrt(l(1));
  spread.largest_mm = std::sqrt(l(2));
  return spread;
}

void require_three_dimensional(const Spread& spread, const std::string& what) {
  // Relative limits: a 1e-3 thickness ratio is far below any casting and far above float noise.
  require(spread.largest_mm > 1e-3, what + " has no extent (all points within " + format_mm(spread.largest_mm, 6) +
                                        " of their centroid): nothing to register");
  require(spread.middle_mm > 1e-2 * spread.largest_mm,
          what + " is degenerate: its points lie on a line (spread " + format_mm(spread.middle_mm) + " across, " +
              format_mm(spread.largest_mm) + " along), so its rotation about that line cannot be determined");
  require(spread.smallest_mm > 1e-3 * spread.largest_mm,
          what + " is degenerate: its points lie in a plane (thickness spread " + format_mm(spread.smallest_mm, 4) +
              " against " + format_mm(spread.largest_mm) + " along it), so its pose cannot be determined");
}

double median_spacing(const geometry::KdTree& tree, std::size_t samples) {
  const auto& points = tree.points();
  if (points.size() < 2) return 0;
  const std::size_t stride = std::max<std::size_t>(1, points.size() / std::max<std::size_t>(1, samples));
  std::vector<float> d;
  geometry::Neighbour found[2];
  for (std::size_t i = 0; i < points.size(); i += stride) {
    const std::size_t k = tree.k_nearest(points[i], 2, found);
    if (k == 2) d.push_back(std::sqrt(found[1].squared_distance_mm2));
  }
  if (d.empty()) return 0;
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  return d[d.size() / 2];
}

std::string format_mm(double value_mm, int decimals) { return format_fixed(value_mm, decimals) + " mm"; }

}  // namespace deflash::registration::detail
