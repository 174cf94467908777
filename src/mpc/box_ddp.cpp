#include "dropout_mpc/mpc/box_ddp.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "dropout_mpc/util/angles.hpp"

namespace dmpc {

void ddp_state_cost(const ShootingProblem& problem, DdpStateCost& c) {
  const int N = problem.settings().N;
  c.lx.resize(N + 1);
  c.lxx.resize(N + 1);
  const std::vector<Vec3>& xs = problem.states();
  for (int k = 0; k <= N; ++k) problem.state_cost(k, xs[k], &c.lx[k], &c.lxx[k]);
}

namespace {

/// One knot's step k and gains K (du = k + K dz over a state of NZ entries) from its regularized
/// Q_uu = H, Q_u and Q_uz, within lo <= du <= hi (lo <= 0 <= hi); false when the model is not
/// usable there. Shared by the 3-state pass and the rate pass over (x, u_{k-1}).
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

}  // namespace

bool ddp_backward_pass(const DdpStateCost& c, const double* u, const std::vector<Mat3>& A, const std::vector<Mat32>& B,
                       const Vec2& R, const Vec2& u_min, const Vec2& u_max, double mu, DdpGains& gains,
                       const std::vector<Mat5>* W, std::vector<Mat5>* W_projected, int* n_projected) {
  const int N = static_cast<int>(A.size());
  Mat3 Vxx = c.lxx[N];
  Vec3 Vx = c.lx[N];
  gains.d1 = gains.d2 = 0.0;
  if (n_projected) *n_projected = 0;
  // One knot with stage Hessian Wk (nullptr: Gauss-Newton); false when its model is not usable.
  auto knot = [&](int k, const Mat5* Wk) {
    const Vec2 uk(u[2 * k], u[2 * k + 1]);
    const Vec3 Qx = c.lx[k] + A[k].transpose() * Vx;
    const Vec2 Qu = 2.0 * R.cwiseProduct(uk) + B[k].transpose() * Vx;
    const Mat32 VB = Vxx * B[k];
    Eigen::Matrix2d Quu = B[k].transpose() * VB;
    Mat23 Qux = VB.transpose() * A[k];
    Mat3 Qxx = A[k].transpose() * Vxx * A[k];
    if (Wk) {
      Qxx += Wk->topLeftCorner<3, 3>();
      Qux += Wk->bottomLeftCorner<2, 3>();
      Quu += Wk->bottomRightCorner<2, 2>();
    } else {  // Gauss-Newton: the cost's own curvature only
      Qxx += c.lxx[k];
      Quu.diagonal() += 2.0 * R;
    }
    Quu.diagonal().array() += mu;
    Vec2& kk = gains.k[k];
    Mat23& KK = gains.K[k];
    if (!knot_gains<3>(Quu, Qu, Qux, u_min - uk, u_max - uk, kk, KK)) return false;
    Vx = Qx + KK.transpose() * (Quu * kk) + KK.transpose() * Qu + Qux.transpose() * kk;
    Vxx = Qxx + KK.transpose() * Quu * KK + KK.transpose() * Qux + Qux.transpose() * KK;
    Vxx = 0.5 * (Vxx + Vxx.transpose()).eval();
    gains.d1 += kk.dot(Qu);
    gains.d2 += 0.5 * kk.dot(Quu * kk);
    return true;
  };
  for (int k = N - 1; k >= 0; --k) {
    if (knot(k, W ? &(*W)[k] : nullptr)) continue;
    if (!W || !W_projected) return false;
    // Where the exact stage model is not usable, its PSD projection is used at this knot only.
    Mat5& Wp = (*W_projected)[k];
    Wp = (*W)[k];
    project_psd(Wp);
    if (n_projected) ++*n_projected;
    if (!knot(k, &Wp)) return false;
  }
  return std::isfinite(gains.d1) && std::isfinite(gains.d2);
}

bool ddp_backward_pass_rate(const DdpStateCost& c, const double* u, const ShootingProblem& problem, double mu,
                            DdpGains& gains, const std::vector<Mat5>* W, std::vector<Mat5>* W_projected,
                            int* n_projected) {
  using Vec5 = Eigen::Matrix<double, 5, 1>;
  using Mat25 = Eigen::Matrix<double, 2, 5>;
  const Ocp& s = problem.settings();
  const std::vector<Mat3>& A = problem.A();
  const std::vector<Mat32>& B = problem.B();
  const int N = s.N;
  const Vec2 D2 = 2.0 * s.R_delta;
  // V over z = (x, p): the terminal cost does not see p.
  Vec5 Vz = Vec5::Zero();
  Mat5 Vzz = Mat5::Zero();
  Vz.head<3>() = c.lx[N];
  Vzz.topLeftCorner<3, 3>() = c.lxx[N];
  gains.d1 = gains.d2 = 0.0;
  if (n_projected) *n_projected = 0;
  auto knot = [&](int k, const Mat5* Wk) {
    const Vec2 uk(u[2 * k], u[2 * k + 1]);
    const Vec2 pk = k == 0 ? problem.previous_input() : Vec2(u[2 * k - 2], u[2 * k - 1]);
    const Vec3 Vx = Vz.head<3>();
    const Vec2 Vp = Vz.tail<2>();
    const Mat3 Vxx = Vzz.topLeftCorner<3, 3>();
    const Mat32 Vxp = Vzz.topRightCorner<3, 2>();
    const Eigen::Matrix2d Vpp = Vzz.bottomRightCorner<2, 2>();
    // z' = (F(x, u), u): dz'/dz = [[A, 0], [0, 0]], dz'/du = [B; I].
    const Mat32 VB = Vxx * B[k] + Vxp;  // the x rows of V_zz dz'/du
    const Vec2 Dd = D2.cwiseProduct(uk - pk);
    Vec5 Qz;
    Qz << c.lx[k] + A[k].transpose() * Vx, -Dd;
    const Vec2 Qu = 2.0 * s.R.cwiseProduct(uk) + Dd + B[k].transpose() * Vx + Vp;
    Eigen::Matrix2d Quu = B[k].transpose() * VB + Vxp.transpose() * B[k] + Vpp;
    Quu.diagonal() += D2;
    Mat25 Quz = Mat25::Zero();
    Quz.leftCols<3>() = VB.transpose() * A[k];
    Quz.rightCols<2>().diagonal() = -D2;
    Mat5 Qzz = Mat5::Zero();
    Qzz.topLeftCorner<3, 3>() = A[k].transpose() * Vxx * A[k];
    Qzz.bottomRightCorner<2, 2>().diagonal() = D2;
    if (Wk) {
      Qzz.topLeftCorner<3, 3>() += Wk->topLeftCorner<3, 3>();
      Quz.leftCols<3>() += Wk->bottomLeftCorner<2, 3>();
      Quu += Wk->bottomRightCorner<2, 2>();
    } else {
      Qzz.topLeftCorner<3, 3>() += c.lxx[k];
      Quu.diagonal() += 2.0 * s.R;
    }
    Quu.diagonal().array() += mu;
    Vec2 lo, hi;
    problem.rate_window(pk, lo, hi);
    Mat25 KK;
    Vec2& kk = gains.k[k];
    bool free[2];
    if (!knot_gains<5>(Quu, Qu, Quz, lo - uk, hi - uk, kk, KK, free)) return false;
    // An input held at its rate bound p_i -+ w_i moves with p_i (du_i = dp_i), it is not fixed:
    // its gain row is e_{p_i}, and a free input's gains take that in (the Schur complement).
    const Vec2 w = problem.rate_width();
    Mat25 Kc = Mat25::Zero();
    bool rate_held = false;
    for (int i = 0; i < 2; ++i) {
      if (free[i]) continue;
      const double u_new = uk[i] + kk[i];
      const bool at_rate_lo = pk[i] - w[i] > s.u_min[i] && u_new <= pk[i] - w[i];
      const bool at_rate_hi = pk[i] + w[i] < s.u_max[i] && u_new >= pk[i] + w[i];
      if (at_rate_lo || at_rate_hi) {
        Kc(i, 3 + i) = 1.0;
        rate_held = true;
      }
    }
    if (rate_held) {
      for (int i = 0; i < 2; ++i)
        if (!free[i]) KK.row(i) = Kc.row(i);
      for (int j = 0; j < 2; ++j)
        if (free[j] && !free[1 - j]) KK.row(j) = -(Quz.row(j) + Quu(j, 1 - j) * Kc.row(1 - j)) / Quu(j, j);
    }
    gains.K[k] = KK.leftCols<3>();
    gains.Kp[k] = KK.rightCols<2>();
    Vz = Qz + KK.transpose() * (Quu * kk) + KK.transpose() * Qu + Quz.transpose() * kk;
    Vzz = Qzz + KK.transpose() * Quu * KK + KK.transpose() * Quz + Quz.transpose() * KK;
    Vzz = 0.5 * (Vzz + Vzz.transpose()).eval();
    gains.d1 += kk.dot(Qu);
    gains.d2 += 0.5 * kk.dot(Quu * kk);
    return true;
  };
  for (int k = N - 1; k >= 0; --k) {
    if (knot(k, W ? &(*W)[k] : nullptr)) continue;
    if (!W || !W_projected) return false;
    Mat5& Wp = (*W_projected)[k];
    Wp = (*W)[k];
    project_psd(Wp);
    if (n_projected) ++*n_projected;
    if (!knot(k, &Wp)) return false;
  }
  return std::isfinite(gains.d1) && std::isfinite(gains.d2);
}

double ddp_slope(const DdpGains& gains, const double* grad, const std::vector<Mat3>& A, const std::vector<Mat32>& B) {
  // Linearized closed loop: du_k = k_k + K_k dx_k, dx_{k+1} = A_k dx_k + B_k du_k, dx_0 = 0.
  Vec3 dx = Vec3::Zero();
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

void feedback_rollout(ShootingProblem& problem, const std::vector<double>& u_ref, const std::vector<Vec3>& x_ref,
                      const std::vector<Mat23>& K, std::vector<double>& u) {
  const Ocp& s = problem.settings();
  u.resize(2 * static_cast<std::size_t>(s.N));
  Vec3 x = problem.initial_state();
  for (int k = 0; k < s.N; ++k) {
    Vec2 uk(u_ref[2 * k], u_ref[2 * k + 1]);
    // pose_difference: the plant's heading may have wrapped since the reference was made.
    if (!K.empty()) uk += K[k] * pose_difference(x, x_ref[k]);
    uk = uk.cwiseMax(s.u_min).cwiseMin(s.u_max);
    u[2 * k] = uk[0];
    u[2 * k + 1] = uk[1];
    if (k + 1 < s.N) x = problem.dynamics().step(s.integrator, s.dt, x, uk, nullptr, nullptr, k);
  }
}

void update_multipliers(ShootingProblem& problem, ObstaclePenalty& penalty, const double* z) {
  const int nob = static_cast<int>(problem.settings().obstacles.size());
  std::vector<double> g(problem.n_obstacle_rows());
  problem.obstacle_constraints(z, g.data(), nullptr);
  for (int k = 1; k <= problem.settings().N; ++k)
    for (int j = 0; j < nob; ++j) {
      double& mu = penalty.mu[k * nob + j];
      mu = std::max(0.0, mu + penalty.rho * g[(k - 1) * nob + j]);
    }
}

std::string box_ddp_unsupported(const Ocp& s, const BoxDdpOptions& o) {
  if (s.terminal != TerminalConstraint::None)
    return "box_ddp has no terminal constraint: set mpc.terminal_constraint.type = none, or use slsqp";
  if (s.x_min.array().isFinite().any() || s.x_max.array().isFinite().any())
    return "box_ddp has no state box: leave mpc.x_min/x_max null, or use slsqp";
  if (!s.obstacles.empty() && !(o.al_growth > 1.0 && o.al_rho > 0.0 && o.al_max_outer >= 1 && o.al_rho_max >= o.al_rho))
    return "box_ddp's augmented Lagrangian needs al.rho > 0, al.growth > 1, al.max_outer >= 1 and al.rho_max >= al.rho";
  if (o.hessian == BoxDdpOptions::Hessian::Exact && s.integrator != Integrator::Euler)
    return "box_ddp's exact second-order terms need mpc.integrator = euler (use mpc.solver.box_ddp.hessian = "
           "gauss_newton with rk4)";
  return "";
}

BoxDdpSolver::BoxDdpSolver(const Ocp& s, const BoxDdpOptions& o, const Mlp& mlp)
    : BoxDdpSolver(s, o, std::make_unique<NetworkDynamics>(mlp)) {}

BoxDdpSolver::BoxDdpSolver(const Ocp& s, const BoxDdpOptions& o, std::unique_ptr<Dynamics> dynamics)
    : s_(s), o_(o), problem_(s, std::move(dynamics)), u_(2 * s.N), u_new_(2 * s.N), grad_(2 * s.N), W_(s.N),
      W_psd_(s.N), rate_(s.has_rate_terms()) {
  if (const std::string why = box_ddp_unsupported(s, o); !why.empty()) throw std::invalid_argument(why);
  gains_.resize(s.N);
  // Every rollout (line search, Jacobians, stage Hessians) evaluates knot k in slot k's stages.
  problem_.dynamics().reserve_memo(s.N * Dynamics::memo_stages(s.integrator));
  trace_.reserve(static_cast<std::size_t>(std::max(0, o.max_iter)) *
                 (s.obstacles.empty() ? 1 : static_cast<std::size_t>(std::max(1, o.al_max_outer))));
}

void BoxDdpSolver::stage_hessians() {
  // Euler: F = x + dt f(x, u), so d^2 (lambda' F) = dt d^2 (lambda' f).
  const std::vector<Vec3>& xs = problem_.states();
  const std::vector<Mat3>& A = problem_.A();
  Vec3 lambda = lc_.lx[s_.N];
  Dynamics& dyn = problem_.dynamics();
  for (int k = s_.N - 1; k >= 0; --k) {
    Mat5& W = W_[k];
    dyn.memo_slot(k);  // the Jacobian rollout at u_ evaluated knot k there (Euler: one stage)
    dyn.f_hessian(xs[k], Vec2(u_[2 * k], u_[2 * k + 1]), lambda, W);
    W *= s_.dt;
    W.topLeftCorner<3, 3>() += lc_.lxx[k];
    W.diagonal().tail<2>() += 2.0 * s_.R;
    lambda = lc_.lx[k] + A[k].transpose() * lambda;
  }
  dyn.memo_slot(-1);
}

double BoxDdpSolver::forward(double alpha) {
  const std::vector<Vec3>& xs = problem_.states();
  Dynamics& dyn = problem_.dynamics();
  Vec3 x = problem_.initial_state();
  double J = 0.0, J_rate = 0.0;
  Vec2 p_new = problem_.previous_input(), p_old = p_new;  // p_k of the new and the nominal inputs
  for (int k = 0; k < s_.N; ++k) {
    const Vec2 uk(u_[2 * k], u_[2 * k + 1]);
    Vec2 un;
    if (!rate_) {
      un = (uk + alpha * gains_.k[k] + gains_.K[k] * (x - xs[k])).cwiseMax(s_.u_min).cwiseMin(s_.u_max);
    } else {
      Vec2 lo, hi;
      problem_.rate_window(p_new, lo, hi);
      un = (uk + alpha * gains_.k[k] + gains_.K[k] * (x - xs[k]) + gains_.Kp[k] * (p_new - p_old)).cwiseMax(lo).cwiseMin(hi);
      J_rate += problem_.rate_cost(un, p_new, nullptr);
      p_old = uk;
      p_new = un;
    }
    u_new_[2 * k] = un[0];
    u_new_[2 * k + 1] = un[1];
    J += problem_.state_cost(k, x, nullptr, nullptr) + un.dot(s_.R.cwiseProduct(un));
    x = dyn.step(s_.integrator, s_.dt, x, un, nullptr, nullptr, k);
  }
  if (rate_) J += J_rate;  // in ShootingProblem::cost's order
  J += problem_.state_cost(s_.N, x, nullptr, nullptr);
  ++rollouts_;
  return std::isfinite(J) ? J : INFINITY;
}

double BoxDdpSolver::projected_gradient() const {
  double m = 0.0;
  Vec2 wlo = s_.u_min, whi = s_.u_max;
  for (int i = 0; i < 2 * s_.N; ++i) {
    if (rate_ && i % 2 == 0)  // knot i/2's window after the knot before it
      problem_.rate_window(i == 0 ? problem_.previous_input() : Vec2(u_[i - 2], u_[i - 1]), wlo, whi);
    const double lo = wlo[i % 2], hi = whi[i % 2];
    double g = grad_[i];
    if (u_[i] <= lo) g = std::min(0.0, g);  // at the lower bound only a negative slope is a descent
    if (u_[i] >= hi) g = std::max(0.0, g);
    m = std::max(m, std::abs(g));
  }
  return m;
}

double BoxDdpSolver::direction(double mu, bool& projected) {
  ddp_state_cost(problem_, lc_);
  auto backward = [&](const std::vector<Mat5>* W, int* n_proj = nullptr) -> double {
    const bool ok = rate_ ? ddp_backward_pass_rate(lc_, u_.data(), problem_, mu, gains_, W, n_proj ? &W_psd_ : nullptr,
                                                   n_proj)
                          : ddp_backward_pass(lc_, u_.data(), problem_.A(), problem_.B(), s_.R, s_.u_min, s_.u_max, mu,
                                              gains_, W, n_proj ? &W_psd_ : nullptr, n_proj);
    if (!ok) return NAN;
    return ddp_slope(gains_, grad_.data(), problem_.A(), problem_.B());
  };
  if (o_.hessian != BoxDdpOptions::Hessian::Exact) return backward(nullptr);
  stage_hessians();
  int n_proj = 0;
  double slope = backward(&W_, &n_proj);
  projected = n_proj > 0;
  if (!(slope < 0.0)) {
    // The exact model gives no descent here: project every stage Hessian for this iteration.
    W_psd_ = W_;
    for (auto& W : W_psd_) project_psd(W);
    projected = true;
    slope = backward(&W_psd_);
  }
  return slope;
}

double BoxDdpSolver::minimize(double J, SolveResult& r) {
  const BoxDdpOptions& d = o_;
  r.status = SolveStatus::MaxEval;
  double mu = 0.0;
  auto raise = [&] {
    mu = mu == 0.0 ? d.reg_min : 10.0 * mu;
    return mu <= d.reg_max;
  };
  int it = 0;
  for (; it < d.max_iter; ++it) {
    const double scale = std::max(1.0, J);
    if (projected_gradient() <= d.grad_tol * scale) {
      r.status = SolveStatus::Ok;
      break;
    }
    bool projected = false;
    const double slope = direction(mu, projected);
    const bool ok = std::isfinite(slope);
    // The first-order gain of a full, unregularized step is negligible: converged
    // (relative-decrease test; with mu > 0 a small slope only means a short step).
    if (ok && mu == 0.0 && slope <= 0.0 && -slope <= d.ftol_rel * scale) {
      r.status = SolveStatus::Ok;
      break;
    }
    double alpha = 1.0, J_new = INFINITY;
    bool accepted = false;
    if (ok && slope < 0.0) {  // an ascent direction (indefinite model) is not searched: raise mu
      for (int ls = 0; ls < d.line_search_steps; ++ls, alpha *= 0.5) {
        J_new = forward(alpha);
        if (ddp_accept(J, J_new, -alpha * slope, d.accept)) {
          accepted = true;
          break;
        }
      }
    }
    if (!accepted) {
      trace_.push_back({J, 0.0, mu, ok ? -slope : 0.0, 0.0, projected});
      if (!raise()) {
        r.status = SolveStatus::Roundoff;
        break;
      }
      continue;
    }
    trace_.push_back({J, alpha, mu, -alpha * slope, J - J_new, projected});
    std::swap(u_, u_new_);
    ++rollouts_;
    J = problem_.cost(u_.data(), grad_.data());  // the accepted point with its Jacobians
    // Levenberg-Marquardt: relax after a full step, tighten after a short one.
    if (alpha == 1.0) mu = mu / 4.0 < d.reg_min ? 0.0 : mu / 4.0;
    else if (alpha < 0.25) mu = std::max(d.reg_min, 4.0 * mu);
    if (mu > d.reg_max) {  // only ever shorter steps: stalled (as when no step is accepted)
      ++it;
      r.status = SolveStatus::Roundoff;
      break;
    }
  }
  r.iterations += it;
  if (r.status == SolveStatus::MaxEval && projected_gradient() <= d.grad_tol * std::max(1.0, J))
    r.status = SolveStatus::Ok;
  return J;
}

SolveResult BoxDdpSolver::solve(const std::vector<double>& warm, const std::vector<double>& fallback) {
  const int n = 2 * s_.N;
  const BoxDdpOptions& d = o_;
  SolveResult r;
  trace_.clear();
  rollouts_ = 0;
  gains_.resize(s_.N);  // no gains from an earlier solve: zero until a backward pass runs
  gains_.rate = rate_;
  const bool constrained = !s_.obstacles.empty();
  if (constrained) {
    al_.mu.assign(static_cast<std::size_t>(s_.N + 1) * s_.obstacles.size(), 0.0);
    al_.rho = d.al_rho;
    problem_.set_penalty(&al_);
  }
  auto load = [&](const std::vector<double>& src) {
    Vec2 lo = s_.u_min, hi = s_.u_max;
    for (int i = 0; i < n; ++i) {
      // With a rate limit, each knot inside its window after the (loaded) knot before it.
      if (rate_ && i % 2 == 0) problem_.rate_window(i == 0 ? problem_.previous_input() : Vec2(u_[i - 2], u_[i - 1]), lo, hi);
      u_[i] = std::clamp(std::isfinite(src[i]) ? src[i] : 0.0, lo[i % 2], hi[i % 2]);
    }
    ++rollouts_;
    const double J = problem_.cost(u_.data(), grad_.data());
    const bool ok = std::isfinite(J) && std::all_of(grad_.begin(), grad_.end(), [](double g) { return std::isfinite(g); });
    return ok ? J : NAN;
  };
  double J = load(warm);
  if (!std::isfinite(J)) {
    J = load(fallback);
    r.status = SolveStatus::NonFinite;
    r.message = "non-finite cost or gradient at the warm start";
  } else if (!constrained) {
    minimize(J, r);
  } else {
    // Augmented Lagrangian outer loop (box_ddp.hpp).
    double viol = problem_.obstacle_violation(u_.data());
    for (int outer = 0; outer < d.al_max_outer; ++outer) {
      minimize(J, r);
      const double before = viol;
      viol = problem_.obstacle_violation(u_.data());
      r.outer_iterations = outer + 1;
      if (viol <= s_.obstacle_tol && r.status == SolveStatus::Ok) break;
      // Stop at the cap; or when rho is at its cap and the violation no longer falls (by 10 %):
      // the problem is infeasible here, and more multiplier updates only grow mu.
      const bool stalled = al_.rho >= d.al_rho_max && viol > 0.9 * before;
      if (outer + 1 == d.al_max_outer || stalled) {
        // Infeasible at the end: stalled at the penalty cap, or out of outer iterations.
        if (viol > s_.obstacle_tol && status_usable(r.status)) r.status = stalled ? SolveStatus::Roundoff : SolveStatus::MaxEval;
        break;
      }
      update_multipliers(problem_, al_, u_.data());
      if (viol > 0.25 * before) al_.rho = std::min(d.al_rho_max, al_.rho * d.al_growth);
      problem_.set_penalty(&al_);  // the changed penalty: no cached cost survives it
      ++rollouts_;
      J = problem_.cost(u_.data(), grad_.data());  // the augmented cost under the new mu, rho
    }
    problem_.set_penalty(nullptr);
  }
  r.evaluations = rollouts_;
  r.u = u_;
  r.cost = problem_.cost(u_.data(), nullptr);  // last: problem().states() is the rollout of r.u
  if (!std::isfinite(r.cost)) r.status = SolveStatus::NonFinite;
  r.terminal_violation = 0.0;
  r.terminal_met = true;
  r.obstacle_violation = problem_.obstacle_violation(u_.data());
  return r;
}

}  // namespace dmpc
