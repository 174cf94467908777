#include "dropout_mpc/mpc/solver.hpp"

#include <algorithm>
#include <cmath>

#include "dropout_mpc/mpc/box_ddp.hpp"

namespace dmpc {

std::string status_name(SolveStatus s) {
  switch (s) {
    case SolveStatus::Ok:
      return "ok";
    case SolveStatus::MaxEval:
      return "maxeval";
    case SolveStatus::MaxTime:
      return "maxtime";
    case SolveStatus::Roundoff:
      return "roundoff";
    case SolveStatus::Infeasible:
      return "infeasible";
    case SolveStatus::Failed:
      return "failed";
    case SolveStatus::NonFinite:
      return "nonfinite";
  }
  return "?";
}

bool status_usable(SolveStatus s) {
  return s == SolveStatus::Ok || s == SolveStatus::MaxEval || s == SolveStatus::MaxTime || s == SolveStatus::Roundoff ||
         s == SolveStatus::Infeasible;
}

bool SlsqpDriver::all_finite(const double* v, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}

template <int NX>
SlsqpSolverT<NX>::SlsqpSolverT(const OcpT<NX>& s, const SlsqpOptions& o, const Mlp& mlp)
    : SlsqpSolverT(s, o, network_dynamics<NX>(mlp)) {}

SlsqpDriver::SlsqpDriver(const OcpBase& s, const SlsqpOptions& o, int n)
    : opt(nlopt::LD_SLSQP, n), lb(n), ub(n), best(n) {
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

void SlsqpDriver::guard(const double* x, std::size_t n) {
  if (all_finite(x, n)) return;
  nan_iterate = true;
  throw nlopt::forced_stop();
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
  nan_iterate = false;
  double f = NAN;
  bool iterate_ok = true;
  SolveStatus status;
  try {
    const nlopt::result res = opt.optimize(x, f);
    status = res == nlopt::MAXEVAL_REACHED   ? SolveStatus::MaxEval
             : res == nlopt::MAXTIME_REACHED ? SolveStatus::MaxTime
                                             : SolveStatus::Ok;
  } catch (const nlopt::roundoff_limited&) {
    // NLopt passes SLSQP no accuracy of its own; roundoff is its usual way to stop and the
    // iterate is normally usable.
    status = SolveStatus::Roundoff;
  } catch (const nlopt::forced_stop&) {
    status = nan_iterate ? SolveStatus::Failed : SolveStatus::NonFinite;
    iterate_ok = false;
    message =
        nan_iterate
            ? "SLSQP's own iterate became non-finite (its QP subproblem broke down): the best finite iterate is kept"
            : "non-finite cost, constraint or gradient";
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

template <int NX>
SlsqpSolverT<NX>::SlsqpSolverT(const OcpT<NX>& s, const SlsqpOptions& o, std::unique_ptr<DynamicsT<NX>> dynamics)
    : problem_(s, std::move(dynamics), o.blocking), d_(s, o, 2 * o.blocking.n_blocks(s.N)), scale_(o.objective_scale) {
  nlopt::opt& opt_ = d_.opt;
  opt_.set_min_objective(&SlsqpSolverT::objective_cb, this);
  if (problem_.n_terminal() > 0) {
    const std::vector<double> tol(problem_.n_terminal(), s.terminal_tol);
    if (s.terminal == TerminalConstraint::Equality)
      opt_.add_equality_mconstraint(&SlsqpSolverT::terminal_cb, this, tol);
    else
      opt_.add_inequality_mconstraint(&SlsqpSolverT::terminal_cb, this, tol);
  }
  if (problem_.n_state_box() > 0)
    opt_.add_inequality_mconstraint(&SlsqpSolverT::box_cb, this, std::vector<double>(problem_.n_state_box(), 1e-8));
  if (problem_.n_obstacle_rows() > 0)
    opt_.add_inequality_mconstraint(&SlsqpSolverT::obstacle_cb, this,
                                    std::vector<double>(problem_.n_obstacle_rows(), 0.1 * s.obstacle_tol));
  if (problem_.n_rate_rows() > 0)
    opt_.add_inequality_mconstraint(&SlsqpSolverT::rate_cb, this, std::vector<double>(problem_.n_rate_rows(), 1e-9));
}

template <int NX>
void SlsqpSolverT<NX>::rate_cb(unsigned m, double* result, unsigned n, const double* x, double* grad, void* data) {
  auto* self = static_cast<SlsqpSolverT*>(data);
  self->d_.guard(x, n);
  self->problem_.rate_constraints(x, result, grad);
  self->stop_if_nonfinite(m, result, n, grad);
}

template <int NX>
double SlsqpSolverT<NX>::objective_cb(unsigned n, const double* x, double* grad, void* data) {
  auto* self = static_cast<SlsqpSolverT*>(data);
  self->d_.guard(x, n);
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

template <int NX>
void SlsqpSolverT<NX>::stop_if_nonfinite(std::size_t m, const double* result, std::size_t n, const double* grad) {
  // A non-finite constraint can make SLSQP hang or return NaN: stop the solve instead.
  if (!SlsqpDriver::all_finite(result, m) || (grad && !SlsqpDriver::all_finite(grad, m * n)))
    throw nlopt::forced_stop();
}

template <int NX>
void SlsqpSolverT<NX>::terminal_cb(unsigned m, double* result, unsigned n, const double* x, double* grad, void* data) {
  auto* self = static_cast<SlsqpSolverT*>(data);
  self->d_.guard(x, n);
  self->problem_.terminal(x, result, grad);
  self->stop_if_nonfinite(m, result, n, grad);
}

template <int NX>
void SlsqpSolverT<NX>::box_cb(unsigned m, double* result, unsigned n, const double* x, double* grad, void* data) {
  auto* self = static_cast<SlsqpSolverT*>(data);
  self->d_.guard(x, n);
  self->problem_.state_box(x, result, grad);
  self->stop_if_nonfinite(m, result, n, grad);
}

template <int NX>
void SlsqpSolverT<NX>::obstacle_cb(unsigned m, double* result, unsigned n, const double* x, double* grad, void* data) {
  auto* self = static_cast<SlsqpSolverT*>(data);
  self->d_.guard(x, n);
  self->problem_.obstacle_constraints(x, result, grad);
  self->stop_if_nonfinite(m, result, n, grad);
}

template <int NX>
std::vector<double> SlsqpDriver::solve(const ShootingProblemT<NX>& p, const std::vector<double>& warm,
                                       const std::vector<double>& fallback, SolveResult& r) {
  const int n = p.n();
  std::vector<double> x(n), fb(n);
  p.to_decision(warm.data(), x.data());
  p.to_decision(fallback.data(), fb.data());
  r.status = run(x, fb, r.message);
  r.evaluations = evals;
  // SLSQP meets its linear constraints only to its own accuracy (rate rows broken by up to 1e-8
  // against the 1e-9 asked): the rate limits are the robot's, so each block is moved into its
  // window after the block before (a no-op when they hold), as box_ddp's forward pass keeps them.
  if (p.n_rate_rows() > 0) {
    const Vec2 w = p.rate_width();
    Vec2 prev = p.previous_input();
    for (int b = 0; 2 * b < n; ++b) {
      for (int i = 0; i < 2; ++i) {
        const std::size_t j = static_cast<std::size_t>(2 * b + i);
        x[j] = std::clamp(x[j], std::max(lb[j], prev[i] - w[i]), std::min(ub[j], prev[i] + w[i]));
      }
      prev = Vec2(x[2 * b], x[2 * b + 1]);
    }
  }
  r.u.resize(2 * p.settings().N);
  p.to_knots(x.data(), r.u.data());
  return x;
}

template <int NX>
SolveResult SlsqpSolverT<NX>::solve(const std::vector<double>& warm, const std::vector<double>& fallback) {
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

template <int NX>
std::unique_ptr<MemberSolverT<NX>> make_member_solver(const OcpT<NX>& ocp, const SolverOptions& solver,
                                                      std::unique_ptr<DynamicsT<NX>> dynamics) {
  if (solver.method == SolverMethod::BoxDdp)
    return std::make_unique<BoxDdpSolverT<NX>>(ocp, solver.box_ddp, std::move(dynamics));
  return std::make_unique<SlsqpSolverT<NX>>(ocp, solver.slsqp, std::move(dynamics));
}

std::unique_ptr<MemberSolver> make_member_solver(const MpcSettings& s, std::unique_ptr<Dynamics> dynamics) {
  return make_member_solver<3>(s, s.solver, std::move(dynamics));
}

std::unique_ptr<MemberSolver> make_member_solver(const MpcSettings& s, const Mlp& mlp) {
  return make_member_solver(s, std::make_unique<NetworkDynamics>(mlp));
}

OcpT<5> velocity_ocp(const Ocp& pose, const MatN<5, 5>& P) {
  OcpT<5> o;
  static_cast<OcpBase&>(o) = pose;
  o.Q = OcpT<5>::padded(pose.Q, pose.Q_velocity);
  o.P = P;
  o.x_min = OcpT<5>::padded(pose.x_min, Vec2::Constant(-INFINITY));
  o.x_max = OcpT<5>::padded(pose.x_max, Vec2::Constant(INFINITY));
  return o;
}

template class SlsqpSolverT<3>;
template class SlsqpSolverT<5>;
template std::vector<double> SlsqpDriver::solve<3>(const ShootingProblemT<3>&, const std::vector<double>&,
                                                   const std::vector<double>&, SolveResult&);
template std::vector<double> SlsqpDriver::solve<5>(const ShootingProblemT<5>&, const std::vector<double>&,
                                                   const std::vector<double>&, SolveResult&);
template std::unique_ptr<MemberSolverT<3>> make_member_solver<3>(const OcpT<3>&, const SolverOptions&,
                                                                 std::unique_ptr<DynamicsT<3>>);
template std::unique_ptr<MemberSolverT<5>> make_member_solver<5>(const OcpT<5>&, const SolverOptions&,
                                                                 std::unique_ptr<DynamicsT<5>>);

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
  static const std::vector<std::pair<std::string, TerminalConstraint>> n = {{"none", TerminalConstraint::None},
                                                                            {"equality", TerminalConstraint::Equality},
                                                                            {"ball", TerminalConstraint::Ball}};
  return n;
}

const std::vector<std::pair<std::string, Integrator>>& integrator_names() {
  static const std::vector<std::pair<std::string, Integrator>> n = {{"euler", Integrator::Euler},
                                                                    {"rk4", Integrator::RK4}};
  return n;
}

}  // namespace dmpc
