#pragma once
/// @file solver.hpp
/// The member-solver interface ("solve this member's NLP from this warm start") and its SLSQP
/// implementation: NLopt LD_SLSQP on a ShootingProblem, with fallbacks so that a failed solve
/// still yields a finite input sequence and a recorded status (never an exception that ends a
/// run). The other implementation is BoxDdpSolver (box_ddp.hpp); make_member_solver picks one by
/// MpcSettings::solver.method, and the ensemble only sees the interface.
#include <memory>
#include <nlopt.hpp>
#include <string>
#include <vector>

#include "dropout_mpc/mpc/shooting.hpp"

namespace dmpc {

/// How a solve stopped. Each status means one thing for every solver (SLSQP, box_ddp, scenario
/// MPC); feasibility is reported beside it, in the same terms for all (SolveResult::terminal_met,
/// obstacle_violation). The first four return the solver's own iterate and take part in the vote
/// (status_usable); the last two return the fallback.
enum class SolveStatus {
  /// Converged: the solver's stopping test was met (SLSQP: NLopt's xtol/ftol success, constraints
  /// within its tolerance; box_ddp: the projected-gradient or relative-decrease test, and with
  /// obstacles max g <= mpc.obstacle_tol).
  Ok,
  /// The budget ran out before the test was met: SLSQP's evaluations (maxeval), box_ddp's
  /// iterations (max_iter) or its augmented Lagrangian's outer iterations (al.max_outer).
  MaxEval,
  /// The time budget ran out first (SLSQP's maxtime).
  MaxTime,
  /// Stalled: the solver can make no further progress from its iterate (NLopt's roundoff limit;
  /// box_ddp's line search failing up to its largest regularization; its augmented Lagrangian's
  /// violation no longer falling at the largest penalty, i.e. infeasible from here).
  Roundoff,
  /// box_ddp with obstacles: no feasible plan found, neither from the warm start nor from the
  /// input box's corners (a margin row at knot 1 depends on u_0 alone and is least near a corner);
  /// the plan is the warm start's end, the least violating near it.
  Infeasible,
  Failed,     ///< the solver failed (NLopt failure or exception): the fallback is returned
  NonFinite,  ///< a non-finite cost or gradient: the fallback (or best finite iterate) is returned
};

std::string status_name(SolveStatus s);
/// A member with this status takes part in the vote (its iterate is SLSQP's own, and finite).
bool status_usable(SolveStatus s);

struct SolveResult {
  SolveStatus status = SolveStatus::Failed;
  std::vector<double> u;  ///< 2N: u_0 .. u_{N-1} (per knot, also with move blocking)
  double cost = NAN;      ///< J at u (recomputed, finite unless NonFinite)
  double terminal_violation = 0.0;
  bool terminal_met = true;         ///< violation <= terminal_tol
  double obstacle_violation = 0.0;  ///< max(0, max g) of the obstacle rows at u [m]
  int outer_iterations = 0;         ///< box_ddp with obstacles: augmented-Lagrangian outer iterations
  int evaluations = 0;              ///< objective evaluations (box_ddp: rollouts, line search included)
  int iterations = 0;               ///< box_ddp: accepted or rejected iterations; SLSQP: 0 (NLopt does not say)
  std::string message;              ///< NLopt's message for failures
};

/// One member's NLP solver with its own workspace, over NX states. Not thread-safe: use one per
/// thread. The problem's state, reference and mask are set before each solve.
template <int NX>
class MemberSolverT {
 public:
  using MatUX = MatN<2, NX>;
  virtual ~MemberSolverT() = default;
  virtual ShootingProblemT<NX>& problem() = 0;
  /// Solves from `warm` (2N per-knot inputs, clamped into the bounds). `fallback` (2N) is used
  /// when the solver's iterate is unusable and no finite iterate was seen. On return
  /// problem().states() is the rollout of the returned inputs.
  virtual SolveResult solve(const std::vector<double>& warm, const std::vector<double>& fallback) = 0;
  /// The gains K_0..K_{N-1} (du_k = K_k dx_k) of a local feedback policy around the last solve's
  /// solution, from a solver that computes one (box_ddp: its last backward pass, zero where none
  /// ran); nullptr from one that does not (SLSQP). The feedback warm start asks this, and
  /// solver_capabilities says it before any solver is built.
  virtual const std::vector<MatUX>* feedback_gains() const { return nullptr; }
  /// Whether a solve that ends infeasible with obstacles tries other starts (box_ddp: the input
  /// box's corners, status Infeasible when none ends feasible); on by default. A caller that
  /// handles infeasibility itself (the cautious margins' back-off) turns it off for its retries.
  virtual void set_infeasible_restarts(bool /*on*/) {}
};
using MemberSolver = MemberSolverT<3>;

/// The solver that `solver.method` names, with its options, for the OCP `ocp` on `dynamics`.
/// Throws std::invalid_argument for an OCP it cannot solve (solver_unsupported).
template <int NX>
std::unique_ptr<MemberSolverT<NX>> make_member_solver(const OcpT<NX>& ocp, const SolverOptions& solver,
                                                      std::unique_ptr<DynamicsT<NX>> dynamics);
/// The same with MpcSettings's OCP and options, on the network (NetworkDynamics of mlp).
std::unique_ptr<MemberSolver> make_member_solver(const MpcSettings& s, const Mlp& mlp);
/// The same for any prediction model (e.g. the oracle's UnicycleDynamics).
std::unique_ptr<MemberSolver> make_member_solver(const MpcSettings& s, std::unique_ptr<Dynamics> dynamics);

/// What member SLSQP and scenario MPC share: an LD_SLSQP opt over a problem's decision vector with
/// the input box and SLSQP's stopping options, and one run of it with its outcome and fallback.
struct SlsqpDriver {
  nlopt::opt opt;
  std::vector<double> lb, ub;  ///< the input box per decision variable
  std::vector<double> best;    ///< the best finite iterate of the run (by the objective)
  double best_cost = INFINITY;
  int evals = 0;  ///< objective evaluations of the run (the callback counts them)
  /// SLSQP handed a callback a non-finite iterate (its QP subproblem broke down): the run is
  /// Failed, not NonFinite (which says the model gave a non-finite value at a finite point).
  bool nan_iterate = false;
  /// n decision variables of n/2 input blocks; the input box from the OCP, xtol/ftol_rel, maxeval,
  /// maxtime from the options.
  SlsqpDriver(const OcpBase& ocp, const SlsqpOptions& o, int n);
  /// Keeps x when its finite objective J is the best of the run.
  void record(const double* x, double J);
  /// Runs from x (clamped into the box) to its status; when the iterate is unusable (an NLopt
  /// failure, a non-finite value), x becomes the best finite iterate, else `fallback`, clamped.
  SolveStatus run(std::vector<double>& x, const std::vector<double>& fallback, std::string& message);
  /// One solve of a problem whose decision vector is `p`'s (blocked per knot as p maps it): the
  /// per-knot warm start and fallback mapped in, run(), the solution mapped back to 2N per-knot
  /// inputs; the status, message and evaluation count filled in. Returns the decision vector.
  template <int NX>
  std::vector<double> solve(const ShootingProblemT<NX>& p, const std::vector<double>& warm,
                            const std::vector<double>& fallback, SolveResult& r);
  /// Whether v[0..n) are all finite (the callbacks stop NLopt on a non-finite value or gradient).
  static bool all_finite(const double* v, std::size_t n);
  /// Called first by every callback: stops the run, marking nan_iterate, when x is not finite.
  void guard(const double* x, std::size_t n);
};

/// SLSQP: an nlopt::opt and its problem workspace. Move blocking averages the warm start per block.
template <int NX>
class SlsqpSolverT final : public MemberSolverT<NX> {
 public:
  SlsqpSolverT(const OcpT<NX>& s, const SlsqpOptions& o, const Mlp& mlp);
  SlsqpSolverT(const OcpT<NX>& s, const SlsqpOptions& o, std::unique_ptr<DynamicsT<NX>> dynamics);
  SlsqpSolverT(const SlsqpSolverT&) = delete;
  SlsqpSolverT& operator=(const SlsqpSolverT&) = delete;

  ShootingProblemT<NX>& problem() override { return problem_; }
  SolveResult solve(const std::vector<double>& warm, const std::vector<double>& fallback) override;

  // NLopt callbacks (raw signature); data = this.
  static double objective_cb(unsigned n, const double* x, double* grad, void* data);
  static void terminal_cb(unsigned m, double* result, unsigned n, const double* x, double* grad, void* data);
  static void box_cb(unsigned m, double* result, unsigned n, const double* x, double* grad, void* data);
  static void obstacle_cb(unsigned m, double* result, unsigned n, const double* x, double* grad, void* data);
  static void rate_cb(unsigned m, double* result, unsigned n, const double* x, double* grad, void* data);

 private:
  void stop_if_nonfinite(std::size_t m, const double* result, std::size_t n, const double* grad);

  ShootingProblemT<NX> problem_;
  SlsqpDriver d_;
  double scale_ = 1.0;
};

extern template class SlsqpSolverT<3>;
extern template class SlsqpSolverT<5>;
using SlsqpSolver = SlsqpSolverT<3>;

}  // namespace dmpc
