// verify.json and residual.png, and reading the pose and path of the job being verified.
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "deflash/core/error.hpp"
#include "deflash/core/format.hpp"
#include "deflash/geometry/geometry.hpp"
#include "deflash/io/file.hpp"
#include "deflash/segmentation/height_map.hpp"
#include "deflash/verify/verify.hpp"

namespace deflash::verify {
namespace {

using Json = nlohmann::ordered_json;

Json matrix_json(const Eigen::Matrix4d& T) {
  Json rows = Json::array();
  for (int r = 0; r < 4; ++r) rows.push_back(Json::array({T(r, 0), T(r, 1), T(r, 2), T(r, 3)}));
  return rows;
}

// The keys of report.json's path that define the curve (docs/report.md).
Json path_json(const pathfit::Nurbs& curve, double length_mm) {
  Json control = Json::array();
  for (const auto& p : curve.control_points) control.push_back(Json::array({p.x(), p.y(), p.z()}));
  return Json{{"frame", "scan"},
              {"units", "mm"},
              {"degree", curve.degree},
              {"closed", curve.closed},
              {"domain", Json::array({curve.domain_begin, curve.domain_end})},
              {"knots", curve.knots},
              {"control_points", control},
              {"weights", curve.weights},
              {"length_mm", length_mm}};
}

Eigen::Matrix4d read_matrix(const nlohmann::json& j, const std::string& label) {
  require(j.is_array() && j.size() == 4, label + ": transform_reference_to_scan is not a 4x4 matrix");
  Eigen::Matrix4d T;
  for (int r = 0; r < 4; ++r) {
    require(j[std::size_t(r)].is_array() && j[std::size_t(r)].size() == 4, label + ": transform_reference_to_scan is not a 4x4 matrix");
    for (int c = 0; c < 4; ++c) T(r, c) = j[std::size_t(r)][std::size_t(c)].get<double>();
  }
  require(T.allFinite(), label + ": transform_reference_to_scan is not finite");
  return T;
}

pathfit::Nurbs read_path(const nlohmann::json& p, const std::string& label) {
  pathfit::Nurbs curve;
  curve.degree = p.at("degree").get<int>();
  curve.closed = p.at("closed").get<bool>();
  curve.knots = p.at("knots").get<std::vector<double>>();
  curve.weights = p.at("weights").get<std::vector<double>>();
  for (const auto& c : p.at("control_points")) curve.control_points.emplace_back(c.at(0).get<double>(), c.at(1).get<double>(), c.at(2).get<double>());
  curve.domain_begin = p.at("domain").at(0).get<double>();
  curve.domain_end = p.at("domain").at(1).get<double>();
  try {
    pathfit::check(curve);
  } catch (const Error& e) {
    throw Error(label + ": the path is not a valid B-spline: " + e.what());
  }
  return curve;
}

}  // namespace

JobGeometry parse_job_geometry(const std::string& json_text, const std::string& label) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(json_text);
  } catch (const std::exception& e) {
    throw Error(label + ": not JSON: " + e.what());
  }
  try {
    const std::string schema = j.value("schema", "");
    JobGeometry job;
    if (schema == kVerifySchema) {
      require(j.value("status", "") == "ok", label + ": the verification it names failed, it has no pose");
      job.T_reference_to_scan = read_matrix(j.at("registration").at("transform_reference_to_scan"), label);
      job.path = read_path(j.at("path"), label);
      return job;
    }
    require(schema == "deflash.report/1", label + ": schema '" + schema + "', expected deflash.report/1 or " + kVerifySchema);
    require(j.value("status", "") == "ok", label + ": the job failed (" +
                                              (j.contains("failure") ? j["failure"].value("reason", "") : std::string()) +
                                              "), there is nothing to verify");
    require(j.contains("path") && !j["path"].is_null(), label + ": the job has no path (nothing was ground), there is nothing to verify");
    job.T_reference_to_scan = read_matrix(j.at("registration").at("transform_reference_to_scan"), label);
    job.path = read_path(j.at("path"), label);
    return job;
  } catch (const nlohmann::json::exception& e) {
    throw Error(label + ": malformed: " + e.what());
  }
}

JobGeometry read_job_geometry(const std::string& directory) {
  const std::filesystem::path dir(directory);
  const std::filesystem::path file = std::filesystem::exists(dir / "verify.json") ? dir / "verify.json" : dir / "report.json";
  require(std::filesystem::exists(file), directory + ": neither report.json nor verify.json (is it the output directory of deflash run?)");
  std::ifstream in(file, std::ios::binary);
  require(bool(in), file.string() + ": cannot be read");
  std::ostringstream text;
  text << in.rdbuf();
  return parse_job_geometry(text.str(), file.string());
}

std::string to_json(const VerifyResult& result, const std::string& of_job, const VerifyOptions& options) {
  Json out{{"schema", kVerifySchema}, {"of_job", of_job}, {"status", result.status}};
  if (result.status != "ok") {
    out["failure"] = result.failure;
    out["passed"] = false;
    out["regrind"] = nullptr;
    return out.dump(2, ' ', false, Json::error_handler_t::replace) + "\n";
  }
  out["passed"] = result.passed;
  out["verdict"] = result.verdict;
  out["tolerances_mm"] = {{"residual_mean", options.residual_mean_max_mm}, {"residual_max", options.residual_max_mm},
                          {"gouge_max", options.gouge_max_mm}};
  out["residual_mm"] = {{"mean", result.residual.mean_mm}, {"max", result.residual.max_mm}, {"p95", result.residual.p95_mm},
                        {"points", result.residual.count}};
  out["gouge_mm"] = {{"max", result.gouge.max_mm}};
  Json spans = Json::array();
  for (const SpanResidual& s : result.spans)
    spans.push_back({{"s_from_mm", s.s_from_mm}, {"s_to_mm", s.s_to_mm}, {"residual_max_mm", s.residual_max_mm},
                     {"gouge_max_mm", s.gouge_max_mm}, {"points", s.points}});
  out["span_mm"] = options.span_mm;
  out["spans"] = spans;
  if (result.regrind.empty()) {
    out["regrind"] = nullptr;
  } else {
    // The job's path in this scan's frame, to be ground only over its spans (s_from > s_to wraps past s = 0).
    Json regrind = path_json(result.path, result.path_length_mm);
    Json list = Json::array();
    double depth = 0;
    for (const RegrindSpan& s : result.regrind) {
      list.push_back({{"s_from_mm", s.s_from_mm}, {"s_to_mm", s.s_to_mm}, {"domain", Json::array({s.t_from, s.t_to})},
                      {"depth_mm", s.depth_mm}});
      depth = std::max(depth, s.depth_mm);
    }
    regrind["spans"] = list;
    regrind["depth_mm"] = depth;
    out["regrind"] = regrind;
  }
  out["registration"] = {{"transform_reference_to_scan", matrix_json(result.T_reference_to_scan)},
                         {"transform_units", "mm"},
                         {"fitness", result.fitness},
                         {"inlier_rmse_mm", result.inlier_rmse_mm},
                         {"from", result.global_registration ? "fresh registration" : "the job's pose"}};
  out["path"] = path_json(result.path, result.path_length_mm);
  Json timings = Json::object();
  for (const auto& [stage, ms] : result.timings_ms) timings[stage] = ms;
  out["timings_ms"] = timings;
  return out.dump(2, ' ', false, Json::error_handler_t::replace) + "\n";
}

std::vector<std::uint8_t> residual_png(const VerifyResult& result, const PointCloud& post_scan,
                                       const pipeline::PipelineOptions& pipeline_options) {
  require(result.status == "ok" && result.height_mm.size() == post_scan.size(), "residual map: the scan was not measured");
  std::vector<segmentation::PointClass> classes(post_scan.size(), segmentation::PointClass::Body);
  std::vector<float> heights(post_scan.size(), 0.0f);
  // Only the band around the path is judged: elsewhere the part is body whatever the scan shows.
  constexpr float kShown = 0.02f;  // below 20 um (the noise left after filtering) drawn as body
  for (std::size_t i = 0; i < post_scan.size(); ++i) {
    if (result.s_mm[i] < 0) continue;
    heights[i] = result.height_mm[i];
    if (heights[i] > kShown) classes[i] = segmentation::PointClass::Flash;
    else if (heights[i] < -kShown) classes[i] = segmentation::PointClass::Deficit;
  }
  const Eigen::Matrix3d R = result.T_reference_to_scan.topLeftCorner<3, 3>();
  const Bounds3f b = bounds(post_scan.points);
  const Eigen::Vector3d centre = (geometry::to_eigen(b.min) + geometry::to_eigen(b.max)) / 2;
  const segmentation::ImageProjection projection =
      segmentation::projection_along(centre, R * pipeline_options.reference.part_axis.normalized());
  segmentation::HeightMapOptions map;
  map.title = "Residual flash height";
  std::vector<std::uint8_t> png;
  segmentation::encode_height_map_png(png, post_scan.points, classes, heights, projection,
                                      pipeline_options.output.image_mm_per_pixel, map);
  return png;
}

std::vector<std::string> write_outputs(const VerifyResult& result, const PointCloud& post_scan, const std::string& directory,
                                       const std::string& of_job, const VerifyOptions& options,
                                       const pipeline::PipelineOptions& pipeline_options) {
  const std::filesystem::path dir(directory);
  for (const char* name : {"verify.json", "residual.png"}) {
    std::error_code ignored;
    std::filesystem::remove(dir / name, ignored);
  }
  std::vector<std::string> written;
  if (result.status == "ok") {
    io::write_file_atomically(dir / "residual.png", residual_png(result, post_scan, pipeline_options));
    written.push_back((dir / "residual.png").string());
  }
  io::write_file_atomically(dir / "verify.json", to_json(result, of_job, options));
  written.push_back((dir / "verify.json").string());
  return written;
}

std::string summary(const VerifyResult& result) {
  if (result.status != "ok") return "verification FAILED: " + result.failure + "\n";
  std::string out = std::string(result.passed ? "PASSED" : "NOT PASSED") + " (" + result.verdict + ")\n";
  out += "residual: mean " + format_fixed(result.residual.mean_mm, 3) + " mm, p95 " + format_fixed(result.residual.p95_mm, 3) +
         " mm, max " + format_fixed(result.residual.max_mm, 3) + " mm over " + std::to_string(result.residual.count) +
         " points within the band; gouge max " + format_fixed(result.gouge.max_mm, 3) + " mm; pose " +
         (result.global_registration ? "registered afresh" : "the job's, refined") + " (fitness " +
         format_fixed(result.fitness, 3) + ", RMSE " + format_fixed(result.inlier_rmse_mm, 4) + " mm)\n";
  if (result.regrind.empty()) {
    out += "re-grind: none\n";
  } else {
    out += "re-grind:";
    for (const RegrindSpan& s : result.regrind)
      out += " s " + format_fixed(s.s_from_mm, 1) + ".." + format_fixed(s.s_to_mm, 1) + " mm (depth " + format_fixed(s.depth_mm, 3) + " mm)";
    out += "\n";
  }
  return out;
}

}  // namespace deflash::verify
