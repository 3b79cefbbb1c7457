#pragma once
// Edge- and gap-aware smoothing of organized height grids (laser-profile scans).
#include "deflash/core/point_cloud.hpp"

namespace deflash::profile {

struct GaussianFilterOptions {
  double sigma_cells = 1.0;   // standard deviation of the kernel, in grid cells, along rows and along columns
  int radius_cells = 0;       // kernel half-size (size 2r+1); 0: auto = ceil(2.5 * sigma)
  int max_gap_cells = 2;      // a run of more missing cells than this ends the kernel: nothing is smeared across a large gap
  double max_step_mm = 0;     // > 0: a neighbour whose z differs from the centre's by more is left out (part edges); 0: off
};

void validate(const GaussianFilterOptions& options);  // Error naming the bad option and value

// Smooths z of an organized cloud: first along each row (profile), then along each column, each a 1-D
// first-order normalised convolution: at every present cell, a Gaussian-weighted least-squares line through
// the present neighbours (within the radius, not past a gap > max_gap_cells, not past a step > max_step_mm) evaluated at the
// centre. With a full symmetric window this is the plain Gaussian average; at edges and beside gaps it stays unbiased on
// slopes, where a zeroth-order normalised convolution would pull the surface. Missing cells stay missing; x, y,
// attributes and grid unchanged. Error for an unorganized cloud or invalid options. Parallel, deterministic.
PointCloud gaussian_filter(const PointCloud& organized, const GaussianFilterOptions& options = {});

}  // namespace deflash::profile
