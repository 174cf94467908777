#pragma once
/// @file controller.hpp
/// The controller interface that the closed loop, the audit and calibrate drive, one class per
/// controller (src/control/<name>.cpp), and the registry that maps each config name to its
/// factory and traits. Nothing else compares controller names: a new controller is one new file
/// and one registry line (src/control/registry.cpp).
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "dropout_mpc/control/ensemble.hpp"

namespace dmpc {

/// What the rest of the tool needs to know of a controller, instead of its name.
struct ControllerTraits {
  bool solves_members = false;    ///< M dropout members solve their own NLPs and vote (members.csv has rows)
  bool audited = false;           ///< `audit` can replay its solves (network NLPs, see trace())
  bool calibrates = false;        ///< `calibrate --controller` may fit a scale on its steps
  bool on_plant_model = false;    ///< its MPC predicts with the plant's own model (and its own DARE)
  bool split_votes = false;       ///< metrics.json reports its split votes
  const char* solve_name = "nn";  ///< its own solve's name in solves.csv's member column
  /// Its own solve is SLSQP at mpc.solver.slsqp's evaluation budget whatever mpc.solver.method
  /// says (scenario MPC): reported as budgeted, not as a solve to convergence.
  bool slsqp_own_solve = false;
};

/// The audit's view of the last step's solves: solve i is 0 (the full network) or a member
/// 1..solves()-1, with the guess it started from, the solution it returned and its mask.
class SolveTrace {
 public:
  virtual ~SolveTrace() = default;
  virtual int solves() const = 0;
  virtual const std::vector<double>& start(int i) const = 0;
  virtual const std::vector<double>& solution(int i) const = 0;
  virtual const DropoutMask* mask(int i) const = 0;  ///< null for solve 0
};

class Controller {
 public:
  virtual ~Controller() = default;
  /// One control step at `step` from the measured state x; keep_horizons copies the predicted
  /// trajectories into the outcome.
  virtual StepOutcome step(long long step, const Vec3& x, bool keep_horizons) = 0;
  /// Back to the state before the first step: the first initial guess, no previous solution.
  virtual void reset() = 0;
  virtual int threads() const = 0;
  /// The audit's view of the last step's solves; null where the controller is not audited.
  virtual const SolveTrace* trace() const { return nullptr; }
};

/// What a controller is built from. `mpc.P` already holds its terminal weight; `plant_model`
/// makes the plant's own model, for a controller whose traits say on_plant_model.
struct ControllerContext {
  const Mlp& mlp;
  MpcSettings mpc;
  EnsembleSettings ensemble;
  Vec3 goal;
  std::function<std::unique_ptr<Dynamics>()> plant_model = nullptr;
  /// For a velocity-state network (velocity_state()): the 5-state OCP's terminal weight and the
  /// goal's velocity state (scenario.goal_velocity).
  MatN<5, 5> P_velocity = MatN<5, 5>::Identity() * 10.0;
  Vec2 goal_velocity = Vec2::Zero();
  /// The plant's own model over (x, y, theta, v_b, omega_b) (LagUnicycleDynamics), for a
  /// controller on it with a velocity-state network.
  std::function<std::unique_ptr<DynamicsT<5>>()> plant_model_velocity = nullptr;
  /// control.delay in control periods: the controller solves from the state predicted over it
  /// (delay_compensation.hpp); 0: from the measured state.
  int delay_periods = 0;
  /// Whether the network is a velocity-state model: the network controllers then run over
  /// (x, y, theta, v_b, omega_b) (member_solves.hpp).
  bool velocity_state() const;
};

struct ControllerSpec {
  std::string name;
  ControllerTraits traits;
  std::function<std::unique_ptr<Controller>(const ControllerContext&)> make;
};

/// Every controller, in the order runs and tables list them.
const std::vector<ControllerSpec>& controller_registry();
/// The registry entry of a name; throws InputError "not a controller: <name> (known: ...)" for an
/// unknown one (configs are validated against controller_names() when they are read; a
/// summary.json edited by hand is not).
const ControllerSpec& controller_spec(const std::string& name);
std::vector<std::string> controller_names();

}  // namespace dmpc
