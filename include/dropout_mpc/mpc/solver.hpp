#pragma once
/// @file solver.hpp
/// NLopt LD_SLSQP on a ShootingProblem, with fallbacks so that a failed solve still yields a
/// finite input sequence and a recorded status (never an exception that ends a run).
#include <memory>
#include <nlopt.hpp>
#include <string>
#include <vector>

#include "dropout_mpc/mpc/shooting.hpp"

namespace dmpc {

/// Outcome of one solve. `Ok`, `MaxEval`, `MaxTime` and `Roundoff` return SLSQP's iterate;
/// `Failed` (NLopt failure or exception) and `NonFinite` return the fallback.
enum class SolveStatus { Ok, MaxEval, MaxTime, Roundoff, Failed, NonFinite };

std::string status_name(SolveStatus s);
/// A member with this status takes part in the vote (its iterate is SLSQP's own, and finite).
bool status_usable(SolveStatus s);

struct SolveResult {
  SolveStatus status = SolveStatus::Failed;
  std::vector<double> u;  ///< 2N: u_0 .. u_{N-1} (per knot, also with move blocking)
  double cost = NAN;      ///< J at u (recomputed, finite unless NonFinite)
  double terminal_violation = 0.0;
  bool terminal_met = true;  ///< violation <= terminal_tol
  int evaluations = 0;       ///< objective evaluations
  std::string message;       ///< NLopt's message for failures
};

/// One reusable solver: an nlopt::opt and its problem workspace. Not thread-safe: use one per
/// thread. The problem's state, reference and mask are set before each solve.
class MpcSolver {
 public:
  MpcSolver(const MpcSettings& s, const Mlp& mlp);
  MpcSolver(const MpcSolver&) = delete;
  MpcSolver& operator=(const MpcSolver&) = delete;

  ShootingProblem& problem() { return problem_; }
  /// Solves from `warm` (2N per-knot inputs, averaged per block, clamped into the bounds).
  /// `fallback` (2N) is used when SLSQP's iterate is unusable and no finite iterate was seen.
  /// On return problem().states() is the rollout of the returned inputs.
  SolveResult solve(const std::vector<double>& warm, const std::vector<double>& fallback);

  // NLopt callbacks (raw signature); data = this.
  static double objective_cb(unsigned n, const double* x, double* grad, void* data);
  static void terminal_cb(unsigned m, double* result, unsigned n, const double* x, double* grad, void* data);
  static void box_cb(unsigned m, double* result, unsigned n, const double* x, double* grad, void* data);

 private:
  void stop_if_nonfinite(std::size_t m, const double* result, std::size_t n, const double* grad);

  ShootingProblem problem_;
  nlopt::opt opt_;
  std::vector<double> lb_, ub_, best_;
  double scale_ = 1.0;
  double best_cost_ = INFINITY;
  int evals_ = 0;
  bool nonfinite_ = false;
};

}  // namespace dmpc
