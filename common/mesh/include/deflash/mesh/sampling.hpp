#pragma once
// Evenly spaced points on a triangle mesh: the reference cloud that registration (features, ICP) and
// segmentation work with when the reference model is a mesh.
//
// Method: stratified, not independent random. The triangles are put in Morton (Z-curve) order of their
// centroids and laid end to end by area; `count` samples at equal steps of area (one random offset for
// all) then give every triangle floor or ceil of its area share (area-weighted, with no counting noise),
// and neighbouring small triangles take turns along the curve. A triangle with m samples is cut into m
// cells of equal area by recursive longest-edge bisection (which keeps cells compact), and each cell gets
// one point, jittered around the cell's centre by up to half the way to its border. So samples neither
// clump nor leave holes the way independent random sampling does: nearest-neighbour spacing varies far
// less (tests/mesh measures it against independent sampling).
//
// Deterministic: the same mesh, count and seed give the same points on every machine and thread count
// (the random numbers come from a counter-based hash of the seed, the triangle index and the draw).
// Points come out grouped by triangle in Morton order, so neighbouring points are close in memory too.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "deflash/core/point_cloud.hpp"
#include "deflash/core/triangle_mesh.hpp"

namespace deflash::mesh {

struct SampledSurface {
  std::vector<Point3f> points;           // mm, on the triangles, in the mesh's frame
  std::vector<Point3f> normals;          // unit outward normal of the triangle each point lies on
  std::vector<std::uint32_t> triangles;  // index into mesh.triangles of each point's triangle
};

// Exactly `count` points, area-weighted. Throws Error for an invalid mesh (see validate), a mesh of zero
// total area, or count == 0. Zero-area triangles get no points.
SampledSurface sample_surface(const TriangleMesh& mesh, std::size_t count, std::uint32_t seed);

// The count that gives about `spacing_mm` between neighbouring samples: area / spacing^2 (the spacing of a
// square grid of that density). Throws Error for spacing_mm <= 0 or a count beyond 2^32 - 1.
std::size_t sample_count_for_spacing(const TriangleMesh& mesh, double spacing_mm);

}  // namespace deflash::mesh
