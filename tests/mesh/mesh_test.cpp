// mesh::validate, areas, normals and bounds.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "deflash/core/error.hpp"
#include "deflash/mesh/mesh.hpp"
#include "mesh_test_support.hpp"

namespace deflash::mesh::test {
namespace {

std::string validation_error(const TriangleMesh& mesh) {
  try {
    validate(mesh, "part.stl");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(Mesh, ValidateNamesTheProblem) {
  EXPECT_EQ(validation_error(cube()), "");
  EXPECT_EQ(validation_error(TriangleMesh{}), "");
  TriangleMesh mesh = cube();
  mesh.triangles[5][2] = 9;
  EXPECT_TRUE(contains(validation_error(mesh), "part.stl: triangle 5 corner 2 refers to vertex 9, but the mesh has 8"));
  mesh = cube();
  mesh.vertices[7].z = std::numeric_limits<float>::quiet_NaN();
  EXPECT_TRUE(contains(validation_error(mesh), "part.stl: vertex 7 has a NaN"));
}

TEST(Mesh, AreasNormalsAndBounds) {
  const TriangleMesh box = cube(10);
  EXPECT_DOUBLE_EQ(surface_area(box), 600.0);
  for (double a : triangle_areas(box)) EXPECT_DOUBLE_EQ(a, 50.0);
  const auto normals = triangle_normals(box);
  ASSERT_EQ(normals.size(), 12u);
  for (std::size_t t = 0; t < normals.size(); ++t) {
    const auto& tri = box.triangles[t];
    const Eigen::Vector3d centroid = (vec(box.vertices[tri[0]]) + vec(box.vertices[tri[1]]) + vec(box.vertices[tri[2]])) / 3;
    const Eigen::Vector3d n = vec(normals[t]);
    EXPECT_NEAR(n.norm(), 1.0, 1e-6);
    // Outward and axis-aligned: the normal is the direction from the centre to the face's plane.
    const Eigen::Vector3d out = centroid - Eigen::Vector3d(5, 5, 5);
    int axis = 0;
    out.cwiseAbs().maxCoeff(&axis);
    EXPECT_NEAR(n[axis], out[axis] > 0 ? 1.0 : -1.0, 1e-6);
  }
  const Bounds3f b = bounds(box);
  EXPECT_TRUE(b.min == (Point3f{0, 0, 0}));
  EXPECT_TRUE(b.max == (Point3f{10, 10, 10}));
  EXPECT_THROW(bounds(TriangleMesh{}), Error);

  // A fine icosphere approaches the sphere's area from below; its normals point outward.
  const TriangleMesh sphere = icosphere(3, 4);
  const double pi = 3.14159265358979323846;
  EXPECT_LT(surface_area(sphere), 4 * pi * 9);
  EXPECT_GT(surface_area(sphere), 0.99 * 4 * pi * 9);
  const auto sphere_normals = triangle_normals(sphere);
  for (std::size_t t = 0; t < sphere_normals.size(); ++t)
    EXPECT_GT(vec(sphere_normals[t]).dot(vec(sphere.vertices[sphere.triangles[t][0]])), 0) << t;

  TriangleMesh degenerate = cube();
  degenerate.triangles.push_back({0, 0, 1});
  EXPECT_TRUE(triangle_normals(degenerate).back() == (Point3f{0, 0, 0}));
  EXPECT_DOUBLE_EQ(surface_area(degenerate), 6.0);
}

}  // namespace
}  // namespace deflash::mesh::test
