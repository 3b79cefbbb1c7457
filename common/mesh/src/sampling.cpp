#include "deflash/mesh/sampling.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>

#include <Eigen/Core>

#include "deflash/core/error.hpp"
#include "deflash/geometry/geometry.hpp"
#include "deflash/geometry/parallel.hpp"
#include "deflash/mesh/mesh.hpp"

namespace deflash::mesh {
namespace {

// Counter-based random numbers (SplitMix64 finaliser): the value for (seed, stream, index) does not
// depend on how many were drawn before, so parallel blocks draw exactly what a serial loop would.
std::uint64_t mix(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

double uniform01(std::uint32_t seed, std::uint64_t stream, std::uint64_t index) {
  const std::uint64_t bits = mix(mix(mix(seed) ^ stream) ^ index);
  return double(bits >> 11) * 0x1.0p-53;  // 53 random bits: [0, 1)
}

// 10 bits per axis interleaved: the Z-order curve position of a point quantised to a 1024^3 grid.
std::uint32_t spread_bits(std::uint32_t v) {
  v = (v | (v << 16)) & 0x030000FFu;
  v = (v | (v << 8)) & 0x0300F00Fu;
  v = (v | (v << 4)) & 0x030C30C3u;
  v = (v | (v << 2)) & 0x09249249u;
  return v;
}

// How far a sample may stray from its cell's centre, as a fraction of the way to the cell's border.
// 0 would give a rigid pattern, 1 plain jittered sampling; at 0.5 spacing is nearly as even as the
// centres' while the seed still moves every point.
constexpr double kJitter = 0.5;

}  // namespace

SampledSurface sample_surface(const TriangleMesh& mesh, std::size_t count, std::uint32_t seed) {
  validate(mesh, "sample_surface: mesh");
  require(count > 0, "sample_surface: count must be at least 1, got 0");
  require(count <= std::numeric_limits<std::uint32_t>::max(),
          "sample_surface: count " + std::to_string(count) + " exceeds 2^32 - 1");
  require(!mesh.triangles.empty(), "sample_surface: the mesh has no triangles");

  const std::size_t triangle_total = mesh.triangles.size();
  const std::vector<double> areas = triangle_areas(mesh);
  const double total_area = std::accumulate(areas.begin(), areas.end(), 0.0);
  require(total_area > 0 && std::isfinite(total_area),
          "sample_surface: the mesh has no area (all " + std::to_string(triangle_total) + " triangles are degenerate)");

  // Morton order of the centroids: consecutive triangles along the area line are spatial neighbours,
  // so the equal-area steps spread the samples of small triangles evenly over the surface.
  const Bounds3f box = bounds(mesh);
  const Eigen::Vector3d low = geometry::to_eigen(box.min);
  const double extent = std::max({double(box.max.x) - box.min.x, double(box.max.y) - box.min.y,
                                  double(box.max.z) - box.min.z, 1e-30});
  std::vector<std::uint64_t> keys(triangle_total);
  for (std::size_t t = 0; t < triangle_total; ++t) {
    const TriangleIndices& tri = mesh.triangles[t];
    const Eigen::Vector3d centroid = (geometry::to_eigen(mesh.vertices[tri[0]]) + geometry::to_eigen(mesh.vertices[tri[1]]) +
                                      geometry::to_eigen(mesh.vertices[tri[2]])) / 3.0;
    std::uint32_t q[3];
    for (int k = 0; k < 3; ++k)
      q[k] = static_cast<std::uint32_t>(std::clamp((centroid[k] - low[k]) / extent * 1023.0, 0.0, 1023.0));
    const std::uint64_t code = spread_bits(q[0]) | spread_bits(q[1]) << 1 | spread_bits(q[2]) << 2;
    keys[t] = code << 32 | t;  // ties broken by index: a total order, so the sort is deterministic
  }
  std::sort(keys.begin(), keys.end());

  // Sample k sits at area position (k + offset) * step; triangle t gets those in its stretch of area.
  const double step = total_area / double(count);
  const double offset = uniform01(seed, 0, 0);
  std::vector<std::uint32_t> order(triangle_total), first(triangle_total + 1);
  double cumulative = 0;
  std::size_t taken = 0;
  for (std::size_t i = 0; i < triangle_total; ++i) {
    order[i] = static_cast<std::uint32_t>(keys[i] & 0xFFFFFFFFu);
    first[i] = static_cast<std::uint32_t>(taken);
    cumulative += areas[order[i]];
    const double end = std::ceil(cumulative / step - offset);
    taken = i + 1 == triangle_total ? count : std::min(count, static_cast<std::size_t>(std::max(end, double(taken))));
  }
  first[triangle_total] = static_cast<std::uint32_t>(count);

  const std::vector<Point3f> normals = triangle_normals(mesh);
  SampledSurface out;
  out.points.resize(count);
  out.normals.resize(count);
  out.triangles.resize(count);
  geometry::parallel_for(
      triangle_total,
      [&](std::size_t begin, std::size_t end) {
        struct Cell {
          Eigen::Vector3d a, b, c;
          std::uint32_t samples;
        };
        std::vector<Cell> stack;
        for (std::size_t i = begin; i < end; ++i) {
          const std::uint32_t t = order[i];
          const std::uint32_t n = first[i + 1] - first[i];
          if (n == 0) continue;
          const TriangleIndices& tri = mesh.triangles[t];
          std::size_t next = first[i];
          std::uint64_t draw = 0;
          stack.clear();
          stack.push_back({geometry::to_eigen(mesh.vertices[tri[0]]), geometry::to_eigen(mesh.vertices[tri[1]]),
                           geometry::to_eigen(mesh.vertices[tri[2]]), n});
          while (!stack.empty()) {
            const Cell cell = stack.back();
            stack.pop_back();
            if (cell.samples == 1) {
              // Jittered within the middle of the cell: random, yet never hard against a cell border,
              // where it could land next to the neighbouring cell's point.
              double u = uniform01(seed, std::uint64_t(t) + 1, draw++), v = uniform01(seed, std::uint64_t(t) + 1, draw++);
              if (u + v > 1) {
                u = 1 - u;
                v = 1 - v;
              }
              const Eigen::Vector3d centroid = (cell.a + cell.b + cell.c) / 3.0;
              const Eigen::Vector3d random = cell.a + u * (cell.b - cell.a) + v * (cell.c - cell.a);
              out.points[next] = geometry::to_point(Eigen::Vector3d(centroid + kJitter * (random - centroid)));
              out.normals[next] = normals[t];
              out.triangles[next] = t;
              ++next;
              continue;
            }
            // Cut the longest edge so that each part's share of the area is its share of the samples:
            // longest-edge bisection keeps the cells compact, so their centres are evenly spread.
            const double ab = (cell.b - cell.a).squaredNorm(), bc = (cell.c - cell.b).squaredNorm(),
                         ca = (cell.a - cell.c).squaredNorm();
            // Renamed so that the longest edge is b-c, opposite a.
            Eigen::Vector3d a = cell.a, b = cell.b, c = cell.c;
            if (ab >= bc && ab >= ca) {
              a = cell.c, b = cell.a, c = cell.b;
            } else if (ca >= bc) {
              a = cell.b, b = cell.c, c = cell.a;
            }
            const std::uint32_t first_part = cell.samples / 2;
            const Eigen::Vector3d cut = b + (double(first_part) / double(cell.samples)) * (c - b);
            stack.push_back({a, cut, c, cell.samples - first_part});
            stack.push_back({a, b, cut, first_part});
          }
        }
      },
      1024);
  return out;
}

std::size_t sample_count_for_spacing(const TriangleMesh& mesh, double spacing_mm) {
  require(spacing_mm > 0 && std::isfinite(spacing_mm),
          "sample_count_for_spacing: spacing_mm must be positive, got " + std::to_string(spacing_mm) + " mm");
  const double count = std::ceil(surface_area(mesh) / (spacing_mm * spacing_mm));
  require(count <= double(std::numeric_limits<std::uint32_t>::max()),
          "sample_count_for_spacing: spacing " + std::to_string(spacing_mm) + " mm gives more than 2^32 - 1 samples");
  return std::max<std::size_t>(1, static_cast<std::size_t>(count));
}

}  // namespace deflash::mesh
