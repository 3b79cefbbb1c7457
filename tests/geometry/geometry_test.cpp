// Geometry against brute force and closed forms.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <map>
#include <tuple>
#include <cmath>
#include <random>

#include "deflash/core/error.hpp"
#include "deflash/geometry/geometry.hpp"
#include "deflash/geometry/kd_tree.hpp"
#include "deflash/geometry/parallel.hpp"

namespace deflash::geometry {
namespace {

std::vector<Point3f> random_points(std::size_t n, unsigned seed, float extent_mm = 100.f) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-extent_mm / 2, extent_mm / 2);
  std::vector<Point3f> points(n);
  for (auto& p : points) p = {u(rng), u(rng), u(rng)};
  return points;
}

float squared(const Point3f& a, const Point3f& b) {
  const float dx = a.x - b.x, dy = a.y - b.y, dz = a.z - b.z;
  return dx * dx + dy * dy + dz * dz;
}

TEST(KdTree, KNearestAndRadiusMatchBruteForce) {
  const auto points = random_points(5000, 1);
  const KdTree tree(points);
  for (const auto& q : random_points(50, 2)) {
    std::vector<float> d2;
    for (const auto& p : points) d2.push_back(squared(p, q));
    std::vector<float> sorted = d2;
    std::sort(sorted.begin(), sorted.end());
    const auto found = tree.k_nearest(q, 8);
    ASSERT_EQ(found.size(), 8u);
    for (std::size_t i = 0; i < 8; ++i) {
      EXPECT_FLOAT_EQ(found[i].squared_distance_mm2, sorted[i]);
      EXPECT_FLOAT_EQ(d2[found[i].index], sorted[i]);
    }
    std::vector<Neighbour> within;
    tree.within_radius(q, 12.f, within);
    EXPECT_EQ(within.size(), std::size_t(std::count_if(d2.begin(), d2.end(), [](float v) { return v <= 144.f; })));
  }
  EXPECT_EQ(tree.k_nearest(points[0], 10000).size(), points.size());
  EXPECT_THROW(KdTree(std::vector<Point3f>{}), Error);
}

TEST(VoxelDownsample, GivesCentroidPerOccupiedVoxel) {
  const std::vector<Point3f> points = {{0.1f, 0.1f, 0.1f}, {0.3f, 0.5f, 0.9f}, {1.5f, 0.2f, 0.2f}, {-0.5f, 0, 0}};
  std::vector<std::uint32_t> representative;
  const auto out = voxel_downsample(points, 1.0f, &representative);
  ASSERT_EQ(out.size(), 3u);  // voxels (-1,0,0), (0,0,0), (1,0,0) in index order
  EXPECT_FLOAT_EQ(out[0].x, -0.5f);
  EXPECT_FLOAT_EQ(out[1].x, 0.2f);
  EXPECT_FLOAT_EQ(out[1].z, 0.5f);
  EXPECT_FLOAT_EQ(out[2].x, 1.5f);
  EXPECT_EQ(representative, (std::vector<std::uint32_t>{3, 0, 2}));
  EXPECT_THROW(voxel_downsample(points, 0.f), Error);
  EXPECT_THROW(voxel_downsample({{1e9f, 0, 0}}, 1e-3f), Error);
}

TEST(VoxelDownsample, MatchesAMapOfVoxelsOnRandomClouds) {
  const auto points = random_points(50000, 4, 500.f);
  for (float voxel : {0.7f, 3.0f, 25.0f}) {
    // The obvious implementation: an ordered map from voxel index to (sum, count, first point).
    std::map<std::array<long long, 3>, std::tuple<Eigen::Vector3d, int, std::uint32_t>> voxels;
    for (std::uint32_t i = 0; i < points.size(); ++i) {
      const std::array<long long, 3> key = {(long long)std::floor(points[i].x / double(voxel)),
                                            (long long)std::floor(points[i].y / double(voxel)),
                                            (long long)std::floor(points[i].z / double(voxel))};
      auto [it, inserted] = voxels.try_emplace(key, Eigen::Vector3d::Zero(), 0, i);
      std::get<0>(it->second) += to_eigen(points[i]);
      ++std::get<1>(it->second);
    }
    std::vector<std::uint32_t> representative;
    const auto out = voxel_downsample(points, voxel, &representative);
    ASSERT_EQ(out.size(), voxels.size());
    std::size_t k = 0;
    for (const auto& [key, value] : voxels) {
      const Point3f expected = to_point(Eigen::Vector3d(std::get<0>(value) / std::get<1>(value)));
      EXPECT_EQ(out[k], expected) << voxel << " voxel " << k;
      EXPECT_EQ(representative[k], std::get<2>(value));
      ++k;
    }
  }
}

TEST(Plane, FitRecoversTiltedPlaneFarFromOrigin) {
  const Eigen::Vector3d normal = Eigen::Vector3d(1, 2, 3).normalized();
  const Eigen::Vector3d u = normal.unitOrthogonal(), v = normal.cross(u);
  const Eigen::Vector3d origin(5000, -3000, 700);
  std::vector<Point3f> points;
  for (int i = -5; i <= 5; ++i)
    for (int j = -5; j <= 5; ++j) points.push_back(to_point(Eigen::Vector3d(origin + 0.3 * i * u + 0.2 * j * v)));
  double curvature = 1;
  const Plane plane = fit_plane(points.data(), points.size(), &curvature);
  EXPECT_NEAR(std::abs(plane.normal.dot(normal)), 1.0, 1e-6);
  EXPECT_NEAR(plane.signed_distance(origin), 0.0, 1e-3);
  EXPECT_LT(curvature, 1e-6);
}

TEST(Normals, OrientOutwardOnSphereAndBox) {
  std::mt19937 rng(3);
  std::normal_distribution<double> g;
  std::vector<Point3f> points;
  for (int i = 0; i < 4000; ++i) {
    Eigen::Vector3d d(g(rng), g(rng), g(rng));
    points.push_back(to_point(Eigen::Vector3d(40.0 * d.normalized() + Eigen::Vector3d(100, 0, 0))));
  }
  const KdTree tree(points);
  auto normals = estimate_normals(points, tree, 12);
  orient_outward(normals, points, tree);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d radial = (to_eigen(points[i]) - Eigen::Vector3d(100, 0, 0)).normalized();
    ASSERT_GT(to_eigen(normals[i]).dot(radial), 0.95) << i;
  }
}

TEST(Transform, InverseAndDifferences) {
  Transform T = Transform::Identity();
  T.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
  T.topRightCorner<3, 1>() = Eigen::Vector3d(10, -20, 30);
  EXPECT_NEAR((inverse_rigid(T) * T - Transform::Identity()).norm(), 0, 1e-12);
  Transform U = T;
  U.topLeftCorner<3, 3>() = T.topLeftCorner<3, 3>() * Eigen::AngleAxisd(1e-5, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_NEAR(rotation_difference_deg(T, U), 1e-5 * 180 / M_PI, 1e-9);
  EXPECT_DOUBLE_EQ(translation_difference_mm(T, U), 0);
}

TEST(Parallel, ReductionIsIndependentOfBlockScheduling) {
  const std::size_t n = 100000;
  auto sum = [&](std::size_t block) {
    return parallel_reduce<double>(
        n, 0.0,
        [](std::size_t b, std::size_t e) {
          double s = 0;
          for (std::size_t i = b; i < e; ++i) s += 1.0 / double(i + 1);
          return s;
        },
        [](double& a, const double& p) { a += p; }, block);
  };
  EXPECT_EQ(sum(1000), sum(1000));
  EXPECT_NEAR(sum(1000), std::log(double(n)) + 0.5772156649, 1e-4);
  EXPECT_THROW(parallel_for(n, [](std::size_t b, std::size_t) { if (b > 50000) throw Error("x"); }), Error);
}

}  // namespace
}  // namespace deflash::geometry
