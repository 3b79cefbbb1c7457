// Benchmark of the seam inspection of one laser-profile grid: filter, registration to the template,
// deviation, features, surfaces (and polishing passes), on a generated blade with two weld beads.
//
//   bench_seams [--points-per-profile 1200] [--profiles 400] [--rounds 10] [--same-fixture]
//
// Prints per-step wall times (median and best over the rounds) in ms; the template is prepared once, as
// a service does per part number, and its time is printed separately.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <vector>

#include <CLI/CLI.hpp>
#include <Eigen/Geometry>

#include "deflash/geometry/parallel.hpp"
#include "deflash/seams/inspection.hpp"
#include "deflash/synthetic/weld_scan.hpp"

namespace {

deflash::profile::ProfileScan as_scan(const deflash::synthetic::WeldScan& generated) {
  deflash::profile::ProfileScan scan;
  scan.cloud = generated.cloud;
  scan.metadata.x_pitch_mm = generated.x_pitch_mm;
  scan.metadata.y_pitch_mm = generated.y_pitch_mm;
  return scan;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench_seams: time of the seam inspection of one profile grid"};
  std::uint32_t width = 1200, height = 400;
  int rounds = 10;
  bool same_fixture = false;
  app.add_option("--points-per-profile", width)->capture_default_str();
  app.add_option("--profiles", height)->capture_default_str();
  app.add_option("--rounds", rounds)->capture_default_str();
  app.add_flag("--same-fixture", same_fixture, "Template and scan share a fixture: no ICP");
  CLI11_PARSE(app, argc, argv);

  using Clock = std::chrono::steady_clock;
  deflash::synthetic::WeldScanOptions template_options;
  template_options.points_per_profile = width;
  template_options.profiles = height;
  template_options.x_pitch_mm = 60.0 / width;
  template_options.y_pitch_mm = 40.0 / height;
  template_options.beads = false;
  template_options.seed = 7;
  if (!same_fixture) {
    template_options.T_part_to_scan.topLeftCorner<3, 3>() =
        Eigen::AngleAxisd(0.8 * 3.14159265358979 / 180, Eigen::Vector3d(0.3, -0.2, 1).normalized()).toRotationMatrix();
    template_options.T_part_to_scan.topRightCorner<3, 1>() = Eigen::Vector3d(0.5, -0.4, 0.3);
  }
  deflash::synthetic::WeldScanOptions scan_options = template_options;
  scan_options.beads = true;
  scan_options.seed = 11;
  scan_options.T_part_to_scan = Eigen::Matrix4d::Identity();

  deflash::seams::InspectionOptions options;
  options.alignment.enabled = !same_fixture;
  const deflash::profile::ProfileScan template_scan = as_scan(deflash::synthetic::weld_scan(template_options));
  const deflash::profile::ProfileScan scan = as_scan(deflash::synthetic::weld_scan(scan_options));
  auto start = Clock::now();
  const deflash::seams::InspectionTemplate prepared = deflash::seams::prepare_inspection_template(template_scan, options);
  const double template_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();

  std::vector<double> filter, align, deviation, features, surfaces, polishing, total;
  std::size_t feature_count = 0, region_count = 0;
  int icp_iterations = 0;
  for (int round = 0; round < rounds; ++round) {
    const deflash::seams::Inspection inspection = deflash::seams::inspect(prepared, scan, options);
    const auto& t = inspection.timings;
    filter.push_back(t.filter_ms), align.push_back(t.align_ms), deviation.push_back(t.deviation_ms);
    features.push_back(t.features_ms), surfaces.push_back(t.surfaces_ms), polishing.push_back(t.polishing_ms);
    total.push_back(t.total_ms);
    feature_count = inspection.features.features.size();
    region_count = inspection.regions.regions.size();
    icp_iterations = inspection.alignment.iterations;
  }
  std::printf("grid %u x %u (%zu points), %d threads, %s; template prepared in %.0f ms\n", width, height, scan.cloud.size(),
              deflash::geometry::thread_count(), same_fixture ? "same fixture (no ICP)" : "ICP to the template", template_ms);
  std::printf("features %zu, regions %zu, ICP iterations %d\n", feature_count, region_count, icp_iterations);
  std::printf("%-10s %9s %9s\n", "step", "median_ms", "best_ms");
  auto row = [](const char* name, const std::vector<double>& v) {
    std::printf("%-10s %9.1f %9.1f\n", name, median(v), *std::min_element(v.begin(), v.end()));
  };
  row("filter", filter), row("align", align), row("deviation", deviation), row("features", features);
  row("surfaces", surfaces), row("polishing", polishing), row("total", total);
  return 0;
}
