#include "deflash/synthetic/raster_scan.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

namespace deflash::synthetic {
namespace {

struct Boss {
  float cx, cy, radius, height, fillet;
};

// Height of the nominal part surface at (x, y), mm; NaN where the laser sees through a hole.
float part_height(float x, float y, float length, float width, const Boss* bosses, int boss_count) {
  constexpr float base = 12.0f, rim_fillet = 3.0f;
  const float hole_cx = 0.72f * length, hole_cy = 0.5f * width, hole_r = 0.08f * width;
  if (std::hypot(x - hole_cx, y - hole_cy) < hole_r) return std::nanf("");
  // Filleted outer rim: the plate rolls down to the fixture near its edges.
  const float edge = std::min({x, y, length - x, width - y});
  float z = edge >= rim_fillet ? base : base - (rim_fillet - std::sqrt(std::max(0.0f, edge * (2 * rim_fillet - edge))));
  for (int i = 0; i < boss_count; ++i) {
    const Boss& b = bosses[i];
    const float r = std::hypot(x - b.cx, y - b.cy);
    if (r <= b.radius) {
      z += b.height;
    } else if (r < b.radius + b.fillet) {
      const float t = (r - b.radius) / b.fillet;  // 0..1 across the fillet
      z += b.height * 0.5f * (1.0f + std::cos(3.14159265f * t));
    }
  }
  // A gentle draft across the part, as castings have.
  return z + 0.01f * x;
}

}  // namespace

PointCloud raster_scan(const RasterScanOptions& options) {
  const float length = float(options.points_per_profile) * options.x_pitch_mm;
  const float width = float(options.profiles) * options.y_pitch_mm;
  const Boss bosses[] = {
      {0.25f * length, 0.30f * width, 0.10f * width, 8.0f, 2.0f},
      {0.25f * length, 0.72f * width, 0.07f * width, 5.0f, 1.5f},
      {0.50f * length, 0.50f * width, 0.05f * width, 3.0f, 1.0f},
  };
  std::mt19937_64 rng(options.seed);
  std::normal_distribution<float> noise(0.0f, options.noise_sigma_mm);
  std::uniform_real_distribution<float> uniform(0.0f, 1.0f);

  PointCloud cloud;
  cloud.frame_id = "scan";
  cloud.grid.width = options.points_per_profile;
  cloud.grid.height = options.profiles;
  const std::size_t cells = cloud.grid.cell_count();
  cloud.points.reserve(cells);
  cloud.grid.cell.reserve(cells);
  std::vector<float> intensity;
  for (std::uint32_t row = 0; row < options.profiles; ++row) {
    const float y = (float(row) + 0.5f) * options.y_pitch_mm;
    for (std::uint32_t column = 0; column < options.points_per_profile; ++column) {
      const float x = (float(column) + 0.5f) * options.x_pitch_mm;
      const float z = part_height(x, y, length, width, bosses, 3);
      if (std::isnan(z) || uniform(rng) < options.dropout_fraction) continue;
      cloud.points.push_back({x, y, z + noise(rng)});
      cloud.grid.cell.push_back(row * options.points_per_profile + column);
      if (options.add_intensity) intensity.push_back(0.6f + 0.3f * uniform(rng));
    }
  }
  if (options.add_intensity) cloud.attributes.push_back({"intensity", "", std::move(intensity)});
  return cloud;
}

PointCloud shuffled_unordered(PointCloud cloud, std::uint64_t seed) {
  std::vector<std::size_t> order(cloud.points.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::shuffle(order.begin(), order.end(), std::mt19937_64(seed));
  PointCloud out;
  out.frame_id = cloud.frame_id;
  out.points.reserve(order.size());
  for (std::size_t i : order) out.points.push_back(cloud.points[i]);
  for (const auto& attribute : cloud.attributes) {
    PointAttribute shuffled{attribute.name, attribute.unit, {}};
    shuffled.values.reserve(order.size());
    for (std::size_t i : order) shuffled.values.push_back(attribute.values[i]);
    out.attributes.push_back(std::move(shuffled));
  }
  return out;
}

}  // namespace deflash::synthetic
