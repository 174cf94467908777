#include "dropout_mpc/mpc/box_ddp.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "dropout_mpc/mpc/kkt.hpp"
#include "dropout_mpc/util/angles.hpp"

namespace dmpc {

template <int NX>
void feedback_rollout(ShootingProblemT<NX>& problem, const std::vector<double>& u_ref,
                      const std::vector<VecN<NX>>& x_ref, const std::vector<MatN<2, NX>>& K, std::vector<double>& u) {
  const OcpT<NX>& s = problem.settings();
  u.resize(2 * static_cast<std::size_t>(s.N));
  VecN<NX> x = problem.initial_state();
  for (int k = 0; k < s.N; ++k) {
    Vec2 uk(u_ref[2 * k], u_ref[2 * k + 1]);
    // pose_difference: the plant's heading may have wrapped since the reference was made.
    if (!K.empty()) uk += K[k] * state_error<NX>(x, x_ref[k]);
    uk = uk.cwiseMax(s.u_min).cwiseMin(s.u_max);
    u[2 * k] = uk[0];
    u[2 * k + 1] = uk[1];
    if (k + 1 < s.N) x = problem.dynamics().step(s.integrator, s.dt, x, uk, nullptr, nullptr, k);
  }
}

template <int NX>
void update_multipliers(ShootingProblemT<NX>& problem, ObstaclePenalty& penalty, const double* z) {
  const int nob = static_cast<int>(problem.settings().obstacles.size());
  std::vector<double> g(problem.n_obstacle_rows());
  problem.obstacle_constraints(z, g.data(), nullptr);
  for (int k = 1; k <= problem.settings().N; ++k)
    for (int j = 0; j < nob; ++j) {
      double& mu = penalty.mu[k * nob + j];
      mu = std::max(0.0, mu + penalty.rho * g[(k - 1) * nob + j]);
    }
}

template <int NX>
std::string box_ddp_unsupported(const OcpT<NX>& s, const BoxDdpOptions& o) {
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

template <int NX>
BoxDdpSolverT<NX>::BoxDdpSolverT(const OcpT<NX>& s, const BoxDdpOptions& o, const Mlp& mlp)
    : BoxDdpSolverT(s, o, network_dynamics<NX>(mlp)) {}

template <int NX>
BoxDdpSolverT<NX>::BoxDdpSolverT(const OcpT<NX>& s, const BoxDdpOptions& o, std::unique_ptr<DynamicsT<NX>> dynamics)
    : s_(s),
      o_(o),
      problem_(s, std::move(dynamics)),
      u_(2 * s.N),
      u_new_(2 * s.N),
      grad_(2 * s.N),
      d_(2 * s.N),
      W_(s.N),
      W_psd_(s.N),
      rate_(s.has_rate_terms()) {
  if (const std::string why = box_ddp_unsupported(s, o); !why.empty()) throw std::invalid_argument(why);
  gains_.resize(s.N);
  // Every rollout (line search, Jacobians, stage Hessians) evaluates knot k in slot k's stages.
  problem_.dynamics().reserve_memo(s.N * DynamicsT<NX>::memo_stages(s.integrator));
  trace_.reserve(static_cast<std::size_t>(std::max(0, o.max_iter)) *
                 (s.obstacles.empty() ? 1 : static_cast<std::size_t>(std::max(1, o.al_max_outer))));
}

template <int NX>
void BoxDdpSolverT<NX>::stage_hessians() {
  // Euler: F = x + dt f(x, u), so d^2 (lambda' F) = dt d^2 (lambda' f).
  const std::vector<VecX>& xs = problem_.states();
  const std::vector<MatX>& A = problem_.A();
  VecX lambda = lc_.lx[s_.N];
  DynamicsT<NX>& dyn = problem_.dynamics();
  for (int k = s_.N - 1; k >= 0; --k) {
    MatZ& W = W_[k];
    dyn.memo_slot(k);  // the Jacobian rollout at u_ evaluated knot k there (Euler: one stage)
    dyn.f_hessian(xs[k], Vec2(u_[2 * k], u_[2 * k + 1]), lambda, W);
    W *= s_.dt;
    W.template topLeftCorner<NX, NX>() += lc_.lxx[k];
    W.diagonal().template tail<2>() += 2.0 * s_.R;
    lambda = lc_.lx[k] + A[k].transpose() * lambda;
  }
  dyn.memo_slot(-1);
}

template <int NX>
double BoxDdpSolverT<NX>::forward(double alpha) {
  const std::vector<VecX>& xs = problem_.states();
  DynamicsT<NX>& dyn = problem_.dynamics();
  VecX x = problem_.initial_state();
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
      un = (uk + alpha * gains_.k[k] + gains_.K[k] * (x - xs[k]) + gains_.Kp[k] * (p_new - p_old))
               .cwiseMax(lo)
               .cwiseMin(hi);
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

template <int NX>
bool BoxDdpSolverT<NX>::stationary(double J, bool at_end) const {
  const double tol = o_.grad_tol * std::max(1.0, J);
  if (!rate_) return projected_gradient() <= tol;
  // Rate limits couple neighbouring knots, so the per-knot projected gradient is no first-order
  // test there (it can read large at a KKT point, and small at a point that is not one). The KKT
  // residual (kkt.hpp) takes the multipliers jointly; it costs a small NNLS per input, so inside
  // the loop it only confirms what the per-knot test suggests, and at the end it decides alone.
  if (!at_end && projected_gradient() > tol) return false;
  return box_rate_kkt_residual(u_.data(), grad_.data(), s_.N, s_.u_min, s_.u_max, problem_.previous_input(),
                               problem_.rate_width()) <= tol;
}

template <int NX>
void BoxDdpSolverT<NX>::clamp_to_windows(std::vector<double>& u) const {
  Vec2 lo = s_.u_min, hi = s_.u_max;
  for (int i = 0; i < 2 * s_.N; ++i) {
    if (rate_ && i % 2 == 0)
      problem_.rate_window(i == 0 ? problem_.previous_input() : Vec2(u[i - 2], u[i - 1]), lo, hi);
    u[i] = std::clamp(u[i], lo[i % 2], hi[i % 2]);
  }
}

template <int NX>
double BoxDdpSolverT<NX>::projected_gradient() const {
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

template <int NX>
double BoxDdpSolverT<NX>::direction(double mu, bool& projected) {
  ddp_state_cost(problem_, lc_);
  auto backward = [&](const std::vector<MatZ>* W, int* n_proj = nullptr) -> double {
    const bool ok =
        rate_ ? ddp_backward_pass_rate(lc_, u_.data(), problem_, mu, gains_, W, n_proj ? &W_psd_ : nullptr, n_proj)
              : ddp_backward_pass(lc_, u_.data(), problem_.A(), problem_.B(), s_.R, s_.u_min, s_.u_max, mu, gains_, W,
                                  n_proj ? &W_psd_ : nullptr, n_proj);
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

template <int NX>
double BoxDdpSolverT<NX>::minimize(double J, SolveResult& r) {
  const BoxDdpOptions& d = o_;
  r.status = SolveStatus::MaxEval;
  double mu = 0.0;
  auto raise = [&] {
    mu = mu == 0.0 ? d.reg_min : 10.0 * mu;
    return mu <= d.reg_max;
  };
  int it = 0;
  bool polished = false;
  for (; it < d.max_iter; ++it) {
    const double scale = std::max(1.0, J);
    if (stationary(J, false)) {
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
      if (rate_ && !polished && mu >= d.polish_mu) {
        // A stall at a rate chain (polish's note) only ends at reg_max, 10 rollouts per raise:
        // polish here, and go on with DDP from its iterate if that does not end converged.
        polished = true;
        J = polish(J, r);
        if (r.status == SolveStatus::Ok) break;
      }
      if (!raise()) {
        r.status = rate_ && stationary(J, true) ? SolveStatus::Ok : SolveStatus::Roundoff;
        break;
      }
      continue;
    }
    trace_.push_back({J, alpha, mu, -alpha * slope, J - J_new, projected});
    std::swap(u_, u_new_);
    ++rollouts_;
    J = problem_.cost(u_.data(), grad_.data());  // the accepted point with its Jacobians
    // Levenberg-Marquardt: relax after a full step, tighten after a short one.
    if (alpha == 1.0)
      mu = mu / 4.0 < d.reg_min ? 0.0 : mu / 4.0;
    else if (alpha < 0.25)
      mu = std::max(d.reg_min, 4.0 * mu);
    if (mu > d.reg_max) {  // only ever shorter steps: stalled (as when no step is accepted)
      ++it;
      r.status = rate_ && stationary(J, true) ? SolveStatus::Ok : SolveStatus::Roundoff;
      break;
    }
  }
  r.iterations += it;
  if (r.status == SolveStatus::MaxEval && stationary(J, true)) r.status = SolveStatus::Ok;
  if (rate_ && r.status == SolveStatus::Roundoff) J = polish(J, r);
  return J;
}

template <int NX>
double BoxDdpSolverT<NX>::polish(double J, SolveResult& r) {
  const BoxDdpOptions& d = o_;
  for (int step = 0; step < kPolishSteps; ++step) {
    // The model at u_: problem_'s cached rollout is u_'s, with its Jacobians (cost() with grad_).
    ddp_state_cost(problem_, lc_);
    const std::vector<MatZ>* W = nullptr;
    if (d.hessian == BoxDdpOptions::Hessian::Exact) {
      stage_hessians();
      W = &W_;
    }
    const double slope = rate_qp_step(problem_, lc_, W, u_.data(), grad_.data(), d_);
    if (!(slope < 0.0)) break;
    bool accepted = false;
    double alpha = 1.0;
    for (int ls = 0; ls < d.line_search_steps && !accepted; ++ls, alpha *= 0.5) {
      // Feasible for every alpha in [0, 1]; the window clamp only removes rounding.
      for (int i = 0; i < 2 * s_.N; ++i) u_new_[i] = u_[i] + alpha * d_[i];
      clamp_to_windows(u_new_);
      ++rollouts_;
      accepted = ddp_accept(J, problem_.cost(u_new_.data(), nullptr), -alpha * slope, d.accept);
    }
    if (!accepted) {
      problem_.cost(u_.data(), grad_.data());  // back to u_'s rollout
      break;
    }
    std::swap(u_, u_new_);
    ++rollouts_;
    ++r.iterations;
    J = problem_.cost(u_.data(), grad_.data());
    if (stationary(J, true)) {
      r.status = SolveStatus::Ok;
      break;
    }
  }
  return J;
}

template <int NX>
double BoxDdpSolverT<NX>::augmented_lagrangian(double J, SolveResult& r) {
  const BoxDdpOptions& d = o_;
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
      if (viol > s_.obstacle_tol && status_usable(r.status))
        r.status = stalled ? SolveStatus::Roundoff : SolveStatus::MaxEval;
      break;
    }
    update_multipliers(problem_, al_, u_.data());
    if (viol > 0.25 * before) al_.rho = std::min(d.al_rho_max, al_.rho * d.al_growth);
    problem_.set_penalty(&al_);  // the changed penalty: no cached cost survives it
    ++rollouts_;
    J = problem_.cost(u_.data(), grad_.data());  // the augmented cost under the new mu, rho
  }
  return J;
}

template <int NX>
void BoxDdpSolverT<NX>::reset_penalty() {
  al_.mu.assign(static_cast<std::size_t>(s_.N + 1) * s_.obstacles.size(), 0.0);
  al_.rho = o_.al_rho;
  problem_.set_penalty(&al_);
}

template <int NX>
double BoxDdpSolverT<NX>::load(const std::vector<double>& src) {
  for (int i = 0; i < 2 * s_.N; ++i) u_[i] = std::isfinite(src[i]) ? src[i] : 0.0;
  clamp_to_windows(u_);
  ++rollouts_;
  const double J = problem_.cost(u_.data(), grad_.data());
  const bool ok =
      std::isfinite(J) && std::all_of(grad_.begin(), grad_.end(), [](double g) { return std::isfinite(g); });
  return ok ? J : NAN;
}

template <int NX>
void BoxDdpSolverT<NX>::restart_at_corners(SolveResult& r) {
  // The augmented Lagrangian ended infeasible from the warm start. An obstacle row at knot 1
  // depends on u_0 alone, and a margin's violation is concave in the position, so its least
  // value over u_0's box sits near a corner. Of the box's corners, each held over the horizon
  // (ramped in by the rate windows), those whose knot 1 clears the margins are candidates; the
  // augmented Lagrangian restarts from each, least violating first, until one ends converged and
  // feasible. No candidate, or none that ends so: infeasible, with the warm start's end.
  const int nob = static_cast<int>(s_.obstacles.size());
  std::vector<double> g(static_cast<std::size_t>(problem_.n_obstacle_rows()));
  std::vector<std::pair<double, std::vector<double>>> starts;
  for (int c = 0; c < 4; ++c) {
    const double a = (c & 1) ? s_.u_max[0] : s_.u_min[0], b = (c & 2) ? s_.u_max[1] : s_.u_min[1];
    std::vector<double> guess(2 * s_.N);
    for (int k = 0; k < s_.N; ++k) guess[2 * k] = a, guess[2 * k + 1] = b;
    clamp_to_windows(guess);
    ++rollouts_;
    problem_.obstacle_constraints(guess.data(), g.data(), nullptr);
    if (*std::max_element(g.begin(), g.begin() + nob) <= s_.obstacle_tol)
      starts.emplace_back(*std::max_element(g.begin(), g.end()), std::move(guess));
  }
  std::stable_sort(starts.begin(), starts.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  r.status = SolveStatus::Infeasible;
  const std::vector<double> u0 = u_;
  for (const auto& [least, start] : starts) {
    reset_penalty();
    const double J = load(start);
    if (!std::isfinite(J)) continue;
    SolveResult rc;
    augmented_lagrangian(J, rc);
    r.iterations += rc.iterations;
    problem_.set_penalty(nullptr);
    if (rc.status == SolveStatus::Ok && problem_.obstacle_violation(u_.data()) <= s_.obstacle_tol) {
      r.status = SolveStatus::Ok;
      r.outer_iterations = rc.outer_iterations;
      return;
    }
  }
  problem_.set_penalty(nullptr);
  u_ = u0;  // no feasible end found: the warm start's, the least violating near it
}

template <int NX>
SolveResult BoxDdpSolverT<NX>::solve(const std::vector<double>& warm, const std::vector<double>& fallback) {
  SolveResult r;
  trace_.clear();
  rollouts_ = 0;
  gains_.resize(s_.N);  // no gains from an earlier solve: zero until a backward pass runs
  gains_.rate = rate_;
  const bool constrained = !s_.obstacles.empty();
  if (constrained) reset_penalty();
  double J = load(warm);
  if (!std::isfinite(J)) {
    J = load(fallback);
    r.status = SolveStatus::NonFinite;
    r.message = "non-finite cost or gradient at the warm start";
  } else if (!constrained) {
    minimize(J, r);
  } else {
    augmented_lagrangian(J, r);
    if (restarts_ && problem_.obstacle_violation(u_.data()) > s_.obstacle_tol && status_usable(r.status))
      restart_at_corners(r);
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

template class BoxDdpSolverT<3>;
template class BoxDdpSolverT<5>;
#define DMPC_INSTANTIATE(NX)                                                                                          \
  template void feedback_rollout<NX>(ShootingProblemT<NX>&, const std::vector<double>&, const std::vector<VecN<NX>>&, \
                                     const std::vector<MatN<2, NX>>&, std::vector<double>&);                          \
  template void update_multipliers<NX>(ShootingProblemT<NX>&, ObstaclePenalty&, const double*);                       \
  template std::string box_ddp_unsupported<NX>(const OcpT<NX>&, const BoxDdpOptions&);
DMPC_INSTANTIATE(3)
DMPC_INSTANTIATE(5)
#undef DMPC_INSTANTIATE

}  // namespace dmpc
