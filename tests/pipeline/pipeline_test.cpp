// The whole pipeline on generated castings, asserted against their ground truth; and its bad inputs.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "deflash/core/error.hpp"
#include "deflash/evaluation/casting_score.hpp"
#include "deflash/geometry/geometry.hpp"
#include "deflash/pathfit/nurbs.hpp"
#include "deflash/pipeline/pipeline.hpp"
#include "deflash/synthetic/casting.hpp"
#include "scratch_dir.hpp"

namespace deflash::pipeline {
namespace {

using synthetic::CastingOptions;

struct Case {
  const char* name;
  std::uint32_t seed;
  CastingOptions::Shape shape;
  CastingOptions::Visibility visibility;
  bool mesh_reference;
};

void PrintTo(const Case& c, std::ostream* os) { *os << c.name; }

synthetic::Casting make_casting(const Case& c) {
  CastingOptions options;
  options.seed = c.seed;
  options.shape = c.shape;
  options.visibility = c.visibility;
  // Smaller than the benchmark's 600k/200k so that the suite stays quick (also under the sanitizers);
  // spacing ~0.4 mm instead of ~0.25 mm.
  options.scan_points = 200000;
  options.reference_points = 80000;
  return synthetic::generate_casting(options);
}

PipelineOptions options_for_tests() {
  PipelineOptions options;
  options.reference.mesh_sample_points = 80000;
  return options;
}

ReferenceHandle reference_of(const synthetic::Casting& casting, bool mesh, const PipelineOptions& options) {
  if (mesh) return make_reference(casting.reference_mesh, options, "generated mesh");
  return make_reference(casting.reference, options, "generated points");
}

class PipelineOnCastings : public ::testing::TestWithParam<Case> {};

TEST_P(PipelineOnCastings, MatchesGroundTruth) {
  const Case& c = GetParam();
  const synthetic::Casting casting = make_casting(c);
  const PipelineOptions options = options_for_tests();
  const ReferenceHandle reference = reference_of(casting, c.mesh_reference, options);
  const Result result = run(*reference, casting.scan, options);
  ASSERT_TRUE(result.ok()) << result.report.failed_stage << ": " << result.report.failure;
  ASSERT_TRUE(result.path.has_value());

  const auto samples = pathfit::sample(*result.path, 20);
  const auto score = evaluation::score_casting(casting, result.report.registration->transform_reference_to_scan,
                                               result.segmentation->flash, result.signed_distance_mm, samples,
                                               options.segmentation.tolerance_mm);
  RecordProperty("rotation_error_deg", std::to_string(score.rotation_error_deg));
  EXPECT_LT(score.rotation_error_deg, 0.01);
  EXPECT_LT(score.translation_error_mm, 0.01);
  EXPECT_GE(score.precision, 0.99);
  EXPECT_GE(score.recall, 0.99);
  EXPECT_LE(score.height_mean_abs_error_mm, 0.01);
  // Seen from one side only the fin's underside is hidden; its middle comes from the edge face's extent,
  // which the smaller test scans sample more coarsely.
  EXPECT_LE(score.path_mean_distance_mm, c.visibility == CastingOptions::Visibility::TopOnly ? 0.04 : 0.02);
  EXPECT_LT(score.contour_max_distance_to_path_mm, 0.5);  // the path goes all the way round
  const auto& validation = result.report.path->validation;
  EXPECT_GT(validation.verification_points, 50u);
  // The goal (0.01 mm) is met at benchmark density (docs/benchmarks.md); these scans are half as dense,
  // and a one-sided view takes the fin's middle from its sparser edge face.
  EXPECT_LE(validation.e_rms_mm, c.visibility == CastingOptions::Visibility::TopOnly ? 0.0125 : 0.01);
  std::cout << c.name << ": rotation " << score.rotation_error_deg << " deg, translation " << score.translation_error_mm
            << " mm, precision " << score.precision << ", recall " << score.recall << ", height MAE "
            << score.height_mean_abs_error_mm << " mm, path mean " << score.path_mean_distance_mm << " mm (max "
            << score.path_max_distance_mm << "), E_rms " << validation.e_rms_mm << " mm\n";
}

INSTANTIATE_TEST_SUITE_P(
    Generated, PipelineOnCastings,
    ::testing::Values(Case{"rounded_full_mesh", 11, CastingOptions::Shape::RoundedRectangle, CastingOptions::Visibility::Full, true},
                    Case{"lobed_full_points", 12, CastingOptions::Shape::Lobed, CastingOptions::Visibility::Full, false},
                    Case{"rounded_top_only_points", 13, CastingOptions::Shape::RoundedRectangle,
                         CastingOptions::Visibility::TopOnly, false},
                    Case{"lobed_top_only_mesh", 14, CastingOptions::Shape::Lobed, CastingOptions::Visibility::TopOnly, true}),
    [](const ::testing::TestParamInfo<Case>& param) { return std::string(param.param.name); });

TEST(Pipeline, ReportCarriesAPathAStandardEvaluatorReproduces) {
  const synthetic::Casting casting = make_casting({"report", 21, CastingOptions::Shape::Random, CastingOptions::Visibility::Full, true});
  const PipelineOptions options = options_for_tests();
  const Result result = run(*reference_of(casting, true, options), casting.scan, options);
  ASSERT_TRUE(result.ok()) << result.report.failure;
  deflash::testing::ScratchDir dir;
  write_outputs(result, dir.path(), options);
  for (const char* file : {"report.json", "flash.ply", "heightmap.png", "path.png"})
    EXPECT_TRUE(std::filesystem::exists(dir.path() / file)) << file;
  std::ifstream in(dir.path() / "report.json");
  const auto json = nlohmann::json::parse(in);
  EXPECT_EQ(json["schema"], "deflash.report/1");
  EXPECT_EQ(json["registration"]["accepted"], true);
  EXPECT_EQ(json["path"]["frame"], "scan");
  // An independent de Boor evaluation of the reported knots and control points passes through the
  // reported fitting points at their parameters.
  const std::vector<double> knots = json["path"]["knots"];
  const std::vector<std::vector<double>> control = json["path"]["control_points"];
  const int degree = json["path"]["degree"];
  const std::vector<std::vector<double>> fitting = json["path"]["fitting_points"];
  const std::vector<double> parameters = json["path"]["fitting_parameters"];
  ASSERT_EQ(fitting.size(), parameters.size());
  ASSERT_EQ(knots.size(), control.size() + std::size_t(degree) + 1);
  for (std::size_t k = 0; k < fitting.size(); ++k) {
    const double t = parameters[k];
    std::size_t span = std::size_t(degree);
    while (span + 1 < control.size() && knots[span + 1] <= t) ++span;
    std::vector<Eigen::Vector3d> d;
    for (int j = 0; j <= degree; ++j) {
      const auto& p = control[span - std::size_t(degree) + std::size_t(j)];
      d.emplace_back(p[0], p[1], p[2]);
    }
    for (int r = 1; r <= degree; ++r)
      for (int j = degree; j >= r; --j) {
        const std::size_t i = span - std::size_t(degree) + std::size_t(j);
        const double alpha = (t - knots[i]) / (knots[i + std::size_t(degree) + 1 - std::size_t(r)] - knots[i]);
        d[std::size_t(j)] = (1 - alpha) * d[std::size_t(j) - 1] + alpha * d[std::size_t(j)];
      }
    const Eigen::Vector3d expected(fitting[k][0], fitting[k][1], fitting[k][2]);
    ASSERT_LT((d[std::size_t(degree)] - expected).norm(), 1e-6) << "fitting point " << k;
  }
}

TEST(Pipeline, ScanOfADifferentPartIsRejectedWithoutAPath) {
  const synthetic::Casting part = make_casting({"a", 31, CastingOptions::Shape::RoundedRectangle, CastingOptions::Visibility::Full, true});
  const synthetic::Casting other = make_casting({"b", 32, CastingOptions::Shape::Lobed, CastingOptions::Visibility::Full, true});
  const PipelineOptions options = options_for_tests();
  const Result result = run(*reference_of(part, true, options), other.scan, options);
  EXPECT_FALSE(result.ok());
  EXPECT_EQ(result.report.failed_stage, "registration");
  EXPECT_FALSE(result.report.failure.empty());
  EXPECT_FALSE(result.path.has_value());
  EXPECT_FALSE(result.report.path.has_value());
}

TEST(Pipeline, EmptyAndDegenerateScansFailClearly) {
  const synthetic::Casting part = make_casting({"a", 41, CastingOptions::Shape::Random, CastingOptions::Visibility::Full, false});
  const PipelineOptions options = options_for_tests();
  const ReferenceHandle reference = reference_of(part, false, options);
  PointCloud empty;
  PointCloud line;
  for (int i = 0; i < 5000; ++i) line.points.push_back({float(i) * 0.1f, 2.f * float(i) * 0.1f, 0.f});
  for (const PointCloud& scan : {empty, line}) {
    const Result result = run(*reference, scan, options);
    EXPECT_FALSE(result.ok());
    EXPECT_EQ(result.report.failed_stage, "registration");
    EXPECT_FALSE(result.report.failure.empty());
    EXPECT_FALSE(result.report.path.has_value());
  }
}

// Where no contour can be found (here: the outline is smaller than the configured smallest plausible part,
// as for a scan that caught only a fragment), the run fails at the contour stage, says why, has no path,
// and still reports registration and flash.
TEST(Pipeline, NoContourEndsTheRunWithoutAPath) {
  const synthetic::Casting casting = make_casting({"a", 61, CastingOptions::Shape::Random, CastingOptions::Visibility::Full, true});
  PipelineOptions options = options_for_tests();
  options.contour.min_area_mm2 = 1e6;
  const Result result = run(*reference_of(casting, true, options), casting.scan, options);
  EXPECT_FALSE(result.ok());
  EXPECT_EQ(result.report.failed_stage, "contour");
  EXPECT_NE(result.report.failure.find("area"), std::string::npos) << result.report.failure;
  EXPECT_FALSE(result.report.path.has_value());
  ASSERT_TRUE(result.report.registration.has_value());
  EXPECT_TRUE(result.report.registration->accepted);
  ASSERT_TRUE(result.report.flash.has_value());
  EXPECT_GT(result.report.flash->points, 0u);
}

TEST(Pipeline, CleanCastingHasNoFlashAndNoPath) {
  CastingOptions clean;
  clean.seed = 51;
  clean.flash = false;
  clean.scan_points = 200000;
  clean.reference_points = 80000;
  const synthetic::Casting casting = synthetic::generate_casting(clean);
  const PipelineOptions options = options_for_tests();
  const Result result = run(*reference_of(casting, true, options), casting.scan, options);
  EXPECT_TRUE(result.ok()) << result.report.failure;
  EXPECT_EQ(result.report.flash->points, 0u);
  EXPECT_FALSE(result.report.path.has_value());
  EXPECT_FALSE(result.report.note.empty());
}

}  // namespace
}  // namespace deflash::pipeline
