#pragma once
/// @file solver_options.hpp
/// How a member's OCP (ocp.hpp) is solved: the method, and one options struct per solver. Move
/// blocking is SLSQP's (a smaller decision vector); box_ddp always solves the unblocked NLP.
/// MpcSettings is the one value a controller is configured with: the OCP and these options.
#include <string>
#include <utility>
#include <vector>

#include "dropout_mpc/mpc/ocp.hpp"

namespace dmpc {

/// Which algorithm solves a member's NLP (`mpc.solver.method`).
enum class SolverMethod { Slsqp, BoxDdp };
/// mpc.solver.method's names.
const std::vector<std::pair<std::string, SolverMethod>>& solver_method_names();

/// SLSQP's move blocking: knots k < free have their own input; the knots after them share one
/// input per `length` consecutive knots (the last block may be shorter). length = 1 is the
/// unblocked NLP.
struct MoveBlocking {
  int free = 0;
  int length = 1;
  /// Decision blocks of a horizon of N knots.
  int n_blocks(int N) const {
    if (length <= 1 || free >= N) return N;
    return free + (N - free + length - 1) / length;
  }
};

/// NLopt LD_SLSQP: stopping criteria, objective scale and move blocking.
struct SlsqpOptions {
  double xtol_rel = 1e-6;
  double ftol_rel = 1e-8;
  /// Evaluation budget per solve. The shipped run configs use 15, a real-time-iteration budget:
  /// each solve continues from the previous step's shifted solution (docs/design_choices.md).
  int maxeval = 15;
  double maxtime = 0.0;  ///< [s], 0 = none
  /// The objective handed to SLSQP is J * objective_scale (same minimizer; it sets how SLSQP's
  /// identity initial BFGS matrix compares with the true Hessian, and so the iteration count).
  double objective_scale = 1.0;
  MoveBlocking blocking{8, 3};
};

/// Control-limited DDP (box_ddp.hpp). Converged when the projected gradient
/// ||P_box(dJ/du)||_inf <= grad_tol * max(1, J), or when the first-order gain of a full,
/// unregularized step is <= ftol_rel * max(1, J).
struct BoxDdpOptions {
  /// Second-order model of the dynamics: Gauss-Newton drops the network's second derivatives;
  /// Exact adds the costate-weighted Hessian lambda' d^2F (Euler integrator only).
  enum class Hessian { GaussNewton, Exact } hessian = Hessian::Exact;
  int max_iter = 100;
  double grad_tol = 1e-6;
  double ftol_rel = 1e-9;
  /// A step is accepted when J - J_new >= accept * alpha * (-slope) (Armijo on the exact slope).
  double accept = 0.1;
  /// alpha = 1, 1/2, ..., 2^-(line_search_steps - 1).
  int line_search_steps = 10;
  /// Levenberg-Marquardt mu added to Q_uu: after a failed step reg_min, then x10 (give up above
  /// reg_max, by either rule); /4 after a full step (0 below reg_min), x4 after an accepted alpha < 1/4.
  double reg_min = 1e-3;
  double reg_max = 1e8;
  /// With the input-rate terms: a failed step at mu >= polish_mu hands the iterate to the SQP
  /// polish (box_ddp.hpp) once per solve, instead of raising mu on to reg_max; DDP goes on from the
  /// polish's iterate when that does not end converged. reg_max or more: polish at the stall only.
  double polish_mu = 1e-2;
  /// Obstacles (augmented Lagrangian, shooting.hpp): the first penalty rho, its growth when an
  /// outer iteration does not quarter the violation, and the outer iteration cap.
  double al_rho = 100.0;
  double al_growth = 10.0;
  /// rho's cap: an infeasible problem (e.g. margins wider than a gap) ends as a finite quadratic
  /// penalty problem instead of an ill-conditioned one.
  double al_rho_max = 1e6;
  int al_max_outer = 10;
};

/// mpc.solver.box_ddp.hessian's names.
const std::vector<std::pair<std::string, BoxDdpOptions::Hessian>>& hessian_names();

/// The defaults are the run config's (experiment/config_keys.cpp; a test holds them to it).
struct SolverOptions {
  SolverMethod method = SolverMethod::BoxDdp;
  SlsqpOptions slsqp;
  BoxDdpOptions box_ddp;
};

/// The OCP of a member and how it is solved.
struct MpcSettings : Ocp {
  SolverOptions solver;
};

/// SLSQP's options for another SLSQP solve of the members' NLP (scenario MPC, the audit's
/// reference): the configured ones, blocked only where SLSQP is also the members' method (move
/// blocking is an option of the SLSQP that the config chose, not of the OCP).
inline SlsqpOptions slsqp_options_for_members(const SolverOptions& s) {
  SlsqpOptions o = s.slsqp;
  if (s.method != SolverMethod::Slsqp) o.blocking = MoveBlocking{};
  return o;
}

/// What a member solver of a method can give beyond its solution: the one place that the config
/// check and the warm-start policy ask.
struct SolverCapabilities {
  bool feedback_gains = false;  ///< MemberSolver::feedback_gains is not null after a solve
};
SolverCapabilities solver_capabilities(SolverMethod method);

/// Why the configured solver cannot solve this OCP with these options, or "" when it can: the one
/// place each solver states it (SLSQP solves every OCP here; box_ddp: box_ddp_unsupported).
std::string solver_unsupported(const Ocp& ocp, const SolverOptions& options);

}  // namespace dmpc
