#pragma once
/// @file ensemble.hpp
/// The Dropout MPC controller (DESIGN.md §1 steps 1-5): the full network's MPC, M Monte-Carlo
/// dropout members' MPCs solved in parallel, the cost vote, the blend and the next-state
/// uncertainty. Which of the three controllers it is, is an explicit choice (ControllerKind):
/// Dropout MPC; neural MPC (u = u_nn), which still reports the members' spread of the next state
/// under its own input, so both controllers' uncertainty can be compared; or oracle MPC, plain
/// MPC on the plant's own model.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "dropout_mpc/control/thread_pool.hpp"
#include "dropout_mpc/mpc/scenario.hpp"
#include "dropout_mpc/mpc/solver.hpp"

namespace dmpc {

/// Initial guesses of the solves of a step.
enum class WarmStart {
  Own,          ///< each solve's own previous solution shifted by one knot (the design)
  FullNetwork,  ///< members: the full network's solution of this step, which is solved first
  /// every solve: the full network's previous solution shifted by one knot, rolled out on the
  /// solve's own (masked) network in closed loop through that solution's box_ddp feedback gains
  /// (feedback_rollout). Members then start on the full network's state trajectory, not on its
  /// inputs. Needs box_ddp (SLSQP has no gains).
  Feedback,
};

/// The controller that a run drives (the config's `controllers`).
enum class ControllerKind {
  Neural,   ///< neural_mpc: the full network's MPC alone, u = u_nn
  Dropout,  ///< dropout_mpc: the full network's and the M members' MPCs, the vote and the blend
  /// oracle_mpc: neural MPC's single solve on another prediction model, the plant's noise-free
  /// kinematics (the constructor's `prediction_model`)
  Oracle,
  /// cautious_dropout_mpc: Dropout MPC whose obstacle margins along the horizon are k sigma_k
  /// (EnsembleSettings::cautious_k), sigma_k the members' position spread (position_spread) at knot
  /// k of their rollouts under the full network's previous solution shifted (the step's warm
  /// start), recomputed once per control step, before the solves, with this step's masks. A solve
  /// whose tightened problem ends infeasible (violation > obstacle_tol) is solved again from the
  /// same start with the margins halved, then with none (kMarginBackoff): the chance constraint is
  /// hard where it can be met, and the footprint is never traded for a margin.
  CautiousDropout,
  /// scenario_mpc: one input sequence against all M members at once (scenario.hpp, SLSQP); no vote.
  Scenario,
};

/// The margin fractions a cautious solve tries after the full margins, in order.
inline constexpr double kMarginBackoff[] = {0.5, 0.0};

/// "neural_mpc", "dropout_mpc", "oracle_mpc", "cautious_dropout_mpc", "scenario_mpc" -> the kind;
/// throws std::logic_error otherwise.
ControllerKind controller_kind(const std::string& name);

struct EnsembleSettings {
  int M = 10;
  double dropout_p = 0.2;
  double kappa = 1.0;
  double lambda = 0.7;
  double xi = 0.3;
  std::uint64_t seed = 0;
  int threads = 0;             ///< 0: all cores
  ControllerKind controller = ControllerKind::Dropout;
  Vec2 initial_guess = Vec2(0.3, 0.3);
  WarmStart warm_start = WarmStart::Own;
  double period = 0.1;         ///< control period: horizon of the uncertainty prediction
  double cautious_k = 2.0;  ///< cautious_dropout_mpc: margin_k = cautious_k sigma_k
};

struct MemberOutcome {
  SolveStatus status = SolveStatus::Failed;
  double cost = NAN;
  double weight = 0.0;
  Vec2 u0 = Vec2::Zero();
  bool terminal_met = true;
  double terminal_violation = 0.0;
  double obstacle_violation = 0.0;
  double margin_scale = 1.0;  ///< cautious_dropout_mpc: the fraction of the margins this solve kept
  int evaluations = 0;       ///< every try of a backed-off solve included
  std::vector<Vec3> horizon;  ///< predicted states x_0..x_N, filled when requested
};

struct StepOutcome {
  Vec2 u = Vec2::Zero(), u_nn = Vec2::Zero(), u_ens = Vec2::Zero();
  MemberOutcome nn;
  std::vector<MemberOutcome> members;  ///< empty for neural MPC
  std::vector<Vec3> predicted;         ///< each member's RK4 next state under u
  Vec3 mean = Vec3::Constant(NAN), std = Vec3::Constant(NAN);
  int voters = 0;
  /// cautious_dropout_mpc: the margins k sigma_k of knots 0..N used by this step's solves.
  std::vector<double> margins;
};

class EnsembleController {
 public:
  /// Makes one prediction model per solver (the oracle's UnicycleDynamics); null: the network.
  using ModelFactory = std::function<std::unique_ptr<Dynamics>()>;
  /// `mpc.P` must already hold the terminal weight. `prediction_model` is what the MPC solves on
  /// (null: the network `mlp`); the uncertainty is always the network members' spread under the
  /// applied input. Only neural MPC and the oracle take another model.
  EnsembleController(const Mlp& mlp, const MpcSettings& mpc, const EnsembleSettings& ens, const Vec3& x_ref,
                     const ModelFactory& prediction_model = nullptr);
  /// One control step at `step` from state x. keep_horizons copies the predicted trajectories.
  StepOutcome step(long long step, const Vec3& x, bool keep_horizons);
  int threads() const { return pool_.size(); }
  /// The initial guess that solve `i` (0 = full network, 1..M = members) started from in the last
  /// step() (what an audit must re-solve from).
  const std::vector<double>& start(int i) const { return start_[i]; }
  /// The solution u_0..u_{N-1} (interleaved v, omega) of solve `i` in the last step() (what an
  /// audit polishes to tell the basin it ended in).
  const std::vector<double>& solution(int i) const { return solution_[i]; }
  /// The mask of member i (1..M) drawn by the last step().
  const DropoutMask& mask(int i) const { return masks_[i]; }

 private:
  MemberOutcome solve_one(int solver_index, int worker, const Vec3& x, bool keep_horizon);
  /// The solves, vote and blend of every controller but scenario_mpc.
  void solve_step(long long step, const Vec3& x, bool keep_horizons, StepOutcome& out);
  /// Shifts solution u into warm_[i] (the next step's own warm start).
  void shift_into(int i, const std::vector<double>& u);
  /// cautious_dropout_mpc: this step's margins from the members' rollouts under warm_[0].
  std::vector<double> cautious_margins(const Vec3& x);

  const Mlp& mlp_;
  MpcSettings mpc_;
  EnsembleSettings ens_;
  Vec3 x_ref_;
  ThreadPool pool_;
  std::vector<std::unique_ptr<MemberSolver>> solvers_;  ///< one per worker (SLSQP or box_ddp)
  std::vector<DropoutMask> masks_;                   ///< index 0: none (full network), 1..M members
  std::vector<std::vector<double>> warm_;            ///< per solve index: its previous solution, shifted
  std::vector<std::vector<double>> start_;           ///< per solve index: the guess of the last step
  std::vector<std::vector<double>> solution_;        ///< per solve index: the solution of the last step
  /// WarmStart::Feedback: the reference of this step (the full network's previous solution
  /// shifted: inputs, states, gains) and the one solve 0 makes for the next step.
  std::vector<double> ref_u_;
  std::vector<Vec3> ref_x_, next_ref_x_;
  std::vector<Mat23> ref_K_, next_ref_K_;
  std::unique_ptr<NetworkDynamics> predictor_;
  std::unique_ptr<ScenarioSolver> scenario_;  ///< scenario_mpc only
  std::vector<double> margins_;               ///< cautious_dropout_mpc: this step's full margins
};

}  // namespace dmpc
