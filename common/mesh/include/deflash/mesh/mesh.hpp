#pragma once
// Checks and measures of a TriangleMesh (deflash/core/triangle_mesh.hpp): vertices in mm, triangles
// counter-clockwise seen from outside, so (b - a) x (c - a) points outward.
#include <string>
#include <vector>

#include "deflash/core/point_cloud.hpp"
#include "deflash/core/triangle_mesh.hpp"

namespace deflash::mesh {

// Throws Error naming `what` (e.g. the file) and the first problem: a vertex with a NaN/Inf coordinate,
// a triangle index out of range, more than 2^32 - 1 vertices. An empty mesh is valid here; the
// algorithms that need a surface (sample_surface, MeshSurface) refuse it themselves.
void validate(const TriangleMesh& mesh, const std::string& what);

// Sum of the triangle areas, mm^2 (computed in double).
double surface_area(const TriangleMesh& mesh);

// Area of each triangle, mm^2.
std::vector<double> triangle_areas(const TriangleMesh& mesh);

// Unit normal of each triangle from its winding, (b - a) x (c - a) normalised; (0, 0, 0) for a triangle of
// zero area. Outward on a consistently wound closed mesh.
std::vector<Point3f> triangle_normals(const TriangleMesh& mesh);

// Axis-aligned bounds of the vertices the triangles use; throws Error for a mesh without triangles.
Bounds3f bounds(const TriangleMesh& mesh);

}  // namespace deflash::mesh
