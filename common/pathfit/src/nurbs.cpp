#include "deflash/pathfit/nurbs.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include "basis.hpp"
#include "deflash/core/error.hpp"

namespace deflash::pathfit {
namespace {

constexpr int kMaxDegree = 9;
constexpr int kMaxOrder = kMaxDegree + 1;  // derivatives above the degree vanish; we still size for them


double binomial(int n, int k) {
  double result = 1;
  for (int i = 1; i <= k; ++i) result = result * (n - k + i) / i;
  return result;
}

// Band matrix: row i keeps columns i - bandwidth .. i + bandwidth.
struct BandMatrix {
  std::size_t n = 0, bw = 0;
  std::vector<double> values;
  BandMatrix(std::size_t size, std::size_t bandwidth) : n(size), bw(bandwidth), values(size * (2 * bandwidth + 1), 0.0) {}
  double& at(std::size_t i, std::size_t j) { return values[i * (2 * bw + 1) + (j + bw - i)]; }
};

// Gaussian elimination without pivoting, which is stable for B-spline collocation matrices (totally
// positive, de Boor 1978) and keeps the fill-in inside the band.
void solve_banded(BandMatrix& A, std::vector<Eigen::Vector3d>& rhs) {
  const std::size_t n = A.n, bw = A.bw;
  for (std::size_t k = 0; k < n; ++k) {
    const double pivot = A.at(k, k);
    require(std::abs(pivot) > 1e-14, "interpolate_cubic: singular interpolation matrix at row " + std::to_string(k));
    const std::size_t last = std::min(n - 1, k + bw);
    for (std::size_t i = k + 1; i <= last; ++i) {
      const double f = A.at(i, k) / pivot;
      if (f == 0.0) continue;
      for (std::size_t j = k; j <= last; ++j) A.at(i, j) -= f * A.at(k, j);
      rhs[i] -= f * rhs[k];
    }
  }
  for (std::size_t k = n; k-- > 0;) {
    const std::size_t last = std::min(n - 1, k + bw);
    for (std::size_t j = k + 1; j <= last; ++j) rhs[k] -= A.at(k, j) * rhs[j];
    rhs[k] /= A.at(k, k);
  }
}

// Tridiagonal solve (Thomas): sub[i] x[i-1] + diag[i] x[i] + super[i] x[i+1] = rhs[i].
template <typename V>
std::vector<V> solve_tridiagonal(const std::vector<double>& sub, std::vector<double> diag,
                                 const std::vector<double>& super, std::vector<V> rhs) {
  const std::size_t n = diag.size();
  std::vector<double> c(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    double denom = diag[i];
    if (i > 0) {
      denom -= sub[i] * c[i - 1];
      rhs[i] = rhs[i] - sub[i] * rhs[i - 1];
    }
    require(std::abs(denom) > 1e-14, "interpolate_cubic: singular periodic interpolation system");
    c[i] = (i + 1 < n ? super[i] : 0.0) / denom;
    rhs[i] = rhs[i] / denom;
  }
  for (std::size_t i = n - 1; i-- > 0;) rhs[i] = rhs[i] - c[i] * rhs[i + 1];
  return rhs;
}

}  // namespace

void check(const Nurbs& c) {
  require(c.degree >= 1 && c.degree <= kMaxDegree,
          "Nurbs: degree " + std::to_string(c.degree) + " outside 1.." + std::to_string(kMaxDegree));
  const std::size_t p = static_cast<std::size_t>(c.degree);
  const std::size_t n1 = c.control_points.size();
  require(n1 >= p + 1, "Nurbs: " + std::to_string(n1) + " control points, need at least degree + 1 = " +
                           std::to_string(p + 1));
  require(c.knots.size() == n1 + p + 1, "Nurbs: " + std::to_string(c.knots.size()) + " knots for " +
                                            std::to_string(n1) + " control points of degree " + std::to_string(p) +
                                            ", need control points + degree + 1 = " + std::to_string(n1 + p + 1));
  require(c.weights.size() == n1, "Nurbs: " + std::to_string(c.weights.size()) + " weights for " +
                                      std::to_string(n1) + " control points");
  for (std::size_t i = 0; i < c.knots.size(); ++i) {
    require(std::isfinite(c.knots[i]), "Nurbs: knot " + std::to_string(i) + " is not finite");
    require(i == 0 || c.knots[i] >= c.knots[i - 1], "Nurbs: knots decrease at index " + std::to_string(i));
  }
  for (std::size_t i = 0; i < n1; ++i) {
    require(c.weights[i] > 0 && std::isfinite(c.weights[i]),
            "Nurbs: weight " + std::to_string(i) + " = " + std::to_string(c.weights[i]) + " must be positive");
    require(c.control_points[i].allFinite(), "Nurbs: control point " + std::to_string(i) + " is not finite");
  }
  require(c.domain_begin == c.knots[p] && c.domain_end == c.knots[n1],
          "Nurbs: domain [" + std::to_string(c.domain_begin) + ", " + std::to_string(c.domain_end) +
              "] is not [knots[degree], knots[control points]]");
  require(c.domain_end > c.domain_begin, "Nurbs: empty parameter domain");
  if (c.closed) {
    for (std::size_t i = 0; i < p; ++i)
      require(c.control_points[i] == c.control_points[n1 - p + i] && c.weights[i] == c.weights[n1 - p + i],
              "Nurbs: closed curve must repeat its first degree control points (and weights) at the end");
  }
}

double Nurbs::normalized_parameter(double t) const {
  if (!closed) return std::clamp(t, domain_begin, domain_end);
  const double period = domain_end - domain_begin;
  double w = std::fmod(t - domain_begin, period);
  if (w < 0) w += period;
  double result = domain_begin + w;
  if (result >= domain_end) result = domain_begin;  // fmod rounding
  return result;
}

std::size_t Nurbs::find_span(double t) const {
  const std::size_t p = static_cast<std::size_t>(degree);
  const std::size_t n = control_points.size() - 1;
  if (t >= knots[n + 1]) {
    // Last non-empty span (the domain end belongs to it).
    std::size_t span = n;
    while (span > p && knots[span] >= knots[n + 1]) --span;
    return span;
  }
  if (t <= knots[p]) {
    std::size_t span = p;
    while (span < n && knots[span + 1] <= knots[p]) ++span;
    return span;
  }
  // Binary search for knots[span] <= t < knots[span + 1] in [p, n].
  const auto first = knots.begin() + static_cast<std::ptrdiff_t>(p);
  const auto last = knots.begin() + static_cast<std::ptrdiff_t>(n + 1);
  const auto it = std::upper_bound(first, last, t);
  return static_cast<std::size_t>(it - knots.begin()) - 1;
}

std::vector<Eigen::Vector3d> Nurbs::derivatives(double t, int order) const {
  require(order >= 0, "Nurbs::derivatives: negative order " + std::to_string(order));
  const double u = normalized_parameter(t);
  const std::size_t span = find_span(u);
  const int p = degree;
  const int nd = std::min(order, p);
  std::array<double, kMaxOrder * kMaxOrder> ders{};  // ders[k * (p + 1) + j]
  detail::basis_derivatives(span, u, p, knots, nd, ders.data());
  // Derivatives of the homogeneous curve (w P, w), then the quotient rule (A4.2).
  std::vector<Eigen::Vector3d> A(static_cast<std::size_t>(order) + 1, Eigen::Vector3d::Zero());
  std::vector<double> W(static_cast<std::size_t>(order) + 1, 0.0);
  for (int k = 0; k <= nd; ++k) {
    for (int j = 0; j <= p; ++j) {
      const std::size_t i = span - static_cast<std::size_t>(p) + static_cast<std::size_t>(j);
      const double wn = ders[std::size_t(k * (p + 1) + j)] * weights[i];
      A[k] += wn * control_points[i];
      W[k] += wn;
    }
  }
  std::vector<Eigen::Vector3d> C(static_cast<std::size_t>(order) + 1);
  for (int k = 0; k <= order; ++k) {
    Eigen::Vector3d v = A[k];
    for (int i = 1; i <= k; ++i) v -= binomial(k, i) * W[i] * C[k - i];
    C[k] = v / W[0];
  }
  return C;
}

Eigen::Vector3d Nurbs::evaluate(double t) const {
  const double u = normalized_parameter(t);
  const std::size_t span = find_span(u);
  std::array<double, kMaxOrder> ders{};
  detail::basis_derivatives(span, u, degree, knots, 0, ders.data());
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  double w = 0;
  for (int j = 0; j <= degree; ++j) {
    const std::size_t i = span - static_cast<std::size_t>(degree) + static_cast<std::size_t>(j);
    const double wn = ders[std::size_t(j)] * weights[i];
    sum += wn * control_points[i];
    w += wn;
  }
  return sum / w;
}

Nurbs interpolate_cubic(const std::vector<Eigen::Vector3d>& input, bool closed, std::vector<double>* parameters_out) {
  constexpr int p = 3;
  std::vector<Eigen::Vector3d> Q = input;
  for (std::size_t i = 0; i < Q.size(); ++i)
    require(Q[i].allFinite(), "interpolate_cubic: point " + std::to_string(i) + " is not finite");
  // Coincidence is judged relative to the point set's size so that units do not matter.
  double extent = 0;
  for (const auto& q : Q) extent = std::max(extent, (q - Q.front()).norm());
  const double tiny = 1e-12 * std::max(extent, 1.0);
  if (closed && Q.size() >= 2 && (Q.back() - Q.front()).norm() <= tiny) Q.pop_back();
  const std::size_t N = Q.size();
  require(N >= 4, "interpolate_cubic: " + std::to_string(N) + " points, a cubic needs at least 4");

  // Chord lengths; closed loops include the chord back to the first point.
  const std::size_t chords = closed ? N : N - 1;
  std::vector<double> chord(chords);
  double total = 0;
  for (std::size_t i = 0; i < chords; ++i) {
    chord[i] = (Q[(i + 1) % N] - Q[i]).norm();
    require(chord[i] > tiny, "interpolate_cubic: points " + std::to_string(i) + " and " +
                                 std::to_string((i + 1) % N) + " coincide");
    total += chord[i];
  }
  std::vector<double> t(N, 0.0);
  for (std::size_t i = 1; i < N; ++i) t[i] = t[i - 1] + chord[i - 1] / total;
  if (!closed) t[N - 1] = 1.0;

  Nurbs curve;
  curve.degree = p;
  curve.closed = closed;
  if (!closed) {
    // Clamped knots; interior ones average p consecutive parameters (eq. 9.8).
    const std::size_t n = N - 1;
    curve.knots.assign(n + p + 2, 0.0);
    for (std::size_t j = n + 1; j < n + p + 2; ++j) curve.knots[j] = 1.0;
    for (std::size_t j = 1; j + p <= n; ++j) {
      double s = 0;
      for (std::size_t i = j; i < j + p; ++i) s += t[i];
      curve.knots[j + p] = s / p;
    }
    curve.domain_begin = 0.0;
    curve.domain_end = 1.0;
    curve.control_points.assign(N, Eigen::Vector3d::Zero());
    curve.weights.assign(N, 1.0);
    BandMatrix A(N, p);
    for (std::size_t k = 0; k < N; ++k) {
      const std::size_t span = curve.find_span(t[k]);
      std::array<double, kMaxOrder> ders{};
      detail::basis_derivatives(span, t[k], p, curve.knots, 0, ders.data());
      for (int j = 0; j <= p; ++j) {
        const std::size_t column = span - p + static_cast<std::size_t>(j);
        if (column + p >= k && column <= k + p)
          A.at(k, column) = ders[std::size_t(j)];
        else  // averaged knots keep the collocation matrix within the band (NURBS Book 9.2.1)
          require(ders[std::size_t(j)] == 0.0, "interpolate_cubic: collocation entry outside the band at row " + std::to_string(k));
      }
    }
    std::vector<Eigen::Vector3d> rhs = Q;
    solve_banded(A, rhs);
    curve.control_points = rhs;
  } else {
    // Periodic knots at the parameters: knots[j] = t[j - p] extended by whole periods.
    auto periodic_t = [&](long i) {
      const long n = static_cast<long>(N);
      long q = i % n;
      long shift = i / n;
      if (q < 0) {
        q += n;
        --shift;
      }
      return t[static_cast<std::size_t>(q)] + static_cast<double>(shift);
    };
    const std::size_t n1 = N + p;  // control points with the wrap
    curve.knots.resize(n1 + p + 1);
    for (std::size_t j = 0; j < curve.knots.size(); ++j) curve.knots[j] = periodic_t(static_cast<long>(j) - p);
    curve.domain_begin = curve.knots[p];
    curve.domain_end = curve.knots[n1];
    curve.weights.assign(n1, 1.0);
    curve.control_points.assign(n1, Eigen::Vector3d::Zero());
    // At t_k = knots[k + p] the non-zero cubic basis functions are N_k, N_{k+1}, N_{k+2} (N_{k+3} starts
    // there and is 0): with Y_m = W_{(m+1) mod N} row k reads a Y_{k-1} + b Y_k + c Y_{k+1} = Q_k, cyclic.
    std::vector<double> sub(N), diag(N), super(N);
    for (std::size_t k = 0; k < N; ++k) {
      std::array<double, kMaxOrder> ders{};
      detail::basis_derivatives(k + p, t[k], p, curve.knots, 0, ders.data());
      sub[k] = ders[0];
      diag[k] = ders[1];
      super[k] = ders[2];
    }
    // Sherman-Morrison: A = T + u v^T with the two corner entries moved into the rank-one part.
    const double alpha = super[N - 1];  // A[N-1][0]
    const double beta = sub[0];         // A[0][N-1]
    const double gamma = -diag[0];
    std::vector<double> diag_t = diag;
    diag_t[0] -= gamma;
    diag_t[N - 1] -= alpha * beta / gamma;
    std::vector<double> sub_t = sub, super_t = super;
    sub_t[0] = 0;
    super_t[N - 1] = 0;
    const std::vector<Eigen::Vector3d> y = solve_tridiagonal(sub_t, diag_t, super_t, Q);
    std::vector<double> u(N, 0.0);
    u[0] = gamma;
    u[N - 1] = alpha;
    const std::vector<double> z = solve_tridiagonal(sub_t, diag_t, super_t, u);
    const double vz = z[0] + beta / gamma * z[N - 1];
    require(std::abs(1.0 + vz) > 1e-14, "interpolate_cubic: singular periodic interpolation system");
    const Eigen::Vector3d vy = y[0] + beta / gamma * y[N - 1];
    for (std::size_t m = 0; m < N; ++m) {
      const Eigen::Vector3d Y = y[m] - (z[m] / (1.0 + vz)) * vy;
      curve.control_points[(m + 1) % N] = Y;
    }
    for (std::size_t i = 0; i < p; ++i) curve.control_points[N + i] = curve.control_points[i];
  }
  if (parameters_out) *parameters_out = t;
  return curve;
}

std::vector<Eigen::Vector3d> sample(const Nurbs& curve, int per_span, std::vector<double>* parameters_out) {
  require(per_span >= 1, "sample: per_span = " + std::to_string(per_span) + " must be >= 1");
  std::vector<double> params;
  const std::size_t p = static_cast<std::size_t>(curve.degree);
  const std::size_t n1 = curve.control_points.size();
  for (std::size_t i = p; i < n1; ++i) {
    const double a = curve.knots[i], b = curve.knots[i + 1];
    if (b <= a) continue;
    for (int k = 0; k < per_span; ++k) params.push_back(a + (b - a) * k / per_span);
  }
  if (!curve.closed) params.push_back(curve.domain_end);
  std::vector<Eigen::Vector3d> points(params.size());
  for (std::size_t i = 0; i < params.size(); ++i) points[i] = curve.evaluate(params[i]);
  if (parameters_out) *parameters_out = std::move(params);
  return points;
}

}  // namespace deflash::pathfit
