// bench_verify: post-grind verification against the grinding simulator's truth, for residuals from 0.02 to
// 0.5 mm (docs/benchmarks.md). One casting, its flash job, then per residual: the whole path ground down to
// that residual in the simulator (part refixtured, fresh noise), verified, and compared point by point.
//
//   bench_verify [--seed N] [--scan-points N] [--noise MM]
#include <CLI/CLI.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>

#include "deflash/core/stopwatch.hpp"
#include "deflash/geometry/geometry.hpp"
#include "deflash/pathfit/path_track.hpp"
#include "deflash/pipeline/pipeline.hpp"
#include "deflash/synthetic/casting.hpp"
#include "deflash/synthetic/grinding.hpp"
#include "deflash/verify/verify.hpp"

int main(int argc, char** argv) {
  using namespace deflash;
  CLI::App app{"bench_verify: residual measurement against the grinding simulator's truth"};
  synthetic::CastingOptions casting_options;
  casting_options.shape = synthetic::CastingOptions::Shape::RoundedRectangle;
  casting_options.seed = 5;
  double noise = 0.02;
  app.add_option("--seed", casting_options.seed)->capture_default_str();
  app.add_option("--scan-points", casting_options.scan_points)->capture_default_str();
  app.add_option("--noise", noise, "noise sigma of the post-grind scan, mm")->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  const synthetic::Casting casting = synthetic::generate_casting(casting_options);
  const synthetic::CastingSurface surface(casting.shape);
  pipeline::PipelineOptions options;
  const pipeline::ReferenceHandle reference = pipeline::make_reference(casting.reference_mesh, options, "mesh");
  const pipeline::Result job = pipeline::run(*reference, casting.scan, options);
  if (!job.ok() || !job.path) {
    std::fprintf(stderr, "the flash job failed: %s\n", job.report.failure.c_str());
    return 1;
  }
  verify::JobGeometry geometry;
  geometry.T_reference_to_scan = job.report.registration->transform_reference_to_scan;
  geometry.path = *job.path;
  const double length = pathfit::PathTrack(*job.path).length_mm();
  std::printf("casting seed %u, %zu scan points, path %.1f mm; post-grind noise sigma %.3f mm\n", casting_options.seed,
              casting.scan.size(), length, noise);
  std::printf("| residual left (mm) | truth max | measured max | measured mean | measured p95 | truth mean | MAE per point | "
              "spans flagged / truth | points above tolerance in a missed span (most) | verdict | verify ms |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (double r : {0.02, 0.05, 0.1, 0.2, 0.5}) {
    synthetic::GrindOptions grind;
    grind.under_ground = {{0, length + 1, r}};
    grind.noise_sigma_mm = noise;
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    T.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.4 * M_PI / 180, Eigen::Vector3d(0.3, -0.5, 0.8).normalized()).toRotationMatrix();
    T.topRightCorner<3, 1>() = Eigen::Vector3d(0.2, -0.1, 0.15);
    grind.T_scan_to_post = T;
    const synthetic::GrindResult g = synthetic::grind(casting.scan, surface, casting.T_reference_to_scan, *job.path, grind);
    const auto start = std::chrono::steady_clock::now();
    const verify::VerifyOptions vo;
    const verify::VerifyResult v = verify::verify_grind(*reference, g.scan, geometry, options, vo);
    const double ms = ms_since(start);
    if (v.status != "ok") {
      std::printf("| %.2f | failed: %s |\n", r, v.failure.c_str());
      continue;
    }
    double error = 0, truth_sum = 0, truth_max = 0;
    std::size_t count = 0;
    for (std::size_t i = 0; i < g.scan.size(); ++i) {
      if (v.s_mm[i] < 0) continue;
      error += std::abs(std::max(0.0, double(v.height_mm[i])) - double(g.residual_mm[i]));
      truth_sum += g.residual_mm[i];
      truth_max = std::max(truth_max, double(g.residual_mm[i]));
      ++count;
    }
    // Truth per span: its largest residual, and how many points carry more than the tolerance.
    std::vector<double> truth_span(v.spans.size(), 0.0);
    std::vector<int> truth_points(v.spans.size(), 0);
    for (std::size_t i = 0; i < g.scan.size(); ++i) {
      if (g.s_mm[i] < 0) continue;
      const std::size_t j = std::min(truth_span.size() - 1, std::size_t(g.s_mm[i] / vo.span_mm));
      truth_span[j] = std::max(truth_span[j], double(g.residual_mm[i]));
      truth_points[j] += g.residual_mm[i] > vo.residual_max_mm + 1e-6;
    }
    std::size_t flagged = 0, truth_flagged = 0;
    int missed_most_points = 0;
    for (std::size_t j = 0; j < v.spans.size(); ++j) {
      const bool measured = v.spans[j].residual_max_mm > vo.residual_max_mm;
      const bool truth = truth_span[j] > vo.residual_max_mm + 1e-6;
      flagged += measured;
      truth_flagged += truth;
      if (truth && !measured) missed_most_points = std::max(missed_most_points, truth_points[j]);
    }
    std::printf("| %.2f | %.3f | %.3f | %.4f | %.3f | %.4f | %.4f | %zu / %zu | %d | %s | %.0f |\n", r, truth_max,
                v.residual.max_mm, v.residual.mean_mm, v.residual.p95_mm, truth_sum / double(count), error / double(count),
                flagged, truth_flagged, missed_most_points, v.passed ? "pass" : "fail", ms);
    std::fflush(stdout);
  }
  return 0;
}
