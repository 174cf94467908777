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

bool SlsqpDriver::all_finite(const double* v, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}

SlsqpSolver::SlsqpSolver(const Ocp& s, const SlsqpOptions& o, const Mlp& mlp)
    : SlsqpSolver(s, o, std::make_unique<NetworkDynamics>(mlp)) {}

SlsqpDriver::SlsqpDriver(const Ocp& s, const SlsqpOptions& o, int n) : opt(nlopt::LD_SLSQP, n), lb(n), ub(n), best(n) {
  for (int b = 0; b < n / 2; ++b) {
    lb[2 * b] = s.u_min[0];
    lb[2 * b + 1] = s.u_min[1];
    ub[2 * b] = s.u_max[0];
    ub[2 * b + 1] = s.u_max[1];
  }
  opt.set_lower_bounds(lb);
  opt.set_upper_bounds(ub);
  if (o.xtol_rel > 0) opt.set_xtol_rel(o.xtol_rel);
  if (o.ftol_rel > 0) opt.set_ftol_rel(o.ftol_rel);
  if (o.maxeval > 0) opt.set_maxeval(o.maxeval);
  if (o.maxtime > 0) opt.set_maxtime(o.maxtime);
}

void SlsqpDriver::record(const double* x, double J) {
  if (J < best_cost) {
    best_cost = J;
    std::copy(x, x + best.size(), best.begin());
  }
}

SolveStatus SlsqpDriver::run(std::vector<double>& x, const std::vector<double>& fallback, std::string& message) {
  const std::size_t n = x.size();
  auto into_box = [&] {  // non-finite entries become 0 first
    for (std::size_t i = 0; i < n; ++i) x[i] = std::clamp(std::isfinite(x[i]) ? x[i] : 0.0, lb[i], ub[i]);
  };
  into_box();
  best_cost = INFINITY;
  evals = 0;
  double f = NAN;
  bool iterate_ok = true;
  SolveStatus status;
  try {
    const nlopt::result res = opt.optimize(x, f);
    status = res == nlopt::MAXEVAL_REACHED ? SolveStatus::MaxEval
             : res == nlopt::MAXTIME_REACHED ? SolveStatus::MaxTime
                                             : SolveStatus::Ok;
  } catch (const nlopt::roundoff_limited&) {
    // NLopt passes SLSQP no accuracy of its own; roundoff is its usual way to stop and the
    // iterate is normally usable.
    status = SolveStatus::Roundoff;
  } catch (const nlopt::forced_stop&) {
    status = SolveStatus::NonFinite;
    iterate_ok = false;
    message = "non-finite cost, constraint or gradient";
  } catch (const std::exception& e) {
    status = SolveStatus::Failed;
    iterate_ok = false;
    message = e.what();
  }
  if (iterate_ok && !all_finite(x.data(), n)) {
    status = SolveStatus::NonFinite;
    iterate_ok = false;
  }
  if (!iterate_ok) {
    // Fallback: the best finite iterate SLSQP evaluated, else the caller's (shifted) solution.
    x = std::isfinite(best_cost) ? best : fallback;
    into_box();
  }
  return status;
}

SlsqpSolver::SlsqpSolver(const Ocp& s, const SlsqpOptions& o, std::unique_ptr<Dynamics> dynamics)
    : problem_(s, std::move(dynamics), o.blocking), d_(s, o, 2 * o.blocking.n_blocks(s.N)), scale_(o.objective_scale) {
  nlopt::opt& opt_ = d_.opt;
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
  if (problem_.n_rate_rows() > 0)
    opt_.add_inequality_mconstraint(&SlsqpSolver::rate_cb, this, std::vector<double>(problem_.n_rate_rows(), 1e-9));
}

void SlsqpSolver::rate_cb(unsigned m, double* result, unsigned n, const double* x, double* grad, void* data) {
  auto* self = static_cast<SlsqpSolver*>(data);
  self->problem_.rate_constraints(x, result, grad);
  self->stop_if_nonfinite(m, result, n, grad);
}

double SlsqpSolver::objective_cb(unsigned n, const double* x, double* grad, void* data) {
  auto* self = static_cast<SlsqpSolver*>(data);
  ++self->d_.evals;
  double J = self->problem_.cost(x, grad);
  // A non-finite value or gradient can make SLSQP hang or return NaN: stop the solve instead.
  if (!std::isfinite(J) || (grad && !SlsqpDriver::all_finite(grad, n))) throw nlopt::forced_stop();
  self->d_.record(x, J);
  if (self->scale_ != 1.0) {
    J *= self->scale_;
    if (grad)
      for (unsigned i = 0; i < n; ++i) grad[i] *= self->scale_;
  }
  return J;
}

void SlsqpSolver::stop_if_nonfinite(std::size_t m, const double* result, std::size_t n, const double* grad) {
  // A non-finite constraint can make SLSQP hang or return NaN: stop the solve instead.
  if (!SlsqpDriver::all_finite(result, m) || (grad && !SlsqpDriver::all_finite(grad, m * n))) throw nlopt::forced_stop();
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

std::vector<double> SlsqpDriver::solve(const ShootingProblem& p, const std::vector<double>& warm,
                                       const std::vector<double>& fallback, SolveResult& r) {
  const int n = p.n();
  std::vector<double> x(n), fb(n);
  p.to_decision(warm.data(), x.data());
  p.to_decision(fallback.data(), fb.data());
  r.status = run(x, fb, r.message);
  r.evaluations = evals;
  r.u.resize(2 * p.settings().N);
  p.to_knots(x.data(), r.u.data());
  return x;
}

SolveResult SlsqpSolver::solve(const std::vector<double>& warm, const std::vector<double>& fallback) {
  SolveResult r;
  const std::vector<double> x = d_.solve(problem_, warm, fallback, r);
  r.terminal_violation = problem_.terminal_violation(x.data());
  r.obstacle_violation = problem_.obstacle_violation(x.data());
  r.cost = problem_.cost(x.data(), nullptr);  // last: problem().states() is the rollout of r.u
  if (!std::isfinite(r.cost)) r.status = SolveStatus::NonFinite;
  r.terminal_met = !(r.terminal_violation > problem_.settings().terminal_tol);  // NaN counts as not met
  return r;
}

SolverCapabilities solver_capabilities(SolverMethod method) {
  SolverCapabilities c;
  c.feedback_gains = method == SolverMethod::BoxDdp;
  return c;
}

std::string solver_unsupported(const Ocp& ocp, const SolverOptions& options) {
  if (options.method == SolverMethod::BoxDdp) return box_ddp_unsupported(ocp, options.box_ddp);
  return "";  // SLSQP takes every constraint of the OCP as a constraint row
}

std::unique_ptr<MemberSolver> make_member_solver(const MpcSettings& s, std::unique_ptr<Dynamics> dynamics) {
  if (s.solver.method == SolverMethod::BoxDdp)
    return std::make_unique<BoxDdpSolver>(s, s.solver.box_ddp, std::move(dynamics));
  return std::make_unique<SlsqpSolver>(s, s.solver.slsqp, std::move(dynamics));
}

std::unique_ptr<MemberSolver> make_member_solver(const MpcSettings& s, const Mlp& mlp) {
  return make_member_solver(s, std::make_unique<NetworkDynamics>(mlp));
}

}  // namespace dmpc

namespace dmpc {

const std::vector<std::pair<std::string, SolverMethod>>& solver_method_names() {
  static const std::vector<std::pair<std::string, SolverMethod>> n = {{"box_ddp", SolverMethod::BoxDdp},
                                                                      {"slsqp", SolverMethod::Slsqp}};
  return n;
}

const std::vector<std::pair<std::string, BoxDdpOptions::Hessian>>& hessian_names() {
  static const std::vector<std::pair<std::string, BoxDdpOptions::Hessian>> n = {
      {"exact", BoxDdpOptions::Hessian::Exact}, {"gauss_newton", BoxDdpOptions::Hessian::GaussNewton}};
  return n;
}

const std::vector<std::pair<std::string, TerminalConstraint>>& terminal_constraint_names() {
  static const std::vector<std::pair<std::string, TerminalConstraint>> n = {
      {"none", TerminalConstraint::None}, {"equality", TerminalConstraint::Equality}, {"ball", TerminalConstraint::Ball}};
  return n;
}

const std::vector<std::pair<std::string, Integrator>>& integrator_names() {
  static const std::vector<std::pair<std::string, Integrator>> n = {{"euler", Integrator::Euler},
                                                                    {"rk4", Integrator::RK4}};
  return n;
}

}  // namespace dmpc
