// Accuracy and time of the in-process pipeline on generated castings, against their ground truth.
//
//   bench_pipeline [--seeds N] [--scan-points N] [--reference-points N] [--top-only] [--points-reference]
//
// Each seed is a different part (shape, features, flash) in a random pose over the full rotation range.
// Prints one markdown row per seed and the worst case; time per stage is the pipeline's own (reference
// preparation, which a cell does once per part number, is timed separately as "prepare").
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>

#include <CLI/CLI.hpp>

#include "deflash/evaluation/casting_score.hpp"
#include "deflash/pathfit/nurbs.hpp"
#include "deflash/pipeline/pipeline.hpp"
#include "deflash/synthetic/casting.hpp"

namespace {

double timing(const deflash::pipeline::Report& report, const std::string& stage) {
  for (const auto& [name, ms] : report.timings_ms)
    if (name == stage) return ms;
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Pipeline accuracy and time against generated ground truth"};
  int seeds = 5;
  std::size_t scan_points = 600000, reference_points = 200000;
  bool top_only = false, points_reference = false;
  app.add_option("--seeds", seeds, "Parts (seeds 1..N)");
  app.add_option("--scan-points", scan_points);
  app.add_option("--reference-points", reference_points);
  app.add_flag("--top-only", top_only, "Single view from the part's top");
  app.add_flag("--points-reference", points_reference, "Reference as the sampled point cloud instead of the mesh");
  std::string config;
  app.add_option("--config", config, "Pipeline configuration (YAML)");
  CLI11_PARSE(app, argc, argv);

  namespace pipeline = deflash::pipeline;
  pipeline::PipelineOptions options = config.empty() ? pipeline::PipelineOptions{} : pipeline::load_options(config);
  options.reference.mesh_sample_points = reference_points;
  std::printf("| seed | rot err ° | trans err mm | precision | recall | height MAE mm | path mean mm | E_rms mm | "
              "prepare ms | registration | segmentation | contour | fit+valid | total ms |\n"
              "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  double worst_rotation = 0, worst_translation = 0, worst_precision = 1, worst_recall = 1, worst_height = 0,
         worst_path = 0, worst_rms = 0, worst_total = 0;
  for (int seed = 1; seed <= seeds; ++seed) {
    deflash::synthetic::CastingOptions casting_options;
    casting_options.seed = std::uint32_t(seed);
    casting_options.scan_points = scan_points;
    casting_options.reference_points = reference_points;
    if (top_only) casting_options.visibility = deflash::synthetic::CastingOptions::Visibility::TopOnly;
    const auto casting = deflash::synthetic::generate_casting(casting_options);

    const auto start = std::chrono::steady_clock::now();
    const auto reference = points_reference ? pipeline::make_reference(casting.reference, options, "points")
                                            : pipeline::make_reference(casting.reference_mesh, options, "mesh");
    const double prepare_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    const auto result = pipeline::run(*reference, casting.scan, options);
    if (!result.ok() || !result.path) {
      std::printf("| %d | FAILED at %s: %s |\n", seed, result.report.failed_stage.c_str(), result.report.failure.c_str());
      worst_precision = 0;
      continue;
    }
    const auto score = deflash::evaluation::score_casting(
        casting, result.report.registration->transform_reference_to_scan, result.segmentation->flash,
        result.signed_distance_mm, deflash::pathfit::sample(*result.path, 20), options.segmentation.tolerance_mm);
    const auto& v = result.report.path->validation;
    const double total = timing(result.report, "total");
    std::printf("| %d | %.5f | %.5f | %.4f | %.4f | %.4f | %.4f | %.4f | %.0f | %.0f | %.0f | %.0f | %.0f | %.0f |\n", seed,
                score.rotation_error_deg, score.translation_error_mm, score.precision, score.recall,
                score.height_mean_abs_error_mm, score.path_mean_distance_mm, v.e_rms_mm, prepare_ms,
                timing(result.report, "registration"), timing(result.report, "segmentation") + timing(result.report, "heights"),
                timing(result.report, "contour"), timing(result.report, "fit") + timing(result.report, "validation"), total);
    std::fflush(stdout);
    worst_rotation = std::max(worst_rotation, score.rotation_error_deg);
    worst_translation = std::max(worst_translation, score.translation_error_mm);
    worst_precision = std::min(worst_precision, score.precision);
    worst_recall = std::min(worst_recall, score.recall);
    worst_height = std::max(worst_height, score.height_mean_abs_error_mm);
    worst_path = std::max(worst_path, score.path_mean_distance_mm);
    worst_rms = std::max(worst_rms, v.e_rms_mm);
    worst_total = std::max(worst_total, total);
  }
  std::printf("| worst | %.5f | %.5f | %.4f | %.4f | %.4f | %.4f | %.4f | | | | | | %.0f |\n", worst_rotation,
              worst_translation, worst_precision, worst_recall, worst_height, worst_path, worst_rms, worst_total);
  return 0;
}
