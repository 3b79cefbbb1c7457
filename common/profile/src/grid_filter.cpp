#include "deflash/profile/grid_filter.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "deflash/core/error.hpp"
#include "deflash/core/format.hpp"
#include "deflash/geometry/parallel.hpp"

namespace deflash::profile {
namespace {

// Bounds that keep the kernel table and the per-line walk small; beyond them an option is a mistake
// (a kernel thousands of cells wide is no longer a smoothing filter of one scan).
constexpr int kMaxRadiusCells = 10000;
constexpr double kMaxSigmaCells = 1000.0;

// Rows per parallel block: every output row is independent of the others, so any block size gives the
// same result; small blocks keep both cores busy on a few hundred rows.
constexpr std::size_t kRowsPerBlock = 8;

int effective_radius_cells(const GaussianFilterOptions& options) {
  if (options.radius_cells > 0) return options.radius_cells;
  return static_cast<int>(std::ceil(2.5 * options.sigma_cells));
}

struct Kernel {
  std::ptrdiff_t radius_cells = 0;
  int max_gap_cells = 0;
  double max_step_mm = 0;
  std::vector<double> weight;      // weight[k] for offset +-k, k = 0..radius
  std::vector<double> normalised;  // weight / (sum over the full window), for the plain average
};

Kernel make_kernel(const GaussianFilterOptions& options) {
  Kernel kernel;
  kernel.radius_cells = effective_radius_cells(options);
  kernel.max_gap_cells = options.max_gap_cells;
  kernel.max_step_mm = options.max_step_mm;
  const auto size = static_cast<std::size_t>(kernel.radius_cells) + 1;
  kernel.weight.resize(size);
  double total = 0;
  for (std::size_t k = 0; k < size; ++k) {
    const double t = double(k) / options.sigma_cells;
    kernel.weight[k] = std::exp(-0.5 * t * t);
    total += k == 0 ? kernel.weight[k] : 2 * kernel.weight[k];
  }
  kernel.normalised.resize(size);
  for (std::size_t k = 0; k < size; ++k) kernel.normalised[k] = kernel.weight[k] / total;
  return kernel;
}

// One line of the grid, a row (stride 1) or a column (stride = width), in a dense buffer.
struct Line {
  const float* z;
  const std::uint8_t* present;
  std::ptrdiff_t length;
  std::ptrdiff_t stride;

  float at(std::ptrdiff_t i) const { return z[i * stride]; }
  bool has(std::ptrdiff_t i) const { return present[i * stride] != 0; }
};

// Weighted sums of the least-squares line z = a + b * k through the usable neighbours, k the cell offset.
// Values are taken relative to the centre so that large z (e.g. 300 mm stand-off) does not cancel digits.
struct LineSums {
  double s0 = 0, s1 = 0, s2 = 0;  // sum w, sum w k, sum w k^2
  double t0 = 0, t1 = 0;          // sum w dz, sum w k dz
  int neighbours = 0;             // usable cells besides the centre

  void add(double w, double k, double dz) {
    s0 += w;
    s1 += w * k;
    s2 += w * k * k;
    t0 += w * dz;
    t1 += w * k * dz;
    ++neighbours;
  }
};

// Adds the usable neighbours on one side of `centre` (direction +1 or -1): stops at the line's end, at the
// radius, after a run of more than max_gap missing cells, or at a step larger than max_step (that cell and
// everything past it belong to another surface).
void walk(const Line& line, std::ptrdiff_t centre, std::ptrdiff_t direction, const Kernel& kernel, LineSums& sums) {
  const double zc = line.at(centre);
  int missing_run = 0;
  for (std::ptrdiff_t k = 1; k <= kernel.radius_cells; ++k) {
    const std::ptrdiff_t i = centre + direction * k;
    if (i < 0 || i >= line.length) return;
    if (!line.has(i)) {
      if (++missing_run > kernel.max_gap_cells) return;
      continue;
    }
    missing_run = 0;
    const double dz = double(line.at(i)) - zc;
    if (kernel.max_step_mm > 0 && std::fabs(dz) > kernel.max_step_mm) return;
    sums.add(kernel.weight[static_cast<std::size_t>(k)], double(direction * k), dz);
  }
}

// The general case, for a window cut by the line's ends, a gap or a step: the weighted line fit at the centre.
float fit_at(const Line& line, std::ptrdiff_t i, const Kernel& kernel) {
  LineSums sums;
  sums.s0 = kernel.weight[0];  // the centre: k = 0, dz = 0 adds nothing else
  walk(line, i, -1, kernel, sums);
  walk(line, i, +1, kernel, sums);
  double correction = 0;
  if (sums.neighbours >= 2) {
    // Value of the line at k = 0: a = (s2 t0 - s1 t1) / (s0 s2 - s1^2). With a symmetric window s1 = 0 and
    // this is the weighted mean t0 / s0.
    const double determinant = sums.s0 * sums.s2 - sums.s1 * sums.s1;
    correction = determinant > 1e-12 * sums.s0 * sums.s2 ? (sums.s2 * sums.t0 - sums.s1 * sums.t1) / determinant
                                                         : sums.t0 / sums.s0;
  } else if (sums.neighbours == 1) {
    // Two cells define a line through both, which would return the centre unchanged: average instead.
    correction = sums.t0 / sums.s0;
  }
  return static_cast<float>(double(line.at(i)) + correction);
}

// Scratch of one output row, reused across the rows of a block.
struct RowScratch {
  std::vector<double> average;          // plain Gaussian average over the full window
  std::vector<std::uint32_t> missing;   // missing cells in the full window
  std::vector<float> largest_step;      // largest |z - z_centre| in the full window (max_step only)

  void reset(std::size_t width) {
    average.assign(width, 0.0);
    missing.assign(width, 0);
    largest_step.assign(width, 0.0f);
  }
};

// Most cells have a full window: every neighbour present, none past a step. There the line fit at the
// centre is the plain Gaussian average, which the passes compute for whole rows at once in loops the
// compiler vectorises (in the column pass along the row, so that it reads whole rows, never a column);
// only the other cells take the per-cell fit.
//
// Row pass: output row `row` of `out` from the same row of `in`.
void smooth_along_row(const float* in, const std::uint8_t* present, std::size_t width, std::size_t row,
                      const Kernel& kernel, RowScratch& scratch, float* out) {
  const float* z = in + row * width;
  const std::uint8_t* has = present + row * width;
  float* result = out + row * width;
  const auto n = static_cast<std::ptrdiff_t>(width);
  const std::ptrdiff_t radius = kernel.radius_cells;
  const double* w = kernel.normalised.data();
  scratch.reset(width);
  const std::ptrdiff_t first = radius, last = n - radius;  // full windows: [first, last)
  for (std::ptrdiff_t c = first; c < last; ++c) scratch.average[c] = w[0] * z[c];
  for (std::ptrdiff_t k = 1; k <= radius; ++k)
    for (std::ptrdiff_t c = first; c < last; ++c) {
      scratch.average[c] += w[k] * (double(z[c - k]) + double(z[c + k]));
      scratch.missing[c] += std::uint32_t(2 - has[c - k] - has[c + k]);
    }
  if (kernel.max_step_mm > 0)
    for (std::ptrdiff_t k = 1; k <= radius; ++k)
      for (std::ptrdiff_t c = first; c < last; ++c)
        scratch.largest_step[c] = std::max(scratch.largest_step[c],
                                           std::max(std::fabs(z[c - k] - z[c]), std::fabs(z[c + k] - z[c])));
  const Line line{z, has, n, 1};
  for (std::ptrdiff_t c = 0; c < n; ++c) {
    if (!has[c]) continue;
    const bool full = c >= first && c < last && scratch.missing[c] == 0 &&
                      (kernel.max_step_mm == 0 || scratch.largest_step[c] <= kernel.max_step_mm);
    result[c] = full ? static_cast<float>(scratch.average[c]) : fit_at(line, c, kernel);
  }
}

// Column pass: output row `row` of `out` from rows row - radius .. row + radius of `in`.
void smooth_across_rows(const float* in, const std::uint8_t* present, std::size_t width, std::size_t height,
                        std::size_t row, const Kernel& kernel, RowScratch& scratch, float* out) {
  const auto r = static_cast<std::ptrdiff_t>(row);
  const auto n = static_cast<std::ptrdiff_t>(width);
  const auto stride = static_cast<std::ptrdiff_t>(width);
  const std::ptrdiff_t radius = kernel.radius_cells;
  const double* w = kernel.normalised.data();
  const float* z = in + r * stride;
  const std::uint8_t* has = present + r * stride;
  float* result = out + r * stride;
  scratch.reset(width);
  const bool full_rows = r >= radius && r + radius < static_cast<std::ptrdiff_t>(height);
  if (full_rows) {
    for (std::ptrdiff_t c = 0; c < n; ++c) scratch.average[c] = w[0] * z[c];
    for (std::ptrdiff_t k = 1; k <= radius; ++k) {
      const float* above = z - k * stride;
      const float* below = z + k * stride;
      const std::uint8_t* has_above = has - k * stride;
      const std::uint8_t* has_below = has + k * stride;
      for (std::ptrdiff_t c = 0; c < n; ++c) {
        scratch.average[c] += w[k] * (double(above[c]) + double(below[c]));
        scratch.missing[c] += std::uint32_t(2 - has_above[c] - has_below[c]);
      }
      if (kernel.max_step_mm > 0)
        for (std::ptrdiff_t c = 0; c < n; ++c)
          scratch.largest_step[c] = std::max(scratch.largest_step[c],
                                             std::max(std::fabs(above[c] - z[c]), std::fabs(below[c] - z[c])));
    }
  }
  for (std::ptrdiff_t c = 0; c < n; ++c) {
    if (!has[c]) continue;
    const bool full = full_rows && scratch.missing[c] == 0 &&
                      (kernel.max_step_mm == 0 || scratch.largest_step[c] <= kernel.max_step_mm);
    if (full) {
      result[c] = static_cast<float>(scratch.average[c]);
    } else {
      const Line column{in + c, present + c, static_cast<std::ptrdiff_t>(height), stride};
      result[c] = fit_at(column, r, kernel);
    }
  }
}

}  // namespace

void validate(const GaussianFilterOptions& options) {
  require(std::isfinite(options.sigma_cells) && options.sigma_cells > 0 && options.sigma_cells <= kMaxSigmaCells,
          "gaussian filter: sigma_cells is " + format_number(options.sigma_cells) + ", must be > 0 and <= " +
              format_number(kMaxSigmaCells));
  require(options.radius_cells >= 0 && options.radius_cells <= kMaxRadiusCells,
          "gaussian filter: radius_cells is " + std::to_string(options.radius_cells) + ", must be 0 (auto) .. " +
              std::to_string(kMaxRadiusCells));
  require(options.max_gap_cells >= 0,
          "gaussian filter: max_gap_cells is " + std::to_string(options.max_gap_cells) + ", must be >= 0");
  require(std::isfinite(options.max_step_mm) && options.max_step_mm >= 0,
          "gaussian filter: max_step_mm is " + format_number(options.max_step_mm) + ", must be >= 0 (0: off)");
}

PointCloud gaussian_filter(const PointCloud& organized, const GaussianFilterOptions& options) {
  validate(options);
  require(organized.organized(), "gaussian filter: the cloud '" + organized.frame_id +
                                     "' is not organized (no grid): the filter smooths along profiles and "
                                     "across them, which needs the grid");
  const Grid& grid = organized.grid;
  require(grid.cell.size() == organized.size(),
          "gaussian filter: the grid names " + std::to_string(grid.cell.size()) + " cells for " +
              std::to_string(organized.size()) + " points");
  const Kernel kernel = make_kernel(options);

  // Dense buffers: the filter reaches neighbours by cell; floats keep them small (z itself is a float).
  // Missing cells hold 0 so that the whole-row loops read defined values; they never reach a result.
  const std::size_t width = grid.width;
  const std::size_t height = grid.height;
  std::vector<float> z(grid.cell_count(), 0.0f);
  std::vector<std::uint8_t> present(grid.cell_count(), 0);
  for (std::size_t i = 0; i < organized.size(); ++i) {
    const std::uint32_t cell = grid.cell[i];
    // The invariants the buffers rely on (deflash::validate checks more, at more cost); `if`, not require,
    // so that no message is built per point.
    if (cell >= grid.cell_count() || (i > 0 && cell <= grid.cell[i - 1]))
      throw Error("gaussian filter: grid cell " + std::to_string(cell) + " of point " + std::to_string(i) +
                  " is out of range or out of order");
    if (!std::isfinite(organized.points[i].z))
      throw Error("gaussian filter: point " + std::to_string(i) + " has a non-finite z");
    z[cell] = organized.points[i].z;
    present[cell] = 1;
  }

  // Along the profiles, then across them: each pass writes every output row from its input alone, so the
  // rows are independent and the result does not depend on the thread count.
  std::vector<float> along_rows(z.size(), 0.0f);
  geometry::parallel_for(
      height,
      [&](std::size_t begin, std::size_t end) {
        RowScratch scratch;
        for (std::size_t row = begin; row < end; ++row)
          smooth_along_row(z.data(), present.data(), width, row, kernel, scratch, along_rows.data());
      },
      kRowsPerBlock);
  std::vector<float>& smoothed = z;  // the row pass's input is no longer needed
  geometry::parallel_for(
      height,
      [&](std::size_t begin, std::size_t end) {
        RowScratch scratch;
        for (std::size_t row = begin; row < end; ++row)
          smooth_across_rows(along_rows.data(), present.data(), width, height, row, kernel, scratch, smoothed.data());
      },
      kRowsPerBlock);

  PointCloud result = organized;
  for (std::size_t i = 0; i < result.size(); ++i) result.points[i].z = smoothed[result.grid.cell[i]];
  return result;
}

}  // namespace deflash::profile
