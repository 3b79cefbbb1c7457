// B-spline basis functions, shared by the curves (nurbs.cpp, approximation.cpp) and the surfaces.
#include "basis.hpp"

#include <algorithm>
#include <utility>

namespace deflash::pathfit {
namespace detail {

// Index of the knot interval [U[span], U[span + 1]) holding t, for count control points of degree p (A2.1);
// the domain end belongs to the last non-empty interval.
std::size_t knot_span(const std::vector<double>& U, int p, std::size_t count, double t) {
  const std::size_t lo = static_cast<std::size_t>(p), hi = count;  // domain [U[p], U[count]]
  if (t >= U[hi]) {
    std::size_t span = hi - 1;
    while (span > lo && U[span] >= U[hi]) --span;
    return span;
  }
  if (t <= U[lo]) {
    std::size_t span = lo;
    while (span + 1 < hi && U[span + 1] <= U[lo]) ++span;
    return span;
  }
  const auto it = std::upper_bound(U.begin() + static_cast<std::ptrdiff_t>(lo), U.begin() + static_cast<std::ptrdiff_t>(hi), t);
  return static_cast<std::size_t>(it - U.begin()) - 1;
}

// Non-zero basis functions N_{span-p..span,p}(t) and their derivatives up to order nd <= p (A2.3):
// ders[k * (p + 1) + j] = d^k/dt^k N_{span-p+j,p}(t). p <= 9.
void basis_derivatives(std::size_t span, double t, int p, const std::vector<double>& U, int nd, double* ders) {
  constexpr int kMax = 10;
  double ndu[kMax][kMax];  // basis values of all degrees (upper triangle), knot differences (lower)
  double left[kMax], right[kMax];
  ndu[0][0] = 1.0;
  for (int j = 1; j <= p; ++j) {
    left[j] = t - U[span + 1 - static_cast<std::size_t>(j)];
    right[j] = U[span + static_cast<std::size_t>(j)] - t;
    double saved = 0.0;
    for (int r = 0; r < j; ++r) {
      ndu[j][r] = right[r + 1] + left[j - r];
      const double temp = ndu[r][j - 1] / ndu[j][r];
      ndu[r][j] = saved + right[r + 1] * temp;
      saved = left[j - r] * temp;
    }
    ndu[j][j] = saved;
  }
  const int w = p + 1;
  for (int j = 0; j <= p; ++j) ders[j] = ndu[j][p];
  nd = std::min(nd, p);
  double a[2][kMax];
  for (int r = 0; r <= p; ++r) {
    int s1 = 0, s2 = 1;
    a[0][0] = 1.0;
    for (int k = 1; k <= nd; ++k) {
      double d = 0.0;
      const int rk = r - k, pk = p - k;
      if (r >= k) {
        a[s2][0] = a[s1][0] / ndu[pk + 1][rk];
        d = a[s2][0] * ndu[rk][pk];
      }
      const int j1 = rk >= -1 ? 1 : -rk;
      const int j2 = (r - 1 <= pk) ? k - 1 : p - r;
      for (int j = j1; j <= j2; ++j) {
        a[s2][j] = (a[s1][j] - a[s1][j - 1]) / ndu[pk + 1][rk + j];
        d += a[s2][j] * ndu[rk + j][pk];
      }
      if (r <= pk) {
        a[s2][k] = -a[s1][k - 1] / ndu[pk + 1][r];
        d += a[s2][k] * ndu[r][pk];
      }
      ders[k * w + r] = d;
      std::swap(s1, s2);
    }
  }
  double factor = p;
  for (int k = 1; k <= nd; ++k) {
    for (int j = 0; j <= p; ++j) ders[k * w + j] *= factor;
    factor *= (p - k);
  }
}

// Values only (A2.2): N[j] = N_{span-p+j,p}(t). The fit's and evaluate()'s inner loop.
void basis_values(std::size_t span, double t, int p, const std::vector<double>& U, double* N) {
  double left[10], right[10];
  N[0] = 1.0;
  for (int j = 1; j <= p; ++j) {
    left[j] = t - U[span + 1 - static_cast<std::size_t>(j)];
    right[j] = U[span + static_cast<std::size_t>(j)] - t;
    double saved = 0.0;
    for (int r = 0; r < j; ++r) {
      const double temp = N[r] / (right[r + 1] + left[j - r]);
      N[r] = saved + right[r + 1] * temp;
      saved = left[j - r] * temp;
    }
    N[j] = saved;
  }
}

}  // namespace detail

}  // namespace deflash::pathfit
