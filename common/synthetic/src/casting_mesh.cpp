// The reference mesh of a casting: a closed triangle mesh, counter-clockwise from outside, whose vertices lie
// on the exact surfaces and whose chords deviate from them by at most ~0.002 mm.
//
// Swept and revolved surfaces are quad grids over shared rings of vertices; the flat top and bottom faces
// are polygons with holes (the rings of the walls, holes and boss footprints), triangulated by ear clipping
// after bridging each hole into the outer boundary. Sharing the rings makes the mesh watertight.
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "casting_model.hpp"
#include "deflash/core/error.hpp"

namespace deflash::synthetic {

using detail::kPi;

namespace {

// Deviation allowed per direction of a curved quad grid; both together stay within 0.002 mm.
constexpr double kChordErrorMm = 0.001;

int steps_for(double radius, double sweep) {
  const double step = 2 * std::acos(std::max(-1.0, 1 - kChordErrorMm / radius));
  return std::max(1, static_cast<int>(std::ceil(std::abs(sweep) / step)));
}

double cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

class MeshBuilder {
 public:
  std::uint32_t add(const Eigen::Vector3d& p) {
    vertices_.push_back(p);
    return static_cast<std::uint32_t>(vertices_.size() - 1);
  }
  void triangle(std::uint32_t a, std::uint32_t b, std::uint32_t c) { triangles_.push_back({a, b, c}); }
  // Quads between two rings of equal size (closed), ring a -> ring b in the profile direction.
  void band(const std::vector<std::uint32_t>& a, const std::vector<std::uint32_t>& b) {
    const std::size_t n = a.size();
    for (std::size_t j = 0; j < n; ++j) {
      const std::size_t k = (j + 1) % n;
      triangle(a[j], a[k], b[k]);
      triangle(a[j], b[k], b[j]);
    }
  }
  Eigen::Vector2d xy(std::uint32_t v) const { return vertices_[v].head<2>(); }

  // Triangulates a polygon with holes lying in a plane z = const: `outer` counter-clockwise, each hole
  // clockwise (all seen from +Z). Triangles come out counter-clockwise, or reversed when `flip`.
  void polygon_with_holes(std::vector<std::uint32_t> outer, std::vector<std::vector<std::uint32_t>> holes, bool flip);

  TriangleMesh finish() const {
    TriangleMesh mesh;
    mesh.frame_id = "reference";
    mesh.vertices.reserve(vertices_.size());
    for (const Eigen::Vector3d& v : vertices_)
      mesh.vertices.push_back({static_cast<float>(v.x()), static_cast<float>(v.y()), static_cast<float>(v.z())});
    mesh.triangles = triangles_;
    return mesh;
  }

 private:
  bool in_wedge(const std::vector<std::uint32_t>& polygon, std::size_t at, const Eigen::Vector2d& direction) const;
  void ear_clip(const std::vector<std::uint32_t>& polygon, bool flip);

  std::vector<Eigen::Vector3d> vertices_;
  std::vector<TriangleIndices> triangles_;
};

bool MeshBuilder::in_wedge(const std::vector<std::uint32_t>& polygon, std::size_t at,
                           const Eigen::Vector2d& d) const {
  const std::size_t n = polygon.size();
  const Eigen::Vector2d p = xy(polygon[at]);
  const Eigen::Vector2d to_prev = xy(polygon[(at + n - 1) % n]) - p, to_next = xy(polygon[(at + 1) % n]) - p;
  const bool convex = cross2(-to_prev, to_next) > 0;
  if (convex) return cross2(to_next, d) > 0 && cross2(d, to_prev) > 0;
  return cross2(to_next, d) > 0 || cross2(d, to_prev) > 0;
}

void MeshBuilder::polygon_with_holes(std::vector<std::uint32_t> outer, std::vector<std::vector<std::uint32_t>> holes,
                                     bool flip) {
  // Holes by decreasing largest x: each bridge then runs right, to the boundary built so far (Eberly).
  auto max_x_index = [&](const std::vector<std::uint32_t>& ring) {
    std::size_t best = 0;
    for (std::size_t i = 1; i < ring.size(); ++i)
      if (xy(ring[i]).x() > xy(ring[best]).x()) best = i;
    return best;
  };
  std::sort(holes.begin(), holes.end(), [&](const auto& a, const auto& b) {
    return xy(a[max_x_index(a)]).x() > xy(b[max_x_index(b)]).x();
  });
  for (const std::vector<std::uint32_t>& hole : holes) {
    const std::size_t m = max_x_index(hole);
    const Eigen::Vector2d M = xy(hole[m]);
    const std::size_t n = outer.size();
    double best_x = std::numeric_limits<double>::max();
    std::size_t edge = n;
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector2d a = xy(outer[i]), b = xy(outer[(i + 1) % n]);
      if ((a.y() > M.y()) == (b.y() > M.y())) continue;
      if (cross2(b - a, M - a) <= 0) continue;  // the ray leaves the interior through edges with M on the left
      const double x = a.x() + (M.y() - a.y()) * (b.x() - a.x()) / (b.y() - a.y());
      if (x >= M.x() && x < best_x) best_x = x, edge = i;
    }
    require(edge < n, "casting mesh: a hole of the top or bottom face lies outside its boundary");
    const Eigen::Vector2d I(best_x, M.y());
    std::size_t target = xy(outer[edge]).x() > xy(outer[(edge + 1) % n]).x() ? edge : (edge + 1) % n;
    // A boundary vertex inside the triangle (M, I, P) would hide P: take the one seen at the smallest angle.
    const Eigen::Vector2d P = xy(outer[target]);
    double best_angle = std::numeric_limits<double>::max(), best_distance = 0;
    std::size_t candidate = n;
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector2d q = xy(outer[i]);
      if (i == target || q == P) continue;
      const Eigen::Vector2d prev = xy(outer[(i + n - 1) % n]), next = xy(outer[(i + 1) % n]);
      if (cross2(q - prev, next - q) > 0) continue;  // only reflex vertices can hide P
      const double s1 = cross2(I - M, q - M), s2 = cross2(P - I, q - I), s3 = cross2(M - P, q - P);
      const bool inside = (s1 >= 0 && s2 >= 0 && s3 >= 0) || (s1 <= 0 && s2 <= 0 && s3 <= 0);
      if (!inside || q.x() < M.x()) continue;
      const Eigen::Vector2d d = q - M;
      const double angle = std::atan2(std::abs(d.y()), d.x()), distance = d.norm();
      if (angle < best_angle || (angle == best_angle && distance < best_distance))
        best_angle = angle, best_distance = distance, candidate = i;
    }
    if (candidate < n) {
      target = candidate;
      // The same vertex may occur twice (an earlier bridge's end): use the occurrence that sees M.
      for (std::size_t i = 0; i < n; ++i)
        if (outer[i] == outer[candidate] && in_wedge(outer, i, M - xy(outer[i]))) {
          target = i;
          break;
        }
    }
    std::vector<std::uint32_t> merged(outer.begin(), outer.begin() + static_cast<std::ptrdiff_t>(target) + 1);
    for (std::size_t k = 0; k <= hole.size(); ++k) merged.push_back(hole[(m + k) % hole.size()]);
    merged.push_back(outer[target]);
    merged.insert(merged.end(), outer.begin() + static_cast<std::ptrdiff_t>(target) + 1, outer.end());
    outer = std::move(merged);
  }
  ear_clip(outer, flip);
}

void MeshBuilder::ear_clip(const std::vector<std::uint32_t>& polygon, bool flip) {
  const std::size_t n = polygon.size();
  std::vector<std::size_t> prev(n), next(n);
  std::vector<char> removed(n, 0), reflex(n, 0);
  for (std::size_t i = 0; i < n; ++i) prev[i] = (i + n - 1) % n, next[i] = (i + 1) % n;
  auto convex = [&](std::size_t i) {
    return cross2(xy(polygon[i]) - xy(polygon[prev[i]]), xy(polygon[next[i]]) - xy(polygon[i])) > 1e-12;
  };
  std::vector<std::size_t> candidates;  // vertices that were ever reflex: only they can lie inside an ear
  for (std::size_t i = 0; i < n; ++i)
    if (!convex(i)) reflex[i] = 1, candidates.push_back(i);
  auto is_ear = [&](std::size_t i) {
    if (reflex[i]) return false;
    const Eigen::Vector2d a = xy(polygon[prev[i]]), b = xy(polygon[i]), c = xy(polygon[next[i]]);
    for (std::size_t j : candidates) {
      if (removed[j] || !reflex[j] || j == i || j == prev[i] || j == next[i]) continue;
      const Eigen::Vector2d q = xy(polygon[j]);
      if (q == a || q == b || q == c) continue;  // a bridge's duplicate of a corner
      if (cross2(b - a, q - a) >= 0 && cross2(c - b, q - b) >= 0 && cross2(a - c, q - c) >= 0) return false;
    }
    return true;
  };
  auto emit = [&](std::size_t a, std::size_t b, std::size_t c) {
    if (flip)
      triangle(polygon[a], polygon[c], polygon[b]);
    else
      triangle(polygon[a], polygon[b], polygon[c]);
  };
  std::size_t remaining = n, i = 0, stall = 0;
  while (remaining > 3) {
    if (is_ear(i)) {
      emit(prev[i], i, next[i]);
      removed[i] = 1;
      const std::size_t p = prev[i], q = next[i];
      next[p] = q;
      prev[q] = p;
      --remaining;
      if (reflex[p] && convex(p)) reflex[p] = 0;
      if (reflex[q] && convex(q)) reflex[q] = 0;
      i = q;
      stall = 0;
    } else {
      i = next[i];
      require(++stall <= 2 * remaining, "casting mesh: ear clipping of a flat face failed");
    }
  }
  emit(prev[i], i, next[i]);
}

}  // namespace

TriangleMesh casting_mesh(const CastingShape& shape) {
  const CastingSurface::Model model(shape);
  const detail::Outline& outline = model.outline;
  MeshBuilder mesh;

  // Stations along the outline: every segment start, plus chord-error steps on arcs. Offsets inward make
  // convex arcs smaller and concave ones larger (by up to the deepest inset of the profile).
  const double deepest = -model.outer.min.x();
  std::vector<detail::OutlinePoint> stations;
  for (std::size_t i = 0; i < outline.segments().size(); ++i) {
    const OutlineSegment& segment = outline.segments()[i];
    int steps = 1;
    if (segment.kind == OutlineSegment::Kind::Arc) {
      const double radius = segment.sweep_rad > 0 ? segment.radius_mm : segment.radius_mm + deepest;
      steps = steps_for(radius, segment.sweep_rad);
    }
    for (int k = 0; k < steps; ++k) stations.push_back(outline.at_segment(i, outline.segment_length(i) * k / steps));
  }
  // Profile stations: wall foot, parting line, top of the upper wall, then along the fillet (if any).
  std::vector<Eigen::Vector2d> profile = {model.outer.primitives[0].p0, model.outer.primitives[1].p0,
                                          model.outer.primitives[1].p1};
  if (model.outer.primitives.size() > 2) {
    const detail::Primitive& fillet = model.outer.primitives[2];
    const int fillet_steps = steps_for(fillet.r, fillet.dphi);
    for (int k = 1; k <= fillet_steps; ++k) profile.push_back(fillet.point(static_cast<double>(k) / fillet_steps));
  }
  std::vector<std::vector<std::uint32_t>> rings(profile.size());
  for (std::size_t k = 0; k < profile.size(); ++k)
    for (const detail::OutlinePoint& o : stations) {
      const Eigen::Vector2d p = o.point + profile[k].x() * o.normal;
      rings[k].push_back(mesh.add({p.x(), p.y(), profile[k].y()}));
    }
  for (std::size_t k = 0; k + 1 < rings.size(); ++k) mesh.band(rings[k], rings[k + 1]);

  const double h = shape.height_mm;
  auto circle = [&](const Eigen::Vector2d& center, double radius, double z, int count) {
    std::vector<std::uint32_t> ring;
    for (int j = 0; j < count; ++j) {
      const double angle = 2 * kPi * j / count;
      ring.push_back(mesh.add({center.x() + radius * std::cos(angle), center.y() + radius * std::sin(angle), z}));
    }
    return ring;
  };
  auto reversed = [](std::vector<std::uint32_t> ring) {
    std::reverse(ring.begin(), ring.end());
    return ring;
  };
  std::vector<std::vector<std::uint32_t>> top_holes, bottom_holes;
  for (const Hole& hole : shape.holes) {
    const int count = std::max(12, steps_for(hole.radius_mm, 2 * kPi));
    const auto top = circle(hole.center, hole.radius_mm, h, count);
    const auto bottom = circle(hole.center, hole.radius_mm, 0, count);
    mesh.band(top, bottom);
    top_holes.push_back(reversed(top));
    bottom_holes.push_back(reversed(bottom));
  }
  for (const Boss& boss : shape.bosses) {
    const double rb = boss.radius_mm, f = boss.fillet_radius_mm, top_z = h + boss.height_mm;
    const int count = std::max(12, steps_for(rb + f, 2 * kPi));
    std::vector<std::vector<std::uint32_t>> boss_rings;
    boss_rings.push_back(circle(boss.center, rb + f, h, count));
    if (f > 0) {
      const detail::Primitive arc = detail::Primitive::circular({rb + f, h + f}, f, -kPi / 2, -kPi / 2);
      const int arc_steps = steps_for(f, kPi / 2);
      for (int k = 1; k <= arc_steps; ++k) {
        const Eigen::Vector2d rz = arc.point(static_cast<double>(k) / arc_steps);
        boss_rings.push_back(circle(boss.center, rz.x(), rz.y(), count));
      }
    }
    boss_rings.push_back(circle(boss.center, rb, top_z, count));
    for (std::size_t k = 0; k + 1 < boss_rings.size(); ++k) mesh.band(boss_rings[k], boss_rings[k + 1]);
    const std::uint32_t center = mesh.add({boss.center.x(), boss.center.y(), top_z});
    const auto& last = boss_rings.back();
    for (std::size_t j = 0; j < last.size(); ++j) mesh.triangle(last[j], last[(j + 1) % last.size()], center);
    top_holes.push_back(reversed(boss_rings.front()));
  }
  mesh.polygon_with_holes(rings.back(), top_holes, false);
  mesh.polygon_with_holes(rings.front(), bottom_holes, true);
  return mesh.finish();
}

}  // namespace deflash::synthetic
