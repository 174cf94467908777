#pragma once
/// @file config.hpp
/// The experiment config (design.md §2): a strict JSON document over run_defaults(), with
/// `--set dotted.key=value` overrides, read into typed, range-checked settings.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "dropout_mpc/control/ensemble.hpp"
#include "dropout_mpc/mpc/dare.hpp"
#include "dropout_mpc/plant/plant.hpp"

namespace dmpc {

/// Every key of a run config with its default.
const nlohmann::json& run_defaults();

struct ExperimentConfig {
  nlohmann::json resolved;  ///< every default filled in (xi resolved), exactly what runs
  // The defaults are the declared ones (config_keys.cpp; a test holds them to it).
  std::string weights = "data/jackal_mlp.json";
  std::string scenario = "custom";
  Vec3 start = Vec3::Zero(), goal = Vec3(0.0, 1.0, 0.0);
  Vec2 goal_velocity = Vec2::Zero();  ///< a velocity-state model's goal (v_b, omega_b)
  double tolerance = 0.05, max_time = 20.0;
  PlantParams plant;
  std::vector<Obstacle> obstacles;  ///< scenario.obstacles
  double plant_radius = 0.333;      ///< plant.radius: the footprint that collides
  std::string robot = "jackal";     ///< plant.robot: the robot simulated (checked against the weights' training.robot)
  /// mpc.input_bounds: the NLP's input box is mpc.u_min/u_max as given, or cut to the commands
  /// the weights file's network was trained on (training.ranges).
  enum class InputBounds { Config, ModelRange } input_bounds = InputBounds::Config;
  double period = 0.1;
  int plant_steps_per_period = 10;
  double control_delay = 0.0;  ///< control.delay [s]: compensated by the controllers (control/delay_compensation.hpp)
  int delay_periods = 0;       ///< control.delay in control periods
  MpcSettings mpc;
  TerminalCostSettings terminal_cost;
  EnsembleSettings ensemble;
  std::vector<std::string> controllers = {"neural_mpc",
                                          "dropout_mpc"};  ///< run in this order (controller_registry() names)
  std::string uncertainty_model;  ///< "epistemic" | "predictive" | "calibrated"; "": best supported
  std::string out_dir = "results/run";
  std::vector<long long> horizon_steps;
};

/// Loads `path` (may be empty: defaults only), applies overrides in order, validates.
/// Errors are InputError "<path or flag>: <dotted.key>: <what was expected>"; flag names where the
/// overrides came from ("--set"; the Python package's "overrides").
ExperimentConfig load_experiment_config(const std::string& path, const std::vector<std::string>& overrides,
                                        const std::string& flag = "--set");
/// The same for a config document already in memory (the Python package's dicts); `origin` names
/// it in errors as a path would.
ExperimentConfig load_experiment_config(const nlohmann::json& user, const std::string& origin,
                                        const std::vector<std::string>& overrides, const std::string& flag = "--set");

/// mpc.input_bounds' names.
const EnumNames<ExperimentConfig::InputBounds>& input_bounds_names();

/// Fills what defaults to the weights file, in the typed and the resolved config: ensemble.dropout_p
/// = null is the network's dropout.p (the members are drawn as the network was trained);
/// mpc.input_bounds = "model_range" cuts mpc.u_min/u_max to training.ranges. Returns the notes a
/// user must see: a dropout_p that replaces the file's (both values), a plant.robot that is not
/// the file's training.robot. Throws InputError when model_range has no range to use.
std::vector<std::string> apply_model_defaults(ExperimentConfig& cfg, const Mlp& mlp);

/// A run directory's resolved config.json as it reads today: a key added since it was written
/// (ConfigKey::added_later) and absent from it takes its default, which is what that run did;
/// every other key must be there, as before.
nlohmann::json with_added_keys(nlohmann::json doc);

/// Validates an already merged document (origin names it in errors).
ExperimentConfig experiment_config_from_json(const nlohmann::json& doc, const std::string& origin);

}  // namespace dmpc
