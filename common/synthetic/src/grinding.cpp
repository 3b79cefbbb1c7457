#include "deflash/synthetic/grinding.hpp"

#include <algorithm>
#include <cmath>
#include <random>

#include "deflash/core/error.hpp"
#include "deflash/geometry/geometry.hpp"
#include "deflash/geometry/parallel.hpp"
#include "deflash/pathfit/path_track.hpp"

namespace deflash::synthetic {
namespace {

bool in_span(double s, double from, double to) {
  // A span may wrap around s = 0 on a closed path (from > to).
  if (from <= to) return s >= from && s < to;
  return s >= from || s < to;
}

// Depth of the wheel's circle below the nominal surface at distance ds along the path from its lowest point.
double gouge_depth_mm(const Gouge& gouge, double wheel_radius_mm, double ds) {
  const double r = wheel_radius_mm;
  if (std::abs(ds) >= r) return 0;
  return std::max(0.0, gouge.depth_mm - (r - std::sqrt(r * r - ds * ds)));
}

void validate(const GrindOptions& o) {
  require(o.tool.wheel_radius_mm > 0, "grind: tool.wheel_radius_mm must be > 0 mm");
  require(o.tool.depth_per_pass_mm > 0, "grind: tool.depth_per_pass_mm must be > 0 mm");
  require(o.tool.passes_run >= -1, "grind: tool.passes_run must be >= 0 (or -1: all)");
  require(o.tool.reach_mm > 0, "grind: tool.reach_mm must be > 0 mm");
  require(o.noise_sigma_mm >= 0, "grind: noise_sigma_mm must be >= 0 mm");
  require(o.flash_threshold_mm > 0, "grind: flash_threshold_mm must be > 0 mm");
  for (const auto& span : o.under_ground)
    require(span.residual_mm >= 0 && span.s_from_mm >= 0 && span.s_to_mm >= 0,
            "grind: an under-ground span needs s_from_mm, s_to_mm and residual_mm >= 0");
  if (o.gouge) require(o.gouge->depth_mm >= 0 && o.gouge->half_width_mm > 0, "grind: gouge depth >= 0 and half width > 0 mm");
}

}  // namespace

double grind_level_mm(const GrindOptions& options, double flash_top_mm, double s_mm, double path_length_mm) {
  const int passes = options.tool.passes_run;
  double level = passes < 0 ? 0.0 : std::max(0.0, flash_top_mm - passes * options.tool.depth_per_pass_mm);
  for (const auto& span : options.under_ground)
    if (in_span(std::fmod(s_mm, path_length_mm), span.s_from_mm, span.s_to_mm)) level = std::max(level, span.residual_mm);
  return level;
}

GrindResult grind(const PointCloud& scan, const geometry::Surface& reference_surface,
                  const Eigen::Matrix4d& T_reference_to_scan, const pathfit::Nurbs& path_scan,
                  const GrindOptions& options) {
  validate(options);
  require(!scan.points.empty(), "grind: the scan is empty");
  const pathfit::PathTrack track(path_scan);
  const geometry::Transform T_scan_to_reference = geometry::inverse_rigid(T_reference_to_scan);
  const Eigen::Matrix3d R = T_reference_to_scan.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = T_reference_to_scan.topRightCorner<3, 1>();
  const std::size_t n = scan.points.size();

  // Where each point is along the path, and (in the band) its foot and normal on the nominal surface.
  std::vector<float> s(n, -1.0f);
  std::vector<float> lateral(n, 0.0f);
  std::vector<geometry::SurfacePoint> foot(n);
  geometry::parallel_for(n, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      const pathfit::TrackPoint where = track.locate(geometry::to_eigen(scan.points[i]));
      if (where.distance_mm > options.tool.reach_mm) continue;
      s[i] = float(where.s_mm);
      lateral[i] = float(where.distance_mm);
      geometry::SurfacePoint hit = reference_surface.closest(geometry::apply(T_scan_to_reference, scan.points[i]));
      hit.point = R * hit.point + t;
      hit.normal = R * hit.normal;
      foot[i] = hit;
    }
  });

  GrindResult out;
  for (std::size_t i = 0; i < n; ++i)
    if (s[i] >= 0) out.flash_top_mm = std::max(out.flash_top_mm, foot[i].signed_distance_mm);
  out.passes_needed = int(std::ceil(out.flash_top_mm / options.tool.depth_per_pass_mm));

  const geometry::Transform T_post = options.T_scan_to_post;
  out.T_reference_to_post = T_post * T_reference_to_scan;
  out.scan.frame_id = "scan";
  out.scan.points.resize(n);
  out.residual_mm.assign(n, 0.0f);
  out.gouge_mm.assign(n, 0.0f);
  out.s_mm = s;
  std::mt19937_64 rng(options.seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  const double length = track.length_mm();
  const auto touched = [&](double s_point) {
    if (options.only_spans.empty()) return true;
    for (const auto& [from, to] : options.only_spans)
      if (in_span(s_point, from, to)) return true;
    return false;
  };
  for (std::size_t i = 0; i < n; ++i) {
    if (s[i] >= 0 && !touched(s[i])) {
      // In the band but outside the spans ground: as it was. Its truth is its distance to the nominal
      // surface (noise included: the earlier grind's exact truth is not known here).
      out.scan.points[i] = geometry::apply(T_post, scan.points[i]);
      const double d = foot[i].signed_distance_mm;
      if (d > options.flash_threshold_mm) out.residual_mm[i] = float(d);
      if (d < -options.flash_threshold_mm) out.gouge_mm[i] = float(-d);
      continue;
    }
    if (s[i] < 0) {
      // Outside the wheel's reach: the point as it was scanned (truth 0: only the band is judged).
      out.scan.points[i] = geometry::apply(T_post, scan.points[i]);
      continue;
    }
    const geometry::SurfacePoint& f = foot[i];
    const double d = f.signed_distance_mm;
    double height = d > options.flash_threshold_mm ? std::min(d, grind_level_mm(options, out.flash_top_mm, s[i], length)) : 0.0;
    if (options.gouge && lateral[i] <= options.gouge->half_width_mm) {
      double ds = std::abs(double(s[i]) - options.gouge->s_mm);
      if (track.closed()) ds = std::min(ds, length - ds);
      const double depth = gouge_depth_mm(*options.gouge, options.tool.wheel_radius_mm, ds);
      if (depth > 0) height = std::min(height, -depth);
    }
    out.residual_mm[i] = float(std::max(0.0, height));
    out.gouge_mm[i] = float(std::max(0.0, -height));
    Eigen::Vector3d p = f.point + height * f.normal;
    if (options.noise_sigma_mm > 0)
      p += options.noise_sigma_mm * Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    out.scan.points[i] = geometry::apply(T_post, geometry::to_point(p));
  }
  return out;
}

}  // namespace deflash::synthetic
