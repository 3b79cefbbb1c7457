#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>

#include "deflash/core/error.hpp"
#include "deflash/geometry/geometry.hpp"
#include "deflash/geometry/parallel.hpp"
#include "deflash/registration/registration.hpp"
#include "internal.hpp"

namespace deflash::registration {
namespace {

using geometry::to_eigen;
using Vec3 = Eigen::Vector3d;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;

constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();

double kernel_weight(RobustKernel kernel, double r, double scale) {
  const double a = std::abs(r);
  switch (kernel) {
    case RobustKernel::None:
      return 1.0;
    case RobustKernel::Huber:
      return a <= scale ? 1.0 : scale / a;
    case RobustKernel::Tukey: {
      if (a >= scale) return 0.0;
      const double u = 1.0 - (a / scale) * (a / scale);
      return u * u;
    }
  }
  return 1.0;
}

// Normal equations of one iteration, centred on `centre` so rotation and translation stay decoupled
// however far the part is from the origin.
struct Accumulator {
  Mat6 H = Mat6::Zero();  // point-to-plane: J^T W J
  Vec6 g = Vec6::Zero();  // point-to-plane: J^T W r
  // point-to-point: weighted moments of (source, target) pairs about the centre
  double w = 0;
  Vec3 sa = Vec3::Zero(), sb = Vec3::Zero();
  Eigen::Matrix3d sab = Eigen::Matrix3d::Zero();
  std::size_t matched = 0;
  double sum_sq = 0;  // unweighted residuals of the matched pairs
};

void add(Accumulator& total, const Accumulator& part) {
  total.H += part.H;
  total.g += part.g;
  total.w += part.w;
  total.sa += part.sa;
  total.sb += part.sb;
  total.sab += part.sab;
  total.matched += part.matched;
  total.sum_sq += part.sum_sq;
}

}  // namespace

namespace detail {

IcpResult icp(const std::vector<Point3f>& source, const geometry::KdTree& target_tree,
              const std::vector<Point3f>& target_normals, const Transform& T_source_to_target_initial,
              const IcpOptions& options, bool evaluate_final_pose) {
  validate_icp(options);
  require(!source.empty(), "ICP: the source cloud is empty");
  const bool point_to_plane = options.method == IcpMethod::PointToPlane;
  const bool have_normals = !target_normals.empty();
  require(!have_normals || target_normals.size() == target_tree.size(),
          "ICP: " + std::to_string(target_normals.size()) + " target normals for " +
              std::to_string(target_tree.size()) + " target points (one each needed)");
  require(!point_to_plane || have_normals, "ICP: point-to-plane needs the target normals");
  require(T_source_to_target_initial.allFinite(), "ICP: the initial transform is not finite");
  const std::vector<Point3f>& target = target_tree.points();
  const std::size_t n = source.size();
  const double max_d2 = options.max_correspondence_distance_mm * options.max_correspondence_distance_mm;
  const double scale_floor = 0.01 * options.max_correspondence_distance_mm;

  Vec3 source_centroid = Vec3::Zero();
  for (const auto& p : source) source_centroid += to_eigen(p);
  source_centroid /= double(n);
  double source_radius = 0;  // how far a rotation step moves the farthest source point
  for (const auto& p : source) source_radius = std::max(source_radius, (to_eigen(p) - source_centroid).norm());

  std::vector<std::uint32_t> partner(n, kNone);
  std::vector<double> residual(n, 0.0);  // what the method minimises: along the normal, or the distance
  std::vector<double> plane_residual(n, 0.0);  // along the target normal where there is one (reported)
  std::vector<Vec3> moved(n);

  // Pairs every source point (moved by T) with its nearest target point within reach; the residual is
  // along the target normal when there is one.
  auto correspond = [&](const Transform& T) {
    const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
    const Vec3 t = T.topRightCorner<3, 1>();
    geometry::parallel_for(
        n,
        [&](std::size_t begin, std::size_t end) {
          for (std::size_t i = begin; i < end; ++i) {
            const Vec3 p = R * to_eigen(source[i]) + t;
            moved[i] = p;
            const geometry::Neighbour nn = target_tree.nearest(geometry::to_point(p));
            if (double(nn.squared_distance_mm2) > max_d2) {
              partner[i] = kNone;
              continue;
            }
            partner[i] = nn.index;
            const Vec3 d = p - to_eigen(target[nn.index]);
            plane_residual[i] = have_normals ? to_eigen(target_normals[nn.index]).dot(d) : d.norm();
            residual[i] = point_to_plane ? plane_residual[i] : d.norm();
          }
        },
        1024);
  };

  Transform T = T_source_to_target_initial;
  IcpResult result;
  double previous_rmse = std::numeric_limits<double>::infinity();
  std::vector<double> magnitudes;
  double annealing_scale = options.initial_kernel_scale_mm > 0
                               ? std::min(options.initial_kernel_scale_mm, options.max_correspondence_distance_mm)
                               : options.max_correspondence_distance_mm;
  double last_scale = 0;
  double last_rmse = 0;
  std::size_t last_matched = 0;
  for (int iteration = 1; iteration <= options.max_iterations; ++iteration) {
    correspond(T);
    // Adaptive scale, annealed: it starts at the correspondence distance and halves every iteration until
    // the residuals' own spread (MAD) takes over. Starting small would ignore exactly the residuals that
    // still carry the misalignment (e.g. the side walls, while the large top face is already aligned).
    double scale = options.kernel_scale_mm;
    bool annealed = true;
    if (options.kernel != RobustKernel::None && scale <= 0) {
      magnitudes.clear();
      for (std::size_t i = 0; i < n; ++i)
        if (partner[i] != kNone) magnitudes.push_back(std::abs(residual[i]));
      if (magnitudes.empty()) break;
      const auto middle = magnitudes.begin() + static_cast<std::ptrdiff_t>(magnitudes.size() / 2);
      std::nth_element(magnitudes.begin(), middle, magnitudes.end());
      const double sigma = 1.4826 * *middle;  // MAD about zero: residuals of a good fit centre on 0
      const double data_scale = std::max(scale_floor, (options.kernel == RobustKernel::Tukey ? 4.685 : 1.345) * sigma);
      scale = std::max(data_scale, annealing_scale);
      annealed = annealing_scale <= data_scale;
      annealing_scale *= 0.5;
    }
    const Vec3 centre = T.topLeftCorner<3, 3>() * source_centroid + T.topRightCorner<3, 1>();
    const Accumulator acc = geometry::parallel_reduce<Accumulator>(
        n, Accumulator{},
        [&](std::size_t begin, std::size_t end) {
          Accumulator a;
          for (std::size_t i = begin; i < end; ++i) {
            if (partner[i] == kNone) continue;
            const double r = residual[i];
            ++a.matched;
            a.sum_sq += plane_residual[i] * plane_residual[i];
            const double w = kernel_weight(options.kernel, r, scale);
            if (w <= 0) continue;
            const Vec3 p = moved[i] - centre;
            if (point_to_plane) {
              const Vec3 normal = to_eigen(target_normals[partner[i]]);
              Vec6 J;
              J.head<3>() = p.cross(normal);
              J.tail<3>() = normal;
              a.H.noalias() += w * J * J.transpose();
              a.g.noalias() += (w * r) * J;
            } else {
              const Vec3 q = to_eigen(target[partner[i]]) - centre;
              a.w += w;
              a.sa += w * p;
              a.sb += w * q;
              a.sab.noalias() += w * p * q.transpose();
            }
          }
          return a;
        },
        add, 2048);
    if (acc.matched < 6) break;  // lost: nothing left within reach
    const double rmse = std::sqrt(acc.sum_sq / double(acc.matched));
    last_scale = options.kernel == RobustKernel::None ? 0.0 : scale;
    last_rmse = rmse;
    last_matched = acc.matched;
    Eigen::Matrix3d dR = Eigen::Matrix3d::Identity();
    Vec3 dt = Vec3::Zero();  // about the centre: p' = centre + dR (p - centre) + dt
    if (point_to_plane) {
      Eigen::LDLT<Mat6> solver(acc.H);
      if (solver.info() != Eigen::Success) break;
      const Vec6 x = solver.solve(-acc.g);
      if (!x.allFinite()) break;
      const Vec3 omega = x.head<3>();
      const double angle = omega.norm();
      if (angle > 0) dR = Eigen::AngleAxisd(angle, omega / angle).toRotationMatrix();
      dt = x.tail<3>();
    } else {
      if (acc.w <= 0) break;
      const Vec3 ma = acc.sa / acc.w, mb = acc.sb / acc.w;
      const Eigen::Matrix3d H = acc.sab - acc.w * ma * mb.transpose();
      Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
      Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
      if ((svd.matrixV() * svd.matrixU().transpose()).determinant() < 0) D(2, 2) = -1;
      dR = svd.matrixV() * D * svd.matrixU().transpose();
      dt = mb - dR * ma;
    }
    Transform step = Transform::Identity();
    step.topLeftCorner<3, 3>() = dR;
    step.topRightCorner<3, 1>() = centre + dt - dR * centre;
    T = geometry::orthonormalized(step * T);
    result.iterations = iteration;
    const double step_angle = std::abs(Eigen::AngleAxisd(dR).angle());
    const bool vanishing_step = step_angle * source_radius + dt.norm() < options.min_step_mm;
    const bool settled = annealed && std::isfinite(previous_rmse) &&
                         std::abs(previous_rmse - rmse) <= options.relative_rmse_change * previous_rmse;
    if ((annealed && vanishing_step) || settled) {
      result.converged = true;
      break;
    }
    previous_rmse = rmse;
  }
  result.T_source_to_target = T;
  result.kernel_scale_mm = last_scale;
  if (!evaluate_final_pose) {  // the figures of the last iteration (one step before T): for inner levels
    result.fitness = double(last_matched) / double(n);
    result.inlier_rmse_mm = last_rmse;
    return result;
  }
  // Quality at the final pose, every pair within reach counted unweighted.
  correspond(T);
  std::size_t matched = 0;
  double sum_sq = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (partner[i] != kNone) {
      ++matched;
      sum_sq += plane_residual[i] * plane_residual[i];
    }
  result.fitness = double(matched) / double(n);
  result.inlier_rmse_mm = matched ? std::sqrt(sum_sq / double(matched)) : 0.0;
  return result;
}

}  // namespace detail

IcpResult icp(const std::vector<Point3f>& source, const geometry::KdTree& target_tree,
              const std::vector<Point3f>& target_normals, const Transform& T_source_to_target_initial,
              const IcpOptions& options) {
  return detail::icp(source, target_tree, target_normals, T_source_to_target_initial, options, true);
}

}  // namespace deflash::registration
