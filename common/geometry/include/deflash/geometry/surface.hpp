#pragma once
// A reference surface that can answer "where is the surface nearest to this point, and which side is
// the point on": the one thing segmentation (flash heights) and path fitting (snapping the contour onto
// the body) need, whether the reference is a point cloud (local plane fits) or a triangle mesh (exact
// point-to-triangle distance).
#include <Eigen/Core>

#include "deflash/core/point_cloud.hpp"

namespace deflash::geometry {

struct SurfacePoint {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();   // on the surface, mm, surface frame
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ(); // unit, outward
  double signed_distance_mm = 0;                     // from the surface to the query, outward positive
};

class Surface {
 public:
  virtual ~Surface() = default;
  // The query is in the surface's own frame. Must be safe to call from many threads at once.
  virtual SurfacePoint closest(const Point3f& query) const = 0;
};

}  // namespace deflash::geometry
