#include "deflash/pathfit/bspline_surface.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>

#include "basis.hpp"
#include "deflash/core/error.hpp"
#include "deflash/geometry/parallel.hpp"

namespace deflash::pathfit {

namespace {

constexpr int kMaxDegree = 9;
// Dense normal equations: (count_u * count_v)^2 doubles. 2500 control points is a 50 MB matrix and a
// sub-second factorisation; nets that fine belong to a different (sparse) solver.
constexpr int kMaxFitControlPoints = 2500;

using Basis = std::array<double, 3 * (kMaxDegree + 1)>;  // values, first and second derivatives

// S and its partial derivatives up to `order` (1 or 2) at (u, v) clamped into [0, 1]^2.
struct Jet {
  Eigen::Vector3d S, Su, Sv, Suu, Suv, Svv;
};

Jet jet(const BsplineSurface& s, double u, double v, int order) {
  u = std::clamp(u, 0.0, 1.0);
  v = std::clamp(v, 0.0, 1.0);
  const int p = s.degree_u, q = s.degree_v;
  const std::size_t su = detail::knot_span(s.knots_u, p, static_cast<std::size_t>(s.count_u), u);
  const std::size_t sv = detail::knot_span(s.knots_v, q, static_cast<std::size_t>(s.count_v), v);
  Basis Nu{}, Nv{};
  detail::basis_derivatives(su, u, p, s.knots_u, order, Nu.data());
  detail::basis_derivatives(sv, v, q, s.knots_v, order, Nv.data());
  const int wu = p + 1, wv = q + 1;
  // Homogeneous sums A = sum N N w P and W = sum N N w, with their derivatives: index [du][dv].
  Eigen::Vector3d A[3][3];
  double W[3][3];
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) {
      A[a][b].setZero();
      W[a][b] = 0;
    }
  const int du_max = std::min(order, p), dv_max = std::min(order, q);
  for (int c = 0; c <= q; ++c) {
    const std::size_t iv = sv - static_cast<std::size_t>(q) + static_cast<std::size_t>(c);
    for (int a = 0; a <= p; ++a) {
      const std::size_t iu = su - static_cast<std::size_t>(p) + static_cast<std::size_t>(a);
      const std::size_t idx = iu + static_cast<std::size_t>(s.count_u) * iv;
      const double w = s.weights[idx];
      const Eigen::Vector3d wp = w * s.control_points[idx];
      for (int ku = 0; ku <= du_max; ++ku)
        for (int kv = 0; kv <= dv_max && ku + kv <= order; ++kv) {
          const double nn = Nu[static_cast<std::size_t>(ku * wu + a)] * Nv[static_cast<std::size_t>(kv * wv + c)];
          A[ku][kv] += nn * wp;
          W[ku][kv] += nn * w;
        }
    }
  }
  // Quotient rule for the rational surface (NURBS Book eq. 4.20, first and second order).
  Jet j;
  j.S = A[0][0] / W[0][0];
  j.Su = (A[1][0] - W[1][0] * j.S) / W[0][0];
  j.Sv = (A[0][1] - W[0][1] * j.S) / W[0][0];
  if (order >= 2) {
    j.Suu = (A[2][0] - 2 * W[1][0] * j.Su - W[2][0] * j.S) / W[0][0];
    j.Svv = (A[0][2] - 2 * W[0][1] * j.Sv - W[0][2] * j.S) / W[0][0];
    j.Suv = (A[1][1] - W[1][0] * j.Sv - W[0][1] * j.Su - W[1][1] * j.S) / W[0][0];
  } else {
    j.Suu.setZero();
    j.Svv.setZero();
    j.Suv.setZero();
  }
  return j;
}

void check_knots(const std::vector<double>& U, int p, int count, const char* dir) {
  const std::string name = std::string("BsplineSurface: knots_") + dir;
  const std::size_t need = static_cast<std::size_t>(count + p + 1);
  require(U.size() == need, name + " has " + std::to_string(U.size()) + " knots, need count_" + dir +
                                " + degree_" + dir + " + 1 = " + std::to_string(need));
  for (std::size_t i = 0; i < U.size(); ++i) {
    if (!std::isfinite(U[i])) throw Error(name + "[" + std::to_string(i) + "] is not finite");
    if (i > 0 && !(U[i] >= U[i - 1])) throw Error(name + " decrease at index " + std::to_string(i));
  }
  for (int i = 0; i <= p; ++i) {
    require(U[static_cast<std::size_t>(i)] == 0.0, name + " not clamped at 0 (first degree + 1 knots must be 0)");
    require(U[need - 1 - static_cast<std::size_t>(i)] == 1.0, name + " not clamped at 1 (last degree + 1 knots must be 1)");
  }
}

// Uniform clamped knots on [0, 1] for `count` control points of degree p.
std::vector<double> uniform_knots(int count, int p) {
  std::vector<double> U(static_cast<std::size_t>(count + p + 1), 0.0);
  const int spans = count - p;
  for (int j = 1; j < spans; ++j) U[static_cast<std::size_t>(p + j)] = static_cast<double>(j) / spans;
  for (int j = 0; j <= p; ++j) U[static_cast<std::size_t>(count + j)] = 1.0;
  return U;
}

}  // namespace

void check(const BsplineSurface& s) {
  require(s.degree_u >= 1 && s.degree_u <= kMaxDegree && s.degree_v >= 1 && s.degree_v <= kMaxDegree,
          "BsplineSurface: degrees " + std::to_string(s.degree_u) + " x " + std::to_string(s.degree_v) +
              " outside 1.." + std::to_string(kMaxDegree));
  require(s.count_u >= s.degree_u + 1 && s.count_v >= s.degree_v + 1,
          "BsplineSurface: " + std::to_string(s.count_u) + " x " + std::to_string(s.count_v) +
              " control points, need at least degree + 1 in each direction");
  check_knots(s.knots_u, s.degree_u, s.count_u, "u");
  check_knots(s.knots_v, s.degree_v, s.count_v, "v");
  const std::size_t n = static_cast<std::size_t>(s.count_u) * static_cast<std::size_t>(s.count_v);
  require(s.control_points.size() == n, "BsplineSurface: " + std::to_string(s.control_points.size()) +
                                            " control points, count_u * count_v = " + std::to_string(n));
  require(s.weights.size() == n, "BsplineSurface: " + std::to_string(s.weights.size()) + " weights for " +
                                     std::to_string(n) + " control points");
  for (std::size_t i = 0; i < n; ++i) {
    if (!s.control_points[i].allFinite())
      throw Error("BsplineSurface: control point " + std::to_string(i) + " is not finite");
    if (!(std::isfinite(s.weights[i]) && s.weights[i] > 0))
      throw Error("BsplineSurface: weight " + std::to_string(i) + " = " + std::to_string(s.weights[i]) + " must be positive");
  }
}

Eigen::Vector3d BsplineSurface::evaluate(double u, double v) const {
  u = std::clamp(u, 0.0, 1.0);
  v = std::clamp(v, 0.0, 1.0);
  const int p = degree_u, q = degree_v;
  const std::size_t su = detail::knot_span(knots_u, p, static_cast<std::size_t>(count_u), u);
  const std::size_t sv = detail::knot_span(knots_v, q, static_cast<std::size_t>(count_v), v);
  Basis Nu{}, Nv{};
  detail::basis_values(su, u, p, knots_u, Nu.data());
  detail::basis_values(sv, v, q, knots_v, Nv.data());
  Eigen::Vector3d A = Eigen::Vector3d::Zero();
  double W = 0;
  for (int c = 0; c <= q; ++c) {
    const std::size_t row = (sv - static_cast<std::size_t>(q) + static_cast<std::size_t>(c)) * static_cast<std::size_t>(count_u);
    for (int a = 0; a <= p; ++a) {
      const std::size_t idx = row + su - static_cast<std::size_t>(p) + static_cast<std::size_t>(a);
      const double nn = Nu[static_cast<std::size_t>(a)] * Nv[static_cast<std::size_t>(c)] * weights[idx];
      A += nn * control_points[idx];
      W += nn;
    }
  }
  return A / W;
}

void BsplineSurface::derivatives(double u, double v, Eigen::Vector3d& S, Eigen::Vector3d& S_u,
                                 Eigen::Vector3d& S_v) const {
  const Jet j = jet(*this, u, v, 1);
  S = j.S;
  S_u = j.Su;
  S_v = j.Sv;
}

Eigen::Vector3d BsplineSurface::normal(double u, double v) const {
  Eigen::Vector3d S, Su, Sv;
  derivatives(u, v, S, Su, Sv);
  const Eigen::Vector3d n = Su.cross(Sv);
  const double len = n.norm();
  // Degenerate only where the control net collapses (e.g. a pole); there is no normal to report.
  if (!(len > 1e-300 && std::isfinite(len)))
    throw Error("BsplineSurface::normal: surface is degenerate at (u, v) = (" + std::to_string(u) + ", " +
                std::to_string(v) + ")");
  return n / len;
}

void validate(const SurfaceFitOptions& o) {
  require(o.degree_u >= 1 && o.degree_u <= kMaxDegree && o.degree_v >= 1 && o.degree_v <= kMaxDegree,
          "SurfaceFitOptions: degrees " + std::to_string(o.degree_u) + " x " + std::to_string(o.degree_v) +
              " outside 1.." + std::to_string(kMaxDegree));
  require(o.control_points_u >= o.degree_u + 1 && o.control_points_v >= o.degree_v + 1,
          "SurfaceFitOptions: " + std::to_string(o.control_points_u) + " x " + std::to_string(o.control_points_v) +
              " control points, need at least degree + 1 in each direction");
  require(static_cast<long>(o.control_points_u) * o.control_points_v <= kMaxFitControlPoints,
          "SurfaceFitOptions: " + std::to_string(o.control_points_u) + " x " + std::to_string(o.control_points_v) +
              " control points exceed " + std::to_string(kMaxFitControlPoints) + " (dense normal equations)");
  require(std::isfinite(o.smoothing) && o.smoothing >= 0,
          "SurfaceFitOptions: smoothing = " + std::to_string(o.smoothing) + " must be finite and >= 0");
}

namespace {

// Per-block normal equations. The matrix is stored by band: entry (r, r + du + count_u dv) for
// |du| <= p, |dv| <= q at band[r * stride + (du + p) + (2p + 1)(dv + q)], which is all a point can touch;
// only the upper half (du + count_u dv >= 0) is accumulated, the matrix being symmetric.
struct Normal {
  std::vector<double> band;
  std::vector<Eigen::Vector3d> rhs;
};

struct Residual {
  double sum_sq = 0;
  double max_sq = 0;
};

}  // namespace

SurfaceFit fit_surface(const std::vector<Eigen::Vector3d>& points, const std::vector<Eigen::Vector2d>& uv,
                       const SurfaceFitOptions& options) {
  validate(options);
  require(points.size() == uv.size(), "fit_surface: " + std::to_string(points.size()) + " points but " +
                                          std::to_string(uv.size()) + " parameter pairs");
  const int p = options.degree_u, q = options.degree_v;
  const int cu = options.control_points_u, cv = options.control_points_v;
  const std::size_t K = static_cast<std::size_t>(cu) * static_cast<std::size_t>(cv);
  const std::size_t N = points.size();
  require(N >= K, "fit_surface: " + std::to_string(N) + " points for " + std::to_string(K) +
                      " control points; need at least as many points as control points");
  // Messages are built only on failure: this loop runs over every point.
  for (std::size_t i = 0; i < N; ++i) {
    if (!points[i].allFinite()) throw Error("fit_surface: point " + std::to_string(i) + " is not finite");
    if (!(uv[i].allFinite() && uv[i].minCoeff() >= 0.0 && uv[i].maxCoeff() <= 1.0))
      throw Error("fit_surface: parameters of point " + std::to_string(i) + " (" + std::to_string(uv[i].x()) + ", " +
                  std::to_string(uv[i].y()) + ") are not finite or outside [0, 1]");
  }

  BsplineSurface s;
  s.degree_u = p;
  s.degree_v = q;
  s.count_u = cu;
  s.count_v = cv;
  s.knots_u = uniform_knots(cu, p);
  s.knots_v = uniform_knots(cv, q);
  s.weights.assign(K, 1.0);

  const int bw_u = 2 * p + 1;
  const std::size_t stride = static_cast<std::size_t>(bw_u * (2 * q + 1));
  const std::size_t ucount = static_cast<std::size_t>(cu), vcount = static_cast<std::size_t>(cv);
  // Each point's spans and basis values, kept from the accumulation for the residuals (about 80 bytes a
  // point for bicubics; evaluating the basis again would cost as much as the accumulation itself).
  const std::size_t wu = static_cast<std::size_t>(p + 1), wv = static_cast<std::size_t>(q + 1);
  std::vector<double> basis_u(N * wu), basis_v(N * wv);
  std::vector<std::size_t> first_index(N);
  const Normal identity{std::vector<double>(K * stride, 0.0), std::vector<Eigen::Vector3d>(K, Eigen::Vector3d::Zero())};
  const Normal total = geometry::parallel_reduce<Normal>(
      N, identity,
      [&](std::size_t begin, std::size_t end) {
        Normal part = identity;
        Basis Nu{}, Nv{};
        std::array<double, (kMaxDegree + 1) * (kMaxDegree + 1)> b{};
        for (std::size_t k = begin; k < end; ++k) {
          const double u = uv[k].x(), v = uv[k].y();
          const std::size_t su = detail::knot_span(s.knots_u, p, ucount, u);
          const std::size_t sv = detail::knot_span(s.knots_v, q, vcount, v);
          detail::basis_values(su, u, p, s.knots_u, Nu.data());
          detail::basis_values(sv, v, q, s.knots_v, Nv.data());
          std::copy(Nu.begin(), Nu.begin() + p + 1, basis_u.begin() + static_cast<std::ptrdiff_t>(k * wu));
          std::copy(Nv.begin(), Nv.begin() + q + 1, basis_v.begin() + static_cast<std::ptrdiff_t>(k * wv));
          for (int c = 0; c <= q; ++c)
            for (int a = 0; a <= p; ++a)
              b[static_cast<std::size_t>(a + (p + 1) * c)] = Nu[static_cast<std::size_t>(a)] * Nv[static_cast<std::size_t>(c)];
          const std::size_t first = (su - static_cast<std::size_t>(p)) + ucount * (sv - static_cast<std::size_t>(q));
          first_index[k] = first;
          for (int c = 0; c <= q; ++c)
            for (int a = 0; a <= p; ++a) {
              const double ba = b[static_cast<std::size_t>(a + (p + 1) * c)];
              const std::size_t r = first + static_cast<std::size_t>(a) + ucount * static_cast<std::size_t>(c);
              part.rhs[r] += ba * points[k];
              // Column (a2, c2) lands at band offset (a2 - a + p) + bw_u (c2 - c + q). The matrix is
              // symmetric: only columns r2 >= r are accumulated (those with (c2, a2) >= (c, a)).
              double* row = part.band.data() + r * stride + static_cast<std::size_t>((p - a) + bw_u * (q - c));
              for (int a2 = a; a2 <= p; ++a2) row[a2 + bw_u * c] += ba * b[static_cast<std::size_t>(a2 + (p + 1) * c)];
              for (int c2 = c + 1; c2 <= q; ++c2)
                for (int a2 = 0; a2 <= p; ++a2)
                  row[a2 + bw_u * c2] += ba * b[static_cast<std::size_t>(a2 + (p + 1) * c2)];
            }
        }
        return part;
      },
      [](Normal& acc, const Normal& part) {
        for (std::size_t i = 0; i < acc.band.size(); ++i) acc.band[i] += part.band[i];
        for (std::size_t i = 0; i < acc.rhs.size(); ++i) acc.rhs[i] += part.rhs[i];
      });

  // Dense system: data term / N plus smoothing / T times the second-difference penalty.
  const Eigen::Index n = static_cast<Eigen::Index>(K);
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(n, n);
  Eigen::MatrixXd R(n, 3);
  const double inv_n = 1.0 / static_cast<double>(N);
  for (int iv = 0; iv < cv; ++iv)
    for (int iu = 0; iu < cu; ++iu) {
      const std::size_t r = static_cast<std::size_t>(iu + cu * iv);
      R.row(static_cast<Eigen::Index>(r)) = inv_n * total.rhs[r].transpose();
      for (int dv = 0; dv <= q; ++dv)
        for (int du = dv == 0 ? 0 : -p; du <= p; ++du) {  // the accumulated upper half, mirrored
          const int ju = iu + du, jv = iv + dv;
          if (ju < 0 || ju >= cu || jv >= cv) continue;
          const double value = inv_n * total.band[r * stride + static_cast<std::size_t>((du + p) + bw_u * (dv + q))];
          M(static_cast<Eigen::Index>(r), ju + cu * jv) = value;
          M(ju + cu * jv, static_cast<Eigen::Index>(r)) = value;
        }
    }
  if (options.smoothing > 0) {
    // Thin-plate-like energy of the net: P_uu^2 + 2 P_uv^2 + P_vv^2 by second differences.
    struct Term {
      int idx[4];
      double coef[4];
      int size;
      double weight;
    };
    std::vector<Term> terms;
    auto at = [&](int iu, int iv) { return iu + cu * iv; };
    for (int iv = 0; iv < cv; ++iv)
      for (int iu = 1; iu + 1 < cu; ++iu) terms.push_back({{at(iu - 1, iv), at(iu, iv), at(iu + 1, iv), 0}, {1, -2, 1, 0}, 3, 1});
    for (int iv = 1; iv + 1 < cv; ++iv)
      for (int iu = 0; iu < cu; ++iu) terms.push_back({{at(iu, iv - 1), at(iu, iv), at(iu, iv + 1), 0}, {1, -2, 1, 0}, 3, 1});
    for (int iv = 0; iv + 1 < cv; ++iv)
      for (int iu = 0; iu + 1 < cu; ++iu)
        terms.push_back({{at(iu, iv), at(iu + 1, iv), at(iu, iv + 1), at(iu + 1, iv + 1)}, {1, -1, -1, 1}, 4, 2});
    const double scale = options.smoothing / static_cast<double>(terms.size());
    for (const Term& t : terms)
      for (int a = 0; a < t.size; ++a)
        for (int b = 0; b < t.size; ++b) M(t.idx[a], t.idx[b]) += scale * t.weight * t.coef[a] * t.coef[b];
  }
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(M);
  // A control point no datum and no penalty reaches leaves an exactly zero pivot, which LDLT's solve
  // silently skips; hence the pivot test besides the condition estimate.
  const Eigen::VectorXd D = ldlt.vectorD();
  require(ldlt.info() == Eigen::Success && D.minCoeff() > 1e-13 * D.cwiseAbs().maxCoeff() && ldlt.rcond() > 1e-13,
          "fit_surface: normal equations are singular: the points do not determine all " + std::to_string(K) +
              " control points (too few or badly spread parameters; smoothing > 0 fills gaps)");
  const Eigen::MatrixXd P = ldlt.solve(R);
  require(P.allFinite(), "fit_surface: solution is not finite");
  s.control_points.resize(K);
  for (std::size_t i = 0; i < K; ++i) s.control_points[i] = P.row(static_cast<Eigen::Index>(i)).transpose();

  const Residual res = geometry::parallel_reduce<Residual>(
      N, Residual{},
      [&](std::size_t begin, std::size_t end) {
        Residual r;
        for (std::size_t k = begin; k < end; ++k) {
          // S = sum N_u N_v P (weights 1), from the stored basis.
          Eigen::Vector3d S = Eigen::Vector3d::Zero();
          for (std::size_t c = 0; c < wv; ++c) {
            Eigen::Vector3d row = Eigen::Vector3d::Zero();
            const Eigen::Vector3d* net = s.control_points.data() + first_index[k] + ucount * c;
            for (std::size_t a = 0; a < wu; ++a) row += basis_u[k * wu + a] * net[a];
            S += basis_v[k * wv + c] * row;
          }
          const double d2 = (S - points[k]).squaredNorm();
          r.sum_sq += d2;
          r.max_sq = std::max(r.max_sq, d2);
        }
        return r;
      },
      [](Residual& acc, const Residual& part) {
        acc.sum_sq += part.sum_sq;
        acc.max_sq = std::max(acc.max_sq, part.max_sq);
      });

  SurfaceFit fit;
  fit.surface = std::move(s);
  fit.rmsd_mm = std::sqrt(res.sum_sq / static_cast<double>(N));
  fit.max_error_mm = std::sqrt(res.max_sq);
  fit.point_count = N;
  return fit;
}

Eigen::Vector2d closest_parameters(const BsplineSurface& surface, const Eigen::Vector3d& q, Eigen::Vector2d uv) {
  check(surface);
  require(q.allFinite(), "closest_parameters: query point is not finite");
  require(uv.allFinite(), "closest_parameters: start parameters are not finite");
  uv = uv.cwiseMax(0.0).cwiseMin(1.0);
  auto distance_sq = [&](const Eigen::Vector2d& x) { return (surface.evaluate(x.x(), x.y()) - q).squaredNorm(); };
  double f = distance_sq(uv);
  for (int iteration = 0; iteration < 100; ++iteration) {
    const Jet j = jet(surface, uv.x(), uv.y(), 2);
    const Eigen::Vector3d r = j.S - q;
    const Eigen::Vector2d g(j.Su.dot(r), j.Sv.dot(r));
    Eigen::Matrix2d H;
    H << j.Su.dot(j.Su) + j.Suu.dot(r), j.Su.dot(j.Sv) + j.Suv.dot(r), j.Su.dot(j.Sv) + j.Suv.dot(r),
        j.Sv.dot(j.Sv) + j.Svv.dot(r);
    // Far from the surface the full Hessian can be indefinite; Gauss-Newton (J^T J) still descends.
    if (H.determinant() <= 0 || H(0, 0) <= 0) {
      H << j.Su.dot(j.Su), j.Su.dot(j.Sv), j.Su.dot(j.Sv), j.Sv.dot(j.Sv);
      H.diagonal().array() += 1e-12 * (H.trace() + 1e-300);
    }
    // Coordinates on a bound whose gradient pushes outward stay there (active set); Newton on the rest.
    bool fixed[2];
    for (int d = 0; d < 2; ++d) fixed[d] = (uv[d] <= 0.0 && g[d] > 0) || (uv[d] >= 1.0 && g[d] < 0);
    Eigen::Vector2d step = Eigen::Vector2d::Zero();
    if (!fixed[0] && !fixed[1])
      step = -H.ldlt().solve(g);
    else if (!fixed[0])
      step[0] = -g[0] / H(0, 0);
    else if (!fixed[1])
      step[1] = -g[1] / H(1, 1);
    if (!step.allFinite() || step.norm() < 1e-15) break;
    // Backtrack until the clamped step decreases the distance.
    bool moved = false;
    for (int halving = 0; halving < 40; ++halving) {
      const Eigen::Vector2d next = (uv + step).cwiseMax(0.0).cwiseMin(1.0);
      const double fn = distance_sq(next);
      if (fn <= f) {
        const double change = (next - uv).norm();
        moved = change > 0;
        uv = next;
        f = fn;
        if (change < 1e-14) moved = false;
        break;
      }
      step *= 0.5;
    }
    if (!moved) break;
  }
  return uv;
}

}  // namespace deflash::pathfit
