#pragma once
/// @file run.hpp
/// `dropout_mpc run`: the config's controllers (controller_registry()) in closed loop with the
/// simulated plant, each on the same noise sequence, and the run directory (run_directory.hpp).
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <variant>
#include <vector>

#include "dropout_mpc/control/calibration.hpp"
#include "dropout_mpc/control/controller.hpp"
#include "dropout_mpc/experiment/config.hpp"
#include "dropout_mpc/mpc/dare.hpp"

namespace dmpc {

struct RunOptions {
  std::string config;                  ///< config file (empty: defaults)
  std::vector<std::string> overrides;  ///< "dotted.key=value", applied in order
  std::string weights;                 ///< non-empty: overrides model.weights
  std::string plant;                   ///< non-empty: a `fit-plant` fragment {"plant": {...}} overriding plant.*
  std::string out;                     ///< non-empty: overrides output.dir
  long long seed = -1;                 ///< >= 0: sets plant.seed and ensemble.seed
  bool force = false;                  ///< replace an existing run directory
};

struct Progress {
  std::string controller;
  long long step;
  double t;
  double distance;  ///< ||x - x_ref|| (heading wrapped)
  double step_ms;
};

/// A run's terminal cost in its controllers' layout: over (x, y, theta), or over (x, y, theta, v_b,
/// omega_b) for a velocity-state network.
using RunTerminalCost = std::variant<TerminalCostT<3>, TerminalCostT<5>>;
/// Its source ("dare", ...) and its metrics.json entry (terminal_cost_json).
const std::string& terminal_cost_source(const RunTerminalCost& tc);
nlohmann::json terminal_cost_json(const RunTerminalCost& tc);

/// The terminal weight P the run uses (DARE or its fallback, design.md §1) for the network's
/// controllers, or, for a controller on the plant's model (traits.on_plant_model), from the
/// plant's own kinematics (with its actuator lag beside a velocity-state network), linearized at
/// the goal (with scenario.goal_velocity for a velocity-state network).
RunTerminalCost run_terminal_cost(const ExperimentConfig& cfg, const Mlp& mlp, const std::string& name = "neural_mpc");

/// Throws InputError naming the weights file when the run's controllers cannot run its model: a
/// velocity-state model that is not body-frame or has no training.sample_period.
void require_run_layout(const ExperimentConfig& cfg, const Mlp& mlp);

/// A run's setup from its config, the one that run, audit, calibrate and the Python Controller use,
/// in one order: the network loaded once, the weights file's defaults applied to the config
/// (apply_model_defaults; its notes kept for the run's warnings), the layout checked
/// (require_run_layout). The uncertainty report is resolved by those that report one
/// (resolve_uncertainty).
struct RunSetup {
  ExperimentConfig cfg;
  Mlp mlp;
  std::vector<std::string> notes;
};
RunSetup setup_run(ExperimentConfig cfg);

/// The controller `name` (a controller_registry() name) of a run, as `run` builds it.
std::unique_ptr<Controller> make_controller(const ExperimentConfig& cfg, const Mlp& mlp, const RunTerminalCost& tc,
                                            const std::string& name);

/// What std_* reports (uncertainty.model): the configured model, or with none configured the best
/// that the weights file supports (calibrated if its scale was fitted at this control period,
/// else predictive if it has a residual, else epistemic). Throws InputError naming
/// uncertainty.model when the file lacks what the configured model needs.
UncertaintyReport resolve_uncertainty(const ExperimentConfig& cfg, const Mlp& mlp);

/// Resolves the options into a validated config (the same rules as `run`).
ExperimentConfig resolve_run_config(const RunOptions& opt);

/// Runs the experiment and writes the run directory; returns summary.json's content.
/// `progress` (may be empty) is called after every control step.
/// force_hint: how the caller replaces an existing run directory, named in the refusal ("--force";
/// the Python package's "force=True").
nlohmann::json run_experiment(const ExperimentConfig& cfg, bool force,
                              const std::function<void(const Progress&)>& progress,
                              const std::string& force_hint = "--force");

/// A one-screen text table comparing the controllers of a summary.
std::string format_summary(const nlohmann::json& summary);

}  // namespace dmpc
