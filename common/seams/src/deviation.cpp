#include "deflash/seams/deviation.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "deflash/core/error.hpp"
#include "deflash/core/median.hpp"
#include "numbers.hpp"
#include "deflash/geometry/parallel.hpp"
#include "deflash/registration/registration.hpp"

namespace deflash::seams {
namespace {

using detail::format;

using geometry::to_eigen;
using geometry::to_point;

}  // namespace

struct ColumnIndex {
  double cell_mm = 0;
  double x0 = 0, y0 = 0;
  std::int64_t columns_x = 0, columns_y = 0;
  std::vector<std::uint32_t> first;   // per column, into `points`; one more entry at the end
  std::vector<std::uint32_t> points;  // template point indices, column by column

  ColumnIndex(const std::vector<Point3f>& cloud, double cell) {
    double min_x = cloud[0].x, min_y = cloud[0].y, max_x = min_x, max_y = min_y;
    for (const Point3f& p : cloud)
      min_x = std::min(min_x, double(p.x)), max_x = std::max(max_x, double(p.x)), min_y = std::min(min_y, double(p.y)),
      max_y = std::max(max_y, double(p.y));
    x0 = min_x, y0 = min_y;
    // About as many columns as points at most (a sparse or far-flung template gets wider columns).
    const double area = std::max(max_x - min_x, cell) * std::max(max_y - min_y, cell);
    cell_mm = std::max(cell, std::sqrt(area / double(cloud.size())));
    columns_x = std::int64_t((max_x - min_x) / cell_mm) + 1;
    columns_y = std::int64_t((max_y - min_y) / cell_mm) + 1;
    first.assign(std::size_t(columns_x * columns_y) + 1, 0);
    std::vector<std::size_t> column_of(cloud.size());
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      column_of[i] = column(cloud[i].x, cloud[i].y);
      ++first[column_of[i] + 1];
    }
    for (std::size_t c = 1; c < first.size(); ++c) first[c] += first[c - 1];
    points.resize(cloud.size());
    std::vector<std::uint32_t> next(first.begin(), first.end() - 1);  // uint32: KdTree limits the points to 2^32 - 1
    for (std::size_t i = 0; i < cloud.size(); ++i) points[next[column_of[i]]++] = std::uint32_t(i);
  }

  std::size_t column(double x, double y) const {
    const std::int64_t cx = std::clamp<std::int64_t>(std::int64_t((x - x0) / cell_mm), 0, columns_x - 1);
    const std::int64_t cy = std::clamp<std::int64_t>(std::int64_t((y - y0) / cell_mm), 0, columns_y - 1);
    return std::size_t(cy * columns_x + cx);
  }

  // The nearest template point, exact: a candidate within cell_mm of q is nearer than anything outside
  // the 3 x 3 columns; otherwise the KD-tree decides.
  geometry::Neighbour nearest(const Point3f& q, const geometry::KdTree& tree) const {
    const auto cx = std::int64_t(std::floor((double(q.x) - x0) / cell_mm)), cy = std::int64_t(std::floor((double(q.y) - y0) / cell_mm));
    geometry::Neighbour best{0, std::numeric_limits<float>::infinity()};
    const std::vector<Point3f>& cloud = tree.points();
    for (std::int64_t y = std::max<std::int64_t>(0, cy - 1); y <= std::min(columns_y - 1, cy + 1); ++y)
      for (std::int64_t x = std::max<std::int64_t>(0, cx - 1); x <= std::min(columns_x - 1, cx + 1); ++x) {
        const auto column = std::size_t(y * columns_x + x);
        for (std::uint32_t k = first[column]; k < first[column + 1]; ++k) {
          const Point3f& p = cloud[points[k]];
          const float dx = p.x - q.x, dy = p.y - q.y, dz = p.z - q.z;
          const float d2 = dx * dx + dy * dy + dz * dz;
          if (d2 < best.squared_distance_mm2) best = {points[k], d2};
        }
      }
    if (best.squared_distance_mm2 <= float(cell_mm * cell_mm)) return best;
    return tree.nearest(q);
  }
};

PreparedTemplate prepare_template(const std::vector<Point3f>& template_points, const TemplateOptions& options) {
  require(options.neighbours >= 3 && options.neighbours <= 200,
          "template: neighbours must be 3..200 points, got " + std::to_string(options.neighbours));
  require(template_points.size() >= 100, "template: needs at least 100 points, has " +
                                             std::to_string(template_points.size()));
  auto tree = std::make_shared<geometry::KdTree>(template_points);
  const std::vector<Point3f>& points = tree->points();
  auto centroids = std::make_shared<std::vector<Point3f>>(points.size());
  auto normals = std::make_shared<std::vector<Point3f>>(points.size());
  std::vector<double> spacing(points.size()), coarse_spacing(points.size());
  const std::size_t k = std::min(options.neighbours, points.size());
  geometry::parallel_for(points.size(), [&](std::size_t begin, std::size_t end) {
    std::vector<geometry::Neighbour> found(k);
    std::vector<std::uint32_t> indices(k);
    for (std::size_t i = begin; i < end; ++i) {
      const std::size_t n = tree->k_nearest(points[i], k, found.data());
      for (std::size_t j = 0; j < n; ++j) indices[j] = found[j].index;
      const geometry::Plane plane = geometry::fit_plane(points, indices.data(), n);
      // The scanner looks down -z: the side of the surface it saw faces +z.
      const Eigen::Vector3d normal = plane.normal.z() < 0 ? Eigen::Vector3d(-plane.normal) : plane.normal;
      (*centroids)[i] = to_point(plane.point);
      (*normals)[i] = to_point(normal);
      spacing[i] = n > 1 ? std::sqrt(double(found[1].squared_distance_mm2)) : 0;
      // The 4th neighbour's distance: about the coarser of the two pitches of a profile grid.
      coarse_spacing[i] = std::sqrt(double(found[std::min<std::size_t>(4, n - 1)].squared_distance_mm2));
    }
  });
  PreparedTemplate prepared;
  prepared.spacing_mm = median_of(std::move(spacing));
  prepared.coarse_spacing_mm = median_of(std::move(coarse_spacing));
  require(prepared.spacing_mm > 0, "template: its points coincide (median spacing 0 mm)");
  // Columns of two spacings: a handful of candidates each, and most queries end inside them.
  prepared.columns = std::make_shared<ColumnIndex>(points, 2 * prepared.spacing_mm);
  prepared.tree = std::move(tree);
  prepared.centroids = std::move(centroids);
  prepared.normals = std::move(normals);
  prepared.neighbours = k;
  return prepared;
}

void validate(const AlignmentOptions& options) {
  require(!options.level_distances_mm.empty(), "alignment: needs at least one ICP level distance (mm)");
  for (double d : options.level_distances_mm)
    require(std::isfinite(d) && d > 0, "alignment: ICP level distances must be > 0 mm, got " + format("%g", d));
  require(options.sample_points >= 100, "alignment: needs at least 100 sample points");
  require(options.max_iterations >= 1, "alignment: max_iterations must be >= 1");
  require(options.min_fitness > 0 && options.min_fitness <= 1, "alignment: min_fitness must be in (0, 1]");
}

void validate(const DeviationOptions& options) {
  require(std::isfinite(options.max_lateral_spacings) && options.max_lateral_spacings > 0,
          "deviation: max_lateral_spacings must be > 0");
  require(options.min_covered_fraction >= 0 && options.min_covered_fraction <= 1,
          "deviation: min_covered_fraction must be in [0, 1]");
}

Alignment align_to_template(const PreparedTemplate& prepared, const std::vector<Point3f>& scan_points_scan,
                            const AlignmentOptions& options) {
  Alignment alignment;
  if (!options.enabled) return alignment;
  validate(options);
  require(scan_points_scan.size() >= 100, "alignment: the scan has only " + std::to_string(scan_points_scan.size()) +
                                              " points, ICP needs at least 100");
  // An even subset: every stride-th point of the (row-major) scan covers the whole part.
  const std::size_t stride = std::max<std::size_t>(1, scan_points_scan.size() / options.sample_points);
  std::vector<Point3f> sample;
  sample.reserve(scan_points_scan.size() / stride + 1);
  for (std::size_t i = 0; i < scan_points_scan.size(); i += stride) sample.push_back(scan_points_scan[i]);

  registration::IcpOptions icp;
  icp.method = registration::IcpMethod::PointToPlane;
  icp.kernel = registration::RobustKernel::Tukey;  // raised features are outliers to the template
  icp.max_iterations = options.max_iterations;
  Transform T = Transform::Identity();
  registration::IcpResult result;
  for (double distance : options.level_distances_mm) {
    icp.max_correspondence_distance_mm = distance;
    result = registration::icp(sample, *prepared.tree, *prepared.normals, T, icp);
    T = result.T_source_to_target;
    alignment.iterations += result.iterations;
  }
  alignment.T_scan_to_template = T;
  alignment.fitness = result.fitness;
  alignment.inlier_rmse_mm = result.inlier_rmse_mm;
  alignment.registered = true;
  require(result.fitness >= options.min_fitness,
          "the template does not fit this scan: after ICP only " + format("%.0f", 100 * result.fitness) +
              " % of the scan lies within " + format("%g", options.level_distances_mm.back()) +
              " mm of the template (at least " + format("%.0f", 100 * options.min_fitness) +
              " % needed). Is it the template of another part, or were the parts placed more than " +
              format("%g", options.level_distances_mm.front()) + " mm apart?");
  return alignment;
}

DeviationResult deviation_from_template(const PreparedTemplate& prepared, const std::vector<Point3f>& scan_points_scan,
                                        const Transform& T_scan_to_template, const DeviationOptions& options) {
  validate(options);
  require(!scan_points_scan.empty(), "deviation: the scan is empty");
  const std::vector<Point3f>& centroids = *prepared.centroids;
  const std::vector<Point3f>& normals = *prepared.normals;
  const Eigen::Matrix3f R = T_scan_to_template.topLeftCorner<3, 3>().cast<float>();
  const Eigen::Vector3f t = T_scan_to_template.topRightCorner<3, 1>().cast<float>();
  const Eigen::Matrix3f R_template_to_scan = R.transpose();
  const float max_lateral_mm = float(options.max_lateral_spacings * prepared.coarse_spacing_mm);
  const float nan = std::numeric_limits<float>::quiet_NaN();

  DeviationResult result;
  result.deviation_mm.resize(scan_points_scan.size());
  result.normals_scan.resize(scan_points_scan.size());
  geometry::parallel_for(scan_points_scan.size(), [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      const Eigen::Vector3f q = R * geometry::to_eigenf(scan_points_scan[i]) + t;
      const geometry::Neighbour nearest = prepared.columns->nearest(to_point(q), *prepared.tree);
      const Eigen::Vector3f p = geometry::to_eigenf(prepared.tree->points()[nearest.index]);
      const Eigen::Vector3f n = geometry::to_eigenf(normals[nearest.index]);
      const Eigen::Vector3f offset = q - p;
      const float along = offset.dot(n);
      const float lateral = (offset - along * n).norm();
      result.normals_scan[i] = to_point(Eigen::Vector3f(R_template_to_scan * n));
      result.deviation_mm[i] =
          lateral <= max_lateral_mm ? (q - geometry::to_eigenf(centroids[nearest.index])).dot(n) : nan;
    }
  });
  std::vector<double> covered;
  covered.reserve(scan_points_scan.size());
  for (float e : result.deviation_mm)
    if (!std::isnan(e)) covered.push_back(e);
  result.covered = covered.size();
  const double fraction = double(result.covered) / double(scan_points_scan.size());
  require(fraction >= options.min_covered_fraction,
          "the template does not cover this scan: only " + format("%.0f", 100 * fraction) +
              " % of the scan lies over it (at least " + format("%.0f", 100 * options.min_covered_fraction) +
              " % needed). Is it the template of another part or another view?");
  result.median_mm = median_of(covered);
  for (double& e : covered) e = std::abs(e - result.median_mm);
  result.noise_sigma_mm = 1.4826 * median_of(std::move(covered));
  return result;
}

DeviationResult moved_deviation(const DeviationResult& deviation, const std::vector<Point3f>& points_from,
                                const std::vector<Point3f>& points_to) {
  require(points_from.size() == deviation.deviation_mm.size() && points_to.size() == points_from.size(),
          "deviation: " + std::to_string(deviation.deviation_mm.size()) + " deviations for " +
              std::to_string(points_from.size()) + " and " + std::to_string(points_to.size()) + " points");
  DeviationResult moved = deviation;
  for (std::size_t i = 0; i < points_to.size(); ++i)
    moved.deviation_mm[i] += (geometry::to_eigenf(points_to[i]) - geometry::to_eigenf(points_from[i])).dot(
        geometry::to_eigenf(deviation.normals_scan[i]));
  return moved;
}

}  // namespace deflash::seams
