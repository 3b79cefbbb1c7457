#pragma once
// Flash segmentation of a registered scan: which points are flash (material beyond the reference surface
// that must be ground off), which are body, sensor specks or deficit, the flash regions and heights.
//
// Frames: the scan points stay in the scan frame (mm); the signed distances come from
// segmentation::signed_distances() of the same points mapped into the reference frame. Heights are
// those signed distances (outward positive), so they do not depend on the frame.
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "deflash/core/point_cloud.hpp"

namespace deflash::segmentation {

struct SegmentationOptions {
  // Points whose signed distance exceeds +tolerance are flash candidates; below -tolerance, deficit
  // (missing material: a short-cast, a dent, or a registration problem). Several sensor noise sigmas.
  double tolerance_mm = 0.1;
  // Scan point spacing (sqrt of surface area per point), mm; 0: estimated from the scan. The distance
  // defaults below are multiples of it, so they work from 0.1 to 0.5 mm spacing.
  double scan_spacing_mm = 0;
  // Statistical outlier removal on the candidates: a candidate is a speck when its mean distance to its
  // sor_neighbours nearest candidates exceeds mean + sor_std_ratio * sigma of that quantity over all
  // candidates — and also exceeds sor_min_spacings scan spacings. The floor matters on thin flash: on a
  // strip a few points wide nearly every point is a boundary point with somewhat larger neighbour
  // distances, and a bare mean + n sigma rule would eat the strip's edges. sor_neighbours = 0 disables.
  std::size_t sor_neighbours = 8;
  double sor_std_ratio = 2.0;
  double sor_min_spacings = 3.0;
  // Euclidean clustering: candidates closer than cluster_distance_mm belong to the same region.
  // 0: cluster_spacings * scan spacing.
  double cluster_distance_mm = 0;
  double cluster_spacings = 3.0;
  // Regions with fewer points are specks too. 0: min_region_area_mm2 / spacing^2, at least 5 points.
  std::size_t min_region_points = 0;
  double min_region_area_mm2 = 1.0;
};

// Throws Error naming the first invalid option (name, value, unit).
void validate(const SegmentationOptions& options);

enum class PointClass : std::uint8_t {
  Body = 0,     // within +-tolerance of the reference surface
  Flash = 1,    // beyond +tolerance, in a region that survived outlier removal
  Outlier = 2,  // beyond +tolerance, but a speck (statistical outlier or too small a region)
  Deficit = 3,  // below -tolerance
};

// Statistics of a set of heights (mm). std_mm is the population standard deviation (divides by count).
// p95_mm is the nearest-rank 95th percentile: the value at rank ceil(0.95 * count) of the sorted heights
// (1-based), i.e. the smallest height that at least 95 % of the heights do not exceed. All zero when empty.
struct HeightStatistics {
  std::size_t count = 0;
  double mean_mm = 0;
  double std_mm = 0;
  double max_mm = 0;
  double p95_mm = 0;
};

// Exact statistics (double sums in input order, percentile by nth_element). Takes a copy: nth_element reorders.
HeightStatistics height_statistics(std::vector<float> heights_mm);

struct FlashRegion {
  std::uint32_t id = 0;              // index into FlashSegmentation::regions
  std::vector<std::uint32_t> points; // scan point indices, ascending
  HeightStatistics height;
  Eigen::Vector3d centroid_mm = Eigen::Vector3d::Zero();  // scan frame
  Bounds3f bounds;                                        // scan frame, mm
};

struct FlashSegmentation {
  std::vector<PointClass> classes;              // one per scan point
  std::vector<std::uint32_t> flash;             // scan point indices, ascending
  std::vector<std::uint32_t> flash_region;      // region id of each entry of `flash`
  std::vector<std::uint32_t> body;
  std::vector<std::uint32_t> outliers;
  std::vector<std::uint32_t> deficit;
  std::vector<FlashRegion> regions;             // largest first (ties: lowest first point index)
  HeightStatistics height;                      // over all flash points
  HeightStatistics deficit_depth;               // over deficit points, of -signed distance (positive depth)
  // The values actually used (resolved from "auto"), for the report.
  double scan_spacing_mm = 0;
  double cluster_distance_mm = 0;
  std::size_t min_region_points = 0;
  std::size_t candidates = 0;                   // points beyond +tolerance before outlier removal
};

// Classifies every scan point by its signed distance (mm, outward positive; one per point). Throws Error
// for an empty scan, mismatched sizes, non-finite distances or invalid options. No flash gives a valid
// result with no regions; so does a scan that is all flash (a wrong part is the registration gate's call).
// Parallel; the result does not depend on the number of threads.
FlashSegmentation segment_flash(const std::vector<Point3f>& scan_points, const std::vector<float>& signed_distance_mm,
                                const SegmentationOptions& options = {});

// Scan spacing (mm): sqrt of the surface area per point, from the distance to the 8th nearest neighbour
// in a seeded pseudo-random subsample of at most 20000 points (a surface-density estimate; about 0.9x
// the pitch of a regular grid, 1.0x for a random sampling). Throws Error for fewer than 9 points.
double estimate_scan_spacing(const std::vector<Point3f>& points);

}  // namespace deflash::segmentation
