#pragma once
// The reference surface of a triangle mesh: exact closest point and signed distance.
//
// closest() finds the true closest point on the triangles (all Voronoi regions of a triangle: its face,
// three edges, three corners), with a bounding-volume hierarchy whose pruning is exact: a subtree is
// skipped only when its box is farther than the best triangle found, so the closest triangle is never
// missed. The sign comes from angle-weighted pseudo-normals (Baerentzen & Aanaes 2005): the face normal
// when the closest point is inside a face, the normalised sum of the adjacent face normals on an edge,
// the sum weighted by the corner angles at a vertex. That makes the sign right near edges and corners,
// where the normal of the one triangle found would not be. It assumes a closed (watertight),
// consistently wound mesh; near open borders or self-intersections the sign can be wrong.
//
// Most scan points lie within the noise of the surface; those are settled without the BVH by a sparse
// grid of cells listing the triangles that touch them (exact too: the ball through the best triangle must
// lie inside the cells searched). Farther queries fall back to the BVH with the grid's bound.
//
// Computed in double from the float vertices. Zero-area triangles are left out (they carry no surface).
// Queries are const and safe from any number of threads. At exactly equidistant triangles the one
// reported may depend on the search order; the distance does not.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "deflash/core/point_cloud.hpp"
#include "deflash/core/triangle_mesh.hpp"
#include "deflash/geometry/surface.hpp"

namespace deflash::mesh {

// Which part of the triangle the closest point lies in.
enum class Feature : std::uint8_t { Face, Edge, Vertex };

struct MeshHit {
  geometry::SurfacePoint surface;   // point on the mesh, outward normal, signed distance (mm)
  std::uint32_t triangle = 0;       // index into the mesh's triangles
  Feature feature = Feature::Face;
  std::uint8_t feature_index = 0;   // Edge: 0 = corners 0-1, 1 = 1-2, 2 = 2-0; Vertex: corner 0..2
};

class MeshSurface : public geometry::Surface {
 public:
  // Copies what it needs from the mesh. Throws Error for an invalid mesh (mesh::validate) or one
  // without a triangle of non-zero area.
  explicit MeshSurface(const TriangleMesh& mesh);
  ~MeshSurface() override;
  MeshSurface(MeshSurface&&) noexcept;
  MeshSurface& operator=(MeshSurface&&) noexcept;
  MeshSurface(const MeshSurface&) = delete;
  MeshSurface& operator=(const MeshSurface&) = delete;

  // The query in the mesh's frame (mm).
  geometry::SurfacePoint closest(const Point3f& query) const override;
  MeshHit closest_hit(const Point3f& query) const;

  // The closest point if it is no farther than max_distance_mm from the query, else nothing; cheaper than
  // closest() for far queries, as the search starts with that bound.
  std::optional<MeshHit> closest_within(const Point3f& query, double max_distance_mm) const;

  // closest() for every query, in parallel (geometry::parallel_for; identical results for any thread
  // count). Consecutive queries that are close together (scan order) are faster: each block of queries
  // starts its search from the previous query's triangle.
  std::vector<geometry::SurfacePoint> closest_all(const std::vector<Point3f>& queries) const;
  std::vector<MeshHit> closest_hits(const std::vector<Point3f>& queries) const;

  std::size_t triangle_count() const;  // triangles searched (zero-area ones left out)

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace deflash::mesh
