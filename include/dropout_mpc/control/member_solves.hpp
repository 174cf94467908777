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

/// How each solve of a step starts (ensemble.warm_start), a strategy of MemberSolves. `warm[i]`
/// is solve i's previous solution shifted by one knot (the first guess before the first step).
class WarmStartPolicy {
 public:
  virtual ~WarmStartPolicy() = default;
  virtual void reset() {}
  /// Before the step's solves (solve 0 overwrites warm[0] as it ends).
  virtual void begin_step(const std::vector<std::vector<double>>& /*warm*/) {}
  /// Solve i's guess, written to start, and the fallback it returns (what an unusable solve gives).
  virtual const std::vector<double>& guess(int i, ShootingProblem& prob, const std::vector<std::vector<double>>& warm,
                                           std::vector<double>& start) = 0;
  /// After solve i (its rollout is prob's states).
  virtual void solved(int /*i*/, const ShootingProblem& /*prob*/, const MemberSolver& /*solver*/,
                      SolveStatus /*status*/) {}
  /// True: solve 0 runs alone first, then seeds() may change the members' warm starts.
  virtual bool solve_first() const { return false; }
  virtual void seed_members(const MemberOutcome& /*nn*/, std::vector<std::vector<double>>& /*warm*/) {}
  /// After every solve of the step.
  virtual void end_step() {}
};

/// The policy of a WarmStart (own, full_network, feedback) for horizons of N knots.
std::unique_ptr<WarmStartPolicy> make_warm_start(WarmStart w, int N);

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
  /// The input applied at the previous control step: every solve's u_{-1} (the rate terms,
  /// ocp.hpp); zero after reset (at rest).
  void set_previous_input(const Vec2& u) { u_prev_ = u; }
  const Vec2& previous_input() const { return u_prev_; }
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
  std::unique_ptr<WarmStartPolicy> warm_start_;
  std::unique_ptr<NetworkDynamics> predictor_;
  int last_solves_ = 0;  ///< how many solves the last step made
  Vec2 u_prev_ = Vec2::Zero();
};

/// A controller built on MemberSolves: its reset, threads and the audit's trace are its solves',
/// and each step's applied input becomes the next step's previous input.
class MemberSolvesController : public Controller {
 public:
  explicit MemberSolvesController(const ControllerContext& c, const MemberSolves::ModelFactory& model = nullptr)
      : solves_(c.mlp, c.mpc, c.ensemble, c.goal, model), ens_(c.ensemble), u_min_(c.mpc.u_min), u_max_(c.mpc.u_max) {}
  StepOutcome step(long long step, const Vec3& x, bool keep_horizons) final {
    StepOutcome out = decide(step, x, keep_horizons);
    solves_.set_previous_input(out.u);
    return out;
  }
  void reset() override { solves_.reset(); }
  int threads() const override { return solves_.threads(); }
  const SolveTrace* trace() const override { return &solves_; }

 protected:
  /// The controller's own step (what step() returns).
  virtual StepOutcome decide(long long step, const Vec3& x, bool keep_horizons) = 0;

  MemberSolves solves_;
  EnsembleSettings ens_;
  Vec2 u_min_, u_max_;  ///< the NLP's input box: the applied input's saturation
};

}  // namespace dmpc
