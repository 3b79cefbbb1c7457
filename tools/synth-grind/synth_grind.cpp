// deflash-synth-grind: grinds a synthetic casting in the simulator along a job's path (or a verification's
// re-grind plan), for the demo and for trying `deflash verify`.
//
//   deflash-synth-grind --casting DIR --scan FILE --of JOBDIR --out DIR2 [--passes N] [--depth-per-pass MM]
//                       [--wheel-radius MM] [--under-ground FROM:TO:RESIDUAL ...]
//                       [--under-ground-at-top LENGTH:RESIDUAL] [--gouge S:DEPTH]
//                       [--noise MM] [--seed N] [--refixture]
//
// --casting is deflash-synth-casting's output (the exact part surface, truth.json), --scan the scan before
// this grind (the casting's scan.pcd, or an earlier post-grind scan), --of the job it grinds by: deflash
// run's output (report.json: the whole path) or deflash verify's (verify.json: the path over its re-grind
// spans only). The pose of --scan is taken from --of. Writes DIR2/scan.pcd (the post-grind scan, x y z),
// DIR2/grind_truth.ply (the same points with residual_mm, gouge_mm and s_mm) and prints what it did.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "deflash/core/error.hpp"
#include "deflash/geometry/geometry.hpp"
#include "deflash/io/point_cloud_io.hpp"
#include "deflash/pipeline/pipeline.hpp"
#include "deflash/synthetic/casting.hpp"
#include "deflash/synthetic/grinding.hpp"
#include "deflash/verify/verify.hpp"

namespace {

std::vector<double> split_numbers(const std::string& text, std::size_t count, const std::string& what) {
  std::vector<double> values;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ':')) values.push_back(std::stod(item));
  deflash::require(values.size() == count, what + " '" + text + "': expected " + std::to_string(count) + " numbers separated by ':'");
  return values;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace deflash;
  CLI::App app{"deflash-synth-grind: the post-grind scan of a synthetic casting, with its exact residual"};
  std::string casting_dir, scan_file, of_dir, out_dir, gouge, at_top;
  std::vector<std::string> under_ground;
  bool refixture = false;
  synthetic::GrindOptions options;
  app.add_option("--casting", casting_dir, "deflash-synth-casting output directory")->required()->check(CLI::ExistingDirectory);
  app.add_option("--scan", scan_file, "the scan before this grind (.pcd or .ply)")->required()->check(CLI::ExistingFile);
  app.add_option("--of", of_dir, "the job ground by: deflash run's or deflash verify's output directory")
      ->required()->check(CLI::ExistingDirectory);
  app.add_option("--out", out_dir, "output directory (scan.pcd, grind_truth.ply)")->required();
  app.add_option("--passes", options.tool.passes_run, "passes run (-1: as many as needed)")->capture_default_str();
  app.add_option("--depth-per-pass", options.tool.depth_per_pass_mm, "mm")->capture_default_str();
  app.add_option("--wheel-radius", options.tool.wheel_radius_mm, "mm")->capture_default_str();
  app.add_option("--under-ground", under_ground, "FROM:TO:RESIDUAL (mm of arc length along the path, mm left)");
  app.add_option("--under-ground-at-top", at_top,
                 "LENGTH:RESIDUAL: an under-ground stretch of LENGTH mm centred where the flash is highest");
  app.add_option("--gouge", gouge, "S:DEPTH (mm along the path, mm below the nominal surface)");
  app.add_option("--noise", options.noise_sigma_mm, "scanner noise sigma of the ground surface, mm")->capture_default_str();
  app.add_option("--seed", options.seed, "random seed")->capture_default_str();
  app.add_flag("--refixture", refixture, "move the part a little (0.4 deg, 0.3 mm), as taking it off and back would");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  }
  try {
    for (const std::string& text : under_ground) {
      const auto v = split_numbers(text, 3, "--under-ground");
      options.under_ground.push_back({v[0], v[1], v[2]});
    }
    if (!gouge.empty()) {
      const auto v = split_numbers(gouge, 2, "--gouge");
      options.gouge = synthetic::Gouge{v[0], v[1], 2};
    }
    if (refixture) {
      Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
      T.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.4 * M_PI / 180, Eigen::Vector3d(0.3, -0.5, 0.8).normalized()).toRotationMatrix();
      T.topRightCorner<3, 1>() = Eigen::Vector3d(0.2, -0.1, 0.15);
      options.T_scan_to_post = T;
    }
    const synthetic::Casting truth = synthetic::read_casting_truth(casting_dir);
    const synthetic::CastingSurface surface(truth.shape);
    const verify::JobGeometry job = verify::read_job_geometry(of_dir);
    // A verification's re-grind plan: the path over its spans only.
    const std::filesystem::path verify_file = std::filesystem::path(of_dir) / "verify.json";
    if (std::filesystem::exists(verify_file)) {
      std::ifstream in(verify_file);
      const nlohmann::json doc = nlohmann::json::parse(in);
      require(!doc.at("regrind").is_null(), verify_file.string() + ": the part passed, there is no re-grind plan");
      for (const auto& span : doc["regrind"].at("spans"))
        options.only_spans.emplace_back(span.at("s_from_mm").get<double>(), span.at("s_to_mm").get<double>());
    }
    const PointCloud scan = pipeline::load_scan(scan_file);
    if (!at_top.empty()) {
      // Where the flash is highest: a dry run (no pass, no noise) gives every point's flash height and s.
      const auto v = split_numbers(at_top, 2, "--under-ground-at-top");
      synthetic::GrindOptions dry = options;
      dry.tool.passes_run = 0;
      dry.noise_sigma_mm = 0;
      dry.under_ground.clear();
      dry.gouge.reset();
      const synthetic::GrindResult raw = synthetic::grind(scan, surface, job.T_reference_to_scan, job.path, dry);
      std::size_t top = 0;
      for (std::size_t i = 0; i < raw.residual_mm.size(); ++i)
        if (raw.residual_mm[i] > raw.residual_mm[top]) top = i;
      const double s0 = std::max(v[0] / 2, double(raw.s_mm[top]));
      options.under_ground.push_back({s0 - v[0] / 2, s0 + v[0] / 2, v[1]});
      std::printf("under-ground: s %.1f..%.1f mm along the path, %.3f mm left\n", s0 - v[0] / 2, s0 + v[0] / 2, v[1]);
    }
    const synthetic::GrindResult g = synthetic::grind(scan, surface, job.T_reference_to_scan, job.path, options);
    std::filesystem::create_directories(out_dir);
    io::write_pcd(g.scan, std::filesystem::path(out_dir) / "scan.pcd");
    PointCloud with_truth = g.scan;
    with_truth.attributes.push_back({"residual_mm", "mm", g.residual_mm});
    with_truth.attributes.push_back({"gouge_mm", "mm", g.gouge_mm});
    with_truth.attributes.push_back({"s_mm", "mm", g.s_mm});
    io::write_ply(with_truth, std::filesystem::path(out_dir) / "grind_truth.ply");
    float residual = 0, deepest = 0;
    for (std::size_t i = 0; i < g.residual_mm.size(); ++i) {
      residual = std::max(residual, g.residual_mm[i]);
      deepest = std::max(deepest, g.gouge_mm[i]);
    }
    std::printf("ground %zu points along the path (%s); flash top before %.3f mm (%d passes of %.2f mm needed); "
                "residual max %.3f mm, gouge max %.3f mm; wrote %s/scan.pcd, grind_truth.ply\n",
                scan.size(), options.only_spans.empty() ? "whole path" : "re-grind spans only", g.flash_top_mm,
                g.passes_needed, options.tool.depth_per_pass_mm, double(residual), double(deepest), out_dir.c_str());
  } catch (const std::exception& e) {
    std::cerr << "deflash-synth-grind: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
