/// @file ddp_backward.cpp
/// box_ddp's model of one iteration (box_ddp.hpp): the state cost's derivatives, the backward
/// passes (over x, and over (x, u_{k-1}) with the input-rate terms), the slope of their forward
/// pass and the line search's acceptance test.
#include <algorithm>
#include <cmath>

#include "dropout_mpc/mpc/box_ddp.hpp"

namespace dmpc {

template <int NX>
void ddp_state_cost(const ShootingProblemT<NX>& problem, DdpStateCostT<NX>& c) {
  const int N = problem.settings().N;
  c.lx.resize(N + 1);
  c.lxx.resize(N + 1);
  const std::vector<VecN<NX>>& xs = problem.states();
  for (int k = 0; k <= N; ++k) problem.state_cost(k, xs[k], &c.lx[k], &c.lxx[k]);
}

namespace {

/// One knot's step k and gains K (du = k + K dz over a state of NZ entries) from its regularized
/// Q_uu = H, Q_u and Q_uz, within lo <= du <= hi (lo <= 0 <= hi); false when the model is not
/// usable there. Shared by the pass over x and the rate pass over (x, u_{k-1}).
template <int NZ>
bool knot_gains(const Eigen::Matrix2d& H, const Vec2& Qu, const Eigen::Matrix<double, 2, NZ>& Qux, const Vec2& lo,
                const Vec2& hi, Vec2& kk, Eigen::Matrix<double, 2, NZ>& KK, bool* free_out = nullptr) {
  if (!H.allFinite()) return false;
  BoxQp2 qp;
  if (H(0, 0) > 0.0 && H(0, 0) * H(1, 1) - H(0, 1) * H(1, 0) > 0.0) {
    qp = solve_box_qp2(H, Qu, lo, hi);
  } else {
    // Indefinite Q_uu: trust the model only locally. An input at a bound that its gradient
    // pushes against stays there (as at a bang-bang optimum); the others must have positive
    // curvature and take a Newton step, else the model is not usable here.
    int n_free = 0, j = -1;
    for (int i = 0; i < 2; ++i) {
      qp.free[i] = !((lo[i] >= 0.0 && Qu[i] > 0.0) || (hi[i] <= 0.0 && Qu[i] < 0.0));
      if (qp.free[i]) {
        ++n_free;
        j = i;
      }
    }
    if (n_free == 2 || (n_free == 1 && !(H(j, j) > 0.0))) return false;
    qp.du.setZero();
    if (n_free == 1) {
      qp.du[j] = std::clamp(-Qu[j] / H(j, j), lo[j], hi[j]);
      qp.free[j] = qp.du[j] > lo[j] && qp.du[j] < hi[j];
    }
  }
  kk = qp.du;
  if (free_out) free_out[0] = qp.free[0], free_out[1] = qp.free[1];
  if (qp.free[0] && qp.free[1]) {
    const double det = H(0, 0) * H(1, 1) - H(0, 1) * H(1, 0);
    Eigen::Matrix2d Hinv;
    Hinv << H(1, 1), -H(0, 1), -H(1, 0), H(0, 0);
    KK = -(Hinv / det) * Qux;
  } else {
    KK.setZero();
    for (int i = 0; i < 2; ++i)
      if (qp.free[i] && !qp.free[1 - i]) KK.row(i) = -Qux.row(i) / H(i, i);
  }
  return true;
}

/// The sweep over the knots N-1 .. 0 of both passes: knot(k, W_k) with the exact stage model;
/// where that is not usable, once more with its PSD projection, at that knot only (counted).
template <class Knot, class W_t>
bool sweep_knots(int N, const Knot& knot, const std::vector<W_t>* W, std::vector<W_t>* W_projected, int* n_projected) {
  for (int k = N - 1; k >= 0; --k) {
    if (knot(k, W ? &(*W)[k] : nullptr)) continue;
    if (!W || !W_projected) return false;
    W_t& Wp = (*W_projected)[k];
    Wp = (*W)[k];
    project_psd(Wp);
    if (n_projected) ++*n_projected;
    if (!knot(k, &Wp)) return false;
  }
  return true;
}

}  // namespace

template <int NX>
bool ddp_backward_pass(const DdpStateCostT<NX>& c, const double* u, const std::vector<MatN<NX, NX>>& A,
                       const std::vector<MatN<NX, 2>>& B, const Vec2& R, const Vec2& u_min, const Vec2& u_max,
                       double mu, DdpGainsT<NX>& gains, const std::vector<MatN<NX + 2, NX + 2>>* W,
                       std::vector<MatN<NX + 2, NX + 2>>* W_projected, int* n_projected) {
  using VecX = VecN<NX>;
  using MatX = MatN<NX, NX>;
  using MatXU = MatN<NX, 2>;
  using MatUX = MatN<2, NX>;
  using MatZ = MatN<NX + 2, NX + 2>;
  const int N = static_cast<int>(A.size());
  MatX Vxx = c.lxx[N];
  VecX Vx = c.lx[N];
  gains.d1 = gains.d2 = 0.0;
  if (n_projected) *n_projected = 0;
  // One knot with stage Hessian Wk (nullptr: Gauss-Newton); false when its model is not usable.
  auto knot = [&](int k, const MatZ* Wk) {
    const Vec2 uk(u[2 * k], u[2 * k + 1]);
    const VecX Qx = c.lx[k] + A[k].transpose() * Vx;
    const Vec2 Qu = 2.0 * R.cwiseProduct(uk) + B[k].transpose() * Vx;
    const MatXU VB = Vxx * B[k];
    Eigen::Matrix2d Quu = B[k].transpose() * VB;
    MatUX Qux = VB.transpose() * A[k];
    MatX Qxx = A[k].transpose() * Vxx * A[k];
    if (Wk) {
      Qxx += Wk->template topLeftCorner<NX, NX>();
      Qux += Wk->template bottomLeftCorner<2, NX>();
      Quu += Wk->template bottomRightCorner<2, 2>();
    } else {  // Gauss-Newton: the cost's own curvature only
      Qxx += c.lxx[k];
      Quu.diagonal() += 2.0 * R;
    }
    Quu.diagonal().array() += mu;
    Vec2& kk = gains.k[k];
    MatUX& KK = gains.K[k];
    if (!knot_gains<NX>(Quu, Qu, Qux, u_min - uk, u_max - uk, kk, KK)) return false;
    Vx = Qx + KK.transpose() * (Quu * kk) + KK.transpose() * Qu + Qux.transpose() * kk;
    Vxx = Qxx + KK.transpose() * Quu * KK + KK.transpose() * Qux + Qux.transpose() * KK;
    Vxx = 0.5 * (Vxx + Vxx.transpose()).eval();
    gains.d1 += kk.dot(Qu);
    gains.d2 += 0.5 * kk.dot(Quu * kk);
    return true;
  };
  if (!sweep_knots(N, knot, W, W_projected, n_projected)) return false;
  return std::isfinite(gains.d1) && std::isfinite(gains.d2);
}

namespace {

/// The value function over z = (x, p = u_{k-1}) of ddp_backward_pass_rate (NX + 2 entries).
template <int NX>
struct RateValue {
  VecN<NX + 2> Vz = VecN<NX + 2>::Zero();
  MatN<NX + 2, NX + 2> Vzz = MatN<NX + 2, NX + 2>::Zero();
};

/// An input that the QP leaves at its rate bound p_i -+ w_i moves with p_i (du_i = dp_i): its gain
/// row is e_{p_i}, and the free input's gains take that in (the Schur complement). An input at
/// u_min/u_max keeps its zero row.
template <int NX>
void follow_rate_bounds(const OcpBase& s, const Vec2& w, const Vec2& uk, const Vec2& pk, const Vec2& kk,
                        const bool free[2], const Eigen::Matrix2d& Quu, const MatN<2, NX + 2>& Quz,
                        MatN<2, NX + 2>& KK) {
  MatN<2, NX + 2> Kc = MatN<2, NX + 2>::Zero();
  bool held = false;
  for (int i = 0; i < 2; ++i) {
    if (free[i]) continue;
    const double u_new = uk[i] + kk[i];
    const bool at_lo = pk[i] - w[i] > s.u_min[i] && u_new <= pk[i] - w[i];
    const bool at_hi = pk[i] + w[i] < s.u_max[i] && u_new >= pk[i] + w[i];
    if (at_lo || at_hi) {
      Kc(i, NX + i) = 1.0;
      held = true;
    }
  }
  if (!held) return;
  for (int i = 0; i < 2; ++i)
    if (!free[i]) KK.row(i) = Kc.row(i);
  for (int j = 0; j < 2; ++j)
    if (free[j] && !free[1 - j]) KK.row(j) = -(Quz.row(j) + Quu(j, 1 - j) * Kc.row(1 - j)) / Quu(j, j);
}

/// One knot of the rate pass with stage Hessian Wk (nullptr: Gauss-Newton): V at k + 1 -> V at k.
template <int NX>
bool rate_knot(int k, const MatN<NX + 2, NX + 2>* Wk, const DdpStateCostT<NX>& c, const double* u,
               const ShootingProblemT<NX>& problem, double mu, DdpGainsT<NX>& gains, RateValue<NX>& V) {
  using VecX = VecN<NX>;
  using MatX = MatN<NX, NX>;
  using MatXU = MatN<NX, 2>;
  using VecZ = VecN<NX + 2>;
  using MatZ = MatN<NX + 2, NX + 2>;
  using MatUZ = MatN<2, NX + 2>;
  const OcpT<NX>& s = problem.settings();
  const MatX& A = problem.A()[k];
  const MatXU& B = problem.B()[k];
  const Vec2 D2 = 2.0 * s.R_delta;
  const Vec2 uk(u[2 * k], u[2 * k + 1]);
  const Vec2 pk = k == 0 ? problem.previous_input() : Vec2(u[2 * k - 2], u[2 * k - 1]);
  const VecX Vx = V.Vz.template head<NX>();
  const Vec2 Vp = V.Vz.template tail<2>();
  const MatX Vxx = V.Vzz.template topLeftCorner<NX, NX>();
  const MatXU Vxp = V.Vzz.template topRightCorner<NX, 2>();
  const Eigen::Matrix2d Vpp = V.Vzz.template bottomRightCorner<2, 2>();
  // z' = (F(x, u), u): dz'/dz = [[A, 0], [0, 0]], dz'/du = [B; I].
  const MatXU VB = Vxx * B + Vxp;  // the x rows of V_zz dz'/du
  const Vec2 Dd = D2.cwiseProduct(uk - pk);
  VecZ Qz;
  Qz << c.lx[k] + A.transpose() * Vx, -Dd;
  const Vec2 Qu = 2.0 * s.R.cwiseProduct(uk) + Dd + B.transpose() * Vx + Vp;
  Eigen::Matrix2d Quu = B.transpose() * VB + Vxp.transpose() * B + Vpp;
  Quu.diagonal() += D2;
  MatUZ Quz = MatUZ::Zero();
  Quz.template leftCols<NX>() = VB.transpose() * A;
  Quz.template rightCols<2>().diagonal() = -D2;
  MatZ Qzz = MatZ::Zero();
  Qzz.template topLeftCorner<NX, NX>() = A.transpose() * Vxx * A;
  Qzz.template bottomRightCorner<2, 2>().diagonal() = D2;
  if (Wk) {
    Qzz.template topLeftCorner<NX, NX>() += Wk->template topLeftCorner<NX, NX>();
    Quz.template leftCols<NX>() += Wk->template bottomLeftCorner<2, NX>();
    Quu += Wk->template bottomRightCorner<2, 2>();
  } else {
    Qzz.template topLeftCorner<NX, NX>() += c.lxx[k];
    Quu.diagonal() += 2.0 * s.R;
  }
  Quu.diagonal().array() += mu;
  Vec2 lo, hi;
  problem.rate_window(pk, lo, hi);
  MatUZ KK;
  Vec2& kk = gains.k[k];
  bool free[2];
  if (!knot_gains<NX + 2>(Quu, Qu, Quz, lo - uk, hi - uk, kk, KK, free)) return false;
  follow_rate_bounds<NX>(s, problem.rate_width(), uk, pk, kk, free, Quu, Quz, KK);
  gains.K[k] = KK.template leftCols<NX>();
  gains.Kp[k] = KK.template rightCols<2>();
  V.Vz = Qz + KK.transpose() * (Quu * kk) + KK.transpose() * Qu + Quz.transpose() * kk;
  V.Vzz = Qzz + KK.transpose() * Quu * KK + KK.transpose() * Quz + Quz.transpose() * KK;
  V.Vzz = 0.5 * (V.Vzz + V.Vzz.transpose()).eval();
  gains.d1 += kk.dot(Qu);
  gains.d2 += 0.5 * kk.dot(Quu * kk);
  return true;
}

}  // namespace

template <int NX>
bool ddp_backward_pass_rate(const DdpStateCostT<NX>& c, const double* u, const ShootingProblemT<NX>& problem, double mu,
                            DdpGainsT<NX>& gains, const std::vector<MatN<NX + 2, NX + 2>>* W,
                            std::vector<MatN<NX + 2, NX + 2>>* W_projected, int* n_projected) {
  const int N = problem.settings().N;
  RateValue<NX> V;  // the terminal cost does not see p
  V.Vz.template head<NX>() = c.lx[N];
  V.Vzz.template topLeftCorner<NX, NX>() = c.lxx[N];
  gains.d1 = gains.d2 = 0.0;
  if (n_projected) *n_projected = 0;
  const auto knot = [&](int k, const MatN<NX + 2, NX + 2>* Wk) {
    return rate_knot<NX>(k, Wk, c, u, problem, mu, gains, V);
  };
  if (!sweep_knots(N, knot, W, W_projected, n_projected)) return false;
  return std::isfinite(gains.d1) && std::isfinite(gains.d2);
}

template <int NX>
double ddp_slope(const DdpGainsT<NX>& gains, const double* grad, const std::vector<MatN<NX, NX>>& A,
                 const std::vector<MatN<NX, 2>>& B) {
  // Linearized closed loop: du_k = k_k + K_k dx_k, dx_{k+1} = A_k dx_k + B_k du_k, dx_0 = 0.
  VecN<NX> dx = VecN<NX>::Zero();
  double s = 0.0;
  if (!gains.rate) {
    for (std::size_t k = 0; k < A.size(); ++k) {
      const Vec2 du = gains.k[k] + gains.K[k] * dx;
      s += grad[2 * k] * du[0] + grad[2 * k + 1] * du[1];
      dx = A[k] * dx + B[k] * du;
    }
    return s;
  }
  // With the rate terms the state carries p_k = u_{k-1}: dp_0 = 0, dp_{k+1} = du_k.
  Vec2 dp = Vec2::Zero();
  for (std::size_t k = 0; k < A.size(); ++k) {
    const Vec2 du = gains.k[k] + gains.K[k] * dx + gains.Kp[k] * dp;
    s += grad[2 * k] * du[0] + grad[2 * k + 1] * du[1];
    dx = A[k] * dx + B[k] * du;
    dp = du;
  }
  return s;
}

bool ddp_accept(double J, double J_new, double predicted_reduction, double c) {
  if (!std::isfinite(J_new) || !(J_new < J)) return false;
  return J - J_new >= c * std::max(0.0, predicted_reduction);
}

#define DMPC_INSTANTIATE(NX)                                                                                          \
  template void ddp_state_cost<NX>(const ShootingProblemT<NX>&, DdpStateCostT<NX>&);                                  \
  template bool ddp_backward_pass<NX>(const DdpStateCostT<NX>&, const double*, const std::vector<MatN<NX, NX>>&,      \
                                      const std::vector<MatN<NX, 2>>&, const Vec2&, const Vec2&, const Vec2&, double, \
                                      DdpGainsT<NX>&, const std::vector<MatN<NX + 2, NX + 2>>*,                       \
                                      std::vector<MatN<NX + 2, NX + 2>>*, int*);                                      \
  template bool ddp_backward_pass_rate<NX>(const DdpStateCostT<NX>&, const double*, const ShootingProblemT<NX>&,      \
                                           double, DdpGainsT<NX>&, const std::vector<MatN<NX + 2, NX + 2>>*,          \
                                           std::vector<MatN<NX + 2, NX + 2>>*, int*);                                 \
  template double ddp_slope<NX>(const DdpGainsT<NX>&, const double*, const std::vector<MatN<NX, NX>>&,                \
                                const std::vector<MatN<NX, 2>>&);
DMPC_INSTANTIATE(3)
DMPC_INSTANTIATE(5)
#undef DMPC_INSTANTIATE

}  // namespace dmpc
