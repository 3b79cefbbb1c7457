// Flash segmentation against the exact ground truth of the analytic cylinder-with-fin scene.
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <string>

#include "cylinder_scene.hpp"
#include "deflash/core/error.hpp"
#include "deflash/segmentation/point_cloud_surface.hpp"
#include "deflash/segmentation/segmentation.hpp"

namespace deflash::segmentation {
namespace {

struct Score {
  double precision = 0, recall = 0, height_mae_mm = 0;
  std::size_t specks_as_flash = 0;
};

// True flash: fin points whose exact height exceeds the tolerance (specks are never flash).
Score score(const test::Scene& scene, const FlashSegmentation& seg, const std::vector<float>& distance, double tolerance) {
  std::size_t tp = 0, fp = 0, fn = 0;
  double error = 0;
  Score s;
  for (std::size_t i = 0; i < scene.scan.size(); ++i) {
    const bool truth = !scene.speck[i] && scene.true_height_mm[i] > tolerance;
    const bool found = seg.classes[i] == PointClass::Flash;
    tp += truth && found;
    fp += !truth && found;
    fn += truth && !found;
    s.specks_as_flash += scene.speck[i] && found;
    if (found && truth) error += std::abs(double(distance[i]) - scene.true_height_mm[i]);
  }
  s.precision = double(tp) / double(std::max<std::size_t>(tp + fp, 1));
  s.recall = double(tp) / double(std::max<std::size_t>(tp + fn, 1));
  s.height_mae_mm = error / double(std::max<std::size_t>(tp, 1));
  return s;
}

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(HeightStatistics, ExactDefinitions) {
  std::vector<float> h(100);
  std::iota(h.begin(), h.end(), 1.f);  // 1 .. 100
  std::shuffle(h.begin(), h.end(), std::mt19937(1));
  const HeightStatistics s = height_statistics(h);
  EXPECT_EQ(s.count, 100u);
  EXPECT_DOUBLE_EQ(s.mean_mm, 50.5);
  EXPECT_NEAR(s.std_mm, std::sqrt((100.0 * 100.0 - 1.0) / 12.0), 1e-12);  // population sigma of 1..n
  EXPECT_DOUBLE_EQ(s.max_mm, 100);
  EXPECT_DOUBLE_EQ(s.p95_mm, 95);  // rank ceil(95) = 95
  EXPECT_DOUBLE_EQ(height_statistics({3.f}).p95_mm, 3);
  EXPECT_DOUBLE_EQ(height_statistics({2.f, 1.f}).p95_mm, 2);  // rank ceil(1.9) = 2
  std::vector<float> twenty_one(21, 1.f);
  twenty_one[20] = 9.f;
  EXPECT_DOUBLE_EQ(height_statistics(twenty_one).p95_mm, 1);  // rank ceil(19.95) = 20: the 20th of 21
  const HeightStatistics empty = height_statistics({});
  EXPECT_EQ(empty.count, 0u);
  EXPECT_EQ(empty.max_mm, 0);
  EXPECT_EQ(empty.p95_mm, 0);
}

TEST(ScanSpacing, EstimatesGridAndRandomSampling) {
  for (const double pitch : {0.1, 0.3, 0.5}) {
    std::vector<Point3f> grid;
    for (int j = 0; j < 300; ++j)
      for (int i = 0; i < 300; ++i) grid.push_back({float(i * pitch), float(j * pitch), 0.f});
    const double s = estimate_scan_spacing(grid);
    EXPECT_GT(s, 0.8 * pitch);
    EXPECT_LT(s, 1.1 * pitch);
  }
  std::mt19937 rng(2);
  std::uniform_real_distribution<float> u(0.f, 40.f);
  std::vector<Point3f> random(40000);  // 1600 mm^2 / 40000 points: spacing 0.2 mm
  for (auto& p : random) p = {u(rng), u(rng), 0.f};
  const double s = estimate_scan_spacing(random);
  EXPECT_GT(s, 0.2 * 0.85);
  EXPECT_LT(s, 0.2 * 1.15);
  EXPECT_THROW(estimate_scan_spacing(std::vector<Point3f>(8)), Error);
  EXPECT_THROW(estimate_scan_spacing(std::vector<Point3f>(100)), Error);  // all coincide
}

class CylinderFin : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    scene_ = new test::Scene(test::make_scene(test::SceneOptions{}));
    const PointCloudSurface surface(scene_->reference, scene_->reference_normals);
    distance_ = new std::vector<float>(signed_distances(surface, scene_->scan));
  }
  static void TearDownTestSuite() {
    delete scene_;
    delete distance_;
  }
  static test::Scene* scene_;
  static std::vector<float>* distance_;
};
test::Scene* CylinderFin::scene_ = nullptr;
std::vector<float>* CylinderFin::distance_ = nullptr;

TEST_F(CylinderFin, FindsTheFinWithPrecisionRecallAndHeights) {
  const SegmentationOptions options;
  const FlashSegmentation seg = segment_flash(scene_->scan, *distance_, options);
  const Score s = score(*scene_, seg, *distance_, options.tolerance_mm);
  EXPECT_GE(s.precision, 0.995);
  EXPECT_GE(s.recall, 0.995);
  EXPECT_LE(s.height_mae_mm, 0.005);  // goal 0.01 mm
  EXPECT_EQ(s.specks_as_flash, 0u);
  // The two arcs are the two regions, the larger (longer, higher) first.
  ASSERT_EQ(seg.regions.size(), 2u);
  EXPECT_GT(seg.regions[0].points.size(), seg.regions[1].points.size());
  EXPECT_NEAR(seg.regions[0].height.max_mm, 1.5, 0.06);
  EXPECT_NEAR(seg.regions[1].height.max_mm, 0.8, 0.06);
  EXPECT_NEAR(seg.height.max_mm, 1.5, 0.06);
  // The first arc (0.3 .. 2.1 rad) is centred at 1.2 rad.
  const Eigen::Vector3d c = seg.regions[0].centroid_mm;
  EXPECT_NEAR(std::atan2(c.y(), c.x()), 1.2, 0.05);
  EXPECT_NEAR(c.z(), 0.0, 0.05);
  EXPECT_LE(seg.regions[0].bounds.max.z, 0.3f + 0.1f);
  EXPECT_GE(seg.regions[0].bounds.min.z, -0.3f - 0.1f);
  // Index lists partition the scan and agree with the classes.
  EXPECT_EQ(seg.flash.size() + seg.body.size() + seg.outliers.size() + seg.deficit.size(), scene_->scan.size());
  EXPECT_EQ(seg.flash.size(), seg.flash_region.size());
  EXPECT_EQ(seg.height.count, seg.flash.size());
  for (std::size_t j = 0; j < seg.flash.size(); ++j) {
    ASSERT_EQ(seg.classes[seg.flash[j]], PointClass::Flash);
    const auto& region = seg.regions[seg.flash_region[j]].points;
    ASSERT_TRUE(std::binary_search(region.begin(), region.end(), seg.flash[j]));
  }
  // Every speck that was a candidate is an outlier; the others are within tolerance of a face's plane
  // beyond a sharp edge of the cylinder (see PointCloudSurface): at most a few percent.
  std::size_t specks_removed = 0, speck_candidates = 0;
  for (const std::uint32_t i : seg.outliers) specks_removed += scene_->speck[i];
  for (std::size_t i = 0; i < scene_->scan.size(); ++i) speck_candidates += scene_->speck[i] && (*distance_)[i] > 0.1f;
  EXPECT_EQ(specks_removed, speck_candidates);
  EXPECT_GE(speck_candidates, 270u);
  // Auto values from the measured spacing (0.25 mm random sampling).
  EXPECT_NEAR(seg.scan_spacing_mm, 0.25, 0.04);
  EXPECT_NEAR(seg.cluster_distance_mm, 3 * seg.scan_spacing_mm, 1e-12);
}

TEST_F(CylinderFin, HeightStatisticsAreThoseOfTheFlashPoints) {
  const FlashSegmentation seg = segment_flash(scene_->scan, *distance_);
  std::vector<float> heights;
  for (const std::uint32_t i : seg.flash) heights.push_back((*distance_)[i]);
  const HeightStatistics expected = height_statistics(heights);
  EXPECT_EQ(seg.height.count, expected.count);
  EXPECT_EQ(seg.height.mean_mm, expected.mean_mm);
  EXPECT_EQ(seg.height.p95_mm, expected.p95_mm);
  EXPECT_GT(seg.height.mean_mm, 0.1);
  EXPECT_LE(seg.height.p95_mm, seg.height.max_mm);
}

TEST_F(CylinderFin, IndependentOfThreadCount) {
  const int threads = omp_get_max_threads();
  omp_set_num_threads(1);
  const FlashSegmentation one = segment_flash(scene_->scan, *distance_);
  omp_set_num_threads(2);
  const FlashSegmentation two = segment_flash(scene_->scan, *distance_);
  omp_set_num_threads(threads);
  EXPECT_TRUE(one.classes == two.classes);
  EXPECT_TRUE(one.flash_region == two.flash_region);
  EXPECT_EQ(one.scan_spacing_mm, two.scan_spacing_mm);
}

TEST_F(CylinderFin, WithoutOutlierRemovalSpecksComeThroughOnlyAsTinyRegions) {
  // SOR off: the specks are isolated, so the region size test alone still removes them; a pile of specks
  // closer than the cluster distance is removed by the SOR.
  SegmentationOptions options;
  options.sor_neighbours = 0;
  const FlashSegmentation seg = segment_flash(scene_->scan, *distance_, options);
  EXPECT_EQ(score(*scene_, seg, *distance_, options.tolerance_mm).specks_as_flash, 0u);
  EXPECT_EQ(seg.regions.size(), 2u);
}

TEST(Segmentation, SpeckClumpIsRemoved) {
  test::SceneOptions o;
  o.radius_mm = 10;
  o.height_mm = 8;
  o.specks = 0;
  test::Scene scene = test::make_scene(o);
  // Eight specks in a 1 mm cube 2 mm off the side: close enough to chain into one cluster of more than
  // min_region_points, but too few for a surface: their 8 nearest candidates reach out to the fin.
  std::mt19937 rng(4);
  std::uniform_real_distribution<float> u(-0.5f, 0.5f);
  for (int i = 0; i < 8; ++i) {
    scene.scan.push_back({12.f + u(rng), u(rng), 3.f + u(rng)});
    scene.speck.push_back(1);
    scene.on_fin.push_back(0);
    scene.true_height_mm.push_back(2.0);
  }
  const PointCloudSurface surface(scene.reference, scene.reference_normals);
  const std::vector<float> d = signed_distances(surface, scene.scan);
  SegmentationOptions options;
  options.min_region_points = 5;
  const FlashSegmentation seg = segment_flash(scene.scan, d, options);
  const Score s = score(scene, seg, d, options.tolerance_mm);
  EXPECT_EQ(s.specks_as_flash, 0u);
  EXPECT_GE(s.recall, 0.99);
  EXPECT_EQ(seg.regions.size(), 2u);
  // Without the SOR the clump is a region of its own: the SOR is what removed it.
  options.sor_neighbours = 0;
  const FlashSegmentation unfiltered = segment_flash(scene.scan, d, options);
  EXPECT_EQ(score(scene, unfiltered, d, options.tolerance_mm).specks_as_flash, 8u);
  EXPECT_EQ(unfiltered.regions.size(), 3u);
}

TEST(Segmentation, NoFlashIsAValidEmptyResult) {
  test::SceneOptions o;
  o.radius_mm = 10;
  o.height_mm = 8;
  o.fins = {};
  o.specks = 0;
  const test::Scene scene = test::make_scene(o);
  const PointCloudSurface surface(scene.reference, scene.reference_normals);
  const std::vector<float> d = signed_distances(surface, scene.scan);
  const FlashSegmentation seg = segment_flash(scene.scan, d);
  EXPECT_TRUE(seg.flash.empty());
  EXPECT_TRUE(seg.regions.empty());
  EXPECT_EQ(seg.height.count, 0u);
  // Noise (0.02 mm) never reaches the 0.1 mm tolerance on the faces; only along the sharp rims a few
  // points read beyond it (see PointCloudSurface), and none of them makes a region.
  EXPECT_GE(double(seg.body.size()), 0.997 * double(scene.scan.size()));
  EXPECT_LE(seg.candidates, 30u);
}

TEST(Segmentation, AllFlashIsAValidResult) {
  std::vector<Point3f> grid;
  for (int j = 0; j < 100; ++j)
    for (int i = 0; i < 100; ++i) grid.push_back({float(i) * 0.2f, float(j) * 0.2f, 0.f});
  const std::vector<float> d(grid.size(), 1.0f);
  const FlashSegmentation seg = segment_flash(grid, d);
  EXPECT_EQ(seg.flash.size(), grid.size());
  ASSERT_EQ(seg.regions.size(), 1u);
  EXPECT_DOUBLE_EQ(seg.height.mean_mm, 1.0);
  EXPECT_DOUBLE_EQ(seg.height.std_mm, 0.0);
  EXPECT_FLOAT_EQ(seg.regions[0].bounds.max.x, 19.8f);
}

TEST(Segmentation, DeficitIsReportedSeparately) {
  std::vector<Point3f> grid;
  std::vector<float> d;
  for (int j = 0; j < 50; ++j)
    for (int i = 0; i < 50; ++i) {
      grid.push_back({float(i) * 0.2f, float(j) * 0.2f, 0.f});
      d.push_back(i < 10 && j < 10 ? -0.3f : 0.f);  // a 2 x 2 mm dent 0.3 mm deep
    }
  const FlashSegmentation seg = segment_flash(grid, d);
  EXPECT_EQ(seg.deficit.size(), 100u);
  EXPECT_TRUE(seg.flash.empty());
  EXPECT_EQ(seg.deficit_depth.count, 100u);
  EXPECT_FLOAT_EQ(float(seg.deficit_depth.max_mm), 0.3f);
  for (const std::uint32_t i : seg.deficit) EXPECT_EQ(seg.classes[i], PointClass::Deficit);
}

TEST(Segmentation, RejectsBadInputWithClearMessages) {
  const std::vector<Point3f> points(10);
  EXPECT_NE(message_of([] { segment_flash({}, {}); }).find("no points"), std::string::npos);
  EXPECT_NE(message_of([&] { segment_flash(points, std::vector<float>(9)); }).find("9 signed distances"),
            std::string::npos);
  std::vector<float> nan(10, 0.f);
  nan[4] = std::nanf("");
  EXPECT_NE(message_of([&] { segment_flash(points, nan); }).find("scan point 4"), std::string::npos);
  SegmentationOptions o;
  o.tolerance_mm = -1;
  const std::string m = message_of([&] { validate(o); });
  EXPECT_NE(m.find("tolerance_mm"), std::string::npos) << m;
  EXPECT_NE(m.find("-1"), std::string::npos) << m;
  o = {};
  o.cluster_distance_mm = -0.5;
  EXPECT_NE(message_of([&] { validate(o); }).find("cluster_distance_mm"), std::string::npos);
  o = {};
  o.sor_std_ratio = std::nan("");
  EXPECT_NE(message_of([&] { validate(o); }).find("sor_std_ratio"), std::string::npos);
  o = {};
  o.min_region_area_mm2 = 0;
  EXPECT_NE(message_of([&] { validate(o); }).find("min_region_area_mm2"), std::string::npos);
}

}  // namespace
}  // namespace deflash::segmentation
