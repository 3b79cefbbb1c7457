#include "deflash/mesh/mesh.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include <Eigen/Core>

#include "deflash/core/error.hpp"
#include "deflash/geometry/geometry.hpp"

namespace deflash::mesh {
namespace {

Eigen::Vector3d twice_area_vector(const TriangleMesh& mesh, const TriangleIndices& t) {
  const Eigen::Vector3d a = geometry::to_eigen(mesh.vertices[t[0]]);
  return (geometry::to_eigen(mesh.vertices[t[1]]) - a).cross(geometry::to_eigen(mesh.vertices[t[2]]) - a);
}

}  // namespace

void validate(const TriangleMesh& mesh, const std::string& what) {
  if (mesh.vertices.size() > std::numeric_limits<std::uint32_t>::max())
    throw Error(what + ": " + std::to_string(mesh.vertices.size()) + " vertices exceed the 2^32 - 1 a mesh can index");
  // Checked first, worded only on failure: this runs on every mesh a stage is given.
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Point3f& p = mesh.vertices[i];
    if (!(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)))
      throw Error(what + ": vertex " + std::to_string(i) + " has a NaN or infinite coordinate");
  }
  const std::size_t n = mesh.vertices.size();
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const TriangleIndices& triangle = mesh.triangles[t];
    for (std::size_t k = 0; k < 3; ++k)
      if (triangle[k] >= n)
        throw Error(what + ": triangle " + std::to_string(t) + " corner " + std::to_string(k) + " refers to vertex " +
                    std::to_string(triangle[k]) + ", but the mesh has " + std::to_string(n) + " vertices");
  }
}

double surface_area(const TriangleMesh& mesh) {
  double total = 0;
  for (const TriangleIndices& t : mesh.triangles) total += 0.5 * twice_area_vector(mesh, t).norm();
  return total;
}

std::vector<double> triangle_areas(const TriangleMesh& mesh) {
  std::vector<double> areas(mesh.triangles.size());
  for (std::size_t t = 0; t < areas.size(); ++t) areas[t] = 0.5 * twice_area_vector(mesh, mesh.triangles[t]).norm();
  return areas;
}

std::vector<Point3f> triangle_normals(const TriangleMesh& mesh) {
  std::vector<Point3f> normals(mesh.triangles.size());
  for (std::size_t t = 0; t < normals.size(); ++t) {
    const Eigen::Vector3d n = twice_area_vector(mesh, mesh.triangles[t]);
    const double length = n.norm();
    normals[t] = length > 0 ? geometry::to_point(Eigen::Vector3d(n / length)) : Point3f{};
  }
  return normals;
}

Bounds3f bounds(const TriangleMesh& mesh) {
  require(!mesh.triangles.empty(), "mesh bounds: the mesh has no triangles");
  constexpr float inf = std::numeric_limits<float>::infinity();
  Bounds3f b{{inf, inf, inf}, {-inf, -inf, -inf}};
  for (const TriangleIndices& t : mesh.triangles)
    for (std::uint32_t v : t) {
      const Point3f& p = mesh.vertices[v];
      b.min = {std::min(b.min.x, p.x), std::min(b.min.y, p.y), std::min(b.min.z, p.z)};
      b.max = {std::max(b.max.x, p.x), std::max(b.max.y, p.y), std::max(b.max.z, p.z)};
    }
  return b;
}

}  // namespace deflash::mesh
