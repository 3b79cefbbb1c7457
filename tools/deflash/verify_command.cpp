#include "verify_command.hpp"

#include <iostream>

#include "deflash/core/error.hpp"
#include "deflash/pipeline/options.hpp"
#include "deflash/pipeline/pipeline.hpp"

CLI::App* add_verify_command(CLI::App& app, VerifyCommand& command) {
  CLI::App* sub = app.add_subcommand(
      "verify", "Measure the flash left and any gouge on a scan taken after grinding; pass, or a re-grind plan");
  sub->add_option("--reference", command.reference_file, "Reference model of the part (as for deflash run)")
      ->required()->check(CLI::ExistingFile);
  sub->add_option("--scan", command.scan_file, "Scan of the part after grinding: .ply or .pcd, mm")
      ->required()->check(CLI::ExistingFile);
  sub->add_option("--of", command.of_dir,
                  "Output directory of the job that was ground: deflash run's (report.json), or an earlier "
                  "deflash verify's (verify.json) for a second round")
      ->required()->check(CLI::ExistingDirectory);
  sub->add_option("--out", command.out_dir, "Output directory (verify.json, residual.png)")->required();
  sub->add_option("--config", command.config_file, "The pipeline's YAML configuration (registration, reference)")
      ->check(CLI::ExistingFile);
  sub->add_option("--residual-mean-max-mm", command.options.residual_mean_max_mm, "Largest mean residual that passes, mm")
      ->capture_default_str();
  sub->add_option("--residual-max-mm", command.options.residual_max_mm, "Largest residual that passes, mm")->capture_default_str();
  sub->add_option("--gouge-max-mm", command.options.gouge_max_mm, "Deepest gouge that passes, mm")->capture_default_str();
  sub->add_option("--band-mm", command.options.band_mm, "Half width of the band around the path that is judged, mm")
      ->capture_default_str();
  sub->add_option("--span-mm", command.options.span_mm, "Length of the path's spans (report and re-grind plan), mm")
      ->capture_default_str();
  sub->add_flag("--quiet,-q", command.quiet, "Print nothing");
  return sub;
}

int verify_command(const VerifyCommand& command) {
  namespace pipeline = deflash::pipeline;
  namespace verify = deflash::verify;
  pipeline::PipelineOptions options;
  try {
    if (!command.config_file.empty()) options = pipeline::load_options(command.config_file);
    pipeline::validate(options);
    verify::validate(command.options);
  } catch (const deflash::Error& e) {
    std::cerr << "deflash verify: configuration: " << e.what() << "\n";
    return 2;
  }
  std::error_code ec;
  std::filesystem::create_directories(command.out_dir, ec);
  if (ec) {
    std::cerr << "deflash verify: cannot create output directory " << command.out_dir << ": " << ec.message() << "\n";
    return 2;
  }
  verify::VerifyResult result;
  deflash::PointCloud scan;
  try {
    const verify::JobGeometry job = verify::read_job_geometry(command.of_dir.string());
    const pipeline::ReferenceHandle reference = pipeline::load_reference(command.reference_file, options);
    scan = pipeline::load_scan(command.scan_file);
    result = verify::verify_grind(*reference, scan, job, options, command.options);
  } catch (const std::exception& e) {
    result.status = "failed";
    result.failure = e.what();
  }
  try {
    verify::write_outputs(result, scan, command.out_dir.string(), command.of_dir.string(), command.options, options);
  } catch (const std::exception& e) {
    std::cerr << "deflash verify: writing outputs to " << command.out_dir << ": " << e.what() << "\n";
    return 1;
  }
  if (result.status != "ok") {
    std::cerr << "deflash verify: FAILED: " << result.failure << "\n";
    return 1;
  }
  if (!command.quiet) std::cout << verify::summary(result) << "wrote " << (command.out_dir / "verify.json").string() << ", residual.png\n";
  return result.passed ? 0 : 3;
}
