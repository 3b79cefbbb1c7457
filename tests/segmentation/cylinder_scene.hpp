#pragma once
// An analytic test part with exact ground truth: a solid cylinder (axis z, centred at the origin) as the
// reference, and a scan of it with a parting-line flash fin (z in [-t/2, t/2]) along some arcs of the
// circumference, Gaussian sensor noise and specks. Every scan point's true height is its exact signed
// distance to the solid cylinder (outward positive), computed from the noisy position itself.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "deflash/core/point_cloud.hpp"

namespace deflash::segmentation::test {

struct FinArc {
  double theta_begin_rad = 0, theta_end_rad = 0;
  double max_height_mm = 0;  // h(theta) = max * sin(pi * (theta - begin) / (end - begin)): tapers to 0
};

struct SceneOptions {
  double radius_mm = 25, height_mm = 20;
  double reference_spacing_mm = 0.3;
  double scan_spacing_mm = 0.25;  // sqrt(area per point) of the random scan sampling
  double noise_sigma_mm = 0.02;   // per axis
  double fin_thickness_mm = 0.6;
  std::vector<FinArc> fins = {{0.3, 2.1, 1.5}, {3.2, 5.6, 0.8}};
  std::size_t specks = 300;       // outside the part, 0.5 to 5 mm from it
  std::uint32_t seed = 7;
};

struct Scene {
  std::vector<Point3f> reference, reference_normals;
  std::vector<Point3f> scan;
  std::vector<double> true_height_mm;  // exact signed distance of each scan point to the cylinder
  std::vector<std::uint8_t> on_fin, speck;
};

constexpr double kPi = 3.14159265358979323846;

inline double cylinder_signed_distance(double radius, double half_height, double x, double y, double z) {
  const double dr = std::hypot(x, y) - radius, dz = std::abs(z) - half_height;
  if (dr <= 0 && dz <= 0) return std::max(dr, dz);
  return std::hypot(std::max(dr, 0.0), std::max(dz, 0.0));
}

inline double fin_height(const std::vector<FinArc>& fins, double theta) {
  for (const FinArc& f : fins)
    if (theta > f.theta_begin_rad && theta < f.theta_end_rad)
      return f.max_height_mm * std::sin(kPi * (theta - f.theta_begin_rad) / (f.theta_end_rad - f.theta_begin_rad));
  return 0;
}

inline Scene make_scene(const SceneOptions& o) {
  Scene s;
  const double R = o.radius_mm, H = o.height_mm, half = H / 2;
  // Reference: a (theta, z) grid on the side, an (x, y) grid on the caps; exact outward normals.
  {
    const double ds = o.reference_spacing_mm;
    const int n_theta = static_cast<int>(std::lround(2 * kPi * R / ds));
    const int n_z = static_cast<int>(std::lround(H / ds)) + 1;
    for (int j = 0; j < n_z; ++j)
      for (int i = 0; i < n_theta; ++i) {
        const double t = 2 * kPi * i / n_theta, z = -half + H * j / (n_z - 1);
        s.reference.push_back({float(R * std::cos(t)), float(R * std::sin(t)), float(z)});
        s.reference_normals.push_back({float(std::cos(t)), float(std::sin(t)), 0.f});
      }
    // Each cap sampled up to its boundary, as CAD exports sample each face: a ring on the rim with the
    // cap's normal, coincident with the side's top and bottom rings.
    for (const double z : {-half, half})
      for (int i = 0; i < n_theta; ++i) {
        const double t = 2 * kPi * i / n_theta;
        s.reference.push_back({float(R * std::cos(t)), float(R * std::sin(t)), float(z)});
        s.reference_normals.push_back({0.f, 0.f, z > 0 ? 1.f : -1.f});
      }
    const int n_xy = static_cast<int>(std::ceil(R / ds));
    for (const double z : {-half, half})
      for (int iy = -n_xy; iy <= n_xy; ++iy)
        for (int ix = -n_xy; ix <= n_xy; ++ix) {
          const double x = ix * ds, y = iy * ds;
          if (std::hypot(x, y) > R - ds / 2) continue;
          s.reference.push_back({float(x), float(y), float(z)});
          s.reference_normals.push_back({0.f, 0.f, z > 0 ? 1.f : -1.f});
        }
  }
  std::mt19937 rng(o.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, o.noise_sigma_mm);
  const double density = 1.0 / (o.scan_spacing_mm * o.scan_spacing_mm);  // points per mm^2
  const double t_half = o.fin_thickness_mm / 2;
  const auto add = [&](double x, double y, double z, bool fin) {
    x += noise(rng);
    y += noise(rng);
    z += noise(rng);
    s.scan.push_back({float(x), float(y), float(z)});
    // The truth from the float position the algorithm sees.
    const Point3f& p = s.scan.back();
    s.true_height_mm.push_back(cylinder_signed_distance(R, half, p.x, p.y, p.z));
    s.on_fin.push_back(fin ? 1 : 0);
    s.speck.push_back(0);
  };
  const auto count = [&](double area) { return static_cast<std::size_t>(std::lround(area * density)); };
  // Side, without the part the fin covers.
  for (std::size_t i = 0, n = count(2 * kPi * R * H); i < n; ++i) {
    const double t = 2 * kPi * unit(rng), z = -half + H * unit(rng);
    if (std::abs(z) < t_half && fin_height(o.fins, t) > 0) continue;
    add(R * std::cos(t), R * std::sin(t), z, false);
  }
  // Caps, uniform over the disc.
  for (const double z : {-half, half})
    for (std::size_t i = 0, n = count(kPi * R * R); i < n; ++i) {
      const double r = R * std::sqrt(unit(rng)), t = 2 * kPi * unit(rng);
      add(r * std::cos(t), r * std::sin(t), z, false);
    }
  // Fin: top and bottom faces (rejection sampling in (theta, rho), weighted by rho for uniform area) and tip.
  for (const FinArc& f : o.fins) {
    const double span = f.theta_end_rad - f.theta_begin_rad, rho_max = R + f.max_height_mm;
    const double box_area = 0.5 * span * (rho_max * rho_max - R * R);
    for (const double z : {-t_half, t_half})
      for (std::size_t i = 0, n = count(box_area); i < n; ++i) {
        const double t = f.theta_begin_rad + span * unit(rng), rho = R + f.max_height_mm * unit(rng);
        if (rho > R + fin_height(o.fins, t) || unit(rng) > rho / rho_max) continue;
        add(rho * std::cos(t), rho * std::sin(t), z, true);
      }
    for (std::size_t i = 0, n = count(span * rho_max * o.fin_thickness_mm); i < n; ++i) {
      const double t = f.theta_begin_rad + span * unit(rng), z = -t_half + o.fin_thickness_mm * unit(rng);
      const double rho = R + fin_height(o.fins, t);
      if (unit(rng) > rho / rho_max) continue;
      add(rho * std::cos(t), rho * std::sin(t), z, true);
    }
  }
  // Specks: anywhere around the part, 0.5 to 5 mm out.
  std::uniform_real_distribution<double> around(-1.0, 1.0);
  for (std::size_t added = 0; added < o.specks;) {
    const double x = (R + 5) * around(rng), y = (R + 5) * around(rng), z = (half + 5) * around(rng);
    const double d = cylinder_signed_distance(R, half, x, y, z);
    if (d < 0.5 || d > 5) continue;
    // Not next to the fin: a speck touching flash is flash to any segmentation.
    double fin_max = 0;
    for (const FinArc& f : o.fins) fin_max = std::max(fin_max, f.max_height_mm);
    if (std::abs(z) < t_half + 2 && std::hypot(x, y) < R + fin_max + 2) continue;
    s.scan.push_back({float(x), float(y), float(z)});
    s.true_height_mm.push_back(d);
    s.on_fin.push_back(0);
    s.speck.push_back(1);
    ++added;
  }
  return s;
}

}  // namespace deflash::segmentation::test
