#pragma once
// The body's outer contour in the part's projection plane: project along the part's axis, rasterise,
// close small gaps, Canny, trace the outer boundary, resample evenly (mm, counter-clockwise).
#include <cstddef>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "deflash/core/point_cloud.hpp"

namespace deflash::pathfit {

// Projection plane in the scan frame: p_scan = origin + u * this->u + v * this->v + a * axis, with
// (u, v, axis) orthonormal and right-handed. 2D coordinates (u, v) and the axial coordinate a are mm.
struct ProjectionFrame {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d u = Eigen::Vector3d::UnitX();
  Eigen::Vector3d v = Eigen::Vector3d::UnitY();
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();

  Eigen::Vector2d project(const Eigen::Vector3d& p_scan) const { return {u.dot(p_scan - origin), v.dot(p_scan - origin)}; }
  double axial(const Eigen::Vector3d& p_scan) const { return axis.dot(p_scan - origin); }
  Eigen::Vector3d point(const Eigen::Vector2d& uv, double a) const { return origin + uv.x() * u + uv.y() * v + a * axis; }
};

// A frame around `axis_scan` (any length > 0) through `origin_scan`; u is the unit axis-perpendicular
// direction closest to the scan's x (or y when the axis is nearly x), v = axis x u.
ProjectionFrame make_projection_frame(const Eigen::Vector3d& origin_scan, const Eigen::Vector3d& axis_scan);

// Throws Error unless the frame is orthonormal and right-handed (within 1e-6) with a finite origin.
void check(const ProjectionFrame& frame);

struct ContourOptions {
  double mm_per_pixel = 0.2;            // raster resolution
  double closing_radius_mm = 0.6;       // gaps between scan points up to ~2x this are closed (> point spacing)
  double margin_mm = 0;                 // empty border around the data; 0 = closing radius + 4 pixels
  std::size_t max_image_pixels = 64u << 20;  // raster cap (memory, time); an error names the needed size
  std::size_t min_points = 100;         // fewer body points cannot outline a part
  double min_area_mm2 = 25;             // smallest plausible part outline
  double min_area_fraction = 0.8;       // the outline must enclose >= this share of all outer outlines' area
  double sample_spacing_mm = 0.25;      // spacing of the resampled contour
  double smoothing_sigma_mm = 0.3;      // Gaussian smoothing of the pixel staircase along the contour; 0 = off
  double canny_low = 50, canny_high = 150;  // hysteresis thresholds on the 0/255 mask
};

struct Contour {
  std::vector<Eigen::Vector2d> points_uv;  // mm, closed (last point not repeated), counter-clockwise, even spacing
  double spacing_mm = 0;                   // actual spacing (length / count)
  double length_mm = 0;                    // perimeter
  double area_mm2 = 0;                     // enclosed area (> 0: counter-clockwise)
  double mm_per_pixel = 0;                 // raster resolution it came from
  std::size_t pixel_count = 0;             // traced boundary pixels
  int image_width = 0, image_height = 0;   // raster size, pixels
};

// Outer contour of the projected body. Throws Error when no contour can be found: too few points, raster
// too large, no closed outline, outline touching the raster border, implausibly small outline area.
Contour trace_body_contour(const std::vector<Point3f>& body_points_scan, const ProjectionFrame& frame,
                           const ContourOptions& options = {});

// Unit outward normal in (u, v) at each point of a counter-clockwise closed polyline (central differences).
std::vector<Eigen::Vector2d> outward_normals(const std::vector<Eigen::Vector2d>& closed_ccw_uv);

}  // namespace deflash::pathfit
