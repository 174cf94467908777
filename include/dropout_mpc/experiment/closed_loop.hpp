#pragma once
/// @file closed_loop.hpp
/// The closed loop of a run, and nothing else: from the start, one control step of the
/// controller, the plant advanced over one control period, until the goal (within tolerance) or
/// the time limit, or the first contact of the plant's footprint with an obstacle (a failure).
/// What a run logs (trajectory, inputs, solves, votes, uncertainty and its
/// calibration) is done by observers that the loop calls at each state and each step, as
/// crocoddyl's solver callbacks are.
#include <functional>
#include <vector>

#include "dropout_mpc/control/calibration.hpp"
#include "dropout_mpc/control/controller.hpp"
#include "dropout_mpc/experiment/config.hpp"
#include "dropout_mpc/plant/plant.hpp"

namespace dmpc {

/// A controller's prediction of the plant's next state x_{k+1}: the step's own, or with
/// control.delay = n periods the one made n steps before (each step predicts the state one period
/// after its command acts, control/delay_compensation.hpp).
struct NextStatePrediction {
  Vec3 mean, std;  ///< the members' mean and spread (StepOutcome::mean, std)
  Vec3 sd;         ///< the reported std (the run's uncertainty model, at x_k's heading and u)
  Vec2 u;          ///< the command acting over the step, which the prediction was made under
  Vec2 mean_velocity = Vec2::Constant(NAN), std_velocity = Vec2::Constant(NAN);  ///< StepOutcome's
};

/// One control step as the observers see it.
struct StepRecord {
  long long step = 0;
  double t = 0.0;
  Vec3 x;  ///< the state the step started from
  const StepOutcome* out = nullptr;
  /// The prediction of x_next; null for the first control.delay periods, whose states the
  /// commands sent before the run (at rest) decide.
  const NextStatePrediction* prediction = nullptr;
  Vec3 x_next;                 ///< the plant's next state
  bool keep_horizons = false;  ///< this step's predicted horizons were kept
};

class LoopObserver {
 public:
  virtual ~LoopObserver() = default;
  /// Every state the loop visits, the last one (goal reached or time out) included.
  virtual void on_state(long long /*step*/, double /*t*/, const Vec3& /*x*/) {}
  /// Every control step, after the plant moved.
  virtual void on_step(const StepRecord& /*r*/) {}
};

struct LoopResult {
  bool reached = false;
  double time_to_goal = NAN;
  bool collided = false;
  double contact_time = NAN;   ///< [s] the plant step of the first contact
  double min_clearance = NAN;  ///< [m] over every plant state visited (NaN without obstacles)
  long long steps = 0;         ///< control steps taken
  Vec3 final_state;
  std::vector<double> step_ms;  ///< wall time of each control step
};

/// The plant over control period `step` under the command u, on the run's noise stream (plant steps
/// step * plant_steps_per_period onwards), its footprint watched for contact with the obstacles.
/// The closed loop and every caller-stepped plant (the Python package's) advance through this.
PlantContact advance_plant_period(Plant& plant, const ExperimentConfig& cfg, long long step, const Vec2& u);

/// Runs the closed loop of `ctrl` from cfg.start; `progress` (optional) after every step.
LoopResult run_closed_loop(const ExperimentConfig& cfg, Controller& ctrl, const UncertaintyReport& ureport,
                           const std::vector<LoopObserver*>& observers,
                           const std::function<void(long long step, double t, double dist, double ms)>& progress);

}  // namespace dmpc
