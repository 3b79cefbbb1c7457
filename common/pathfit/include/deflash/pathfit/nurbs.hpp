#pragma once
// Non-uniform rational B-spline curves in 3D (mm) and cubic interpolation through points
// (The NURBS Book, Piegl & Tiller: A2.1 span search, A2.3 basis derivatives, A4.2 rational derivatives,
// section 9.2.1 global interpolation with chord-length parameters and knots by averaging).
//
// Representation (what report.json carries, and what any standard B-spline evaluator understands):
//   C(t) = sum_i w_i N_{i,p}(t) P_i / sum_i w_i N_{i,p}(t),   t in [domain_begin, domain_end]
// with control_points.size() = n + 1, knots.size() = n + p + 2, domain = [knots[p], knots[n + 1]].
//   open curves:   clamped knots (p + 1 equal knots at either end), C(domain_begin) = first control point.
//   closed curves: periodic, unclamped knots; the first p control points are repeated at the end (wrapped),
//                  so the curve is C^(p-1) across the seam and the plain formula above evaluates it on the
//                  domain. evaluate() additionally wraps any t into the domain (one period = domain length).
#include <cstddef>
#include <vector>

#include <Eigen/Core>

namespace deflash::pathfit {

struct Nurbs {
  int degree = 3;
  std::vector<double> knots;                     // non-decreasing
  std::vector<Eigen::Vector3d> control_points;   // mm
  std::vector<double> weights;                   // > 0, one per control point (all 1 for interpolants)
  bool closed = false;
  double domain_begin = 0;                       // = knots[degree]
  double domain_end = 1;                         // = knots[control_points.size()]

  // Point at t (mm). Open: t clamped to the domain; closed: t wrapped into it.
  Eigen::Vector3d evaluate(double t) const;
  // C(t), C'(t), ..., C^(order)(t) (derivatives with respect to t). At an interior knot the right limit;
  // at domain_end the left one.
  std::vector<Eigen::Vector3d> derivatives(double t, int order) const;
  // Open: t clamped into [domain_begin, domain_end]; closed: wrapped into [domain_begin, domain_end).
  double normalized_parameter(double t) const;
  // Index i of the knot interval [knots[i], knots[i + 1]) holding t (A2.1); t must be in the domain.
  std::size_t find_span(double t) const;
};

// Throws Error naming the broken invariant (sizes, ordering, weights, domain, degree 1..9).
// evaluate() and derivatives() assume a valid curve; interpolate_cubic() output always is.
void check(const Nurbs& curve);

// Cubic B-spline (weights 1) through `points`, in order:
//   open:   clamped, chord-length parameters in [0, 1], knots by averaging (NURBS Book eq. 9.8), n + 1
//           control points for n + 1 points, banded solve.
//   closed: periodic, C2 everywhere including the seam; chord-length parameters over the closed loop
//           (including the chord from the last point back to the first) in [0, 1), knots at the parameters
//           (odd degree), cyclic tridiagonal system (Sherman-Morrison). Pass each point once; a last point
//           equal to the first is dropped.
// parameters_out (optional) receives the parameter of each (kept) point: C(parameters[k]) = points[k].
// Throws Error for fewer than 4 (distinct) points or consecutive coincident points.
Nurbs interpolate_cubic(const std::vector<Eigen::Vector3d>& points, bool closed,
                        std::vector<double>* parameters_out = nullptr);

// Dense samples of the curve (mm): `per_span` equally spaced parameters in every non-empty knot interval of
// the domain (the end point added for open curves). parameters_out (optional) receives their parameters.
std::vector<Eigen::Vector3d> sample(const Nurbs& curve, int per_span, std::vector<double>* parameters_out = nullptr);

// Least-squares B-spline approximation of points in order (NURBS Book 9.4.1): the end points are interpolated,
// chord-length parameters in [0, 1], clamped knots placed by eq. 9.68/9.69 so every knot span holds data.
// control_count in [degree + 1, points.size()]; at points.size() the result interpolates, with the knots of
// eq. 9.8 (averaged parameters), as 9.69 would put knots onto parameters there. Weights all 1.
// parameters_out (optional): parameter of each point.
// Throws Error for too few points, consecutive coincident points, or an invalid count/degree.
Nurbs approximate(const std::vector<Eigen::Vector3d>& points, std::size_t control_count, int degree = 3,
                  std::vector<double>* parameters_out = nullptr);

}  // namespace deflash::pathfit
