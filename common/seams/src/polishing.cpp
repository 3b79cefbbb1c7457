#include "deflash/seams/polishing.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "deflash/core/error.hpp"
#include "numbers.hpp"

namespace deflash::seams {
namespace {

using detail::format;

using Vec3 = Eigen::Vector3d;

struct SurfacePoint {
  Vec3 point, normal, tangent;
};

}  // namespace

void validate(const PolishingOptions& o) {
  auto positive = [](double value, const char* name, const char* unit) {
    require(std::isfinite(value) && value > 0,
            std::string("polishing: ") + name + " must be > 0 " + unit + ", got " + format("%g", value));
  };
  positive(o.max_depth_per_pass_mm, "max_depth_per_pass_mm", "mm");
  positive(o.waypoint_spacing_mm, "waypoint_spacing_mm", "mm");
  positive(o.contact_force_n, "contact_force_n", "N");
  positive(o.feed_mm_s, "feed_mm_s", "mm/s");
  positive(o.finish_contact_force_n, "finish_contact_force_n", "N");
  positive(o.finish_feed_mm_s, "finish_feed_mm_s", "mm/s");
  require(std::isfinite(o.run_out_mm) && o.run_out_mm >= 0, "polishing: run_out_mm must be >= 0 mm");
}

std::vector<PolishingPass> plan_polishing(const std::vector<Feature>& features, const std::vector<Region>& regions,
                                          const PolishingOptions& options) {
  validate(options);
  std::vector<PolishingPass> passes;
  for (const Feature& feature : features) {
    if (regions.empty() || !(feature.max_height_mm > 0)) continue;  // nothing to run on, nothing measured
    const ArcLengthTable table = arc_length_table(feature.centerline_scan);
    const double length = table.total_mm();
    // Along the centerline and beyond its ends by the run-out (straight on along the end tangents).
    const double start = -options.run_out_mm, end = length + options.run_out_mm;
    const auto steps = std::size_t(std::max(1.0, std::round((end - start) / options.waypoint_spacing_mm)));
    std::vector<SurfacePoint> path;
    path.reserve(steps + 1);
    bool on_surface = true;
    for (std::size_t k = 0; k <= steps && on_surface; ++k) {
      const double s = start + (end - start) * double(k) / double(steps);
      const double s_on = std::clamp(s, 0.0, length);
      const std::vector<Vec3> d = feature.centerline_scan.derivatives(table.parameter_at(s_on), 1);
      const Vec3 tangent = d[1].normalized();
      const Vec3 on_curve = d[0] + (s - s_on) * tangent;
      // The feature's own normal (the template's, at the nearest station) says which side is up.
      Vec3 up = Vec3::UnitZ();
      double nearest = 1e300;
      for (const Station& station : feature.stations)
        if (station.valid && std::abs(station.s_mm - s_on) < nearest) nearest = std::abs(station.s_mm - s_on), up = station.normal_scan;
      SurfacePoint p;
      on_surface = closest_surface_point(regions, on_curve, up, p.point, p.normal) >= 0;
      p.tangent = (tangent - tangent.dot(p.normal) * p.normal).normalized();
      path.push_back(p);
    }
    if (!on_surface) continue;
    const int count = std::max(1, int(std::ceil(feature.max_height_mm / options.max_depth_per_pass_mm - 1e-9)));
    for (int k = 1; k <= count; ++k) {
      PolishingPass pass;
      pass.feature_id = feature.id;
      pass.pass = k;
      pass.passes = count;
      pass.tool_height_mm = feature.max_height_mm * (1.0 - double(k) / count);
      pass.depth_mm = feature.max_height_mm / count;
      const bool finish = k == count;
      pass.contact_force_n = finish ? options.finish_contact_force_n : options.contact_force_n;
      pass.feed_mm_s = finish ? options.finish_feed_mm_s : options.feed_mm_s;
      for (const SurfacePoint& p : path) {
        robot::Pose pose;
        pose.position_mm = p.point + pass.tool_height_mm * p.normal;
        Eigen::Matrix3d R;
        const Vec3 z = -p.normal;
        const Vec3 x = p.tangent;
        R.col(0) = x;
        R.col(1) = z.cross(x);
        R.col(2) = z;
        pose.orientation = Eigen::Quaterniond(R).normalized();
        pass.waypoints_scan.push_back(pose);
      }
      passes.push_back(std::move(pass));
    }
  }
  return passes;
}

}  // namespace deflash::seams
