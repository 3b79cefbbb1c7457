// Registration against computable ground truth: known poses of analytic parts, brute-force matching,
// closed-form transforms. Sizes are kept small so that the suite stays quick under the sanitizers.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <thread>

#include <omp.h>

#include "deflash/core/error.hpp"
#include "deflash/geometry/geometry.hpp"
#include "deflash/geometry/kd_tree.hpp"
#include "deflash/registration/features.hpp"
#include "deflash/registration/registration.hpp"
#include "test_parts.hpp"

namespace deflash::registration {
namespace {

using geometry::Transform;
using testing::Part;

constexpr std::size_t kReferencePoints = 25000;
constexpr std::size_t kScanPoints = 60000;

const testing::SampledSurface& plate_surface() {
  static const testing::SampledSurface s = testing::sample_part(Part::Plate, kReferencePoints, 99);
  return s;
}

const PreparedReference& plate_reference() {
  static const PreparedReference r = prepare_reference(plate_surface().points, plate_surface().normals);
  return r;
}

std::vector<Point3f> plate_scan(const Transform& T_reference_to_scan, std::uint64_t seed, bool top_only) {
  testing::ScanOptions o;
  o.points = kScanPoints;
  o.top_only = top_only;
  o.seed = seed;
  return testing::make_scan(Part::Plate, T_reference_to_scan, o);
}

template <typename F>
std::string error_message(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no Error thrown)";
}

TEST(Fpfh, IsInvariantToRigidMotion) {
  const auto surface = testing::sample_part(Part::Plate, 3000, 5);
  const Transform T = testing::random_pose(11);
  const auto moved = geometry::apply(T, surface.points);
  const auto moved_normals = geometry::rotate(T, surface.normals);
  const geometry::KdTree tree(surface.points), moved_tree(moved);
  const auto a = compute_fpfh(surface.points, surface.normals, tree, 12.0, 100);
  const auto b = compute_fpfh(moved, moved_normals, moved_tree, 12.0, 100);
  ASSERT_EQ(a.size(), b.size());
  double worst = 0;
  std::size_t nonzero = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    float sum = 0;
    for (std::size_t k = 0; k < kFpfhSize; ++k) {
      worst = std::max(worst, double(std::abs(a[i][k] - b[i][k])));
      sum += a[i][k];
    }
    if (sum > 0) {
      ++nonzero;
      EXPECT_NEAR(sum, 600.f, 0.1f);  // 3 histograms of 200 each
    }
  }
  EXPECT_EQ(nonzero, a.size());
  // Float rounding can move a pair across a bin edge now and then: a few units of 100 / neighbours.
  EXPECT_LT(worst, 5.0);
}

TEST(MatchFeatures, AgreesWithBruteForce) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0.f, 10.f);
  auto random_features = [&](std::size_t n) {
    std::vector<Feature> f(n);
    for (auto& x : f)
      for (auto& v : x) v = u(rng);
    return f;
  };
  const auto reference = random_features(300), scan = random_features(200);
  auto distance = [](const Feature& a, const Feature& b) {
    double s = 0;
    for (std::size_t k = 0; k < kFpfhSize; ++k) s += (double(a[k]) - b[k]) * (double(a[k]) - b[k]);
    return s;
  };
  auto nearest = [&](const Feature& f, const std::vector<Feature>& set) {
    std::size_t best = 0;
    for (std::size_t i = 1; i < set.size(); ++i)
      if (distance(f, set[i]) < distance(f, set[best])) best = i;
    return best;
  };
  const auto all = match_features(reference, scan, false);
  ASSERT_EQ(all.size(), scan.size());
  for (const auto& c : all) EXPECT_EQ(c.reference, nearest(scan[c.scan], reference));
  const auto mutual = match_features(reference, scan, true);
  std::size_t expected_mutual = 0;
  for (std::size_t s = 0; s < scan.size(); ++s) expected_mutual += nearest(reference[nearest(scan[s], reference)], scan) == s;
  EXPECT_EQ(mutual.size(), expected_mutual);
  for (const auto& c : mutual) EXPECT_EQ(nearest(reference[c.reference], scan), c.scan);
}

TEST(Kabsch, RecoversARigidTransform) {
  const Transform T = testing::random_pose(3);
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-50, 50);
  std::vector<Eigen::Vector3d> a(20), b(20);
  for (std::size_t i = 0; i < a.size(); ++i) {
    a[i] = {u(rng), u(rng), u(rng)};
    b[i] = T.topLeftCorner<3, 3>() * a[i] + T.topRightCorner<3, 1>();
  }
  const Transform found = kabsch(a, b);
  EXPECT_LT(geometry::rotation_difference_deg(found, T), 1e-9);
  EXPECT_LT(geometry::translation_difference_mm(found, T), 1e-9);
  EXPECT_GT((found.topLeftCorner<3, 3>().determinant()), 0.99);  // a rotation, never a reflection
}

TEST(Ransac, FindsThePoseAmongMostlyWrongCorrespondences) {
  const auto surface = testing::sample_part(Part::Plate, 4000, 8);
  const Transform truth = testing::random_pose(21);
  const auto scan = geometry::apply(truth, surface.points);
  std::mt19937 rng(2);
  std::vector<Correspondence> pairs;
  for (std::uint32_t i = 0; i < 4000; i += 4) {  // 1000 pairs, 75 % of them wrong
    const bool good = rng() % 4 == 0;
    pairs.push_back({i, good ? i : static_cast<std::uint32_t>(rng() % 4000)});
  }
  const geometry::KdTree tree(surface.points);
  RansacOptions options;
  options.distance_mm = 1.0;
  const CoarseResult r = ransac_on_correspondences(surface.points, scan, pairs, tree, options, 5.0);
  ASSERT_TRUE(r.found);
  EXPECT_LT(geometry::rotation_difference_deg(r.T_reference_to_scan, truth), 1e-3);
  EXPECT_LT(geometry::translation_difference_mm(r.T_reference_to_scan, truth), 1e-3);
  EXPECT_GT(r.inlier_correspondences, 200u);
  EXPECT_GT(r.fitness, 0.99);
  EXPECT_LT(r.iterations, options.max_iterations);  // stopped by the confidence rule
  // No usable sample at all: not found, no throw.
  EXPECT_FALSE(ransac_on_correspondences(surface.points, scan, {{0, 0}, {1, 1}}, tree, options, 5.0).found);
}

TEST(Icp, PointToPlaneAndPointToPointConvergeFromASmallError) {
  const auto& reference = plate_reference();
  const Transform truth = testing::random_pose(4);  // scan frame <- reference frame
  const auto source = geometry::apply(truth, testing::sample_part(Part::Plate, 8000, 77).points);
  Transform perturbation = Transform::Identity();
  perturbation.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.02, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  perturbation.topRightCorner<3, 1>() = Eigen::Vector3d(0.8, -0.5, 0.3);
  const Transform expected = geometry::inverse_rigid(truth);  // T_scan_to_reference
  for (IcpMethod method : {IcpMethod::PointToPlane, IcpMethod::PointToPoint}) {
    IcpOptions options;
    options.method = method;
    options.max_correspondence_distance_mm = 4.0;
    options.max_iterations = method == IcpMethod::PointToPlane ? 30 : 200;
    const IcpResult r =
        icp(source, *reference.target_tree, reference.target_normals, perturbation * expected, options);
    // Point-to-plane lies on the exact tangent planes; point-to-point is biased by the target's point
    // spacing (~0.9 mm here), so it only has to remove most of the initial error (1.15 deg, ~1.5 mm).
    const bool plane = method == IcpMethod::PointToPlane;
    EXPECT_LT(geometry::translation_difference_mm(r.T_source_to_target, expected), plane ? 0.003 : 0.5) << int(method);
    EXPECT_LT(geometry::rotation_difference_deg(r.T_source_to_target, expected), plane ? 0.003 : 0.1) << int(method);
    EXPECT_GT(r.fitness, 0.99);
    EXPECT_GT(r.iterations, 1);
  }
}

struct PoseCase {
  std::uint64_t seed;
  bool top_only;
};

class RegisterToScan : public ::testing::TestWithParam<PoseCase> {};

TEST_P(RegisterToScan, FindsAnyPoseToAHundredthOfAMillimetre) {
  const PoseCase c = GetParam();
  const Transform truth = testing::random_pose(c.seed);
  const RegistrationResult r = register_to_scan(plate_reference(), plate_scan(truth, c.seed, c.top_only));
  ASSERT_TRUE(r.accepted) << r.rejection_reason;
  EXPECT_TRUE(r.rejection_reason.empty());
  EXPECT_LT(geometry::rotation_difference_deg(r.T_reference_to_scan, truth), 0.01);
  EXPECT_LT(geometry::translation_difference_mm(r.T_reference_to_scan, truth), 0.01);
  EXPECT_LT(geometry::rotation_difference_deg(r.coarse.T_reference_to_scan, truth), 5.0);
  EXPECT_GT(r.fine.fitness, 0.9);
  EXPECT_LT(r.fine.inlier_rmse_mm, 0.2);
  EXPECT_TRUE(r.fine.converged);
  EXPECT_GT(r.coarse.valid_hypotheses, 0u);
  // fine.T_source_to_target is scan -> reference
  EXPECT_LT(geometry::translation_difference_mm(r.fine.T_source_to_target, geometry::inverse_rigid(truth)), 0.01);
}

INSTANTIATE_TEST_SUITE_P(Poses, RegisterToScan,
                         ::testing::Values(PoseCase{1, false}, PoseCase{2, false}, PoseCase{3, true},
                                           PoseCase{4, true}));

TEST(RegisterToScanDeterminism, SameInputGivesBitIdenticalResultsForAnyThreadCount) {
  const Transform truth = testing::random_pose(5);
  const auto scan = plate_scan(truth, 5, true);
  const int threads = omp_get_max_threads();
  omp_set_num_threads(1);
  const RegistrationResult one = register_to_scan(plate_reference(), scan);
  omp_set_num_threads(3);
  const RegistrationResult three = register_to_scan(plate_reference(), scan);
  omp_set_num_threads(threads);
  EXPECT_TRUE(one.T_reference_to_scan == three.T_reference_to_scan);
  EXPECT_TRUE(one.coarse.T_reference_to_scan == three.coarse.T_reference_to_scan);
  EXPECT_EQ(one.coarse.iterations, three.coarse.iterations);
  EXPECT_EQ(one.fine.iterations, three.fine.iterations);
  EXPECT_EQ(one.fine.fitness, three.fine.fitness);
  EXPECT_EQ(one.fine.inlier_rmse_mm, three.fine.inlier_rmse_mm);
}

TEST(RegisterToScanDeterminism, OnePreparedReferenceServesConcurrentRegistrations) {
  const Transform pose_a = testing::random_pose(6), pose_b = testing::random_pose(7);
  const auto scan_a = plate_scan(pose_a, 6, false), scan_b = plate_scan(pose_b, 7, true);
  const PreparedReference& reference = plate_reference();
  const Transform sequential_a = register_to_scan(reference, scan_a).T_reference_to_scan;
  const Transform sequential_b = register_to_scan(reference, scan_b).T_reference_to_scan;
  Transform parallel_a, parallel_b;
  std::thread ta([&] { parallel_a = register_to_scan(reference, scan_a).T_reference_to_scan; });
  std::thread tb([&] { parallel_b = register_to_scan(reference, scan_b).T_reference_to_scan; });
  ta.join();
  tb.join();
  EXPECT_TRUE(parallel_a == sequential_a);
  EXPECT_TRUE(parallel_b == sequential_b);
  EXPECT_LT(geometry::translation_difference_mm(parallel_b, pose_b), 0.01);
}

TEST(QualityGate, RejectsADifferentPart) {
  const Transform truth = testing::random_pose(8);
  const auto scan = plate_scan(truth, 8, false);
  for (Part other : {Part::Cylinder, Part::SquarePlate}) {
    const auto surface = testing::sample_part(other, kReferencePoints, 42);
    const PreparedReference wrong = prepare_reference(surface.points, surface.normals);
    const RegistrationResult r = register_to_scan(wrong, scan);
    EXPECT_FALSE(r.accepted) << "fitness " << r.fine.fitness << " rmse " << r.fine.inlier_rmse_mm;
    EXPECT_NE(r.rejection_reason.find("registration rejected: "), std::string::npos) << r.rejection_reason;
  }
}

TEST(QualityGate, NamesTheFigureItsValueAndTheLimit) {
  const Transform truth = testing::random_pose(9);
  const auto scan = plate_scan(truth, 9, false);
  RegistrationOptions strict;
  strict.gate.min_fitness = 0.999;
  const RegistrationResult r = register_to_scan(plate_reference(), scan, strict);
  EXPECT_FALSE(r.accepted);
  char expected[96];
  std::snprintf(expected, sizeof expected, "registration rejected: fitness %.3f below the minimum 0.999", r.fine.fitness);
  EXPECT_EQ(r.rejection_reason.rfind(expected, 0), 0u) << r.rejection_reason;
  // The pose itself is still the right one: the gate judges, it does not change the answer.
  EXPECT_LT(geometry::translation_difference_mm(r.T_reference_to_scan, truth), 0.01);

  RegistrationOptions tight_rmse;
  tight_rmse.gate.max_inlier_rmse_mm = 0.001;
  const RegistrationResult q = register_to_scan(plate_reference(), scan, tight_rmse);
  EXPECT_FALSE(q.accepted);
  EXPECT_NE(q.rejection_reason.find("inlier RMSE"), std::string::npos) << q.rejection_reason;
  EXPECT_NE(q.rejection_reason.find("above the maximum 0.001 mm"), std::string::npos) << q.rejection_reason;
}

TEST(BadInput, EmptyTinyAndDegenerateCloudsAreErrors) {
  const PreparedReference& reference = plate_reference();
  EXPECT_NE(error_message([&] { register_to_scan(reference, {}); }).find("empty"), std::string::npos);
  EXPECT_NE(error_message([&] { register_to_scan(reference, std::vector<Point3f>(10)); }).find("only 10 points"),
            std::string::npos);
  // All points in one spot, on a line, in a plane.
  std::mt19937 rng(4);
  std::uniform_real_distribution<float> u(0.f, 100.f);
  std::vector<Point3f> same(5000, Point3f{1, 2, 3}), line(5000), plane(5000);
  for (auto& p : line) p = {u(rng), 0.5f * u(rng) * 1e-4f, 0};
  for (auto& p : plane) p = {u(rng), u(rng), 0};
  EXPECT_NE(error_message([&] { register_to_scan(reference, same); }).find("scan"), std::string::npos);
  EXPECT_NE(error_message([&] { register_to_scan(reference, line); }).find("line"), std::string::npos);
  EXPECT_NE(error_message([&] { register_to_scan(reference, plane); }).find("plane"), std::string::npos);
  std::vector<Point3f> nan_scan = plane;
  nan_scan[17].y = std::nanf("");
  EXPECT_NE(error_message([&] { register_to_scan(reference, nan_scan); }).find("point 17 is not finite"),
            std::string::npos);
  std::vector<Point3f> normals(plane.size(), Point3f{0, 0, 1});
  EXPECT_NE(error_message([&] { prepare_reference(plane, normals); }).find("plane"), std::string::npos);
  EXPECT_NE(error_message([&] { prepare_reference(line, {}); }).find("0 normals"), std::string::npos);
  const auto& s = plate_surface();
  std::vector<Point3f> zero_normal = s.normals;
  zero_normal[3] = {0, 0, 0};
  EXPECT_NE(error_message([&] { prepare_reference(s.points, zero_normal); }).find("normal 3"), std::string::npos);
}

TEST(Options, InvalidValuesAreNamedWithTheirValue) {
  RegistrationOptions o;
  o.ransac.edge_length_similarity = 1.2;
  const std::string m = error_message([&] { validate(o); });
  EXPECT_NE(m.find("ransac.edge_length_similarity"), std::string::npos) << m;
  EXPECT_NE(m.find("1.2"), std::string::npos) << m;
  o = {};
  o.sampling.coarse_voxel_mm = -1;
  EXPECT_NE(error_message([&] { validate(o); }).find("sampling.coarse_voxel_mm = -1.000000 mm"), std::string::npos);
  o = {};
  o.fine.level_distances_mm = {2.0, 0.0};
  EXPECT_NE(error_message([&] { validate(o); }).find("fine.level_distances_mm[1]"), std::string::npos);
  o = {};
  o.gate.min_fitness = 1.5;
  EXPECT_NE(error_message([&] { validate(o); }).find("gate.min_fitness"), std::string::npos);
  EXPECT_NO_THROW(validate(RegistrationOptions{}));
  // Sampling sizes explicitly different from those the reference was prepared with.
  o = {};
  o.sampling.coarse_voxel_mm = 2.0;
  const std::string mismatch = error_message([&] { register_to_scan(plate_reference(), plate_surface().points, o); });
  EXPECT_NE(mismatch.find("sampling.coarse_voxel_mm"), std::string::npos) << mismatch;
  EXPECT_NE(mismatch.find("prepared"), std::string::npos) << mismatch;
}

TEST(PreparedReference, ResolvesAutoSizesFromTheDiagonal) {
  const PreparedReference& r = plate_reference();
  EXPECT_NEAR(r.diagonal_mm, std::sqrt(120.0 * 120 + 80 * 80 + 30 * 30), 0.5);
  EXPECT_NEAR(r.sampling.coarse_voxel_mm, r.diagonal_mm / 40, 1e-9);
  EXPECT_NEAR(r.sampling.feature_radius_mm, 5 * r.sampling.coarse_voxel_mm, 1e-9);
  EXPECT_EQ(r.coarse_points.size(), r.coarse_features.size());
  EXPECT_EQ(r.coarse_points.size(), r.coarse_normals.size());
  EXPECT_EQ(r.target_tree->size(), r.target_normals.size());
  EXPECT_GT(r.target_spacing_mm, 0);
  // Bosses on one face, holes off-centre: no half turn maps the plate nearly onto itself, so a registration
  // refines no extra pose.
  EXPECT_TRUE(r.near_symmetries.empty()) << r.near_symmetries.size() << " near-symmetries";
  // Copies share the trees: cheap to hand to several services.
  const PreparedReference copy = r;
  EXPECT_EQ(copy.target_tree.get(), r.target_tree.get());
}

}  // namespace
}  // namespace deflash::registration
