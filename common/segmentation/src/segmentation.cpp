#include "deflash/segmentation/segmentation.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>
#include <string>

#include "deflash/core/error.hpp"
#include "deflash/core/format.hpp"
#include "deflash/geometry/geometry.hpp"
#include "deflash/geometry/kd_tree.hpp"
#include "deflash/geometry/parallel.hpp"

namespace deflash::segmentation {
namespace {

void require_finite_positive(double value, const char* name, const char* unit, bool zero_allowed) {
  require(std::isfinite(value) && (value > 0 || (zero_allowed && value == 0)),
          std::string("segmentation option ") + name + " must be " + (zero_allowed ? "0 (auto) or " : "") +
              "a positive number of " + unit + ", got " + format_number(value));
}

// splitmix64: a well-mixed hash of the point index, so the spacing subsample does not line up with the
// rows of an organized scan.
std::uint64_t mix(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

// Union-find with the smaller index as root: the partition, and each component's root (its lowest
// member), do not depend on the order the edges come in.
struct DisjointSets {
  std::vector<std::uint32_t> parent;
  explicit DisjointSets(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
  std::uint32_t find(std::uint32_t x) {
    while (parent[x] != x) {
      parent[x] = parent[parent[x]];
      x = parent[x];
    }
    return x;
  }
  void unite(std::uint32_t a, std::uint32_t b) {
    a = find(a);
    b = find(b);
    if (a == b) return;
    if (a < b) parent[b] = a;
    else parent[a] = b;
  }
};

}  // namespace

void validate(const SegmentationOptions& o) {
  require(std::isfinite(o.tolerance_mm) && o.tolerance_mm >= 0,
          "segmentation option tolerance_mm must be a non-negative number of mm, got " + format_number(o.tolerance_mm));
  require_finite_positive(o.scan_spacing_mm, "scan_spacing_mm", "mm", true);
  require(o.sor_neighbours <= 256,
          "segmentation option sor_neighbours must be 0 (off) to 256, got " + std::to_string(o.sor_neighbours));
  require(std::isfinite(o.sor_std_ratio) && o.sor_std_ratio >= 0,
          "segmentation option sor_std_ratio must be a non-negative number of standard deviations, got " +
              format_number(o.sor_std_ratio));
  require(std::isfinite(o.sor_min_spacings) && o.sor_min_spacings >= 0,
          "segmentation option sor_min_spacings must be a non-negative number of scan spacings, got " +
              format_number(o.sor_min_spacings));
  require_finite_positive(o.cluster_distance_mm, "cluster_distance_mm", "mm", true);
  require_finite_positive(o.cluster_spacings, "cluster_spacings", "scan spacings", false);
  require_finite_positive(o.min_region_area_mm2, "min_region_area_mm2", "mm^2", false);
}

HeightStatistics height_statistics(std::vector<float> heights) {
  HeightStatistics s;
  s.count = heights.size();
  if (heights.empty()) return s;
  double sum = 0;
  double max = -std::numeric_limits<double>::infinity();
  for (const float h : heights) {
    sum += h;
    max = std::max(max, double(h));
  }
  s.mean_mm = sum / double(s.count);
  double squares = 0;  // two passes: no cancellation for heights far from zero
  for (const float h : heights) squares += (h - s.mean_mm) * (h - s.mean_mm);
  s.std_mm = std::sqrt(squares / double(s.count));
  s.max_mm = max;
  const std::size_t rank = (95 * s.count + 99) / 100;  // ceil(0.95 * count), 1-based
  const auto nth = heights.begin() + static_cast<std::ptrdiff_t>(rank - 1);
  std::nth_element(heights.begin(), nth, heights.end());
  s.p95_mm = *nth;
  return s;
}

double estimate_scan_spacing(const std::vector<Point3f>& points) {
  constexpr std::size_t kSample = 20000;
  constexpr std::size_t kNeighbour = 8;
  require(points.size() > kNeighbour, "scan spacing: needs more than " + std::to_string(kNeighbour) +
                                          " points, the scan has " + std::to_string(points.size()));
  std::vector<Point3f> sample;
  if (points.size() <= kSample) {
    sample = points;
  } else {
    const double keep = double(kSample) / double(points.size());
    const auto limit = static_cast<std::uint64_t>(keep * 9007199254740992.0);  // keep * 2^53
    sample.reserve(kSample + kSample / 10);
    for (std::size_t i = 0; i < points.size(); ++i)
      if ((mix(i) >> 11) < limit) sample.push_back(points[i]);
    if (sample.size() <= kNeighbour) sample = points;  // cannot happen for n > kSample, but never divide by 0
  }
  const double fraction = double(sample.size()) / double(points.size());
  const geometry::KdTree tree(sample);
  std::vector<float> radius(sample.size());
  geometry::parallel_for(sample.size(), [&](std::size_t begin, std::size_t end) {
    geometry::Neighbour found[kNeighbour + 1];
    for (std::size_t i = begin; i < end; ++i) {
      const std::size_t n = tree.k_nearest(sample[i], kNeighbour + 1, found);  // the first is the point itself
      radius[i] = std::sqrt(found[n - 1].squared_distance_mm2);
    }
  });
  const auto mid = radius.begin() + static_cast<std::ptrdiff_t>(radius.size() / 2);
  std::nth_element(radius.begin(), mid, radius.end());
  // 8 neighbours within r: density 8 / (pi r^2) in the subsample, that / fraction in the scan; the
  // spacing is 1 / sqrt(density). The median ignores edges of the surface and specks.
  const double spacing = std::sqrt(fraction) * double(*mid) * std::sqrt(M_PI / double(kNeighbour));
  require(spacing > 0 && std::isfinite(spacing),
          "scan spacing: could not be estimated (" + std::to_string(points.size()) +
              " points, most of them coincide); give scan_spacing_mm");
  return spacing;
}

FlashSegmentation segment_flash(const std::vector<Point3f>& scan, const std::vector<float>& distance,
                                const SegmentationOptions& options) {
  validate(options);
  require(!scan.empty(), "flash segmentation: the scan has no points");
  require(distance.size() == scan.size(), "flash segmentation: " + std::to_string(distance.size()) +
                                              " signed distances for " + std::to_string(scan.size()) + " scan points");
  const std::size_t n = scan.size();
  require(n < std::numeric_limits<std::uint32_t>::max(), "flash segmentation: more than 2^32 - 1 scan points");
  FlashSegmentation result;
  result.classes.assign(n, PointClass::Body);
  const auto tolerance = static_cast<float>(options.tolerance_mm);
  std::size_t bad = n;
  for (std::size_t i = 0; i < n; ++i) {
    const float d = distance[i];
    if (!std::isfinite(d)) {
      bad = i;
      break;
    }
    if (d > tolerance) result.classes[i] = PointClass::Flash;
    else if (d < -tolerance) result.classes[i] = PointClass::Deficit;
  }
  require(bad == n, "flash segmentation: the signed distance of scan point " + std::to_string(bad) + " is not finite");
  std::vector<std::uint32_t> candidates;
  for (std::uint32_t i = 0; i < n; ++i)
    if (result.classes[i] == PointClass::Flash) candidates.push_back(i);
  result.candidates = candidates.size();

  if (!candidates.empty()) {
    result.scan_spacing_mm = options.scan_spacing_mm > 0 ? options.scan_spacing_mm : estimate_scan_spacing(scan);
    const double spacing = result.scan_spacing_mm;
    result.cluster_distance_mm =
        options.cluster_distance_mm > 0 ? options.cluster_distance_mm : options.cluster_spacings * spacing;
    result.min_region_points =
        options.min_region_points > 0
            ? options.min_region_points
            : std::max<std::size_t>(5, static_cast<std::size_t>(std::ceil(options.min_region_area_mm2 / (spacing * spacing))));

    const std::size_t m = candidates.size();
    std::vector<Point3f> candidate_points(m);
    for (std::size_t c = 0; c < m; ++c) candidate_points[c] = scan[candidates[c]];
    const geometry::KdTree tree(candidate_points);
    std::vector<std::uint8_t> keep(m, 1);

    // Statistical outlier removal. With no more candidates than neighbours there is nothing to compare
    // with; the region size test below judges them.
    const std::size_t k = options.sor_neighbours;
    if (k > 0 && m > k) {
      std::vector<double> mean_distance(m);
      geometry::parallel_for(m, [&](std::size_t begin, std::size_t end) {
        std::vector<geometry::Neighbour> found(k + 1);
        for (std::size_t c = begin; c < end; ++c) {
          const std::size_t f = tree.k_nearest(candidate_points[c], k + 1, found.data());
          double sum = 0;
          std::size_t used = 0;
          for (std::size_t j = 0; j < f && used < k; ++j) {
            if (found[j].index == c) continue;  // itself (a coincident twin still counts, at distance 0)
            sum += std::sqrt(double(found[j].squared_distance_mm2));
            ++used;
          }
          mean_distance[c] = sum / double(used);
        }
      });
      double sum = 0;
      for (const double d : mean_distance) sum += d;
      const double mean = sum / double(m);
      double squares = 0;
      for (const double d : mean_distance) squares += (d - mean) * (d - mean);
      const double sigma = std::sqrt(squares / double(m));
      const double threshold = std::max(mean + options.sor_std_ratio * sigma, options.sor_min_spacings * spacing);
      for (std::size_t c = 0; c < m; ++c)
        if (mean_distance[c] > threshold) keep[c] = 0;
    }

    // Euclidean clustering of the survivors: neighbour pairs found in parallel, joined in order.
    const auto radius = static_cast<float>(result.cluster_distance_mm);
    const std::size_t block = geometry::kDefaultBlockSize;
    std::vector<std::vector<std::pair<std::uint32_t, std::uint32_t>>> edges(geometry::block_count(m, block));
    geometry::parallel_for(
        m,
        [&](std::size_t begin, std::size_t end) {
          auto& mine = edges[begin / block];
          std::vector<geometry::Neighbour> found;
          for (std::size_t c = begin; c < end; ++c) {
            if (!keep[c]) continue;
            tree.within_radius(candidate_points[c], radius, found);
            for (const auto& nb : found)
              if (nb.index > c && keep[nb.index]) mine.emplace_back(static_cast<std::uint32_t>(c), nb.index);
          }
        },
        block);
    DisjointSets sets(m);
    for (auto& list : edges) {
      for (const auto& [a, b] : list) sets.unite(a, b);
      list = {};  // release as we go: the pairs are the biggest allocation here
    }
    std::vector<std::uint32_t> size(m, 0);
    for (std::uint32_t c = 0; c < m; ++c)
      if (keep[c]) ++size[sets.find(c)];
    // Regions: roots of large enough components, largest first, ties by lowest member.
    std::vector<std::uint32_t> roots;
    for (std::uint32_t c = 0; c < m; ++c)
      if (keep[c] && sets.find(c) == c && size[c] >= result.min_region_points) roots.push_back(c);
    std::stable_sort(roots.begin(), roots.end(), [&](std::uint32_t a, std::uint32_t b) { return size[a] > size[b]; });
    constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
    std::vector<std::uint32_t> region_of_root(m, kNone);
    result.regions.resize(roots.size());
    for (std::uint32_t r = 0; r < roots.size(); ++r) {
      region_of_root[roots[r]] = r;
      result.regions[r].id = r;
      result.regions[r].points.reserve(size[roots[r]]);
    }
    for (std::uint32_t c = 0; c < m; ++c) {
      const std::uint32_t region = keep[c] ? region_of_root[sets.find(c)] : kNone;
      const std::uint32_t i = candidates[c];
      if (region == kNone) {
        result.classes[i] = PointClass::Outlier;
        continue;
      }
      result.regions[region].points.push_back(i);
      result.flash.push_back(i);
      result.flash_region.push_back(region);
    }
    for (FlashRegion& region : result.regions) {
      std::vector<float> heights(region.points.size());
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      region.bounds.min = region.bounds.max = scan[region.points.front()];
      for (std::size_t j = 0; j < region.points.size(); ++j) {
        const std::uint32_t i = region.points[j];
        heights[j] = distance[i];
        const Point3f& p = scan[i];
        sum += geometry::to_eigen(p);
        region.bounds.min = {std::min(region.bounds.min.x, p.x), std::min(region.bounds.min.y, p.y),
                             std::min(region.bounds.min.z, p.z)};
        region.bounds.max = {std::max(region.bounds.max.x, p.x), std::max(region.bounds.max.y, p.y),
                             std::max(region.bounds.max.z, p.z)};
      }
      region.centroid_mm = sum / double(region.points.size());
      region.height = height_statistics(std::move(heights));
    }
  }

  std::vector<float> flash_heights, deficit_depths;
  flash_heights.reserve(result.flash.size());
  for (std::uint32_t i = 0; i < n; ++i) {
    switch (result.classes[i]) {
      case PointClass::Body: result.body.push_back(i); break;
      case PointClass::Flash: flash_heights.push_back(distance[i]); break;
      case PointClass::Outlier: result.outliers.push_back(i); break;
      case PointClass::Deficit:
        result.deficit.push_back(i);
        deficit_depths.push_back(-distance[i]);
        break;
    }
  }
  result.height = height_statistics(std::move(flash_heights));
  result.deficit_depth = height_statistics(std::move(deficit_depths));
  return result;
}

}  // namespace deflash::segmentation
