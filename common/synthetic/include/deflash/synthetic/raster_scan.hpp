#pragma once
// Synthetic laser-profile raster scans of a casting-like part, for tests and benchmarks.
//
// The surface is a height field over a rectangular plate: a filleted rim, round bosses and a through hole
// (cells with no return), plus Gaussian sensor noise and random dropouts. Each row is one laser profile
// (x along the profile, y between profiles, z up), as a line scanner on a conveyor delivers them.
// Deterministic for a given seed.
#include <cstdint>

#include "deflash/core/point_cloud.hpp"

namespace deflash::synthetic {

struct RasterScanOptions {
  std::uint32_t points_per_profile = 1000;  // grid width
  std::uint32_t profiles = 600;             // grid height
  float x_pitch_mm = 0.25f;                 // spacing along a profile
  float y_pitch_mm = 0.40f;                 // spacing between profiles
  float noise_sigma_mm = 0.02f;             // Gaussian noise on z
  float dropout_fraction = 0.01f;           // cells with no return besides the hole
  std::uint64_t seed = 1;
  bool add_intensity = false;               // adds a unitless "intensity" attribute in [0, 1]
};

// An organized cloud in frame "scan": grid cells without a return hold no point.
PointCloud raster_scan(const RasterScanOptions& options);

// The same points in a seeded random order with the grid dropped: an unordered cloud.
PointCloud shuffled_unordered(PointCloud cloud, std::uint64_t seed);

}  // namespace deflash::synthetic
