#include "dropout_mpc/mpc/solver.hpp"

#include <algorithm>
#include <cmath>

#include "dropout_mpc/mpc/box_ddp.hpp"

namespace dmpc {

std::string status_name(SolveStatus s) {
  switch (s) {
    case SolveStatus::Ok: return "ok";
    case SolveStatus::MaxEval: return "maxeval";
    case SolveStatus::MaxTime: return "maxtime";
    case SolveStatus::Roundoff: return "roundoff";
    case SolveStatus::Failed: return "failed";
    case SolveStatus::NonFinite: return "nonfinite";
  }
  return "?";
}

bool status_usable(SolveStatus s) {
  return s == SolveStatus::Ok || s == SolveStatus::MaxEval || s == SolveStatus::MaxTime || s == SolveStatus::Roundoff;
}

namespace {
bool all_finite(const double* v, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}
}  // namespace

SlsqpSolver::SlsqpSolver(const MpcSettings& s, const Mlp& mlp) : SlsqpSolver(s, std::make_unique<NetworkDynamics>(mlp)) {}

SlsqpSolver::SlsqpSolver(const MpcSettings& s, std::unique_ptr<Dynamics> dynamics)
    : problem_(s, std::move(dynamics)),
      opt_(nlopt::LD_SLSQP, 2 * s.n_blocks()),
      lb_(2 * s.n_blocks()),
      ub_(2 * s.n_blocks()),
      best_(2 * s.n_blocks()),
      scale_(s.objective_scale) {
  for (int b = 0; b < s.n_blocks(); ++b) {
    lb_[2 * b] = s.u_min[0];
    lb_[2 * b + 1] = s.u_min[1];
    ub_[2 * b] = s.u_max[0];
    ub_[2 * b + 1] = s.u_max[1];
  }
  opt_.set_lower_bounds(lb_);
  opt_.set_upper_bounds(ub_);
  opt_.set_min_objective(&SlsqpSolver::objective_cb, this);
  if (problem_.n_terminal() > 0) {
    const std::vector<double> tol(problem_.n_terminal(), s.terminal_tol);
    if (s.terminal == TerminalConstraint::Equality)
      opt_.add_equality_mconstraint(&SlsqpSolver::terminal_cb, this, tol);
    else
      opt_.add_inequality_mconstraint(&SlsqpSolver::terminal_cb, this, tol);
  }
  if (problem_.n_state_box() > 0)
    opt_.add_inequality_mconstraint(&SlsqpSolver::box_cb, this, std::vector<double>(problem_.n_state_box(), 1e-8));
  if (problem_.n_obstacle_rows() > 0)
    opt_.add_inequality_mconstraint(&SlsqpSolver::obstacle_cb, this,
                                    std::vector<double>(problem_.n_obstacle_rows(), 0.1 * s.obstacle_tol));
  if (s.xtol_rel > 0) opt_.set_xtol_rel(s.xtol_rel);
  if (s.ftol_rel > 0) opt_.set_ftol_rel(s.ftol_rel);
  if (s.maxeval > 0) opt_.set_maxeval(s.maxeval);
  if (s.maxtime > 0) opt_.set_maxtime(s.maxtime);
}

double SlsqpSolver::objective_cb(unsigned n, const double* x, double* grad, void* data) {
  auto* self = static_cast<SlsqpSolver*>(data);
  ++self->evals_;
  double J = self->problem_.cost(x, grad);
  // A non-finite value or gradient can make SLSQP hang or return NaN: stop the solve instead.
  if (!std::isfinite(J) || (grad && !all_finite(grad, n))) {
    self->nonfinite_ = true;
    throw nlopt::forced_stop();
  }
  if (J < self->best_cost_) {
    self->best_cost_ = J;
    std::copy(x, x + n, self->best_.begin());
  }
  if (self->scale_ != 1.0) {
    J *= self->scale_;
    if (grad)
      for (unsigned i = 0; i < n; ++i) grad[i] *= self->scale_;
  }
  return J;
}

void SlsqpSolver::stop_if_nonfinite(std::size_t m, const double* result, std::size_t n, const double* grad) {
  // A non-finite constraint can make SLSQP hang or return NaN: stop the solve instead.
  if (!all_finite(result, m) || (grad && !all_finite(grad, m * n))) {
    nonfinite_ = true;
    throw nlopt::forced_stop();
  }
}

void SlsqpSolver::terminal_cb(unsigned m, double* result, unsigned n, const double* x, double* grad, void* data) {
  auto* self = static_cast<SlsqpSolver*>(data);
  self->problem_.terminal(x, result, grad);
  self->stop_if_nonfinite(m, result, n, grad);
}

void SlsqpSolver::box_cb(unsigned m, double* result, unsigned n, const double* x, double* grad, void* data) {
  auto* self = static_cast<SlsqpSolver*>(data);
  self->problem_.state_box(x, result, grad);
  self->stop_if_nonfinite(m, result, n, grad);
}

void SlsqpSolver::obstacle_cb(unsigned m, double* result, unsigned n, const double* x, double* grad, void* data) {
  auto* self = static_cast<SlsqpSolver*>(data);
  self->problem_.obstacle_constraints(x, result, grad);
  self->stop_if_nonfinite(m, result, n, grad);
}

SolveResult SlsqpSolver::solve(const std::vector<double>& warm, const std::vector<double>& fallback) {
  const int n = problem_.n();
  SolveResult r;
  std::vector<double> x(n), fb(n);
  problem_.to_decision(warm.data(), x.data());
  problem_.to_decision(fallback.data(), fb.data());
  for (int i = 0; i < n; ++i) x[i] = std::clamp(std::isfinite(x[i]) ? x[i] : 0.0, lb_[i], ub_[i]);
  best_cost_ = INFINITY;
  evals_ = 0;
  nonfinite_ = false;
  double f = NAN;
  bool iterate_ok = true;
  try {
    const nlopt::result res = opt_.optimize(x, f);
    r.status = (res == nlopt::MAXEVAL_REACHED) ? SolveStatus::MaxEval
               : (res == nlopt::MAXTIME_REACHED) ? SolveStatus::MaxTime
                                                 : SolveStatus::Ok;
  } catch (const nlopt::roundoff_limited& e) {
    // NLopt passes SLSQP no accuracy of its own; roundoff is its usual way to stop and the
    // iterate is normally usable.
    r.status = SolveStatus::Roundoff;
  } catch (const nlopt::forced_stop& e) {
    r.status = SolveStatus::NonFinite;
    iterate_ok = false;
    r.message = "non-finite cost, constraint or gradient";
  } catch (const std::exception& e) {
    r.status = SolveStatus::Failed;
    iterate_ok = false;
    r.message = e.what();
  }
  r.evaluations = evals_;
  if (iterate_ok && !all_finite(x.data(), n)) {
    r.status = SolveStatus::NonFinite;
    iterate_ok = false;
  }
  if (!iterate_ok) {
    // Fallback: the best finite iterate SLSQP evaluated, else the caller's (shifted) solution.
    if (std::isfinite(best_cost_)) x = best_;
    else x = fb;
    for (int i = 0; i < n; ++i) x[i] = std::clamp(std::isfinite(x[i]) ? x[i] : 0.0, lb_[i], ub_[i]);
  }
  r.u.resize(2 * problem_.settings().N);
  problem_.to_knots(x.data(), r.u.data());
  r.terminal_violation = problem_.terminal_violation(x.data());
  r.obstacle_violation = problem_.obstacle_violation(x.data());
  r.cost = problem_.cost(x.data(), nullptr);  // last: problem().states() is the rollout of r.u
  if (!std::isfinite(r.cost)) r.status = SolveStatus::NonFinite;
  r.terminal_met = !(r.terminal_violation > problem_.settings().terminal_tol);  // NaN counts as not met
  return r;
}

std::unique_ptr<MemberSolver> make_member_solver(const MpcSettings& s, std::unique_ptr<Dynamics> dynamics) {
  if (s.method == SolverMethod::BoxDdp) return std::make_unique<BoxDdpSolver>(s, std::move(dynamics));
  return std::make_unique<SlsqpSolver>(s, std::move(dynamics));
}

std::unique_ptr<MemberSolver> make_member_solver(const MpcSettings& s, const Mlp& mlp) {
  return make_member_solver(s, std::make_unique<NetworkDynamics>(mlp));
}

}  // namespace dmpc
