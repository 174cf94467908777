#include "dropout_mpc/mpc/scenario.hpp"

#include <algorithm>
#include <cmath>

namespace dmpc {

namespace {
bool all_finite(const double* v, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}
}  // namespace

ScenarioSolver::ScenarioSolver(const MpcSettings& s, const Mlp& mlp, int M)
    : s_(s), opt_(nlopt::LD_SLSQP, 2 * s.n_blocks()), lb_(2 * s.n_blocks()), ub_(2 * s.n_blocks()),
      best_(2 * s.n_blocks()), g_(2 * s.n_blocks()) {
  for (int i = 0; i < std::max(1, M); ++i) problems_.push_back(std::make_unique<ShootingProblem>(s, mlp));
  for (int b = 0; b < s.n_blocks(); ++b) {
    lb_[2 * b] = s.u_min[0];
    lb_[2 * b + 1] = s.u_min[1];
    ub_[2 * b] = s.u_max[0];
    ub_[2 * b + 1] = s.u_max[1];
  }
  opt_.set_lower_bounds(lb_);
  opt_.set_upper_bounds(ub_);
  opt_.set_min_objective(&ScenarioSolver::objective_cb, this);
  if (n_constraints() > 0)
    opt_.add_inequality_mconstraint(&ScenarioSolver::constraint_cb, this,
                                    std::vector<double>(n_constraints(), 0.1 * s.obstacle_tol));
  if (s.xtol_rel > 0) opt_.set_xtol_rel(s.xtol_rel);
  if (s.ftol_rel > 0) opt_.set_ftol_rel(s.ftol_rel);
  if (s.maxeval > 0) opt_.set_maxeval(s.maxeval);
  if (s.maxtime > 0) opt_.set_maxtime(s.maxtime);
}

void ScenarioSolver::set_initial_state(const Vec3& x0) {
  for (auto& p : problems_) p->set_initial_state(x0);
}

double ScenarioSolver::cost(const double* z, double* grad) {
  const int nz = n();
  const double w = 1.0 / members();
  double J = 0.0;
  if (grad) std::fill(grad, grad + nz, 0.0);
  for (auto& p : problems_) {
    J += w * p->cost(z, grad ? g_.data() : nullptr);
    if (grad)
      for (int i = 0; i < nz; ++i) grad[i] += w * g_[i];
  }
  return J;
}

void ScenarioSolver::constraints(const double* z, double* c, double* jac) {
  const int rows = problems_.front()->n_obstacle_rows();
  const int nz = n();
  for (int i = 0; i < members(); ++i)
    problems_[i]->obstacle_constraints(z, c + static_cast<std::size_t>(i) * rows,
                                       jac ? jac + static_cast<std::size_t>(i) * rows * nz : nullptr);
}

double ScenarioSolver::objective_cb(unsigned n, const double* x, double* grad, void* data) {
  auto* self = static_cast<ScenarioSolver*>(data);
  ++self->evals_;
  const double J = self->cost(x, grad);
  if (!std::isfinite(J) || (grad && !all_finite(grad, n))) {
    self->nonfinite_ = true;
    throw nlopt::forced_stop();
  }
  if (J < self->best_cost_) {
    self->best_cost_ = J;
    std::copy(x, x + n, self->best_.begin());
  }
  return J;
}

void ScenarioSolver::constraint_cb(unsigned m, double* result, unsigned n, const double* x, double* grad, void* data) {
  auto* self = static_cast<ScenarioSolver*>(data);
  self->constraints(x, result, grad);
  if (!all_finite(result, m) || (grad && !all_finite(grad, static_cast<std::size_t>(m) * n))) {
    self->nonfinite_ = true;
    throw nlopt::forced_stop();
  }
}

SolveResult ScenarioSolver::solve(const std::vector<double>& warm, const std::vector<double>& fallback) {
  ShootingProblem& p0 = *problems_.front();
  const int nz = n();
  SolveResult r;
  std::vector<double> x(nz), fb(nz);
  p0.to_decision(warm.data(), x.data());
  p0.to_decision(fallback.data(), fb.data());
  for (int i = 0; i < nz; ++i) x[i] = std::clamp(std::isfinite(x[i]) ? x[i] : 0.0, lb_[i], ub_[i]);
  best_cost_ = INFINITY;
  evals_ = 0;
  nonfinite_ = false;
  double f = NAN;
  bool iterate_ok = true;
  try {
    const nlopt::result res = opt_.optimize(x, f);
    r.status = res == nlopt::MAXEVAL_REACHED ? SolveStatus::MaxEval
               : res == nlopt::MAXTIME_REACHED ? SolveStatus::MaxTime
                                               : SolveStatus::Ok;
  } catch (const nlopt::roundoff_limited&) {
    r.status = SolveStatus::Roundoff;
  } catch (const nlopt::forced_stop&) {
    r.status = SolveStatus::NonFinite;
    iterate_ok = false;
    r.message = "non-finite cost, constraint or gradient";
  } catch (const std::exception& e) {
    r.status = SolveStatus::Failed;
    iterate_ok = false;
    r.message = e.what();
  }
  r.evaluations = evals_;
  if (iterate_ok && !all_finite(x.data(), nz)) {
    r.status = SolveStatus::NonFinite;
    iterate_ok = false;
  }
  if (!iterate_ok) {
    x = std::isfinite(best_cost_) ? best_ : fb;
    for (int i = 0; i < nz; ++i) x[i] = std::clamp(std::isfinite(x[i]) ? x[i] : 0.0, lb_[i], ub_[i]);
  }
  r.u.resize(2 * s_.N);
  p0.to_knots(x.data(), r.u.data());
  r.obstacle_violation = 0.0;
  for (auto& p : problems_) r.obstacle_violation = std::max(r.obstacle_violation, p->obstacle_violation(x.data()));
  r.cost = cost(x.data(), nullptr);
  if (!std::isfinite(r.cost)) r.status = SolveStatus::NonFinite;
  return r;
}

}  // namespace dmpc
