#pragma once
// Raised features (weld seams, burrs, flash on a free-form surface) from the deviations of a profile grid:
//   1. points deviating more than a threshold above the template, grouped into 8-connected pieces of the grid;
//   2. per piece, a first centerline: points ordered by their geodesic distance (along the piece, over the
//      grid) from one end, bin centroids weighted by deviation, a least-squares cubic B-spline through them;
//   3. cross-sections across the centerline every station_spacing_mm: the deviation profile across it
//      (feature and the surface either side), its crest (height, a parabola through the top), its baseline
//      (the surface beside the feature) and on each side the base where the feature meets the surface: the
//      flank's crossings of 15 %..65 % of the height, extrapolated by a quadratic to 0 %. So the width is the
//      base width, not the width above the threshold, whatever the profile's shape (parabolic, fuller, steep);
//   4. the centerline fitted again through the middles of the bases, projected onto the template surface,
//      and the cross-sections measured again along it;
//   5. width and height averaged over N equal-length intervals of the centerline, as an inspection table.
//
// Frames and units: scan frame, mm. Heights are along the template's normal, widths across the centerline
// in the surface.
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "deflash/core/point_cloud.hpp"
#include "deflash/pathfit/nurbs.hpp"
#include "deflash/seams/deviation.hpp"

namespace deflash::seams {

struct FeatureOptions {
  double threshold_mm = 0;          // deviation above which a point is raised; 0: auto = max(min, 8 x noise sigma)
  double min_threshold_mm = 0.05;   // floor of the auto threshold
  std::size_t min_points = 200;     // smaller pieces are noise or dirt, not features
  double min_length_mm = 5;         // shorter features are reported as discarded
  int intervals = 3;                // N equal-length intervals of the inspection table
  double station_spacing_mm = 0.5;  // between cross-sections
  double section_thickness_mm = 1.0;  // points within half of it of a cross-section's plane belong to it
  double section_margin_mm = 2.5;   // surface beside the feature taken into each cross-section
  double bin_mm = 0;                // lateral bins of a cross-section profile; 0: auto = 2 x scan spacing
  double centerline_control_spacing_mm = 4;  // arc length per control point of the centerline
  double footprint_margin_mm = 0.5;  // beyond the base, still the feature's (left out of the surfaces)
};

void validate(const FeatureOptions& options);  // Error naming the option, its value and unit

// One cross-section.
struct Station {
  double s_mm = 0;                  // arc length along the centerline from its start
  Eigen::Vector3d point_scan = Eigen::Vector3d::Zero();    // middle of the base, on the template surface
  Eigen::Vector3d tangent_scan = Eigen::Vector3d::UnitX(); // unit, along the centerline
  Eigen::Vector3d normal_scan = Eigen::Vector3d::UnitZ();  // unit, the surface's (template's) normal
  double width_mm = 0;              // base width
  double height_mm = 0;             // crest above the surface beside it
  double offset_mm = 0;             // middle of the base from the section's centre, across (signed)
  bool valid = false;               // both bases and the crest were found
};

struct Interval {
  double s_from_mm = 0, s_to_mm = 0;
  double width_mm = 0, height_mm = 0;  // means over the valid stations in the interval; NaN when none
  std::size_t stations = 0;            // valid stations averaged
};

struct Feature {
  int id = 0;                          // 1, 2, ... in the order of their first grid cell
  std::vector<std::uint32_t> points;   // scan points above the threshold (indices into the scan)
  pathfit::Nurbs centerline_scan;      // cubic, clamped, on the template surface, mm
  double length_mm = 0;                // arc length of the centerline
  std::vector<Station> stations;
  std::vector<Interval> intervals;
  double max_height_mm = 0;            // largest station height
  double mean_width_mm = 0, mean_height_mm = 0;  // over valid stations
};

struct FeatureResult {
  std::vector<Feature> features;
  double threshold_mm = 0;             // as used
  // Per scan point: the id of the feature whose footprint (base plus margin) holds it; -1 where the
  // template does not cover the scan (nothing is known there); else 0. What the surfaces leave out.
  std::vector<int> footprint;
  std::size_t discarded_pieces = 0;    // raised pieces too small or too short to be features
};

// A scan with its deviations (deviation_from_template of these points).
struct DeviatedScan {
  const PointCloud& scan;             // organized (a profile grid), scan frame
  const DeviationResult& deviation;
};

// grouped: the filtered scan, whose points above the threshold make the features. measured: the same
// points before filtering (same grid, same order), on which the cross-sections are measured: a section
// averages tens of points per bin anyway, and the filter would round a steep toe outwards by its sigma,
// widening the base. Pass the filtered scan twice when there is no other.
// Throws Error for an unorganized scan, mismatched sizes or invalid options.
FeatureResult extract_features(const DeviatedScan& grouped, const DeviatedScan& measured, const FeatureOptions& options = {});

// Arc length along a curve, tabulated densely, for equal-length stations and intervals.
struct ArcLengthTable {
  std::vector<double> parameters;
  std::vector<double> lengths_mm;  // cumulative, from the domain's start
  double total_mm() const { return lengths_mm.empty() ? 0 : lengths_mm.back(); }
  double parameter_at(double s_mm) const;  // clamped into [0, total]
};
ArcLengthTable arc_length_table(const pathfit::Nurbs& curve, int samples_per_span = 32);

}  // namespace deflash::seams
