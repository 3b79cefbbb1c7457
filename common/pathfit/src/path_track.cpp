#include "deflash/pathfit/path_track.hpp"

#include <algorithm>
#include <cmath>

#include "deflash/core/error.hpp"
#include "deflash/geometry/geometry.hpp"
#include "deflash/geometry/kd_tree.hpp"

namespace deflash::pathfit {

struct PathTrack::Impl {
  bool closed = false;
  std::vector<Eigen::Vector3d> points;  // polyline; closed: the first point is not repeated
  std::vector<double> s;                // arc length at each point
  std::vector<double> t;                // curve parameter at each point
  double length = 0;
  double domain_end = 1;
  std::unique_ptr<geometry::KdTree> tree;

  // Nearest point on segment [i, i + 1] (wrapping for a closed path).
  TrackPoint on_segment(std::size_t i, const Eigen::Vector3d& p) const {
    const std::size_t j = i + 1 < points.size() ? i + 1 : 0;
    const Eigen::Vector3d a = points[i], b = points[j];
    const double s_b = j == 0 ? length : s[j];
    const Eigen::Vector3d ab = b - a;
    const double len2 = ab.squaredNorm();
    const double u = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
    TrackPoint out;
    out.point = a + u * ab;
    out.distance_mm = (p - out.point).norm();
    out.s_mm = s[i] + u * (s_b - s[i]);
    if (closed && out.s_mm >= length) out.s_mm -= length;
    return out;
  }
};

PathTrack::PathTrack(const Nurbs& curve, double spacing_mm) : impl_(std::make_unique<Impl>()) {
  check(curve);
  require(std::isfinite(spacing_mm) && spacing_mm > 0, "path track: spacing must be > 0 mm");
  Impl& m = *impl_;
  m.closed = curve.closed;
  m.domain_end = curve.domain_end;
  // A coarse pass for the length, then a uniform parameter step fine enough for the spacing (chord lengths
  // vary with the parameterization; a factor of 4 over the coarse estimate keeps every chord under it).
  std::vector<double> coarse_t;
  const std::vector<Eigen::Vector3d> coarse = sample(curve, 16, &coarse_t);
  double coarse_length = 0;
  for (std::size_t i = 1; i < coarse.size(); ++i) coarse_length += (coarse[i] - coarse[i - 1]).norm();
  const double domain = curve.domain_end - curve.domain_begin;
  const std::size_t n = std::max<std::size_t>(16, std::size_t(std::ceil(4 * coarse_length / spacing_mm)));
  const std::size_t count = m.closed ? n : n + 1;
  m.points.reserve(count);
  for (std::size_t i = 0; i < count; ++i) {
    const double t = curve.domain_begin + domain * double(i) / double(n);
    m.t.push_back(t);
    m.points.push_back(curve.evaluate(std::min(t, curve.domain_end)));
  }
  m.s.assign(count, 0.0);
  for (std::size_t i = 1; i < count; ++i) m.s[i] = m.s[i - 1] + (m.points[i] - m.points[i - 1]).norm();
  m.length = m.s.back() + (m.closed ? (m.points.front() - m.points.back()).norm() : 0.0);
  require(m.length > 0, "path track: the path has zero length");
  std::vector<Point3f> cloud;
  cloud.reserve(count);
  for (const auto& p : m.points) cloud.push_back(geometry::to_point(p));
  m.tree = std::make_unique<geometry::KdTree>(std::move(cloud));
}

PathTrack::~PathTrack() = default;
PathTrack::PathTrack(PathTrack&&) noexcept = default;
PathTrack& PathTrack::operator=(PathTrack&&) noexcept = default;

double PathTrack::length_mm() const { return impl_->length; }
bool PathTrack::closed() const { return impl_->closed; }

TrackPoint PathTrack::locate(const Eigen::Vector3d& p) const {
  const Impl& m = *impl_;
  const std::size_t i = m.tree->nearest(geometry::to_point(p)).index;
  const std::size_t count = m.points.size();
  // The nearest sample's two segments hold the nearest point of the polyline (for samples this dense).
  TrackPoint best = m.closed || i + 1 < count ? m.on_segment(i, p) : m.on_segment(i - 1, p);
  if (m.closed || (i > 0 && i + 1 < count)) {
    const TrackPoint before = m.on_segment(i > 0 ? i - 1 : count - 1, p);
    if (before.distance_mm < best.distance_mm) best = before;
  }
  return best;
}

double PathTrack::parameter_at(double s_mm) const {
  const Impl& m = *impl_;
  if (m.closed) {
    s_mm = std::fmod(s_mm, m.length);
    if (s_mm < 0) s_mm += m.length;
  } else {
    s_mm = std::clamp(s_mm, 0.0, m.length);
  }
  const auto it = std::upper_bound(m.s.begin(), m.s.end(), s_mm);
  const std::size_t i = std::size_t(std::max<std::ptrdiff_t>(0, (it - m.s.begin()) - 1));
  const bool last = i + 1 >= m.s.size();
  if (last && !m.closed) return m.t.back();
  const double s1 = last ? m.length : m.s[i + 1];
  const double t1 = last ? m.domain_end : m.t[i + 1];
  const double u = s1 > m.s[i] ? (s_mm - m.s[i]) / (s1 - m.s[i]) : 0.0;
  return m.t[i] + u * (t1 - m.t[i]);
}

Eigen::Vector3d PathTrack::at(double s_mm) const {
  const Impl& m = *impl_;
  double s = s_mm;
  if (m.closed) {
    s = std::fmod(s, m.length);
    if (s < 0) s += m.length;
  } else {
    s = std::clamp(s, 0.0, m.length);
  }
  const auto it = std::upper_bound(m.s.begin(), m.s.end(), s);
  const std::size_t i = std::size_t(std::max<std::ptrdiff_t>(0, (it - m.s.begin()) - 1));
  if (i + 1 >= m.points.size() && !m.closed) return m.points.back();
  const std::size_t j = i + 1 < m.points.size() ? i + 1 : 0;
  const double s1 = j == 0 ? m.length : m.s[j];
  const double u = s1 > m.s[i] ? (s - m.s[i]) / (s1 - m.s[i]) : 0.0;
  return m.points[i] + u * (m.points[j] - m.points[i]);
}

}  // namespace deflash::pathfit
