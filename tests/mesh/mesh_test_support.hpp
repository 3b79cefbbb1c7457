#pragma once
// Meshes built in the tests, with ground truth an independent computation can check against.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "deflash/core/triangle_mesh.hpp"

namespace deflash::mesh::test {

inline Eigen::Vector3d vec(const Point3f& p) { return {p.x, p.y, p.z}; }
inline Point3f pt(const Eigen::Vector3d& v) {
  return {static_cast<float>(v.x()), static_cast<float>(v.y()), static_cast<float>(v.z())};
}

// Axis-aligned cube [0, size]^3, each face split into two triangles, wound outward: 8 vertices, 12 triangles.
inline TriangleMesh cube(float size = 1.0f) {
  TriangleMesh mesh;
  for (int i = 0; i < 8; ++i)
    mesh.vertices.push_back({(i & 1) ? size : 0.0f, (i & 2) ? size : 0.0f, (i & 4) ? size : 0.0f});
  // Faces as corner quads (counter-clockwise seen from outside).
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    mesh.triangles.push_back({std::uint32_t(q[0]), std::uint32_t(q[1]), std::uint32_t(q[2])});
    mesh.triangles.push_back({std::uint32_t(q[0]), std::uint32_t(q[2]), std::uint32_t(q[3])});
  }
  return mesh;
}

// Icosahedron subdivided `levels` times, vertices pushed onto the sphere: 20 * 4^levels nearly equal
// triangles, outward winding.
inline TriangleMesh icosphere(double radius, int levels) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                                    {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  for (auto& p : v) p.normalize();
  std::vector<std::array<std::uint32_t, 3>> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                                 {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                                 {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                                 {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (int level = 0; level < levels; ++level) {
    std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> middle;
    auto mid = [&](std::uint32_t a, std::uint32_t b) {
      const auto key = std::minmax(a, b);
      const auto it = middle.find(key);
      if (it != middle.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      const auto id = static_cast<std::uint32_t>(v.size() - 1);
      middle.emplace(key, id);
      return id;
    };
    std::vector<std::array<std::uint32_t, 3>> next;
    for (const auto& tri : f) {
      const std::uint32_t ab = mid(tri[0], tri[1]), bc = mid(tri[1], tri[2]), ca = mid(tri[2], tri[0]);
      next.push_back({tri[0], ab, ca});
      next.push_back({tri[1], bc, ab});
      next.push_back({tri[2], ca, bc});
      next.push_back({ab, bc, ca});
    }
    f = std::move(next);
  }
  TriangleMesh mesh;
  for (const auto& p : v) mesh.vertices.push_back(pt(p * radius));
  for (const auto& tri : f) mesh.triangles.push_back({tri[0], tri[1], tri[2]});
  return mesh;
}

// Torus around z: major radius R, minor r, u x v quads split in two, outward winding. Not convex.
inline TriangleMesh torus(double major, double minor, int u_steps, int v_steps) {
  TriangleMesh mesh;
  const double pi = 3.14159265358979323846;
  for (int i = 0; i < u_steps; ++i)
    for (int j = 0; j < v_steps; ++j) {
      const double u = 2 * pi * i / u_steps, v = 2 * pi * j / v_steps;
      mesh.vertices.push_back(pt({(major + minor * std::cos(v)) * std::cos(u), (major + minor * std::cos(v)) * std::sin(u),
                                  minor * std::sin(v)}));
    }
  auto id = [&](int i, int j) { return std::uint32_t(((i % u_steps) * v_steps) + (j % v_steps)); };
  for (int i = 0; i < u_steps; ++i)
    for (int j = 0; j < v_steps; ++j) {
      mesh.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      mesh.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return mesh;
}

// A closed, non-convex solid made of unit voxels: the boundary faces between filled and empty cells,
// each split into two triangles, vertices shared through their integer grid position. Concave edges and
// corners wherever the voxels make a step. Inside/outside is exact: a point is inside iff its cell is filled.
struct VoxelSolid {
  std::set<std::tuple<int, int, int>> filled;
  bool inside(const Eigen::Vector3d& p) const {
    return filled.count({int(std::floor(p.x())), int(std::floor(p.y())), int(std::floor(p.z()))}) > 0;
  }
  TriangleMesh mesh(double cell_mm) const {
    TriangleMesh mesh;
    std::map<std::tuple<int, int, int>, std::uint32_t> index;
    auto vertex = [&](int x, int y, int z) {
      const auto key = std::make_tuple(x, y, z);
      const auto it = index.find(key);
      if (it != index.end()) return it->second;
      mesh.vertices.push_back(pt(Eigen::Vector3d(x, y, z) * cell_mm));
      const auto id = static_cast<std::uint32_t>(mesh.vertices.size() - 1);
      index.emplace(key, id);
      return id;
    };
    for (const auto& [x, y, z] : filled)
      for (int axis = 0; axis < 3; ++axis)
        for (int side = 0; side < 2; ++side) {
          int n[3] = {x, y, z};
          n[axis] += side ? 1 : -1;
          if (filled.count({n[0], n[1], n[2]})) continue;
          // Face on plane axis = (cell + side); two tangent axes in right-handed order.
          const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
          int corner[4][3];
          const int offsets[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
          for (int c = 0; c < 4; ++c) {
            corner[c][0] = x;
            corner[c][1] = y;
            corner[c][2] = z;
            corner[c][axis] += side;
            corner[c][a1] += offsets[c][0];
            corner[c][a2] += offsets[c][1];
          }
          std::uint32_t q[4];
          for (int c = 0; c < 4; ++c) q[c] = vertex(corner[c][0], corner[c][1], corner[c][2]);
          // (a1, a2) counter-clockwise looks along +axis: outward for side 1, reversed for side 0.
          if (side) {
            mesh.triangles.push_back({q[0], q[1], q[2]});
            mesh.triangles.push_back({q[0], q[2], q[3]});
          } else {
            mesh.triangles.push_back({q[0], q[2], q[1]});
            mesh.triangles.push_back({q[0], q[3], q[2]});
          }
        }
    return mesh;
  }
};

// Closest point on one triangle, computed another way than the library does: the projection onto the
// plane if it falls inside, else the best of the three edge segments.
inline Eigen::Vector3d closest_on_segment(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d d = b - a;
  const double t = std::clamp((p - a).dot(d) / d.squaredNorm(), 0.0, 1.0);
  return a + t * d;
}

inline Eigen::Vector3d brute_closest_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                                 const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
  const Eigen::Vector3d q = p - n * n.dot(p - a);
  const bool inside = n.dot((b - a).cross(q - a)) >= 0 && n.dot((c - b).cross(q - b)) >= 0 &&
                      n.dot((a - c).cross(q - c)) >= 0;
  if (inside) return q;
  Eigen::Vector3d best = closest_on_segment(p, a, b);
  for (const Eigen::Vector3d& e : {closest_on_segment(p, b, c), closest_on_segment(p, c, a)})
    if ((p - e).squaredNorm() < (p - best).squaredNorm()) best = e;
  return best;
}

struct BruteClosest {
  Eigen::Vector3d point;
  double distance = std::numeric_limits<double>::infinity();
  std::size_t triangle = 0;
};

inline BruteClosest brute_closest(const TriangleMesh& mesh, const Eigen::Vector3d& p) {
  BruteClosest best;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    const Eigen::Vector3d c =
        brute_closest_on_triangle(p, vec(mesh.vertices[tri[0]]), vec(mesh.vertices[tri[1]]), vec(mesh.vertices[tri[2]]));
    const double d = (p - c).norm();
    if (d < best.distance) best = {c, d, t};
  }
  return best;
}

// Largest signed distance to the face planes: negative exactly inside a convex mesh.
inline double convex_plane_distance(const TriangleMesh& mesh, const Eigen::Vector3d& p) {
  double worst = -std::numeric_limits<double>::infinity();
  for (const auto& tri : mesh.triangles) {
    const Eigen::Vector3d a = vec(mesh.vertices[tri[0]]);
    const Eigen::Vector3d n = (vec(mesh.vertices[tri[1]]) - a).cross(vec(mesh.vertices[tri[2]]) - a).normalized();
    worst = std::max(worst, n.dot(p - a));
  }
  return worst;
}

}  // namespace deflash::mesh::test

namespace deflash::mesh::test {

// For error messages: says what was missing from what.
inline ::testing::AssertionResult contains(const std::string& text, const std::string& part) {
  if (text.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "'" << text << "' does not contain '" << part << "'";
}

}  // namespace deflash::mesh::test
