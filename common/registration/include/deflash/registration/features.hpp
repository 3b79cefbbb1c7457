#pragma once
// Fast Point Feature Histograms (Rusu, Blodow, Beetz 2009) and feature-space correspondences, the
// rotation-invariant local descriptors the coarse registration matches between reference and scan.
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "deflash/core/point_cloud.hpp"
#include "deflash/geometry/kd_tree.hpp"

namespace deflash::registration {

// 3 angular histograms (alpha, phi, theta) of 11 bins each; each histogram sums to 200 (100 for the
// point's own pair statistics, 100 for its neighbours' distance-weighted ones), so features compare
// without depending on the neighbour count or the unit.
constexpr std::size_t kFpfhBins = 11;
constexpr std::size_t kFpfhSize = 3 * kFpfhBins;
using Feature = std::array<float, kFpfhSize>;

// FPFH of every point from its neighbours within radius_mm (the closest max_neighbours of them) in
// `tree`, which must hold exactly `points`. Normals: unit, consistently oriented (the descriptor depends
// on their sign). A point without usable neighbours gets an all-zero feature. Parallel, deterministic.
std::vector<Feature> compute_fpfh(const std::vector<Point3f>& points, const std::vector<Point3f>& normals,
                                  const geometry::KdTree& tree, double radius_mm, std::size_t max_neighbours = 100);

// A putative pair: reference point index <-> scan point index (into the clouds the features describe).
struct Correspondence {
  std::uint32_t reference = 0;
  std::uint32_t scan = 0;
};

// Nearest neighbours in feature space (squared L2, exact brute force; ties to the lower index).
// mutual: keep only pairs that are each other's nearest neighbour (clean, but few on partial views);
// otherwise every scan point with its nearest reference feature. Ordered by scan index. Parallel,
// deterministic. All-zero features (points without neighbours) are never matched.
std::vector<Correspondence> match_features(const std::vector<Feature>& reference, const std::vector<Feature>& scan,
                                           bool mutual);

}  // namespace deflash::registration
