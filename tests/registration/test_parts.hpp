#pragma once
// Analytic test parts for the registration tests and the sweep: surfaces sampled uniformly by area with
// exact outward normals, and scans of them with the defects a real one has (noise, a flash fin on the
// parting line, outliers, a single view), in a random pose.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "deflash/core/point_cloud.hpp"
#include "deflash/geometry/geometry.hpp"

namespace deflash::registration::testing {

enum class Part {
  Plate,        // 120 x 80 x 20 mm L-shaped plate, two bosses (to z = 30), two through holes: no symmetry
  Cylinder,     // 50 mm radius, 30 mm high, one hole: a different part
  SquarePlate,  // 100 x 100 x 20 mm plate with one centred boss: another different part
};

struct SampledSurface {
  std::vector<Point3f> points;   // mm, part frame
  std::vector<Point3f> normals;  // outward unit
};

// `count` points uniformly by area over the whole surface of the part (upward-facing and side faces only
// when top_only: what a single view from +z sees).
SampledSurface sample_part(Part part, std::size_t count, std::uint64_t seed, bool top_only = false);

struct ScanOptions {
  std::size_t points = 100000;     // total, defects included
  bool top_only = false;           // single view from +z (part frame): no bottom face
  float noise_sigma_mm = 0.02f;    // isotropic Gaussian
  double flash_fraction = 0.03;    // fin on the parting line (z = 10 mm), 0.1 .. 3 mm out from the side walls
  double outlier_fraction = 0.001; // uniform in the bounds grown by 20 mm
  std::uint64_t seed = 1;
};

// A scan of `part` in the scan frame: p_scan = T_reference_to_scan * p_part.
std::vector<Point3f> make_scan(Part part, const geometry::Transform& T_reference_to_scan, const ScanOptions& options);

// Uniform random rotation (full SO(3)) and a translation of up to translation_mm per axis.
geometry::Transform random_pose(std::uint64_t seed, double translation_mm = 400);

}  // namespace deflash::registration::testing
