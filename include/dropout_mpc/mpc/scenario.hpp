#pragma once
/// @file scenario.hpp
/// Scenario MPC (multi-model robust MPC, do-mpc's multi-stage MPC without branching): one input
/// sequence z for all M members at once,
///
///   min_z  (1/M) sum_i J_i(z)   s.t.  every member's rollout keeps every obstacle row g_ikj <= 0,
///          u_min <= u_k <= u_max, the rate limits (shooting.hpp's rate rows, once),
///
/// where J_i is member i's single-shooting cost (shooting.hpp) on its own masked network. The
/// gradient is the mean of the members' adjoint gradients, the constraint Jacobian the members'
/// rows stacked. Solved with NLopt LD_SLSQP under the mpc.solver.slsqp options: box_ddp's
/// backward pass is written for one 3-state rollout, and this problem's state is 3M.
/// Not thread-safe; the M rollouts of one evaluation run in sequence.
#include <memory>
#include <nlopt.hpp>
#include <vector>

#include "dropout_mpc/mpc/solver.hpp"

namespace dmpc {

template <int NX>
class ScenarioSolverT {
 public:
  ScenarioSolverT(const OcpT<NX>& s, const SlsqpOptions& o, const Mlp& mlp, int M);
  ScenarioSolverT(const ScenarioSolverT&) = delete;
  ScenarioSolverT& operator=(const ScenarioSolverT&) = delete;
  int members() const { return static_cast<int>(problems_.size()); }
  ShootingProblemT<NX>& problem(int i) { return *problems_[i]; }
  /// Every member's initial state, and previous input (the rate term's u_{-1}).
  void set_initial_state(const VecN<NX>& x0);
  void set_previous_input(const Vec2& u);
  /// Number of decision variables (as one member's problem).
  int n() const { return problems_.front()->n(); }
  /// (1/M) sum_i J_i(z) and its gradient (size n) when grad is non-null.
  double cost(const double* z, double* grad);
  /// The members' obstacle rows stacked (member i's rows at i * n_obstacle_rows()), Jacobian row-major.
  void constraints(const double* z, double* c, double* jac);
  int n_constraints() const { return members() * problems_.front()->n_obstacle_rows(); }
  /// Solves from `warm` (2N per-knot inputs); `fallback` as MemberSolver::solve. cost is the
  /// members' mean J, obstacle_violation the worst over members.
  SolveResult solve(const std::vector<double>& warm, const std::vector<double>& fallback);

 private:
  static double objective_cb(unsigned n, const double* x, double* grad, void* data);
  static void constraint_cb(unsigned m, double* result, unsigned n, const double* x, double* grad, void* data);
  static void rate_cb(unsigned m, double* result, unsigned n, const double* x, double* grad, void* data);

  std::vector<std::unique_ptr<ShootingProblemT<NX>>> problems_;
  SlsqpDriver d_;
  std::vector<double> g_;
};
extern template class ScenarioSolverT<3>;
extern template class ScenarioSolverT<5>;
using ScenarioSolver = ScenarioSolverT<3>;

}  // namespace dmpc
