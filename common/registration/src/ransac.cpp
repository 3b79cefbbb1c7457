#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <random>

#include <Eigen/SVD>

#include "deflash/core/error.hpp"
#include "deflash/geometry/geometry.hpp"
#include "deflash/geometry/parallel.hpp"
#include "deflash/registration/registration.hpp"
#include "deflash/core/format.hpp"
#include "internal.hpp"

namespace deflash::registration {
namespace {

using geometry::to_eigen;
using Vec3 = Eigen::Vector3d;

// Kabsch on centred moments; the sign correction keeps it a rotation (no reflection).
Transform rigid_from_moments(const Vec3& mean_a, const Vec3& mean_b, const Eigen::Matrix3d& covariance_ab) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance_ab, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  if ((svd.matrixV() * svd.matrixU().transpose()).determinant() < 0) D(2, 2) = -1;
  const Eigen::Matrix3d R = svd.matrixV() * D * svd.matrixU().transpose();
  Transform T = Transform::Identity();
  T.topLeftCorner<3, 3>() = R;
  T.topRightCorner<3, 1>() = mean_b - R * mean_a;
  return T;
}

Transform kabsch3(const std::array<Vec3, 3>& a, const std::array<Vec3, 3>& b) {
  const Vec3 ma = (a[0] + a[1] + a[2]) / 3.0, mb = (b[0] + b[1] + b[2]) / 3.0;
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (int i = 0; i < 3; ++i) H += (a[i] - ma) * (b[i] - mb).transpose();
  return rigid_from_moments(ma, mb, H);
}

// Uniform index in [0, n) from 32 random bits without the platform-defined std::uniform_int_distribution.
std::size_t draw(std::mt19937& rng, std::size_t n) {
  return static_cast<std::size_t>((std::uint64_t(rng()) * std::uint64_t(n)) >> 32);
}

struct Hypothesis {
  std::size_t inliers = 0;
  std::size_t index = 0;  // sample number: the deterministic tie break
  Transform T = Transform::Identity();
};

bool better(const Hypothesis& a, const Hypothesis& b) {
  return a.inliers != b.inliers ? a.inliers > b.inliers : a.index < b.index;
}

}  // namespace

Transform kabsch(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b,
                 const std::vector<double>* weights) {
  require(a.size() == b.size(), "Kabsch: " + std::to_string(a.size()) + " source and " + std::to_string(b.size()) +
                                    " target points (pairs needed)");
  require(a.size() >= 3, "Kabsch: at least 3 point pairs needed, got " + std::to_string(a.size()));
  require(!weights || weights->size() == a.size(), "Kabsch: one weight per pair needed");
  double w_sum = 0;
  Vec3 ma = Vec3::Zero(), mb = Vec3::Zero();
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double w = weights ? (*weights)[i] : 1.0;
    w_sum += w;
    ma += w * a[i];
    mb += w * b[i];
  }
  require(w_sum > 0, "Kabsch: the weights sum to zero");
  ma /= w_sum;
  mb /= w_sum;
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < a.size(); ++i) H += (weights ? (*weights)[i] : 1.0) * (a[i] - ma) * (b[i] - mb).transpose();
  return rigid_from_moments(ma, mb, H);
}

CoarseResult ransac_on_correspondences(const std::vector<Point3f>& reference_points,
                                       const std::vector<Point3f>& scan_points,
                                       const std::vector<Correspondence>& correspondences,
                                       const geometry::KdTree& reference_tree, const RansacOptions& options,
                                       double min_edge_length_mm) {
  require(options.distance_mm > 0 && std::isfinite(options.distance_mm),
          "RANSAC: distance_mm must be resolved to a positive distance in mm (got " +
              format_fixed(options.distance_mm, 6) + ")");
  require(options.max_iterations >= 1 && options.confidence > 0 && options.confidence < 1 &&
              options.edge_length_similarity > 0 && options.edge_length_similarity < 1 && options.rescore_hypotheses >= 1,
          "RANSAC: invalid options (see registration::validate)");
  CoarseResult result;
  result.correspondences = correspondences.size();
  const std::size_t n = correspondences.size();
  if (n < 3 || scan_points.empty()) return result;
  std::vector<Vec3> ref(n), scan(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (correspondences[i].reference >= reference_points.size() || correspondences[i].scan >= scan_points.size())
      throw Error("RANSAC: correspondence " + std::to_string(i) + " indexes outside the clouds");
    ref[i] = to_eigen(reference_points[correspondences[i].reference]);
    scan[i] = to_eigen(scan_points[correspondences[i].scan]);
  }
  const double threshold2 = options.distance_mm * options.distance_mm;
  const double similarity = options.edge_length_similarity;
  const double min_edge = std::max(0.0, min_edge_length_mm);

  auto count_inliers = [&](const Transform& T) {
    const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
    const Vec3 t = T.topRightCorner<3, 1>();
    std::size_t c = 0;
    for (std::size_t i = 0; i < n; ++i) c += (R * ref[i] + t - scan[i]).squaredNorm() < threshold2 ? 1 : 0;
    return c;
  };

  // Sequential: pre-rejection throws away almost every sample at the cost of a few edge lengths, and the
  // few survivors are scored on a few hundred pairs, so threads (and their barriers) would cost more than
  // they save. Deterministic for a seed by construction.
  const std::size_t keep = std::max<std::size_t>(4 * options.rescore_hypotheses, 32);
  std::mt19937 rng(options.seed);
  std::vector<Hypothesis> top;  // best `keep` so far, best first
  std::size_t drawn = 0;
  std::size_t needed = options.max_iterations;
  const double log_miss = std::log(1.0 - options.confidence);
  std::size_t best_inliers = 0;
  while (drawn < needed) {
    const std::size_t i0 = draw(rng, n);
    std::size_t i1 = draw(rng, n);
    while (i1 == i0) i1 = draw(rng, n);
    std::size_t i2 = draw(rng, n);
    while (i2 == i0 || i2 == i1) i2 = draw(rng, n);
    ++drawn;
    const std::array<Vec3, 3> a{ref[i0], ref[i1], ref[i2]};
    const std::array<Vec3, 3> c{scan[i0], scan[i1], scan[i2]};
    // Pre-rejection: a rigid motion keeps edge lengths, so both triangles must have nearly equal edges;
    // short edges and slivers give unstable rotations.
    bool ok = true;
    double longest = 0;
    for (int e = 0; e < 3 && ok; ++e) {
      const double la = (a[e] - a[(e + 1) % 3]).norm(), lc = (c[e] - c[(e + 1) % 3]).norm();
      ok = la >= min_edge && lc >= min_edge && std::min(la, lc) >= similarity * std::max(la, lc);
      longest = std::max(longest, la);
    }
    if (!ok || (a[1] - a[0]).cross(a[2] - a[0]).norm() < 0.1 * longest * longest) continue;
    ++result.valid_hypotheses;
    Hypothesis h;
    h.T = kabsch3(a, c);
    h.inliers = count_inliers(h.T);
    h.index = drawn;
    if (top.size() < keep || better(h, top.back())) {
      top.insert(std::upper_bound(top.begin(), top.end(), h, better), h);
      if (top.size() > keep) top.pop_back();
    }
    if (h.inliers > best_inliers && h.inliers >= 3) {
      best_inliers = h.inliers;
      const double w = double(best_inliers) / double(n);
      const double all_inlier = w * w * w;
      const double required = all_inlier >= 1 ? 1.0 : std::ceil(log_miss / std::log(1.0 - all_inlier));
      needed = std::min<std::size_t>(options.max_iterations, static_cast<std::size_t>(std::min(1e18, required)));
    }
  }
  result.iterations = drawn;
  if (top.empty()) return result;

  // The correspondence count favours poses that explain many putative pairs, which on repetitive geometry
  // is not always the true one: refine the best distinct hypotheses on their inlier pairs and let the
  // clouds themselves decide.
  std::vector<Hypothesis> distinct;
  const double same_translation_mm = 2 * options.distance_mm;
  for (const Hypothesis& h : top) {
    bool duplicate = false;
    for (const Hypothesis& d : distinct)
      duplicate = duplicate || (geometry::rotation_difference_deg(h.T, d.T) < 5.0 &&
                                geometry::translation_difference_mm(h.T, d.T) < same_translation_mm);
    if (!duplicate) distinct.push_back(h);
    if (distinct.size() == options.rescore_hypotheses) break;
  }
  struct Score {
    std::size_t inliers = 0;
    double sum_sq = 0;
  };
  Score best_score;
  bool have_best = false;
  std::vector<std::pair<Transform, Score>> scored;  // every re-scored hypothesis, for the runner-up
  for (Hypothesis& h : distinct) {
    Transform T = h.T;
    for (int round = 0; round < 2; ++round) {  // Kabsch on all inlier pairs, twice
      std::vector<Vec3> a, b;
      const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
      const Vec3 t = T.topRightCorner<3, 1>();
      for (std::size_t i = 0; i < n; ++i)
        if ((R * ref[i] + t - scan[i]).squaredNorm() < threshold2) {
          a.push_back(ref[i]);
          b.push_back(scan[i]);
        }
      if (a.size() < 3) break;
      T = kabsch(a, b);
    }
    const Transform T_scan_to_reference = geometry::inverse_rigid(T);
    const Eigen::Matrix3d R = T_scan_to_reference.topLeftCorner<3, 3>();
    const Vec3 t = T_scan_to_reference.topRightCorner<3, 1>();
    const Score score = geometry::parallel_reduce<Score>(
        scan_points.size(), Score{},
        [&](std::size_t begin, std::size_t end) {
          Score s;
          for (std::size_t i = begin; i < end; ++i) {
            const Point3f q = geometry::to_point(Vec3(R * to_eigen(scan_points[i]) + t));
            const double d2 = reference_tree.nearest(q).squared_distance_mm2;
            if (d2 < threshold2) {
              ++s.inliers;
              s.sum_sq += d2;
            }
          }
          return s;
        },
        [](Score& total, const Score& part) {
          total.inliers += part.inliers;
          total.sum_sq += part.sum_sq;
        },
        512);
    scored.emplace_back(T, score);
    const bool wins = !have_best || score.inliers > best_score.inliers ||
                      (score.inliers == best_score.inliers && score.sum_sq < best_score.sum_sq);
    if (wins) {
      have_best = true;
      best_score = score;
      result.T_reference_to_scan = geometry::orthonormalized(T);
      result.inlier_correspondences = count_inliers(T);
    }
  }
  result.found = true;
  // The best hypothesis that is another pose: close behind the winner, the part looks (nearly) the same
  // in both, and a user should know whether the choice was safe or a coin toss.
  for (const auto& [T, score] : scored) {
    if (geometry::rotation_difference_deg(T, result.T_reference_to_scan) < 5.0 &&
        geometry::translation_difference_mm(T, result.T_reference_to_scan) < same_translation_mm)
      continue;
    const double fitness = double(score.inliers) / double(scan_points.size());
    result.other_poses.push_back({T, fitness});
    if (fitness > result.runner_up_fitness) {
      result.runner_up_fitness = fitness;
      result.runner_up_T_reference_to_scan = geometry::orthonormalized(T);
      result.runner_up_rotation_deg = geometry::rotation_difference_deg(T, result.T_reference_to_scan);
      result.runner_up_translation_mm = geometry::translation_difference_mm(T, result.T_reference_to_scan);
    }
  }
  result.fitness = double(best_score.inliers) / double(scan_points.size());
  result.inlier_rmse_mm = best_score.inliers ? std::sqrt(best_score.sum_sq / double(best_score.inliers)) : 0.0;
  return result;
}

}  // namespace deflash::registration
