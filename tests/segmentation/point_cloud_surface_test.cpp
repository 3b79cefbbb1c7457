// The local-plane reference surface against closed forms: planes and cylinders, both normal estimates,
// the batch path against single queries, and thread-count independence.
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

#include "cylinder_scene.hpp"
#include "deflash/core/error.hpp"
#include "deflash/geometry/kd_tree.hpp"
#include "deflash/segmentation/point_cloud_surface.hpp"

namespace deflash::segmentation {
namespace {

// The plane z = 0 sampled on a square grid of the given pitch, normals +z.
void grid_plane(double pitch_mm, int half_cells, std::vector<Point3f>& points, std::vector<Point3f>& normals) {
  for (int j = -half_cells; j <= half_cells; ++j)
    for (int i = -half_cells; i <= half_cells; ++i) {
      points.push_back({float(i * pitch_mm), float(j * pitch_mm), 0.f});
      normals.push_back({0.f, 0.f, 1.f});
    }
}

TEST(PointCloudSurface, PlaneGivesExactDistancesWhereNearestPointDoesNot) {
  std::vector<Point3f> points, normals;
  grid_plane(0.5, 40, points, normals);  // 20 x 20 mm at 0.5 mm pitch
  const PointCloudSurface surface(points, normals);
  const geometry::KdTree tree(points);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> xy(-15.f, 15.f), z(-2.f, 2.f);
  double nearest_error_sum = 0;
  for (int i = 0; i < 500; ++i) {
    const Point3f q{xy(rng), xy(rng), i % 2 ? z(rng) : 0.f};
    const geometry::SurfacePoint s = surface.closest(q);
    EXPECT_NEAR(s.signed_distance_mm, q.z, 1e-5);
    EXPECT_NEAR(s.point.x(), q.x, 1e-5);
    EXPECT_NEAR(s.point.y(), q.y, 1e-5);
    EXPECT_NEAR(s.point.z(), 0.0, 1e-5);
    EXPECT_NEAR(s.normal.z(), 1.0, 1e-9);
    if (q.z == 0.f) nearest_error_sum += std::sqrt(tree.nearest(q).squared_distance_mm2);
  }
  // Points on the surface read, by nearest sample, about 0.19 mm (the mean over a 0.5 mm cell) of "flash".
  EXPECT_GT(nearest_error_sum / 250, 0.15);
}

TEST(PointCloudSurface, SideFollowsTheGivenNormals) {
  std::vector<Point3f> points, normals;
  grid_plane(0.5, 10, points, normals);
  for (auto& n : normals) n.z = -1.f;  // material above: outward is -z
  const PointCloudSurface surface(points, normals);
  const geometry::SurfacePoint s = surface.closest({0.1f, 0.2f, 0.7f});
  EXPECT_NEAR(s.signed_distance_mm, -0.7, 1e-6);
  EXPECT_NEAR(s.normal.z(), -1.0, 1e-9);
}

TEST(PointCloudSurface, CylinderDistancesMatchTheClosedForm) {
  test::SceneOptions o;
  o.fins = {};
  o.specks = 0;
  const test::Scene scene = test::make_scene(o);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> theta(0, 2 * test::kPi), z(-7, 7), h(-1.0, 2.0);
  for (const NormalEstimate estimate : {NormalEstimate::PlaneFit, NormalEstimate::Pca}) {
    PointCloudSurfaceOptions options;
    options.normal = estimate;
    const PointCloudSurface surface(scene.reference, scene.reference_normals, options);
    double worst = 0;
    for (int i = 0; i < 2000; ++i) {
      const double t = theta(rng), r = o.radius_mm + h(rng);
      const Point3f q{float(r * std::cos(t)), float(r * std::sin(t)), float(z(rng))};
      const double truth = std::hypot(double(q.x), double(q.y)) - o.radius_mm;
      const geometry::SurfacePoint s = surface.closest(q);
      worst = std::max(worst, std::abs(s.signed_distance_mm - truth));
      EXPECT_GT(s.normal.dot(Eigen::Vector3d(q.x, q.y, 0).normalized()), 0.999);
    }
    // Chord sag of a 0.3 mm sampled R 25 mm cylinder plus the normal's tilt over the patch: a few um.
    EXPECT_LT(worst, 0.005) << (estimate == NormalEstimate::Pca ? "pca" : "plane fit");
  }
}

// A surface of another kind: the generic batch path must call closest() and keep the input order.
struct ExactPlane final : geometry::Surface {
  geometry::SurfacePoint closest(const Point3f& q) const override {
    geometry::SurfacePoint s;
    s.point = {q.x, q.y, 0};
    s.signed_distance_mm = q.z;
    return s;
  }
};

TEST(SignedDistances, GenericSurfaceKeepsInputOrder) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> u(-50.f, 50.f);
  std::vector<Point3f> queries(10000);
  for (auto& q : queries) q = {u(rng), u(rng), u(rng)};
  const std::vector<float> d = signed_distances(ExactPlane{}, queries);
  ASSERT_EQ(d.size(), queries.size());
  for (std::size_t i = 0; i < queries.size(); ++i) ASSERT_EQ(d[i], queries[i].z);
  EXPECT_TRUE(signed_distances(ExactPlane{}, {}).empty());
}

TEST(SignedDistances, BatchEqualsSingleQueriesAndIgnoresThreadCount) {
  test::SceneOptions o;
  o.radius_mm = 10;
  o.height_mm = 8;
  o.specks = 100;
  const test::Scene scene = test::make_scene(o);  // random order, with fin and specks: both batch paths
  for (const NormalEstimate estimate : {NormalEstimate::PlaneFit, NormalEstimate::Pca}) {
    PointCloudSurfaceOptions options;
    options.normal = estimate;
    const PointCloudSurface surface(scene.reference, scene.reference_normals, options);
    const int threads = omp_get_max_threads();
    omp_set_num_threads(1);
    const std::vector<float> one = signed_distances(surface, scene.scan);
    omp_set_num_threads(2);
    const std::vector<float> two = signed_distances(surface, scene.scan);
    omp_set_num_threads(threads);
    ASSERT_EQ(one.size(), scene.scan.size());
    EXPECT_TRUE(one == two);
    std::size_t differ = 0;
    for (std::size_t i = 0; i < scene.scan.size(); ++i) {
      const double single = surface.closest(scene.scan[i]).signed_distance_mm;
      differ += std::abs(single - double(one[i])) > 1e-6;
    }
    EXPECT_EQ(differ, 0u);
  }
}

TEST(PointCloudSurface, RejectsBadInput) {
  std::vector<Point3f> points, normals;
  grid_plane(1.0, 3, points, normals);
  EXPECT_THROW(PointCloudSurface({}, {}), Error);
  EXPECT_THROW(PointCloudSurface(points, {}), Error);
  auto zero = normals;
  zero[3] = {0, 0, 0};
  try {
    PointCloudSurface bad(points, zero);
    FAIL() << "zero normal accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("normal 3"), std::string::npos) << e.what();
  }
  PointCloudSurfaceOptions options;
  options.plane_neighbours = 2;
  EXPECT_THROW(PointCloudSurface(points, normals, options), Error);
  options = {};
  options.normal = NormalEstimate::Pca;
  options.normal_neighbours = 60;  // more than the 49 points
  EXPECT_THROW(PointCloudSurface(points, normals, options), Error);
  options.normal_neighbours = 4;  // fewer than the plane's 6
  EXPECT_THROW(PointCloudSurface(points, normals, options), Error);
}

}  // namespace
}  // namespace deflash::segmentation
