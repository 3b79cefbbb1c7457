#include "deflash/registration/features.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "deflash/core/error.hpp"
#include "deflash/geometry/geometry.hpp"
#include "deflash/geometry/parallel.hpp"
#include "internal.hpp"

namespace deflash::registration {
namespace {

using geometry::to_eigen;

std::size_t bin_of(double value, double lo, double hi) {
  const double t = (value - lo) / (hi - lo) * double(kFpfhBins);
  if (!(t > 0)) return 0;  // also NaN
  return std::min(kFpfhBins - 1, static_cast<std::size_t>(t));
}

// The three Darboux-frame angles of a point pair (Rusu 2009): the source is the point whose normal makes
// the smaller angle with the line to the other, so the pair gives the same triple either way round.
bool pair_feature(const Eigen::Vector3d& p_i, const Eigen::Vector3d& n_i, const Eigen::Vector3d& p_j,
                  const Eigen::Vector3d& n_j, double features[3]) {
  Eigen::Vector3d d = p_j - p_i;
  const double length = d.norm();
  if (length <= 0) return false;
  d /= length;
  const Eigen::Vector3d* u = &n_i;
  const Eigen::Vector3d* n_t = &n_j;
  if (n_i.dot(d) < -n_j.dot(d)) {  // acos(n_i . d) > acos(n_j . -d): j is the source
    u = &n_j;
    n_t = &n_i;
    d = -d;
  }
  Eigen::Vector3d v = u->cross(d);
  const double v_norm = v.norm();
  if (v_norm < 1e-9) return false;  // normal along the connecting line: frame undefined
  v /= v_norm;
  const Eigen::Vector3d w = u->cross(v);
  features[0] = v.dot(*n_t);                                // alpha in [-1, 1]
  features[1] = u->dot(d);                                  // phi in [-1, 1]
  features[2] = std::atan2(w.dot(*n_t), u->dot(*n_t));      // theta in [-pi, pi]
  return true;
}

void normalise_histograms(float* h) {
  for (std::size_t part = 0; part < 3; ++part) {
    double sum = 0;
    for (std::size_t b = 0; b < kFpfhBins; ++b) sum += h[part * kFpfhBins + b];
    if (sum <= 0) continue;
    const double scale = 100.0 / sum;
    for (std::size_t b = 0; b < kFpfhBins; ++b)
      h[part * kFpfhBins + b] = static_cast<float>(h[part * kFpfhBins + b] * scale);
  }
}

}  // namespace

std::vector<Feature> compute_fpfh(const std::vector<Point3f>& points, const std::vector<Point3f>& normals,
                                  const geometry::KdTree& tree, double radius_mm, std::size_t max_neighbours) {
  require(normals.size() == points.size(), "FPFH: " + std::to_string(normals.size()) + " normals for " +
                                               std::to_string(points.size()) + " points (one each needed)");
  require(tree.size() == points.size(), "FPFH: the KD-tree must hold exactly the points");
  require(std::isfinite(radius_mm) && radius_mm > 0,
          "FPFH: radius_mm must be a positive size in mm (got " + std::to_string(radius_mm) + ")");
  require(max_neighbours >= 1, "FPFH: max_neighbours must be at least 1");
  const std::size_t n = points.size();
  // Neighbourhoods once (both passes use them): closest max_neighbours within the radius, self excluded.
  std::vector<std::uint32_t> neighbours(n * max_neighbours);
  std::vector<float> distances(n * max_neighbours);
  std::vector<std::uint32_t> counts(n, 0);
  const auto radius = static_cast<float>(radius_mm);
  geometry::parallel_for(
      n,
      [&](std::size_t begin, std::size_t end) {
        std::vector<geometry::Neighbour> found;
        for (std::size_t i = begin; i < end; ++i) {
          tree.within_radius(points[i], radius, found);
          std::uint32_t c = 0;
          for (const auto& f : found) {
            if (c == max_neighbours) break;
            if (f.index == i || f.squared_distance_mm2 <= 0) continue;
            neighbours[i * max_neighbours + c] = f.index;
            distances[i * max_neighbours + c] = std::sqrt(f.squared_distance_mm2);
            ++c;
          }
          counts[i] = c;
        }
      },
      256);
  // Simplified point feature histograms: each point with its own neighbours.
  std::vector<Feature> spfh(n);
  geometry::parallel_for(
      n,
      [&](std::size_t begin, std::size_t end) {
        for (std::size_t i = begin; i < end; ++i) {
          Feature& h = spfh[i];
          h.fill(0);
          const Eigen::Vector3d p_i = to_eigen(points[i]);
          const Eigen::Vector3d n_i = to_eigen(normals[i]);
          for (std::uint32_t k = 0; k < counts[i]; ++k) {
            const std::uint32_t j = neighbours[i * max_neighbours + k];
            double f[3];
            if (!pair_feature(p_i, n_i, to_eigen(points[j]), to_eigen(normals[j]), f)) continue;
            h[bin_of(f[0], -1, 1)] += 1;
            h[kFpfhBins + bin_of(f[1], -1, 1)] += 1;
            h[2 * kFpfhBins + bin_of(f[2], -M_PI, M_PI)] += 1;
          }
          normalise_histograms(h.data());
        }
      },
      256);
  // FPFH: own SPFH plus the neighbours' weighted by inverse distance (closer ones describe this point
  // better), each part normalised to 100.
  std::vector<Feature> fpfh(n);
  geometry::parallel_for(
      n,
      [&](std::size_t begin, std::size_t end) {
        for (std::size_t i = begin; i < end; ++i) {
          Feature& out = fpfh[i];
          out.fill(0);
          bool own = false;
          for (float v : spfh[i]) own = own || v > 0;
          if (!own) continue;
          std::array<double, kFpfhSize> sum{};
          for (std::uint32_t k = 0; k < counts[i]; ++k) {
            const std::uint32_t j = neighbours[i * max_neighbours + k];
            const double w = 1.0 / distances[i * max_neighbours + k];
            for (std::size_t b = 0; b < kFpfhSize; ++b) sum[b] += w * spfh[j][b];
          }
          for (std::size_t b = 0; b < kFpfhSize; ++b) out[b] = static_cast<float>(sum[b]);
          normalise_histograms(out.data());
          for (std::size_t b = 0; b < kFpfhSize; ++b) out[b] += spfh[i][b];
        }
      },
      256);
  return fpfh;
}

namespace {

bool is_zero(const Feature& f) {
  for (float v : f)
    if (v != 0) return false;
  return true;
}

// Squared L2 distances from one feature to a block of 16 (bin-major layout). The SSE2 path and the
// scalar one do the same float operations in the same order per lane, so they agree bit for bit.
void squared_distances_16(const float* v, const float* block, float* out) {
#if defined(__SSE2__)
  __m128 a0 = _mm_setzero_ps(), a1 = _mm_setzero_ps(), a2 = _mm_setzero_ps(), a3 = _mm_setzero_ps();
  for (std::size_t b = 0; b < kFpfhSize; ++b) {
    const __m128 value = _mm_set1_ps(v[b]);
    const float* row = block + b * 16;
    const __m128 t0 = _mm_sub_ps(value, _mm_loadu_ps(row));
    const __m128 t1 = _mm_sub_ps(value, _mm_loadu_ps(row + 4));
    const __m128 t2 = _mm_sub_ps(value, _mm_loadu_ps(row + 8));
    const __m128 t3 = _mm_sub_ps(value, _mm_loadu_ps(row + 12));
    a0 = _mm_add_ps(a0, _mm_mul_ps(t0, t0));
    a1 = _mm_add_ps(a1, _mm_mul_ps(t1, t1));
    a2 = _mm_add_ps(a2, _mm_mul_ps(t2, t2));
    a3 = _mm_add_ps(a3, _mm_mul_ps(t3, t3));
  }
  _mm_storeu_ps(out, a0);
  _mm_storeu_ps(out + 4, a1);
  _mm_storeu_ps(out + 8, a2);
  _mm_storeu_ps(out + 12, a3);
#else
  float acc[16] = {};
  for (std::size_t b = 0; b < kFpfhSize; ++b)
    for (std::size_t j = 0; j < 16; ++j) {
      const float t = v[b] - block[b * 16 + j];
      acc[j] = acc[j] + t * t;
    }
  for (std::size_t j = 0; j < 16; ++j) out[j] = acc[j];
#endif
}

struct Best {
  float distance = std::numeric_limits<float>::infinity();
  std::uint32_t index = std::numeric_limits<std::uint32_t>::max();
  // Strictly closer, or as close with a lower index: independent of the order of comparisons.
  void offer(float d, std::uint32_t i) {
    if (d < distance || (d == distance && i < index)) {
      distance = d;
      index = i;
    }
  }
};

}  // namespace

namespace detail {

void match_features(const std::vector<Feature>& reference, const std::vector<Feature>& scan,
                    std::vector<Correspondence>& nearest, std::vector<Correspondence>* mutual_pairs) {
  nearest.clear();
  if (mutual_pairs) mutual_pairs->clear();
  if (reference.empty() || scan.empty()) return;
  const bool mutual = mutual_pairs != nullptr;
  require(reference.size() < std::numeric_limits<std::uint32_t>::max() &&
              scan.size() < std::numeric_limits<std::uint32_t>::max(),
          "feature matching: more than 2^32 - 1 features");
  // Only features with content take part; the reference ones are stored dimension-major (one row of all
  // reference values per histogram bin) so the distance loop runs over reference features in SIMD lanes.
  std::vector<std::uint32_t> valid_reference;
  for (std::size_t i = 0; i < reference.size(); ++i)
    if (!is_zero(reference[i])) valid_reference.push_back(static_cast<std::uint32_t>(i));
  const std::size_t m = valid_reference.size();
  if (m == 0) return;
  constexpr std::size_t kLanes = 16;  // reference features per register block
  const std::size_t padded = (m + kLanes - 1) / kLanes * kLanes;
  // Blocked layout: per block of 16 reference features, bin-major (16 values of bin 0, then of bin 1, ...),
  // so the distance kernel reads memory strictly sequentially.
  std::vector<float> blocked(kFpfhSize * padded, 0.f);
  for (std::size_t k = 0; k < m; ++k)
    for (std::size_t b = 0; b < kFpfhSize; ++b)
      blocked[(k / kLanes) * kFpfhSize * kLanes + b * kLanes + k % kLanes] = reference[valid_reference[k]][b];
  // Blocks of scan rows: each finds its rows' nearest reference feature and, for mutuality, its own best
  // scan row for every reference column; blocks combine by min with a lower-index tie break, so the result
  // is independent of the block schedule.
  constexpr std::size_t kRows = 64;
  const std::size_t blocks = geometry::block_count(scan.size(), kRows);
  std::vector<Best> row_best(scan.size());
  std::vector<std::vector<float>> column_distance(mutual ? blocks : 0);
  std::vector<std::vector<std::uint32_t>> column_row(mutual ? blocks : 0);
  geometry::parallel_for(
      scan.size(),
      [&](std::size_t begin, std::size_t end) {
        std::vector<float> d(padded);
        float* cd = nullptr;
        std::uint32_t* ci = nullptr;
        if (mutual) {
          column_distance[begin / kRows].assign(m, std::numeric_limits<float>::infinity());
          column_row[begin / kRows].assign(m, std::numeric_limits<std::uint32_t>::max());
          cd = column_distance[begin / kRows].data();
          ci = column_row[begin / kRows].data();
        }
        for (std::size_t s = begin; s < end; ++s) {
          if (is_zero(scan[s])) continue;
          const float* v = scan[s].data();
          for (std::size_t k0 = 0; k0 < padded; k0 += kLanes)
            squared_distances_16(v, &blocked[k0 * kFpfhSize], &d[k0]);
          Best best;
          for (std::size_t k = 0; k < m; ++k) best.offer(d[k], static_cast<std::uint32_t>(k));
          row_best[s] = best;
          // Rows come in increasing order, so within a block an equal distance never replaces.
          if (mutual)
            for (std::size_t k = 0; k < m; ++k)
              if (d[k] < cd[k]) {
                cd[k] = d[k];
                ci[k] = static_cast<std::uint32_t>(s);
              }
        }
      },
      kRows);
  const auto none = std::numeric_limits<std::uint32_t>::max();
  for (std::size_t s = 0; s < scan.size(); ++s)
    if (row_best[s].index != none)
      nearest.push_back({valid_reference[row_best[s].index], static_cast<std::uint32_t>(s)});
  if (!mutual) return;
  std::vector<Best> column(m);
  for (std::size_t b = 0; b < blocks; ++b)
    for (std::size_t k = 0; k < m; ++k) column[k].offer(column_distance[b][k], column_row[b][k]);
  for (std::size_t s = 0; s < scan.size(); ++s) {
    const std::uint32_t k = row_best[s].index;
    if (k != none && column[k].index == s) mutual_pairs->push_back({valid_reference[k], static_cast<std::uint32_t>(s)});
  }
}

}  // namespace detail

std::vector<Correspondence> match_features(const std::vector<Feature>& reference, const std::vector<Feature>& scan,
                                           bool mutual) {
  std::vector<Correspondence> nearest, mutual_pairs;
  detail::match_features(reference, scan, nearest, mutual ? &mutual_pairs : nullptr);
  return mutual ? mutual_pairs : nearest;
}

}  // namespace deflash::registration
