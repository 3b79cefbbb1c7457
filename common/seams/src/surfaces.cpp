#include "deflash/seams/surfaces.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include <Eigen/Eigenvalues>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "deflash/core/error.hpp"
#include "numbers.hpp"
#include "deflash/geometry/geometry.hpp"
#include "deflash/geometry/parallel.hpp"

namespace deflash::seams {
namespace {

using detail::format;

using geometry::to_eigen;
using Vec3 = Eigen::Vector3d;

// A run of up to this many missing cells between footprint cells (lost profiles across a feature) belongs
// to the footprint, so a region does not leak through it to the other side of the feature.
constexpr int kMaxGapCells = 3;

// 4-connected pieces of the cells outside every footprint (missing cells included), as lists of points.
std::vector<std::vector<std::uint32_t>> free_pieces(const PointCloud& scan, const std::vector<int>& footprint) {
  const std::size_t width = scan.grid.width, height = scan.grid.height;
  const std::vector<std::int32_t> point_at = point_index_by_cell(scan);
  cv::Mat covered = cv::Mat::zeros(int(height), int(width), CV_8UC1);
  for (std::size_t i = 0; i < scan.size(); ++i)
    if (footprint[i] != 0) covered.data[scan.grid.cell[i]] = 255;
  cv::Mat across_rows, across_columns;
  cv::morphologyEx(covered, across_rows, cv::MORPH_CLOSE, cv::Mat::ones(2 * kMaxGapCells + 1, 1, CV_8UC1));
  cv::morphologyEx(covered, across_columns, cv::MORPH_CLOSE, cv::Mat::ones(1, 2 * kMaxGapCells + 1, CV_8UC1));
  std::vector<char> open(point_at.size(), 1);
  for (std::size_t cell = 0; cell < open.size(); ++cell)
    open[cell] = !(covered.data[cell] || (point_at[cell] < 0 && (across_rows.data[cell] || across_columns.data[cell])));
  std::vector<std::vector<std::uint32_t>> pieces;
  std::vector<std::size_t> stack;
  for (std::size_t seed = 0; seed < open.size(); ++seed) {
    if (!open[seed]) continue;
    std::vector<std::uint32_t> piece;
    open[seed] = 0;
    stack.push_back(seed);
    while (!stack.empty()) {
      const std::size_t cell = stack.back();
      stack.pop_back();
      if (point_at[cell] >= 0) piece.push_back(std::uint32_t(point_at[cell]));
      const std::size_t row = scan.grid.row_of(cell), column = scan.grid.column_of(cell);
      const std::size_t next[4] = {column > 0 ? cell - 1 : cell, column + 1 < width ? cell + 1 : cell,
                                   row > 0 ? cell - width : cell, row + 1 < height ? cell + width : cell};
      for (std::size_t n : next)
        if (open[n]) {
          open[n] = 0;
          stack.push_back(n);
        }
    }
    std::sort(piece.begin(), piece.end());
    if (!piece.empty()) pieces.push_back(std::move(piece));
  }
  return pieces;
}

int control_count(const RegionOptions& options, int fixed, int degree, double extent_mm) {
  if (fixed > 0) return fixed;
  const int wanted = int(std::lround(extent_mm / options.control_spacing_mm)) + degree;
  return std::clamp(wanted, std::max(4, degree + 1), 40);
}

}  // namespace

void validate(const RegionOptions& o) {
  require(o.min_points >= 50, "regions: min_points must be >= 50, got " + std::to_string(o.min_points));
  require(o.degree_u >= 1 && o.degree_u <= 5 && o.degree_v >= 1 && o.degree_v <= 5,
          "regions: surface degrees must be 1..5, got " + std::to_string(o.degree_u) + " x " + std::to_string(o.degree_v));
  require(std::isfinite(o.control_spacing_mm) && o.control_spacing_mm > 0,
          "regions: control_spacing_mm must be > 0 mm, got " + format("%g", o.control_spacing_mm));
  require(o.control_points_u >= 0 && o.control_points_v >= 0 && o.control_points_u <= 200 && o.control_points_v <= 200,
          "regions: control point counts must be 0 (auto) .. 200");
  require((o.control_points_u == 0 || o.control_points_u > o.degree_u) &&
              (o.control_points_v == 0 || o.control_points_v > o.degree_v),
          "regions: a fixed control point count must exceed the degree");
  require(std::isfinite(o.smoothing) && o.smoothing >= 0, "regions: smoothing must be >= 0, got " + format("%g", o.smoothing));
  require(std::isfinite(o.extension_mm) && o.extension_mm >= 0,
          "regions: extension_mm must be >= 0 mm, got " + format("%g", o.extension_mm));
  require(o.max_fit_points >= 100, "regions: max_fit_points must be >= 100");
}

Eigen::Vector2d Region::parameters_of(const Eigen::Vector3d& p_scan) const {
  const Vec3 d = p_scan - origin_scan;
  return {(d.dot(u_axis_scan) - u_min_mm) / (u_max_mm - u_min_mm), (d.dot(v_axis_scan) - v_min_mm) / (v_max_mm - v_min_mm)};
}

RegionResult fit_regions(const PointCloud& scan, const std::vector<int>& footprint, const RegionOptions& options) {
  validate(options);
  require(scan.organized(), "regions: the scan must be a profile grid (an organized cloud)");
  require(footprint.size() == scan.size(), "regions: " + std::to_string(scan.size()) + " scan points but " +
                                               std::to_string(footprint.size()) + " footprint labels");
  RegionResult result;
  for (std::vector<std::uint32_t>& piece : free_pieces(scan, footprint)) {
    if (piece.size() < options.min_points) {
      ++result.small_regions;
      continue;
    }
    Region region;
    region.id = int(result.regions.size()) + 1;
    // Principal plane of the region.
    Vec3 mean = Vec3::Zero();
    for (std::uint32_t i : piece) mean += to_eigen(scan.points[i]);
    mean /= double(piece.size());
    Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
    for (std::uint32_t i : piece) {
      const Vec3 d = to_eigen(scan.points[i]) - mean;
      covariance += d * d.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(covariance);
    region.origin_scan = mean;
    // The plane's normal: the points' least principal direction, unless a long, narrow region curved across
    // makes that lie in the surface; the scanner's view (+z) then, the direction a profile grid is a height
    // field along. The normal faces the scanner, and S_u x S_v with it.
    Vec3 normal = solver.eigenvectors().col(0);
    if (std::abs(normal.z()) < 0.5) normal = Vec3::UnitZ();
    if (normal.z() < 0) normal = -normal;
    Vec3 u_axis = solver.eigenvectors().col(2) - solver.eigenvectors().col(2).dot(normal) * normal;
    if (u_axis.norm() < 1e-6) u_axis = solver.eigenvectors().col(1) - solver.eigenvectors().col(1).dot(normal) * normal;
    region.u_axis_scan = u_axis.normalized();
    region.v_axis_scan = normal.cross(region.u_axis_scan);
    double u0 = std::numeric_limits<double>::infinity(), u1 = -u0, v0 = u0, v1 = -u0;
    for (std::uint32_t i : piece) {
      const Vec3 d = to_eigen(scan.points[i]) - mean;
      const double u = d.dot(region.u_axis_scan), v = d.dot(region.v_axis_scan);
      u0 = std::min(u0, u), u1 = std::max(u1, u), v0 = std::min(v0, v), v1 = std::max(v1, v);
    }
    region.u_min_mm = u0 - options.extension_mm, region.u_max_mm = u1 + options.extension_mm;
    region.v_min_mm = v0 - options.extension_mm, region.v_max_mm = v1 + options.extension_mm;

    const std::size_t stride = (piece.size() + options.max_fit_points - 1) / options.max_fit_points;
    std::vector<Vec3> fit_points;
    std::vector<Eigen::Vector2d> fit_uv;
    for (std::size_t k = 0; k < piece.size(); k += stride) {
      const Vec3 p = to_eigen(scan.points[piece[k]]);
      fit_points.push_back(p);
      fit_uv.push_back(region.parameters_of(p));
    }
    pathfit::SurfaceFitOptions fit;
    fit.degree_u = options.degree_u, fit.degree_v = options.degree_v;
    fit.control_points_u = control_count(options, options.control_points_u, options.degree_u, u1 - u0 + 2 * options.extension_mm);
    fit.control_points_v = control_count(options, options.control_points_v, options.degree_v, v1 - v0 + 2 * options.extension_mm);
    fit.smoothing = options.smoothing;
    require(fit_points.size() >= std::size_t(fit.control_points_u * fit.control_points_v),
            "regions: region " + std::to_string(region.id) + " has " + std::to_string(fit_points.size()) +
                " points for " + std::to_string(fit.control_points_u * fit.control_points_v) +
                " control points: lower the control point counts");
    region.surface = pathfit::fit_surface(fit_points, fit_uv, fit).surface;
    region.fitted_points = fit_points.size();
    // RMSD over every point of the region, not only the fitted subset.
    struct Sums {
      double squared = 0, max = 0;
    };
    const Sums sums = geometry::parallel_reduce<Sums>(
        piece.size(), Sums{},
        [&](std::size_t begin, std::size_t end) {
          Sums s;
          for (std::size_t k = begin; k < end; ++k) {
            const Vec3 p = to_eigen(scan.points[piece[k]]);
            const Eigen::Vector2d uv = region.parameters_of(p);
            const double e = (region.surface.evaluate(uv.x(), uv.y()) - p).norm();
            s.squared += e * e;
            s.max = std::max(s.max, e);
          }
          return s;
        },
        [](Sums& total, const Sums& part) {
          total.squared += part.squared;
          total.max = std::max(total.max, part.max);
        });
    region.rmsd_mm = std::sqrt(sums.squared / double(piece.size()));
    region.max_error_mm = sums.max;
    region.points = std::move(piece);
    result.regions.push_back(std::move(region));
  }
  return result;
}

int closest_surface_point(const std::vector<Region>& regions, const Eigen::Vector3d& p_scan, const Eigen::Vector3d& up,
                          Eigen::Vector3d& point_scan, Eigen::Vector3d& normal_scan) {
  int best = -1;
  double best_distance = std::numeric_limits<double>::infinity();
  for (std::size_t r = 0; r < regions.size(); ++r) {
    const Region& region = regions[r];
    const Eigen::Vector2d start = region.parameters_of(p_scan).cwiseMax(0.0).cwiseMin(1.0);
    const Eigen::Vector2d uv = pathfit::closest_parameters(region.surface, p_scan, start);
    const Vec3 s = region.surface.evaluate(uv.x(), uv.y());
    const double distance = (s - p_scan).norm();
    if (distance < best_distance) {
      best_distance = distance;
      best = int(r);
      point_scan = s;
      normal_scan = region.surface.normal(uv.x(), uv.y());
      if (normal_scan.dot(up) < 0) normal_scan = -normal_scan;
    }
  }
  return best;
}

}  // namespace deflash::seams
