/// @file rate_qp.cpp
/// box_ddp's polish step with the input-rate terms (box_ddp.hpp, rate_qp_step): the condensed
/// quadratic model of J over all 2N inputs, under the box and the rate windows as the linear
/// constraints they are, solved as a least-distance program.
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "dropout_mpc/mpc/box_ddp.hpp"
#include "dropout_mpc/mpc/kkt.hpp"

namespace dmpc {

template <int NX>
Eigen::MatrixXd condensed_hessian(const ShootingProblemT<NX>& problem, const DdpStateCostT<NX>& c,
                                  const std::vector<MatN<NX + 2, NX + 2>>* W) {
  const OcpT<NX>& s = problem.settings();
  const int N = s.N, n = 2 * N;
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(n, n), S = Eigen::MatrixXd::Zero(NX, n), Z(NX + 2, n);
  for (int k = 0; k < N; ++k) {
    // Z_k has nonzero columns 0 .. 2k + 1 only.
    const int m = 2 * k + 2;
    Z.setZero();
    Z.topLeftCorner(NX, m) = S.leftCols(m);
    Z(NX, 2 * k) = 1.0;
    Z(NX + 1, 2 * k + 1) = 1.0;
    MatN<NX + 2, NX + 2> Wk;
    if (W) {
      Wk = (*W)[k];
    } else {
      Wk.setZero();
      Wk.template topLeftCorner<NX, NX>() = c.lxx[k];
      Wk(NX, NX) = 2.0 * s.R[0];
      Wk(NX + 1, NX + 1) = 2.0 * s.R[1];
    }
    H.topLeftCorner(m, m) += Z.leftCols(m).transpose() * Wk * Z.leftCols(m);
    S.leftCols(m) = (problem.A()[k] * S.leftCols(m)).eval();
    S.col(2 * k) += problem.B()[k].col(0);
    S.col(2 * k + 1) += problem.B()[k].col(1);
  }
  H += S.transpose() * c.lxx[N] * S;
  for (int k = 0; k < N; ++k)
    for (int i = 0; i < 2; ++i) {
      const double D = 2.0 * s.R_delta[i];
      const int a = 2 * k + i;
      H(a, a) += D;
      if (k == 0) continue;  // u_{-1} is the previous input, fixed
      const int b = a - 2;
      H(b, b) += D;
      H(a, b) -= D;
      H(b, a) -= D;
    }
  return 0.5 * (H + H.transpose());
}

template <int NX>
double rate_qp_step(const ShootingProblemT<NX>& problem, const DdpStateCostT<NX>& c,
                    const std::vector<MatN<NX + 2, NX + 2>>* W, const double* u, const double* grad,
                    std::vector<double>& d) {
  const OcpT<NX>& s = problem.settings();
  const int N = s.N, n = 2 * N;
  // H = V diag(lambda) V', each |lambda| kept at least 1e-8 of the largest (a saddle's negative
  // curvature taken as positive): then L^-T = V diag(lambda^-1/2) for H = L L'.
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(condensed_hessian(problem, c, W));
  if (eig.info() != Eigen::Success) return NAN;
  Eigen::VectorXd lam = eig.eigenvalues().cwiseAbs();
  const double floor = std::max(1e-300, 1e-8 * lam.maxCoeff());
  lam = lam.cwiseMax(floor);
  const Eigen::MatrixXd LinvT = eig.eigenvectors() * lam.cwiseSqrt().cwiseInverse().asDiagonal();
  const Eigen::Map<const Eigen::VectorXd> g(grad, n);
  const Eigen::VectorXd Hinv_g = eig.eigenvectors() * (eig.eigenvectors().transpose() * g).cwiseQuotient(lam);
  // C d <= b: each input's box, and its rate window against the knot before (u_{-1} = p, fixed).
  const Vec2 w = problem.rate_width(), p = problem.previous_input();
  std::vector<std::pair<Eigen::VectorXd, double>> rows;
  auto add = [&](int a, int b_idx, double sign, double slack) {  // sign (d_a - d_b) <= slack
    if (!std::isfinite(slack)) return;
    Eigen::VectorXd row = Eigen::VectorXd::Zero(n);
    row[a] = sign;
    if (b_idx >= 0) row[b_idx] = -sign;
    rows.push_back({row, std::max(0.0, slack)});  // u is feasible: a rounding-negative slack is 0
  };
  for (int k = 0; k < N; ++k)
    for (int i = 0; i < 2; ++i) {
      const int a = 2 * k + i;
      add(a, -1, 1.0, s.u_max[i] - u[a]);
      add(a, -1, -1.0, u[a] - s.u_min[i]);
      if (!std::isfinite(w[i])) continue;
      const double step = u[a] - (k == 0 ? p[i] : u[a - 2]);
      add(a, k == 0 ? -1 : a - 2, 1.0, w[i] - step);
      add(a, k == 0 ? -1 : a - 2, -1.0, w[i] + step);
    }
  // With z = L' d + L^-1 g: min ||z|| s.t. G z >= h, G = -C L^-T, h = -(b + C H^-1 g) (a
  // least-distance program), whose solution is z = -r_{1..n} / r_{n+1} for the residual r of the
  // NNLS min ||E y - e_{n+1}||, E = [G'; h'], y >= 0 (Lawson & Hanson 1974, ch. 23). Over a working
  // set: the rows at their bound first, then each row that the step would cross, added, up to
  // four times; what the last step still crosses shortens it (a ratio test), so u + d is feasible.
  std::vector<char> in(rows.size(), 0), used;
  std::vector<bool> positive(rows.size(), false);
  for (std::size_t j = 0; j < rows.size(); ++j) in[j] = positive[j] = rows[j].second <= 1e-12;
  Eigen::VectorXd step;
  double tol = 0.0;
  for (int round = 0; round < 5; ++round) {
    used = in;
    std::vector<std::size_t> idx;
    for (std::size_t j = 0; j < rows.size(); ++j)
      if (in[j]) idx.push_back(j);
    const auto m = static_cast<Eigen::Index>(idx.size());
    if (m == 0) {
      step = -Hinv_g;
    } else {
      Eigen::MatrixXd E(n + 1, m);
      for (Eigen::Index c2 = 0; c2 < m; ++c2) {
        const auto& [Cj, bj] = rows[idx[static_cast<std::size_t>(c2)]];
        E.col(c2).head(n) = -(LinvT.transpose() * Cj);
        E(n, c2) = -(bj + Cj.dot(Hinv_g));
      }
      Eigen::VectorXd f = Eigen::VectorXd::Zero(n + 1);
      f[n] = 1.0;
      // Warm start: the rows at their bound are guessed active, and a later round keeps the
      // previous round's active rows.
      std::vector<bool> start(idx.size());
      for (std::size_t c2 = 0; c2 < idx.size(); ++c2) start[c2] = positive[idx[c2]];
      const Eigen::VectorXd y = nnls(E, f, static_cast<int>(3 * m + 10), &start);
      std::fill(positive.begin(), positive.end(), false);
      for (std::size_t c2 = 0; c2 < idx.size(); ++c2) positive[idx[c2]] = y[static_cast<Eigen::Index>(c2)] > 0.0;
      const Eigen::VectorXd r = E * y - f;
      if (!r.allFinite() || !(std::abs(r[n]) > 1e-14)) return NAN;  // infeasible (d = 0 is feasible: rounding)
      step = LinvT * (-r.head(n) / r[n]) - Hinv_g;
    }
    if (!step.allFinite()) return NAN;
    // A row counts as crossed beyond rounding (the window clamp of the caller removes that).
    tol = 1e-10 * step.cwiseAbs().maxCoeff();
    bool added = false;
    for (std::size_t j = 0; j < rows.size(); ++j)
      if (!in[j] && rows[j].first.dot(step) > rows[j].second + tol) in[j] = 1, added = true;
    if (!added) break;
  }
  double alpha = 1.0;  // the rows the last QP held it meets (to its accuracy: the clamp's)
  for (std::size_t j = 0; j < rows.size(); ++j) {
    const double move = rows[j].first.dot(step);
    if (!used[j] && move > rows[j].second + tol) alpha = std::min(alpha, rows[j].second / move);
  }
  step *= alpha;
  d.assign(step.data(), step.data() + n);
  return g.dot(step);
}

#define DMPC_INSTANTIATE(NX)                                                                            \
  template Eigen::MatrixXd condensed_hessian<NX>(const ShootingProblemT<NX>&, const DdpStateCostT<NX>&, \
                                                 const std::vector<MatN<NX + 2, NX + 2>>*);
DMPC_INSTANTIATE(3)
DMPC_INSTANTIATE(5)
#undef DMPC_INSTANTIATE
#define DMPC_INSTANTIATE(NX)                                                                               \
  template double rate_qp_step<NX>(const ShootingProblemT<NX>&, const DdpStateCostT<NX>&,                  \
                                   const std::vector<MatN<NX + 2, NX + 2>>*, const double*, const double*, \
                                   std::vector<double>&);
DMPC_INSTANTIATE(3)
DMPC_INSTANTIATE(5)
#undef DMPC_INSTANTIATE

}  // namespace dmpc
