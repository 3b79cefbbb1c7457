#pragma once
// A triangle mesh: the form CAD exports reference models in (STL, PLY with faces).
//
// Units: vertex positions in mm in the frame named by frame_id. Triangles index vertices; their corner
// order is counter-clockwise seen from outside, so (b - a) x (c - a) points outward on a closed part.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "deflash/core/point_cloud.hpp"

namespace deflash {

using TriangleIndices = std::array<std::uint32_t, 3>;

struct TriangleMesh {
  std::string frame_id;
  std::vector<Point3f> vertices;           // mm
  std::vector<TriangleIndices> triangles;  // counter-clockwise from outside

  bool empty() const { return triangles.empty(); }
};

}  // namespace deflash
