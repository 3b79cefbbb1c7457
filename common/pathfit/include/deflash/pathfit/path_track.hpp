#pragma once
// Arc length along a path, and where along it a point lies: what the grinding simulator and the post-grind
// verification share, so that "span [s0, s1)" means the same stretch of the part to both. s is measured
// along the curve from C(domain_begin) in the direction of increasing parameter, mm; a closed path wraps
// at its length.
#include <cstddef>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "deflash/pathfit/nurbs.hpp"

namespace deflash::pathfit {

struct TrackPoint {
  double s_mm = 0;          // arc length of the nearest point of the path
  double distance_mm = 0;   // from the query to that point
  Eigen::Vector3d point = Eigen::Vector3d::Zero();  // the nearest point of the path (same frame as the curve)
};

class PathTrack {
 public:
  // The curve sampled every spacing_mm (at most; chords of the curve, so s is exact to the chord error).
  // Throws Error for an invalid curve or spacing.
  explicit PathTrack(const Nurbs& curve, double spacing_mm = 0.05);
  ~PathTrack();
  PathTrack(PathTrack&&) noexcept;
  PathTrack& operator=(PathTrack&&) noexcept;

  double length_mm() const;
  bool closed() const;
  // Nearest point of the path to p (same frame as the curve). Thread-safe.
  TrackPoint locate(const Eigen::Vector3d& p) const;
  // The point at arc length s (closed: s wrapped; open: clamped) and the curve parameter there.
  Eigen::Vector3d at(double s_mm) const;
  double parameter_at(double s_mm) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace deflash::pathfit
