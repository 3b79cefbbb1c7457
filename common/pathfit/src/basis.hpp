#pragma once
// B-spline basis functions (The NURBS Book A2.1-A2.3), internal to pathfit: curves and surfaces share them.
#include <cstddef>
#include <vector>

namespace deflash::pathfit::detail {

// Index of the knot interval [U[span], U[span + 1]) holding t, for count control points of degree p (A2.1);
// the domain end belongs to the last non-empty interval.
std::size_t knot_span(const std::vector<double>& U, int p, std::size_t count, double t);

// Non-zero basis functions N_{span-p..span,p}(t) and their derivatives up to order nd <= p (A2.3):
// ders[k * (p + 1) + j] = d^k/dt^k N_{span-p+j,p}(t), (nd + 1) x (p + 1) values. p <= 9.
void basis_derivatives(std::size_t span, double t, int p, const std::vector<double>& U, int nd, double* ders);

// Values only (A2.2): N[j] = N_{span-p+j,p}(t), p + 1 values.
void basis_values(std::size_t span, double t, int p, const std::vector<double>& U, double* N);

}  // namespace deflash::pathfit::detail
