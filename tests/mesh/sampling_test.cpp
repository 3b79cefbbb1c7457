// sample_surface: count, points on their triangles, area-proportional coverage, even spacing, determinism.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

#include "deflash/core/error.hpp"
#include "deflash/geometry/kd_tree.hpp"
#include "deflash/mesh/mesh.hpp"
#include "deflash/mesh/sampling.hpp"
#include "mesh_test_support.hpp"

namespace deflash::mesh::test {
namespace {

struct Spacing {
  double mean = 0;
  double cv = 0;          // standard deviation / mean of the nearest-neighbour distances
  double p01 = 0;         // 1st percentile, as a fraction of the mean
};

Spacing nearest_neighbour_spacing(const std::vector<Point3f>& points) {
  const geometry::KdTree tree(points);
  std::vector<double> d(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    geometry::Neighbour n[2];
    tree.k_nearest(points[i], 2, n);
    d[i] = std::sqrt(double(n[1].squared_distance_mm2));
  }
  Spacing s;
  s.mean = std::accumulate(d.begin(), d.end(), 0.0) / double(d.size());
  double var = 0;
  for (double x : d) var += (x - s.mean) * (x - s.mean);
  s.cv = std::sqrt(var / double(d.size())) / s.mean;
  std::sort(d.begin(), d.end());
  s.p01 = d[d.size() / 100] / s.mean;
  return s;
}

// The textbook alternative, for comparison: independent area-weighted random points.
std::vector<Point3f> independent_samples(const TriangleMesh& mesh, std::size_t count, unsigned seed) {
  const std::vector<double> areas = triangle_areas(mesh);
  std::mt19937 rng(seed);
  std::discrete_distribution<std::size_t> pick(areas.begin(), areas.end());
  std::uniform_real_distribution<double> u01(0, 1);
  std::vector<Point3f> points;
  for (std::size_t i = 0; i < count; ++i) {
    const auto& t = mesh.triangles[pick(rng)];
    double u = u01(rng), v = u01(rng);
    if (u + v > 1) u = 1 - u, v = 1 - v;
    const Eigen::Vector3d a = vec(mesh.vertices[t[0]]);
    points.push_back(pt(a + u * (vec(mesh.vertices[t[1]]) - a) + v * (vec(mesh.vertices[t[2]]) - a)));
  }
  return points;
}

void expect_on_triangles(const TriangleMesh& mesh, const SampledSurface& s) {
  const auto normals = triangle_normals(mesh);
  for (std::size_t i = 0; i < s.points.size(); ++i) {
    const auto& t = mesh.triangles[s.triangles[i]];
    const Eigen::Vector3d p = vec(s.points[i]);
    const Eigen::Vector3d c =
        brute_closest_on_triangle(p, vec(mesh.vertices[t[0]]), vec(mesh.vertices[t[1]]), vec(mesh.vertices[t[2]]));
    ASSERT_LT((p - c).norm(), 1e-5) << "point " << i;
    ASSERT_TRUE(s.normals[i] == normals[s.triangles[i]]) << "point " << i;
  }
}

// Every triangle gets its area share of the samples, rounded up or down.
void expect_area_proportional(const TriangleMesh& mesh, const SampledSurface& s) {
  std::vector<std::size_t> per_triangle(mesh.triangles.size(), 0);
  for (std::uint32_t t : s.triangles) ++per_triangle[t];
  const std::vector<double> areas = triangle_areas(mesh);
  const double total = std::accumulate(areas.begin(), areas.end(), 0.0);
  for (std::size_t t = 0; t < areas.size(); ++t) {
    const double expected = double(s.points.size()) * areas[t] / total;
    ASSERT_LT(std::fabs(double(per_triangle[t]) - expected), 1.0 + 1e-9) << "triangle " << t;
  }
}

TEST(Sampling, ExactCountOnTheTrianglesInProportionToArea) {
  const TriangleMesh sphere = icosphere(50, 4);  // 5120 nearly equal triangles
  for (std::size_t count : {std::size_t(1), std::size_t(777), std::size_t(5120), std::size_t(40000)}) {
    const SampledSurface s = sample_surface(sphere, count, 7);
    ASSERT_EQ(s.points.size(), count);
    ASSERT_EQ(s.normals.size(), count);
    ASSERT_EQ(s.triangles.size(), count);
    expect_on_triangles(sphere, s);
    expect_area_proportional(sphere, s);
  }
  // Very different triangle sizes: a coarse cube next to a fine torus in one mesh.
  TriangleMesh mixed = torus(30, 5, 90, 24);
  const TriangleMesh box = cube(20);
  const auto offset = static_cast<std::uint32_t>(mixed.vertices.size());
  for (const Point3f& v : box.vertices) mixed.vertices.push_back({v.x + 50, v.y, v.z});
  for (const auto& t : box.triangles) mixed.triangles.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
  mixed.triangles.push_back({0, 0, 1});  // zero area: no samples
  const SampledSurface s = sample_surface(mixed, 30000, 3);
  expect_on_triangles(mixed, s);
  expect_area_proportional(mixed, s);
  EXPECT_EQ(std::count(s.triangles.begin(), s.triangles.end(), std::uint32_t(mixed.triangles.size() - 1)), 0);
}

TEST(Sampling, SpacingIsEven) {
  // Many samples per triangle (cube) and few per triangle (fine sphere, torus): all far more even than
  // independent random sampling, whose nearest-neighbour distances scatter with CV ~0.52 and whose 1st
  // percentile is ~0.12 of the mean (measured here: ~0.20 and ~0.58 for sample_surface).
  struct Case {
    TriangleMesh mesh;
    std::size_t count;
  };
  for (const Case& c : {Case{cube(10), 30000}, Case{icosphere(20, 5), 40000}, Case{torus(30, 6, 200, 50), 40000}}) {
    const Spacing even = nearest_neighbour_spacing(sample_surface(c.mesh, c.count, 11).points);
    const Spacing random = nearest_neighbour_spacing(independent_samples(c.mesh, c.count, 11));
    EXPECT_GT(random.cv, 0.4);
    EXPECT_LT(even.cv, 0.3) << "triangles " << c.mesh.triangles.size();
    EXPECT_LT(even.cv, 0.6 * random.cv) << "triangles " << c.mesh.triangles.size();
    EXPECT_GT(even.p01, 0.4) << "clumps: 1% of the points have a neighbour closer than this fraction of the mean";
    // The spacing sample_count_for_spacing promises, within the factor a hexagonal vs square packing makes.
    const double spacing = std::sqrt(surface_area(c.mesh) / double(c.count));
    EXPECT_GT(even.mean, 0.6 * spacing);
    EXPECT_LT(even.mean, 1.2 * spacing);
  }
}

TEST(Sampling, DeterministicForASeed) {
  const TriangleMesh mesh = torus(30, 6, 60, 20);
  const SampledSurface a = sample_surface(mesh, 10000, 5), b = sample_surface(mesh, 10000, 5);
  ASSERT_EQ(a.points.size(), b.points.size());
  for (std::size_t i = 0; i < a.points.size(); ++i) {
    ASSERT_TRUE(a.points[i] == b.points[i]) << i;
    ASSERT_EQ(a.triangles[i], b.triangles[i]) << i;
  }
  const SampledSurface c = sample_surface(mesh, 10000, 6);
  std::size_t same = 0;
  for (std::size_t i = 0; i < a.points.size(); ++i) same += a.points[i] == c.points[i];
  EXPECT_LT(same, 10u);
}

TEST(Sampling, CountForSpacingAndErrors) {
  EXPECT_EQ(sample_count_for_spacing(cube(10), 0.5), 2400u);
  EXPECT_THROW(sample_count_for_spacing(cube(10), 0), Error);
  EXPECT_THROW(sample_surface(cube(), 0, 1), Error);
  EXPECT_THROW(sample_surface(TriangleMesh{}, 10, 1), Error);
  TriangleMesh flat = cube();
  flat.triangles = {{0, 0, 1}, {2, 2, 2}};
  EXPECT_THROW(sample_surface(flat, 10, 1), Error);
  TriangleMesh bad = cube();
  bad.triangles[0][0] = 100;
  EXPECT_THROW(sample_surface(bad, 10, 1), Error);
}

}  // namespace
}  // namespace deflash::mesh::test
