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
#include "dropout_mpc/control/delay_compensation.hpp"

namespace dmpc {

/// How each solve of a step starts (ensemble.warm_start), a strategy of MemberSolves. `warm[i]`
/// is solve i's previous solution shifted by one knot (the first guess before the first step).
template <int NX>
class WarmStartPolicyT {
 public:
  using Problem = ShootingProblemT<NX>;
  virtual ~WarmStartPolicyT() = default;
  virtual void reset() {}
  /// Before the step's solves (solve 0 overwrites warm[0] as it ends).
  virtual void begin_step(const std::vector<std::vector<double>>& /*warm*/) {}
  /// Solve i's guess, written to start, and the fallback it returns (what an unusable solve gives).
  virtual const std::vector<double>& guess(int i, Problem& prob, const std::vector<std::vector<double>>& warm,
                                           std::vector<double>& start) = 0;
  /// After solve i (its rollout is prob's states).
  virtual void solved(int /*i*/, const Problem& /*prob*/, const MemberSolverT<NX>& /*solver*/, SolveStatus /*status*/) {
  }
  /// True: solve 0 runs alone first, then seeds() may change the members' warm starts.
  virtual bool solve_first() const { return false; }
  virtual void seed_members(const MemberOutcome& /*nn*/, std::vector<std::vector<double>>& /*warm*/) {}
  /// After every solve of the step.
  virtual void end_step() {}
};

/// The policy of a WarmStart (own, full_network, feedback) for horizons of N knots.
template <int NX>
std::unique_ptr<WarmStartPolicyT<NX>> make_warm_start(WarmStart w, int N);

/// The velocity state (v_b, omega_b) from successive measured poses, by the dataset's own rule
/// (`dataset --previous-rates`): the body forward rate and the heading rate over the last control
/// period, in the body frame at its start heading, (cos t, sin t) . (p_k - p_{k-1}) / T and
/// wrap(theta_k - theta_{k-1}) / T; zero before the second pose (a run starts at rest).
class VelocityEstimate {
 public:
  explicit VelocityEstimate(double period) : period_(period) {}
  void reset() { have_ = false; }
  /// The state (pose, v_b, omega_b) at the measured pose x; x becomes the previous pose.
  Vec5 state(const Vec3& x);

 private:
  double period_;
  bool have_ = false;
  Vec3 prev_ = Vec3::Zero();
};

template <int NX>
class MemberSolvesT : public SolveTrace {
 public:
  using VecX = VecN<NX>;
  /// Makes one prediction model per solver; null: the network.
  using ModelFactory = std::function<std::unique_ptr<DynamicsT<NX>>()>;
  /// `ocp.P` must already hold the terminal weight.
  MemberSolvesT(const Mlp& mlp, const OcpT<NX>& ocp, const SolverOptions& solver, const EnsembleSettings& ens,
                const VecX& x_ref, const ModelFactory& prediction_model = nullptr);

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
  std::vector<MemberOutcome> solve(int n, const VecX& x, bool keep_horizons, const std::vector<double>* margins);
  /// Each member's next state over one control period from x under u (RK4 for the pose, one Euler
  /// step of the sample period for the velocity state, member_solves.cpp); their mean and std
  /// (the velocity state's in out.mean_velocity, std_velocity).
  void predict(const VecX& x, const Vec2& u, StepOutcome& out);
  /// The members' position spread (position_spread) at knots 0..N of their rollouts from x under
  /// the full network's warm start (its previous solution shifted).
  std::vector<double> member_spread(const VecX& x);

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
  MemberOutcome solve_one(int i, int worker, const VecX& x, bool keep_horizon, const std::vector<double>* margins);
  void shift_into(int i, const std::vector<double>& u);

  const Mlp& mlp_;
  OcpT<NX> mpc_;
  EnsembleSettings ens_;
  ThreadPool pool_;
  std::vector<std::unique_ptr<MemberSolverT<NX>>> solvers_;  ///< one per worker
  std::vector<DropoutMask> masks_;                           ///< index 0: none (full network), 1..M members
  std::vector<std::vector<double>> warm_;                    ///< per solve: its previous solution, shifted
  std::vector<std::vector<double>> start_;                   ///< per solve: the guess of the last step
  std::vector<std::vector<double>> solution_;                ///< per solve: the solution of the last step
  std::unique_ptr<WarmStartPolicyT<NX>> warm_start_;
  std::unique_ptr<DynamicsT<NX>> predictor_;  ///< the network (masked per member)
  int last_solves_ = 0;                       ///< how many solves the last step made
  Vec2 u_prev_ = Vec2::Zero();
};

extern template class MemberSolvesT<3>;
extern template class MemberSolvesT<5>;
using MemberSolves = MemberSolvesT<3>;

/// The OCP and goal of a controller's layout: the config's (NX = 3), or the velocity-state OCP
/// (velocity_ocp with P_velocity) and the goal with its velocity (NX = 5).
template <int NX>
OcpT<NX> layout_ocp(const ControllerContext& c);
template <int NX>
VecN<NX> layout_goal(const ControllerContext& c);

/// A controller built on MemberSolves: its reset, threads and the audit's trace are its solves',
/// and each step's applied input becomes the next step's previous input. It solves from the
/// measured state: the pose, with its VelocityEstimate for a velocity-state controller (NX = 5);
/// with a declared delay (c.delay_periods), from that state's DelayPrediction on the controller's
/// own model.
template <int NX>
class MemberSolvesControllerT : public Controller {
 public:
  using VecX = VecN<NX>;
  explicit MemberSolvesControllerT(const ControllerContext& c,
                                   const typename MemberSolvesT<NX>::ModelFactory& model = nullptr)
      : solves_(c.mlp, layout_ocp<NX>(c), c.mpc.solver, c.ensemble, layout_goal<NX>(c), model),
        ens_(c.ensemble),
        u_min_(c.mpc.u_min),
        u_max_(c.mpc.u_max),
        velocity_(c.ensemble.period) {
    if (c.delay_periods > 0)
      delay_ = std::make_unique<DelayPredictionT<NX>>(model ? model() : network_dynamics<NX>(c.mlp), c.mpc.integrator,
                                                      c.ensemble.period, c.delay_periods);
  }
  StepOutcome step(long long step, const Vec3& x, bool keep_horizons) final {
    VecX xs;
    if constexpr (NX == 3)
      xs = x;
    else
      xs = velocity_.state(x);
    if (delay_) xs = delay_->predict(xs);
    StepOutcome out = decide(step, xs, keep_horizons);
    out.solved_pose = xs.template head<3>();
    if constexpr (NX == 5) out.velocity = xs.template tail<2>();
    solves_.set_previous_input(out.u);
    if (delay_) delay_->sent(out.u);
    return out;
  }
  void reset() override {
    solves_.reset();
    velocity_.reset();
    if (delay_) delay_->reset();
  }
  int threads() const override { return solves_.threads(); }
  const SolveTrace* trace() const override { return &solves_; }

 protected:
  /// The controller's own step (what step() returns).
  virtual StepOutcome decide(long long step, const VecX& x, bool keep_horizons) = 0;
  MemberSolvesT<NX> solves_;
  EnsembleSettings ens_;
  Vec2 u_min_, u_max_;  ///< the NLP's input box: the applied input's saturation
  VelocityEstimate velocity_;
  std::unique_ptr<DelayPredictionT<NX>> delay_;  ///< null without a declared delay
};
using MemberSolvesController = MemberSolvesControllerT<3>;

/// The controller C<3> or C<5>, by the context's layout (ControllerContext::velocity_state()).
template <template <int> class C, class... Args>
std::unique_ptr<Controller> make_in_layout(const ControllerContext& c, Args&&... args) {
  if (c.velocity_state()) return std::make_unique<C<5>>(c, std::forward<Args>(args)...);
  return std::make_unique<C<3>>(c, std::forward<Args>(args)...);
}

}  // namespace dmpc
