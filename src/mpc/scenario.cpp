#include "dropout_mpc/mpc/scenario.hpp"

#include <algorithm>
#include <cmath>

namespace dmpc {

template <int NX>
ScenarioSolverT<NX>::ScenarioSolverT(const OcpT<NX>& s, const SlsqpOptions& o, const Mlp& mlp, int M)
    : d_(s, o, 2 * o.blocking.n_blocks(s.N)), g_(2 * o.blocking.n_blocks(s.N)) {
  for (int i = 0; i < std::max(1, M); ++i)
    problems_.push_back(std::make_unique<ShootingProblemT<NX>>(s, mlp, o.blocking));
  d_.opt.set_min_objective(&ScenarioSolverT::objective_cb, this);
  if (n_constraints() > 0)
    d_.opt.add_inequality_mconstraint(&ScenarioSolverT::constraint_cb, this,
                                      std::vector<double>(n_constraints(), 0.1 * s.obstacle_tol));
  if (problems_.front()->n_rate_rows() > 0)
    d_.opt.add_inequality_mconstraint(&ScenarioSolverT::rate_cb, this,
                                      std::vector<double>(problems_.front()->n_rate_rows(), 1e-9));
}

template <int NX>
void ScenarioSolverT<NX>::set_previous_input(const Vec2& u) {
  for (auto& p : problems_) p->set_previous_input(u);
}

template <int NX>
void ScenarioSolverT<NX>::rate_cb(unsigned m, double* result, unsigned n, const double* x, double* grad, void* data) {
  auto* self = static_cast<ScenarioSolverT*>(data);
  self->d_.guard(x, n);
  self->problems_.front()->rate_constraints(x, result, grad);
  if (!SlsqpDriver::all_finite(result, m) || (grad && !SlsqpDriver::all_finite(grad, static_cast<std::size_t>(m) * n)))
    throw nlopt::forced_stop();
}

template <int NX>
void ScenarioSolverT<NX>::set_initial_state(const VecN<NX>& x0) {
  for (auto& p : problems_) p->set_initial_state(x0);
}

template <int NX>
double ScenarioSolverT<NX>::cost(const double* z, double* grad) {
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

template <int NX>
void ScenarioSolverT<NX>::constraints(const double* z, double* c, double* jac) {
  const int rows = problems_.front()->n_obstacle_rows();
  const int nz = n();
  for (int i = 0; i < members(); ++i)
    problems_[i]->obstacle_constraints(z, c + static_cast<std::size_t>(i) * rows,
                                       jac ? jac + static_cast<std::size_t>(i) * rows * nz : nullptr);
}

template <int NX>
double ScenarioSolverT<NX>::objective_cb(unsigned n, const double* x, double* grad, void* data) {
  auto* self = static_cast<ScenarioSolverT*>(data);
  self->d_.guard(x, n);
  ++self->d_.evals;
  const double J = self->cost(x, grad);
  if (!std::isfinite(J) || (grad && !SlsqpDriver::all_finite(grad, n))) throw nlopt::forced_stop();
  self->d_.record(x, J);
  return J;
}

template <int NX>
void ScenarioSolverT<NX>::constraint_cb(unsigned m, double* result, unsigned n, const double* x, double* grad,
                                        void* data) {
  auto* self = static_cast<ScenarioSolverT*>(data);
  self->d_.guard(x, n);
  self->constraints(x, result, grad);
  if (!SlsqpDriver::all_finite(result, m) || (grad && !SlsqpDriver::all_finite(grad, static_cast<std::size_t>(m) * n)))
    throw nlopt::forced_stop();
}

template <int NX>
SolveResult ScenarioSolverT<NX>::solve(const std::vector<double>& warm, const std::vector<double>& fallback) {
  SolveResult r;
  const std::vector<double> x = d_.solve(*problems_.front(), warm, fallback, r);
  r.obstacle_violation = 0.0;
  for (auto& p : problems_) r.obstacle_violation = std::max(r.obstacle_violation, p->obstacle_violation(x.data()));
  r.cost = cost(x.data(), nullptr);
  if (!std::isfinite(r.cost)) r.status = SolveStatus::NonFinite;
  return r;
}

template class ScenarioSolverT<3>;
template class ScenarioSolverT<5>;

}  // namespace dmpc
