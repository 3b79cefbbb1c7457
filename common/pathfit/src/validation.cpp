#include "deflash/pathfit/validation.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>

#include "deflash/core/error.hpp"
#include "deflash/core/format.hpp"
#include "deflash/geometry/parallel.hpp"

namespace deflash::pathfit {
namespace {

// Index of the contour point whose arc length is nearest to s (arc lengths increasing, s in [0, length)).
std::size_t nearest_by_arc(const std::vector<double>& arc, double length, double s) {
  const auto it = std::lower_bound(arc.begin(), arc.end(), s);
  std::size_t hi = static_cast<std::size_t>(it - arc.begin());
  if (hi == 0) return 0;
  const std::size_t lo = hi - 1;
  const double next = hi < arc.size() ? arc[hi] : length;
  if (next - s < s - arc[lo]) return hi % arc.size();
  return lo;
}

}  // namespace

FitSplit split_fitting_verification(const LiftedContour& c, const SplitOptions& o) {
  const std::size_t m = c.points_scan.size();
  require(m >= 8 && c.arc_length_mm.size() == m && c.length_mm > 0,
          "split_fitting_verification: the lifted contour has " + std::to_string(m) + " points, need at least 8");
  std::size_t count = 0;
  if (o.mode == SplitOptions::Mode::count) {
    require(o.count >= 4, "split_fitting_verification: count = " + std::to_string(o.count) + " must be >= 4");
    count = o.count;
  } else {
    require(o.spacing_mm >= 0 && std::isfinite(o.spacing_mm),
            "split_fitting_verification: spacing_mm = " + format_number(o.spacing_mm) + " mm must be >= 0 (0 = auto)");
    // Auto: about 150 points around the part, but never closer than 1 mm nor farther than 5 mm apart.
    const double spacing = o.spacing_mm > 0 ? o.spacing_mm : std::clamp(c.length_mm / 150.0, 1.0, 5.0);
    count = std::max<std::size_t>(4, static_cast<std::size_t>(std::llround(c.length_mm / spacing)));
  }
  {
    std::ostringstream s;
    s << "split_fitting_verification: " << count << " fitting points on a contour of " << m << " points ("
      << c.length_mm << " mm) leave no verification point between them; need at least 2 contour points per "
      << "fitting point (larger spacing_mm / smaller count, or a finer contour sample_spacing_mm)";
    require(2 * count <= m, s.str());
  }

  FitSplit out;
  out.fitting_indices.reserve(count);
  for (std::size_t k = 0; k < count; ++k) {
    const double s = c.length_mm * static_cast<double>(k) / static_cast<double>(count);
    std::size_t index = nearest_by_arc(c.arc_length_mm, c.length_mm, s);
    if (!out.fitting_indices.empty() && index <= out.fitting_indices.back()) index = out.fitting_indices.back() + 1;
    out.fitting_indices.push_back(index);
  }
  require(out.fitting_indices.back() < m,
          "split_fitting_verification: fitting points wrap around the contour");
  // Verification: the contour point nearest to the middle of each gap (the worst place for an interpolant).
  std::vector<std::size_t> gaps(count);
  for (std::size_t k = 0; k < count; ++k) gaps[k] = k;
  if (o.max_verification > 0 && o.max_verification < count) {
    for (std::size_t k = 0; k < o.max_verification; ++k) gaps[k] = k * count / o.max_verification;
    gaps.resize(o.max_verification);
  }
  for (const std::size_t k : gaps) {
    const std::size_t a = out.fitting_indices[k];
    const std::size_t b = k + 1 < count ? out.fitting_indices[k + 1] : out.fitting_indices[0] + m;
    if (b - a < 2) continue;  // adjacent: no contour point between them
    const double sa = c.arc_length_mm[a];
    const double sb = b < m ? c.arc_length_mm[b] : c.length_mm + c.arc_length_mm[b - m];
    double mid = 0.5 * (sa + sb);
    if (mid >= c.length_mm) mid -= c.length_mm;
    std::size_t index = nearest_by_arc(c.arc_length_mm, c.length_mm, mid);
    // Keep it strictly inside the gap.
    const std::size_t unwrapped = index < a ? index + m : index;
    if (unwrapped <= a) index = (a + 1) % m;
    if (unwrapped >= b) index = (b - 1) % m;
    out.verification_indices.push_back(index);
  }
  require(!out.verification_indices.empty(), "split_fitting_verification: no verification points");
  for (const auto i : out.fitting_indices) out.fitting_points.push_back(c.points_scan[i]);
  for (const auto i : out.verification_indices) out.verification_points.push_back(c.points_scan[i]);
  out.spacing_mm = c.length_mm / static_cast<double>(count);
  return out;
}

Validation validate_path(const Nurbs& curve, const std::vector<Eigen::Vector3d>& points, const ValidationOptions& o) {
  check(curve);
  require(!points.empty(), "validate_path: no verification points");
  require(o.samples_per_span >= 1, "validate_path: samples_per_span = " + std::to_string(o.samples_per_span) + " must be >= 1");
  require(o.max_iterations >= 1, "validate_path: max_iterations = " + std::to_string(o.max_iterations) + " must be >= 1");
  std::vector<double> sample_t;
  const std::vector<Eigen::Vector3d> samples = sample(curve, o.samples_per_span, &sample_t);
  const std::size_t ns = samples.size();
  const double period = curve.domain_end - curve.domain_begin;

  Validation v;
  const std::size_t np = points.size();
  v.errors_mm.resize(np);
  v.parameters.resize(np);
  v.closest_points.resize(np);
  std::vector<int> iterations(np, 0);
  std::vector<std::uint8_t> converged(np, 0);
  geometry::parallel_for(np, [&](std::size_t b, std::size_t e) {
    for (std::size_t j = b; j < e; ++j) {
      const Eigen::Vector3d& P = points[j];
      require(P.allFinite(), "validate_path: verification point " + std::to_string(j) + " is not finite");
      // Start candidates: the (up to) three best local minima of the sampled distance. One start is not
      // enough where distant parts of the curve come close (an open curve whose ends meet, a narrow neck).
      std::vector<double> d2(ns);
      for (std::size_t i = 0; i < ns; ++i) d2[i] = (samples[i] - P).squaredNorm();
      std::vector<std::size_t> starts;
      for (std::size_t i = 0; i < ns; ++i) {
        const bool has_prev = curve.closed || i > 0, has_next = curve.closed || i + 1 < ns;
        const std::size_t prev = i > 0 ? i - 1 : ns - 1, next = i + 1 < ns ? i + 1 : 0;
        if ((!has_prev || d2[i] <= d2[prev]) && (!has_next || d2[i] < d2[next])) starts.push_back(i);
      }
      if (starts.empty()) starts.push_back(static_cast<std::size_t>(std::min_element(d2.begin(), d2.end()) - d2.begin()));
      std::sort(starts.begin(), starts.end(), [&](std::size_t x, std::size_t y) { return d2[x] < d2[y] || (d2[x] == d2[y] && x < y); });
      if (starts.size() > 3) starts.resize(3);

      double best_t = sample_t[starts[0]], best_dist = std::sqrt(d2[starts[0]]);
      int best_it = 0;
      bool best_done = false;
      for (const std::size_t s0 : starts) {
        // Bracket: the neighbouring samples (unwrapped across the seam for closed curves).
        double lo, hi;
        if (curve.closed) {
          lo = s0 > 0 ? sample_t[s0 - 1] : sample_t[ns - 1] - period;
          hi = s0 + 1 < ns ? sample_t[s0 + 1] : sample_t[0] + period;
        } else {
          lo = s0 > 0 ? sample_t[s0 - 1] : curve.domain_begin;
          hi = s0 + 1 < ns ? sample_t[s0 + 1] : curve.domain_end;
        }
        double t = sample_t[s0];
        bool done = false;
        int it = 0;
        for (; it < o.max_iterations && !done; ++it) {
          const auto d = curve.derivatives(t, 2);
          const Eigen::Vector3d r = d[0] - P;
          const double dist = r.norm();
          const double speed = d[1].norm();
          const double g = d[1].dot(r);
          if (dist <= o.tolerance_mm || std::abs(g) <= o.cosine_tolerance * speed * dist) {
            done = true;
            break;
          }
          // Keep the minimum bracketed: g < 0 means the closest point lies at larger t.
          if (g < 0)
            lo = t;
          else
            hi = t;
          const double gp = d[2].dot(r) + speed * speed;
          double t_new = gp > 0 ? t - g / gp : 0.5 * (lo + hi);
          if (!(t_new > lo && t_new < hi)) t_new = 0.5 * (lo + hi);
          if (std::abs(t_new - t) * speed <= o.tolerance_mm) done = true;
          t = t_new;
        }
        const double dist = (curve.evaluate(t) - P).norm();
        if (dist < best_dist || (s0 == starts[0] && dist <= best_dist)) {
          best_dist = dist;
          best_t = t;
          best_it = it;
          best_done = done;
        }
      }
      const double t = best_t;
      const double dist = best_dist;
      const bool done = best_done;
      const int it = best_it;
      v.parameters[j] = curve.normalized_parameter(t);
      v.closest_points[j] = curve.evaluate(v.parameters[j]);
      v.errors_mm[j] = dist;
      iterations[j] = it;
      converged[j] = done ? 1 : 0;
    }
  }, 64);
  double sum = 0, sum2 = 0;
  for (std::size_t j = 0; j < np; ++j) {
    sum += v.errors_mm[j];
    sum2 += v.errors_mm[j] * v.errors_mm[j];
    if (v.errors_mm[j] > v.e_max_mm) {
      v.e_max_mm = v.errors_mm[j];
      v.worst_index = j;
    }
    v.unconverged += converged[j] ? 0 : 1;
    v.max_iterations_used = std::max(v.max_iterations_used, iterations[j]);
  }
  v.e_avg_mm = sum / static_cast<double>(np);
  v.e_rms_mm = std::sqrt(sum2 / static_cast<double>(np));
  return v;
}

}  // namespace deflash::pathfit
