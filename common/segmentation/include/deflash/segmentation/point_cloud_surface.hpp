#pragma once
// The reference model as a point cloud surface, and signed distances of many points to any surface.
//
// Frames: a PointCloudSurface lives in the reference frame; queries must be given in that frame
// (p_reference = inverse_rigid(T_reference_to_scan) * p_scan). Units: mm.
#include <cstddef>
#include <memory>
#include <vector>

#include "deflash/core/point_cloud.hpp"
#include "deflash/geometry/kd_tree.hpp"
#include "deflash/geometry/surface.hpp"

namespace deflash::segmentation {

// Where the normal of the local plane comes from.
enum class NormalEstimate {
  // The least-squares plane through the plane_neighbours (k = 6) nearest reference points: normal and
  // position from the same small neighbourhood. Follows curvature closely (the right choice on fillets
  // and small features); on flat areas of a noise-free (CAD-sampled) reference it is exact.
  PlaneFit,
  // The plane passes through the centroid of the plane_neighbours (k = 6) nearest points, but its normal
  // is the PCA normal of the normal_neighbours (k = 20) nearest: a steadier direction when the reference
  // itself is noisy (a scanned master part), at the price of smoothing the normal over a wider patch —
  // on tight fillets (radius comparable to the k = 20 patch) the tilt shows as height error.
  Pca,
};

struct PointCloudSurfaceOptions {
  std::size_t plane_neighbours = 6;    // k of the local plane (>= 3)
  NormalEstimate normal = NormalEstimate::PlaneFit;
  std::size_t normal_neighbours = 20;  // k of the PCA normal (NormalEstimate::Pca only; >= plane_neighbours)
  // Neighbours whose given normal is more than this from the nearest neighbour's lie on another face of
  // a sharp edge and are left out of the plane (180: never).
  double face_angle_deg = 30;
};

// The local-plane surface of a reference point cloud.
//
// closest(q): the k nearest reference points (KD-tree) -> least-squares plane (geometry::fit_plane) ->
// normal turned to agree with those points' given outward normals -> foot point q - d n, outward normal
// n, signed distance d = n . (q - centroid), outward positive.
//
// Why a plane and not the nearest reference point: a point lying exactly on the surface is, seen from
// the nearest sample, up to about spacing / sqrt(2) away (0.2 mm at 0.3 mm reference spacing) — the
// raw nearest-point distance reads the reference's point spacing as flash. On a flat area the k samples
// lie in the surface plane, so their least-squares plane *is* the surface, wherever the query falls
// between the samples: the distance is unbiased (and with a noisy reference the noise averages over k).
// On a fillet of radius rho the samples' centroid lies inside the arc by about mean(r_i^2) / (2 rho)
// (r_i: the samples' distances from the foot point), so convex fillets read a little high: ~0.01 mm at
// 0.3 mm spacing and rho = 2 mm, negligible for rho >= 10 mm. At a sharp edge (no fillet) the samples
// straddle both faces and their plane would be a chamfer across the edge, reading points on the edge
// ~spacing / 3 high (false flash along every sharp edge); so neighbours whose given normal disagrees with
// the nearest one's by more than face_angle_deg are left out and the nearest face's plane is used. A
// point beyond a sharp convex edge then gets its distance to that face's plane, a lower bound of the
// true distance to the edge (a mesh reference gives exact distances there).
class PointCloudSurface final : public geometry::Surface {
 public:
  // outward_normals: one unit normal per point, pointing out of the material. Throws Error for an empty
  // cloud, fewer points than the neighbourhoods need, mismatched sizes, non-finite or zero normals, or
  // invalid options.
  PointCloudSurface(std::vector<Point3f> points, std::vector<Point3f> outward_normals,
                    const PointCloudSurfaceOptions& options = {});
  // The same over a KD-tree already built on the points (the one their normals were estimated with).
  PointCloudSurface(geometry::KdTree tree, std::vector<Point3f> outward_normals,
                    const PointCloudSurfaceOptions& options = {});
  ~PointCloudSurface() override;
  PointCloudSurface(PointCloudSurface&&) noexcept;
  PointCloudSurface& operator=(PointCloudSurface&&) noexcept;

  geometry::SurfacePoint closest(const Point3f& query) const override;

  // Signed distances (mm, outward positive) of many points at once, equal to closest(q).signed_distance_mm
  // for each (up to ties between equidistant reference points). Fast path: queries are visited in
  // spatial (Morton) order; near the surface their k nearest come from a uniform grid of reference
  // points (the 3x3x3 block of cells around the query, gathered once for consecutive queries in the same
  // cell, used only where provably exact); farther queries (flash, specks) use the KD-tree. Parallel;
  // the result does not depend on the number of threads.
  std::vector<float> signed_distances(const std::vector<Point3f>& points_in_reference_frame) const;

  std::size_t size() const;
  const std::vector<Point3f>& points() const;
  const std::vector<Point3f>& normals() const;
  const PointCloudSurfaceOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Signed distances (mm, outward positive) of points given in the surface's frame, in input order.
// Uses PointCloudSurface's fast batch path when `surface` is one; otherwise calls surface.closest() for
// each point, in spatial order (cache locality for any spatial index), in parallel and deterministically.
std::vector<float> signed_distances(const geometry::Surface& surface, const std::vector<Point3f>& points_in_surface_frame);

}  // namespace deflash::segmentation
