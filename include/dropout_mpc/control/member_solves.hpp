#pragma once
/// @file member_solves.hpp
/// The solves that every controller of the ensemble family shares, apart from what it does with
/// them: one solver per worker (SLSQP or box_ddp) on the network or on another model, the M
/// dropout masks drawn each step from (seed, step, member) alone, each solve's warm start
/// (WarmStart), the obstacle margins' backoff, and the members' prediction of the next state.
/// Solve 0 is the full network's, solves 1..M the members'.
#include <functional>
#include <memory>
#include <vector>

#include "dropout_mpc/control/controller.hpp"

namespace dmpc {

class MemberSolves : public SolveTrace {
 public:
  /// Makes one prediction model per solver; null: the network.
  using ModelFactory = std::function<std::unique_ptr<Dynamics>()>;
  /// `mpc.P` must already hold the terminal weight.
  MemberSolves(const Mlp& mlp, const MpcSettings& mpc, const EnsembleSettings& ens, const Vec3& x_ref,
               const ModelFactory& prediction_model = nullptr);

  /// Every warm start back to the first guess, which breaks the parking problem's stationary
  /// point u = 0 (design.md §1).
  void reset();
  /// This step's masks of members 1..M.
  void draw_masks(long long step);
  /// Solves 0..n-1 from x, in parallel, each from its warm start; then shifts each solution into
  /// the next step's warm start. With `margins` (the obstacle margins of knots 0..N), a solve
  /// whose tightened problem ends infeasible is solved again with them scaled by kMarginBackoff.
  std::vector<MemberOutcome> solve(int n, const Vec3& x, bool keep_horizons, const std::vector<double>* margins);
  /// Each member's next state, RK4 over one control period from x under u; their mean and std.
  void predict(const Vec3& x, const Vec2& u, StepOutcome& out);
  /// The members' position spread (position_spread) at knots 0..N of their rollouts from x under
  /// the full network's warm start (its previous solution shifted).
  std::vector<double> member_spread(const Vec3& x);

  /// Solve 0's warm start, guess and solution, for a controller that solves it another way
  /// (scenario MPC): begin_own_solve() returns the guess, end_own_solve() shifts the solution.
  const std::vector<double>& begin_own_solve();
  void end_own_solve(const std::vector<double>& u);

  int threads() const { return pool_.size(); }
  const DropoutMask* member_mask(int i) const { return &masks_[i]; }

  int solves() const override { return last_solves_; }
  const std::vector<double>& start(int i) const override { return start_[i]; }
  const std::vector<double>& solution(int i) const override { return solution_[i]; }
  const DropoutMask* mask(int i) const override { return i == 0 ? nullptr : &masks_[i]; }

 private:
  MemberOutcome solve_one(int i, int worker, const Vec3& x, bool keep_horizon, const std::vector<double>* margins);
  void shift_into(int i, const std::vector<double>& u);

  const Mlp& mlp_;
  MpcSettings mpc_;
  EnsembleSettings ens_;
  ThreadPool pool_;
  std::vector<std::unique_ptr<MemberSolver>> solvers_;  ///< one per worker
  std::vector<DropoutMask> masks_;                      ///< index 0: none (full network), 1..M members
  std::vector<std::vector<double>> warm_;               ///< per solve: its previous solution, shifted
  std::vector<std::vector<double>> start_;              ///< per solve: the guess of the last step
  std::vector<std::vector<double>> solution_;           ///< per solve: the solution of the last step
  /// WarmStart::Feedback: the reference of this step (the full network's previous solution
  /// shifted: inputs, states, gains) and the one solve 0 makes for the next step.
  std::vector<double> ref_u_;
  std::vector<Vec3> ref_x_, next_ref_x_;
  std::vector<Mat23> ref_K_, next_ref_K_;
  std::unique_ptr<NetworkDynamics> predictor_;
  int last_solves_ = 0;  ///< how many solves the last step made
};

}  // namespace dmpc
