#include "deflash/evaluation/casting_score.hpp"

#include <algorithm>
#include <cmath>

#include "deflash/core/error.hpp"
#include "deflash/geometry/geometry.hpp"
#include "deflash/geometry/kd_tree.hpp"
#include "deflash/geometry/parallel.hpp"

namespace deflash::evaluation {
namespace {

double distance_to_segment(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double t = std::clamp(ab.squaredNorm() > 0 ? (p - a).dot(ab) / ab.squaredNorm() : 0.0, 0.0, 1.0);
  return (a + t * ab - p).norm();
}

}  // namespace

std::vector<double> distances_to_closed_polyline(const std::vector<Eigen::Vector3d>& points,
                                                 const std::vector<Eigen::Vector3d>& polyline) {
  require(polyline.size() >= 3, "polyline distance: needs a closed polyline of at least 3 points");
  std::vector<Point3f> vertices;
  for (const auto& v : polyline) vertices.push_back(geometry::to_point(v));
  const geometry::KdTree tree(vertices);
  const std::size_t n = polyline.size();
  std::vector<double> out(points.size());
  geometry::parallel_for(points.size(), [&](std::size_t begin, std::size_t end) {
    std::vector<geometry::Neighbour> near(8);
    for (std::size_t i = begin; i < end; ++i) {
      // The closest segment has an end among the nearest vertices (the polyline is dense and smooth).
      const std::size_t found = tree.k_nearest(geometry::to_point(points[i]), 8, near.data());
      double best = INFINITY;
      for (std::size_t k = 0; k < found; ++k) {
        const std::size_t j = near[k].index;
        best = std::min(best, distance_to_segment(points[i], polyline[j], polyline[(j + 1) % n]));
        best = std::min(best, distance_to_segment(points[i], polyline[(j + n - 1) % n], polyline[j]));
      }
      out[i] = best;
    }
  });
  return out;
}

CastingScore score_casting(const synthetic::Casting& truth, const Eigen::Matrix4d& T_reference_to_scan,
                           const std::vector<std::uint32_t>& flash_indices,
                           const std::vector<float>& measured_height_mm_per_scan_point,
                           const std::vector<Eigen::Vector3d>& path_samples_scan, double tolerance_mm) {
  CastingScore score;
  score.rotation_error_deg = geometry::rotation_difference_deg(truth.T_reference_to_scan, T_reference_to_scan);
  score.translation_error_mm = geometry::translation_difference_mm(truth.T_reference_to_scan, T_reference_to_scan);

  const std::size_t n = truth.scan.size();
  require(measured_height_mm_per_scan_point.empty() || measured_height_mm_per_scan_point.size() == n,
          "score: one measured height per scan point needed (" + std::to_string(measured_height_mm_per_scan_point.size()) +
              " for " + std::to_string(n) + " points)");
  auto truly_flash = [&](std::size_t i) {
    return truth.is_flash[i] && !truth.is_outlier[i] && truth.true_height_mm[i] > tolerance_mm;
  };
  for (std::size_t i = 0; i < n; ++i) score.true_flash += truly_flash(i) ? 1 : 0;
  score.predicted_flash = flash_indices.size();
  double abs_sum = 0;
  std::size_t fin_predicted = 0;
  for (std::uint32_t i : flash_indices) {
    require(i < n, "score: flash index out of range");
    if (truly_flash(i)) ++score.true_positives;
    if (truth.is_flash[i] && !measured_height_mm_per_scan_point.empty()) {
      const double e = std::abs(double(measured_height_mm_per_scan_point[i]) - truth.true_height_mm[i]);
      abs_sum += e;
      score.height_max_abs_error_mm = std::max(score.height_max_abs_error_mm, e);
      ++fin_predicted;
    }
  }
  score.precision = score.predicted_flash ? double(score.true_positives) / double(score.predicted_flash) : 1.0;
  score.recall = score.true_flash ? double(score.true_positives) / double(score.true_flash) : 1.0;
  score.height_mean_abs_error_mm = fin_predicted ? abs_sum / double(fin_predicted) : 0.0;

  if (!path_samples_scan.empty()) {
    std::vector<Eigen::Vector3d> contour;
    for (const auto& p : truth.true_contour_scan) contour.push_back(geometry::to_eigen(p));
    const auto to_contour = distances_to_closed_polyline(path_samples_scan, contour);
    double sum = 0;
    for (double d : to_contour) {
      sum += d;
      score.path_max_distance_mm = std::max(score.path_max_distance_mm, d);
    }
    score.path_mean_distance_mm = sum / double(to_contour.size());
    const auto to_path = distances_to_closed_polyline(contour, path_samples_scan);
    score.contour_max_distance_to_path_mm = *std::max_element(to_path.begin(), to_path.end());
  }
  return score;
}

}  // namespace deflash::evaluation
