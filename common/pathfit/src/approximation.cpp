// Least-squares curve approximation with fixed end points (The NURBS Book, section 9.4.1).
#include <algorithm>
#include <cmath>
#include <string>

#include "basis.hpp"
#include "deflash/core/error.hpp"
#include "deflash/pathfit/nurbs.hpp"

namespace deflash::pathfit {


namespace {

// Symmetric positive definite band matrix (half bandwidth bw) solved by Cholesky: N^T N of a B-spline
// least-squares problem couples only control points less than degree + 1 apart.
struct SpdBand {
  std::size_t n, bw;
  std::vector<double> lower;  // lower[i * (bw + 1) + (i - j)] = A(i, j), 0 <= i - j <= bw
  SpdBand(std::size_t size, std::size_t bandwidth) : n(size), bw(bandwidth), lower(size * (bandwidth + 1), 0.0) {}
  double& at(std::size_t i, std::size_t j) { return lower[i * (bw + 1) + (i - j)]; }  // i >= j

  // In-place Cholesky factorisation A = L L^T (L kept in the band).
  void factor() {
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t j0 = i > bw ? i - bw : 0;
      for (std::size_t j = j0; j <= i; ++j) {
        double sum = at(i, j);
        const std::size_t k0 = std::max(j0, j > bw ? j - bw : 0);
        for (std::size_t k = k0; k < j; ++k) sum -= at(i, k) * at(j, k);
        if (j == i) {
          if (!(sum > 1e-300 && std::isfinite(sum)))
            throw Error("approximate: singular normal equations at control point " + std::to_string(i + 1));
          at(i, i) = std::sqrt(sum);
        } else {
          at(i, j) = sum / at(j, j);
        }
      }
    }
  }
  // Solves L L^T x = rhs in place (after factor()).
  void solve(std::vector<Eigen::Vector3d>& rhs) {
    for (std::size_t i = 0; i < n; ++i) {  // L y = b
      const std::size_t j0 = i > bw ? i - bw : 0;
      for (std::size_t j = j0; j < i; ++j) rhs[i] -= at(i, j) * rhs[j];
      rhs[i] /= at(i, i);
    }
    for (std::size_t i = n; i-- > 0;) {  // L^T x = y
      for (std::size_t j = i + 1; j <= std::min(n - 1, i + bw); ++j) rhs[i] -= at(j, i) * rhs[j];
      rhs[i] /= at(i, i);
    }
  }
};

}  // namespace

Nurbs approximate(const std::vector<Eigen::Vector3d>& Q, std::size_t control_count, int degree,
                  std::vector<double>* parameters_out) {
  require(degree >= 1 && degree <= 9, "approximate: degree " + std::to_string(degree) + " outside 1..9");
  const std::size_t p = static_cast<std::size_t>(degree);
  require(Q.size() >= p + 1, "approximate: " + std::to_string(Q.size()) + " points, degree " +
                                 std::to_string(degree) + " needs at least " + std::to_string(p + 1));
  require(control_count >= p + 1 && control_count <= Q.size(),
          "approximate: control_count " + std::to_string(control_count) + " outside [degree + 1, points] = [" +
              std::to_string(p + 1) + ", " + std::to_string(Q.size()) + "]");
  for (std::size_t i = 0; i < Q.size(); ++i)  // messages only on failure: this runs over every point
    if (!Q[i].allFinite()) throw Error("approximate: point " + std::to_string(i) + " is not finite");
  // Coincidence relative to the point set's size, as in interpolate_cubic, so units do not matter.
  double extent = 0;
  for (const auto& q : Q) extent = std::max(extent, (q - Q.front()).norm());
  const double tiny = 1e-12 * std::max(extent, 1.0);

  const std::size_t m = Q.size() - 1, n = control_count - 1;
  std::vector<double> t(m + 1, 0.0);
  for (std::size_t k = 1; k <= m; ++k) {
    const double chord = (Q[k] - Q[k - 1]).norm();
    if (!(chord > tiny)) throw Error("approximate: points " + std::to_string(k - 1) + " and " + std::to_string(k) + " coincide");
    t[k] = t[k - 1] + chord;
  }
  const double total = t[m];
  for (double& x : t) x /= total;
  t[m] = 1.0;

  Nurbs curve;
  curve.degree = degree;
  curve.closed = false;
  curve.domain_begin = 0.0;
  curve.domain_end = 1.0;
  curve.knots.assign(n + p + 2, 0.0);
  for (std::size_t j = n + 1; j < n + p + 2; ++j) curve.knots[j] = 1.0;
  // Eq. 9.68/9.69: interior knots interpolate the parameters at steps of d = (m + 1) / (n - p + 1) data
  // points, so each knot span contains at least one parameter and the normal equations are regular.
  // As many control points as points is interpolation: there 9.69 puts knots onto parameters, which makes
  // even degrees nearly singular, so the interpolation knots of eq. 9.8 (averages of p parameters) are used.
  const double d = static_cast<double>(m + 1) / static_cast<double>(n - p + 1);
  for (std::size_t j = 1; j + p <= n; ++j) {
    if (n == m) {
      double sum = 0;
      for (std::size_t i = j; i < j + p; ++i) sum += t[i];
      curve.knots[p + j] = sum / static_cast<double>(p);
      continue;
    }
    const double jd = static_cast<double>(j) * d;
    const std::size_t i = static_cast<std::size_t>(std::floor(jd));
    const double alpha = jd - static_cast<double>(i);
    curve.knots[p + j] = (1 - alpha) * t[i - 1] + alpha * t[i];  // 1 <= i <= m since 1 <= d and j d < m + 1
  }
  curve.weights.assign(n + 1, 1.0);
  curve.control_points.assign(n + 1, Eigen::Vector3d::Zero());
  curve.control_points.front() = Q.front();
  curve.control_points.back() = Q.back();

  if (n >= 2) {
    // Unknowns P_1 .. P_{n-1}; rows Q_1 .. Q_{m-1} with the fixed end points moved to the right side.
    struct Row {
      std::size_t span;
      std::vector<double> N;
      Eigen::Vector3d r;
    };
    std::vector<Row> rows(m - 1);
    SpdBand A(n - 1, p);
    std::vector<Eigen::Vector3d> rhs(n - 1, Eigen::Vector3d::Zero());
    for (std::size_t k = 1; k < m; ++k) {
      Row& row = rows[k - 1];
      row.span = detail::knot_span(curve.knots, degree, n + 1, t[k]);
      row.N.assign(p + 1, 0.0);
      detail::basis_derivatives(row.span, t[k], degree, curve.knots, 0, row.N.data());
      row.r = Q[k];
      for (std::size_t a = 0; a <= p; ++a) {
        const std::size_t i = row.span - p + a;
        if (i == 0) row.r -= row.N[a] * Q.front();
        if (i == n) row.r -= row.N[a] * Q.back();
      }
      for (std::size_t a = 0; a <= p; ++a) {
        const std::size_t i = row.span - p + a;
        if (i == 0 || i == n) continue;
        rhs[i - 1] += row.N[a] * row.r;
        for (std::size_t b = 0; b <= a; ++b) {
          const std::size_t j = row.span - p + b;
          if (j != 0 && j != n) A.at(i - 1, j - 1) += row.N[a] * row.N[b];
        }
      }
    }
    A.factor();
    std::vector<Eigen::Vector3d> x = rhs;
    A.solve(x);
    // The normal equations square the condition of the collocation matrix (noticeable for even degrees
    // and counts near the point count); two steps of refinement with the residual N^T (r - N x) taken
    // from the rows recover the accuracy of a direct least-squares solve.
    for (int refinement = 0; refinement < 2; ++refinement) {
      std::vector<Eigen::Vector3d> correction(n - 1, Eigen::Vector3d::Zero());
      for (const Row& row : rows) {
        Eigen::Vector3d e = row.r;
        for (std::size_t a = 0; a <= p; ++a) {
          const std::size_t i = row.span - p + a;
          if (i != 0 && i != n) e -= row.N[a] * x[i - 1];
        }
        for (std::size_t a = 0; a <= p; ++a) {
          const std::size_t i = row.span - p + a;
          if (i != 0 && i != n) correction[i - 1] += row.N[a] * e;
        }
      }
      A.solve(correction);
      for (std::size_t i = 0; i + 1 < n; ++i) x[i] += correction[i];
    }
    for (std::size_t i = 1; i < n; ++i) curve.control_points[i] = x[i - 1];
  }
  if (parameters_out) *parameters_out = std::move(t);
  return curve;
}

}  // namespace deflash::pathfit
