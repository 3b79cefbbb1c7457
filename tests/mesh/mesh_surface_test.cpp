// MeshSurface: exact closest points against brute force, the sign near faces, edges and corners of convex
// and non-convex solids, the batch query, bounded queries and errors.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "deflash/core/error.hpp"
#include "deflash/geometry/parallel.hpp"
#include "deflash/mesh/mesh.hpp"
#include "deflash/mesh/mesh_surface.hpp"
#include "deflash/mesh/sampling.hpp"
#include "mesh_test_support.hpp"

namespace deflash::mesh::test {
namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Vector3d random_direction(std::mt19937& rng) {
  std::normal_distribution<double> g(0, 1);
  Eigen::Vector3d v(g(rng), g(rng), g(rng));
  return v.normalized();
}

// Queries that stress every Voronoi region: around corners, around edge midpoints, off the faces, and
// anywhere in a box around the mesh. Returned as floats, the queries' real type: the tests then take
// them to double from memory (GCC 12.2 at -O2 can drop a float rounding between double values that stay
// in registers, which would make the brute force answer a slightly different query).
std::vector<Point3f> stress_queries(const TriangleMesh& mesh, double reach_mm, std::size_t per_kind,
                                            unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u01(0, 1);
  std::uniform_int_distribution<std::size_t> any_triangle(0, mesh.triangles.size() - 1);
  std::vector<Point3f> q;
  const Bounds3f b = bounds(mesh);
  const Eigen::Vector3d low = vec(b.min), high = vec(b.max), pad = (high - low) * 0.2;
  for (std::size_t i = 0; i < per_kind; ++i) {
    const auto& t = mesh.triangles[any_triangle(rng)];
    const Eigen::Vector3d a = vec(mesh.vertices[t[0]]), bb = vec(mesh.vertices[t[1]]), c = vec(mesh.vertices[t[2]]);
    q.push_back(pt(a + random_direction(rng) * reach_mm * u01(rng)));
    q.push_back(pt((a + bb) / 2 + random_direction(rng) * reach_mm * u01(rng)));
    double u = u01(rng), v = u01(rng);
    if (u + v > 1) u = 1 - u, v = 1 - v;
    const Eigen::Vector3d n = (bb - a).cross(c - a).normalized();
    q.push_back(pt(a + u * (bb - a) + v * (c - a) + n * reach_mm * (2 * u01(rng) - 1)));
    q.push_back(pt(low - pad + (high - low + 2 * pad).cwiseProduct(Eigen::Vector3d(u01(rng), u01(rng), u01(rng)))));
  }
  return q;
}

// Distance and closest point as brute force finds them; the sign as `inside` says, wherever the query
// is clearly off the surface.
template <typename Inside>
void expect_matches_brute_force(const TriangleMesh& mesh, const std::vector<Point3f>& queries, Inside inside,
                                double sign_margin_mm) {
  const MeshSurface surface(mesh);
  std::size_t signs_checked = 0, features[3] = {0, 0, 0};
  for (std::size_t i = 0; i < queries.size(); ++i) {
    const Point3f& q = queries[i];
    const Eigen::Vector3d qd = vec(q);
    const BruteClosest truth = brute_closest(mesh, qd);
    const MeshHit hit = surface.closest_hit(q);
    const double distance = std::fabs(hit.surface.signed_distance_mm);
    ASSERT_NEAR(distance, truth.distance, 1e-9 * (1 + truth.distance)) << "query " << i;
    ASSERT_NEAR((hit.surface.point - qd).norm(), distance, 1e-9 * (1 + distance)) << "query " << i;
    // The reported point lies on the reported triangle.
    const auto& t = mesh.triangles[hit.triangle];
    const Eigen::Vector3d on = brute_closest_on_triangle(hit.surface.point, vec(mesh.vertices[t[0]]),
                                                         vec(mesh.vertices[t[1]]), vec(mesh.vertices[t[2]]));
    ASSERT_LT((on - hit.surface.point).norm(), 1e-9) << "query " << i;
    ASSERT_NEAR(hit.surface.normal.norm(), 1.0, 1e-12);
    ++features[static_cast<int>(hit.feature)];
    if (truth.distance > sign_margin_mm) {
      ++signs_checked;
      ASSERT_EQ(hit.surface.signed_distance_mm < 0, inside(qd))
          << "query " << i << " at " << qd.transpose() << ", distance " << truth.distance << ", feature "
          << int(hit.feature);
    }
  }
  // The queries reached every kind of region, so each sign rule was exercised.
  EXPECT_GT(signs_checked, queries.size() / 2);
  for (std::size_t f : features) EXPECT_GT(f, queries.size() / 50);
}

TEST(MeshSurface, ConvexSphereMatchesBruteForce) {
  const TriangleMesh sphere = icosphere(20, 3);
  const auto queries = stress_queries(sphere, 2.0, 400, 1);
  expect_matches_brute_force(sphere, queries, [&](const Eigen::Vector3d& p) { return convex_plane_distance(sphere, p) < 0; },
                             1e-6);
}

TEST(MeshSurface, NonConvexVoxelSolidMatchesBruteForce) {
  // A 4x4x2 block with a pit in the top, a notch out of one top corner and a bump on another: concave
  // edges and corners (the pit floor, notch, bump base) as well as convex ones. Rotated and moved off
  // the axes so nothing is aligned with the BVH boxes.
  VoxelSolid solid;
  for (int x = 0; x < 4; ++x)
    for (int y = 0; y < 4; ++y)
      for (int z = 0; z < 2; ++z) solid.filled.insert({x, y, z});
  solid.filled.erase({1, 1, 1});
  solid.filled.erase({3, 3, 1});
  solid.filled.insert({0, 3, 2});
  constexpr double cell = 10;
  const TriangleMesh local = solid.mesh(cell);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::Vector3d shift(12.5, -40.25, 7.125);
  TriangleMesh mesh = local;
  for (auto& v : mesh.vertices) v = pt(R * vec(v) + shift);
  const auto queries = stress_queries(mesh, 4.0, 500, 2);
  auto inside = [&](const Eigen::Vector3d& p) { return solid.inside(R.transpose() * (p - shift) / cell); };
  // Float vertices move the surface by up to ~1e-5 mm from the exact solid the inside test knows.
  expect_matches_brute_force(mesh, queries, inside, 1e-3);
}

TEST(MeshSurface, TorusSignsAgreeWithTheAnalyticSurface) {
  constexpr double R = 30, r = 6;
  const int u_steps = 120, v_steps = 40;
  const TriangleMesh mesh = torus(R, r, u_steps, v_steps);
  const MeshSurface surface(mesh);
  // The polygonal torus lies within the sagitta of the smooth one.
  const double sagitta = (R + r) * (1 - std::cos(kPi / u_steps)) + r * (1 - std::cos(kPi / v_steps));
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u01(0, 1);
  std::size_t checked = 0;
  for (int i = 0; i < 5000; ++i) {
    const Eigen::Vector3d p((u01(rng) * 2 - 1) * 40, (u01(rng) * 2 - 1) * 40, (u01(rng) * 2 - 1) * 10);
    const double analytic = std::hypot(std::hypot(p.x(), p.y()) - R, p.z()) - r;
    if (std::fabs(analytic) < 2 * sagitta) continue;
    ++checked;
    const double d = surface.closest(pt(p)).signed_distance_mm;
    ASSERT_EQ(d < 0, analytic < 0) << p.transpose();
    ASSERT_NEAR(d, analytic, 2 * sagitta);
  }
  EXPECT_GT(checked, 4000u);
}

TEST(MeshSurface, CubeFeaturesAndPseudoNormals) {
  const MeshSurface surface(cube(10));
  EXPECT_EQ(surface.triangle_count(), 12u);
  struct Expect {
    Point3f query;
    Feature feature;
    Eigen::Vector3d normal;
    double signed_distance;
    Eigen::Vector3d point;
  };
  const double s2 = std::sqrt(0.5), s3 = std::sqrt(1.0 / 3);
  const Expect cases[] = {
      {{5, 4, 15}, Feature::Face, {0, 0, 1}, 5, {5, 4, 10}},
      {{5, 4, 9}, Feature::Face, {0, 0, 1}, -1, {5, 4, 10}},
      {{12, 12, 12}, Feature::Vertex, {s3, s3, s3}, 2 * std::sqrt(3.0), {10, 10, 10}},
      {{-1, -1, -1}, Feature::Vertex, {-s3, -s3, -s3}, std::sqrt(3.0), {0, 0, 0}},
      {{3, -1, -1}, Feature::Edge, {0, -s2, -s2}, std::sqrt(2.0), {3, 0, 0}},
      {{11, 7, 11}, Feature::Edge, {s2, 0, s2}, std::sqrt(2.0), {10, 7, 10}},
  };
  for (const Expect& e : cases) {
    const MeshHit hit = surface.closest_hit(e.query);
    EXPECT_EQ(hit.feature, e.feature) << vec(e.query).transpose();
    EXPECT_LT((hit.surface.normal - e.normal).norm(), 1e-12) << vec(e.query).transpose();
    EXPECT_NEAR(hit.surface.signed_distance_mm, e.signed_distance, 1e-12);
    EXPECT_LT((hit.surface.point - e.point).norm(), 1e-12);
  }
  // Just inside a corner: three faces at the same distance, any one of them, always negative.
  EXPECT_NEAR(surface.closest({0.1f, 0.1f, 0.1f}).signed_distance_mm, -double(0.1f), 1e-9);
  EXPECT_NEAR(surface.closest({9.9f, 9.9f, 9.9f}).signed_distance_mm, -(10 - double(9.9f)), 1e-9);
  // On the surface: distance 0.
  EXPECT_EQ(surface.closest({10, 3, 4}).signed_distance_mm, 0);
}

TEST(MeshSurface, BatchAndBoundedQueriesAgreeWithSingleOnes) {
  const TriangleMesh mesh = torus(30, 6, 80, 30);
  const MeshSurface surface(mesh);
  const SampledSurface samples = sample_surface(mesh, 20000, 9);
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> offset(-3, 3);
  std::vector<Point3f> queries;
  for (std::size_t i = 0; i < samples.points.size(); ++i)
    queries.push_back(pt(vec(samples.points[i]) + vec(samples.normals[i]) * offset(rng)));
  const auto all = surface.closest_all(queries);
  const auto hits = surface.closest_hits(queries);
  ASSERT_EQ(all.size(), queries.size());
  ASSERT_EQ(hits.size(), queries.size());
  for (std::size_t i = 0; i < queries.size(); ++i) {
    const geometry::SurfacePoint one = surface.closest(queries[i]);
    ASSERT_NEAR(all[i].signed_distance_mm, one.signed_distance_mm, 1e-12) << i;
    ASSERT_EQ(hits[i].surface.signed_distance_mm, all[i].signed_distance_mm) << i;
    ASSERT_EQ(hits[i].surface.point, all[i].point) << i;
    const double d = std::fabs(one.signed_distance_mm);
    const auto near = surface.closest_within(queries[i], 1.5);
    ASSERT_EQ(near.has_value(), d <= 1.5) << i;
    if (near) {
      ASSERT_NEAR(near->surface.signed_distance_mm, one.signed_distance_mm, 1e-12);
    }
  }
  EXPECT_FALSE(surface.closest_within({0, 0, 100}, 10).has_value());
  EXPECT_THROW(surface.closest_within({0, 0, 0}, -1), Error);
  EXPECT_TRUE(surface.closest_all({}).empty());
}

TEST(MeshSurface, RefusesMeshesWithoutSurface) {
  EXPECT_THROW(MeshSurface(TriangleMesh{}), Error);
  TriangleMesh flat = cube();
  flat.triangles = {{0, 0, 1}, {0, 1, 3}};  // one zero-area triangle, one real one: searchable
  EXPECT_EQ(MeshSurface(flat).triangle_count(), 1u);
  flat.triangles = {{0, 0, 1}, {4, 4, 4}};
  EXPECT_THROW(MeshSurface{flat}, Error);
  TriangleMesh bad = cube();
  bad.triangles[2][1] = 42;
  try {
    MeshSurface{bad};
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_TRUE(contains(e.what(), "refers to vertex 42"));
  }
  // A zero-area triangle among good ones is left out of the search.
  TriangleMesh with_degenerate = cube();
  with_degenerate.triangles.push_back({1, 1, 2});
  EXPECT_EQ(MeshSurface(with_degenerate).triangle_count(), 12u);
}

}  // namespace
}  // namespace deflash::mesh::test
