#pragma once
// Deviation of a laser-profile scan from the template (a scan of a smooth, defect-free part of the same
// part number): for each scan point q, the local plane of the template there (centroid p̄ and PCA normal N
// of k = 20 template points) and E = (q - p̄) . N, positive where the scan stands above the template.
//
// The template's planes are computed once per template (prepare_template; services cache it per part
// number), one per template point from its own k nearest template points. A scan point uses the plane of
// its nearest template point: that is the same neighbourhood as the k nearest template points of q, up to
// one point spacing, and the plane's error over that shift is curvature x spacing^2 (1e-5 mm on a blade),
// while a k-nearest search and an eigen decomposition per scan point would cost five times the time.
//
// Frames: the template lives in its own frame ("template"), +z towards the scanner (a scan of the template
// part, as a laser profile scanner gives it). When the part was scanned on another fixture, fine
// registration (ICP, part to template) gives T_scan_to_template first; deviations do not depend on the frame.
#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "deflash/core/point_cloud.hpp"
#include "deflash/geometry/geometry.hpp"
#include "deflash/geometry/kd_tree.hpp"

namespace deflash::seams {

using geometry::Transform;

struct TemplateOptions {
  std::size_t neighbours = 20;  // k of each template plane (PCA of k points)
};

// Nearest-template-point search over columns of the template's x-y plane (deviation.cpp): a scan of a
// part is dense in x and y, so the nearest point is among few candidates in the 3 x 3 columns around the
// query; the KD-tree answers the rest. Exact either way, and several times faster than the tree alone.
struct ColumnIndex;

// Everything about the template that does not depend on the scan. Immutable; cheap to copy (shared).
struct PreparedTemplate {
  std::shared_ptr<const ColumnIndex> columns;
  std::shared_ptr<const geometry::KdTree> tree;            // template points, template frame, mm
  std::shared_ptr<const std::vector<Point3f>> centroids;   // p̄ of each template point's neighbourhood
  std::shared_ptr<const std::vector<Point3f>> normals;     // unit N, oriented towards +z (the scanner)
  double spacing_mm = 0;                                   // median nearest-neighbour distance
  double coarse_spacing_mm = 0;                            // median 4th-neighbour distance (the coarser pitch)
  std::size_t neighbours = 0;
};

// template_points: mm, template frame. Throws Error for fewer than 100 points or invalid options.
PreparedTemplate prepare_template(const std::vector<Point3f>& template_points, const TemplateOptions& options = {});

struct AlignmentOptions {
  bool enabled = true;             // false: the scan and the template share a fixture (T = identity)
  std::size_t sample_points = 1500;  // scan points ICP uses, taken evenly from the scan (precision ~ noise / sqrt(n))
  // Correspondence distances of the ICP levels, mm: coarse first (how far apart the fixtures may put the part).
  std::vector<double> level_distances_mm = {3.0, 1.0, 0.3};
  int max_iterations = 40;         // per level
  // The template matches the scan when at least this fraction of the ICP sample lies within the last level's
  // distance of it: raised features are a small part of a scan, a template of another part fits nowhere.
  double min_fitness = 0.6;
};

void validate(const AlignmentOptions& options);  // Error naming the option

struct Alignment {
  Transform T_scan_to_template = Transform::Identity();
  double fitness = 0;           // fraction of the ICP sample within the last level's distance
  double inlier_rmse_mm = 0;    // point-to-plane RMSE of those
  int iterations = 0;           // over all levels
  bool registered = false;      // ICP ran (options.enabled)
};

// Fine registration of the scan onto the template (robust point-to-plane ICP over the levels).
// Throws Error when the template does not fit the scan (fitness below min_fitness), naming the fitness and
// the likely cause, and for invalid options.
Alignment align_to_template(const PreparedTemplate& prepared, const std::vector<Point3f>& scan_points_scan,
                            const AlignmentOptions& options = {});

struct DeviationOptions {
  // A scan point whose nearest template point is farther than this many template spacings (the coarser
  // pitch, in the template's plane) has no template under it: its deviation is NaN ("not covered"). The template must cover the scan.
  double max_lateral_spacings = 4;
  // ... and at least this fraction of the scan must be covered, or the template is of another part or view.
  double min_covered_fraction = 0.8;
};

void validate(const DeviationOptions& options);

struct DeviationResult {
  std::vector<float> deviation_mm;      // per scan point, along the template normal; NaN: not covered
  std::vector<Point3f> normals_scan;    // the template normal N at each point, in the scan frame (unit)
  std::size_t covered = 0;              // points with a deviation
  double noise_sigma_mm = 0;            // robust spread of the deviations (1.4826 MAD): the scan's noise where it matches
  double median_mm = 0;                 // median deviation (the registration's residual offset)
};

// scan_points_scan: mm, scan frame; T_scan_to_template from align_to_template (or identity).
// Throws Error when less than min_covered_fraction of the scan lies over the template.
DeviationResult deviation_from_template(const PreparedTemplate& prepared, const std::vector<Point3f>& scan_points_scan,
                                        const Transform& T_scan_to_template, const DeviationOptions& options = {});

// The deviations of the same points moved slightly (the scan before filtering: z differs by the noise)
// against the same template planes: E' = E + (q' - q) . N, no search. points_from: the points `deviation`
// is of; points_to: the moved ones, one per point, in the same order.
DeviationResult moved_deviation(const DeviationResult& deviation, const std::vector<Point3f>& points_from,
                                const std::vector<Point3f>& points_to);

}  // namespace deflash::seams
