#pragma once
/// @file datagen.hpp
/// Simulated training data: the plant driven at the logging rate (53 Hz in the paper) by random
/// walks and teleoperation-like command profiles, logged as poses and turned into
/// difference-quotient examples exactly as a real log is (dataset.hpp).
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "dropout_mpc/data/dataset.hpp"
#include "dropout_mpc/plant/plant.hpp"
#include "dropout_mpc/util/config_keys.hpp"

namespace dmpc {

/// The generator's config keys (`generate-data --config`; configs/datagen.json overrides the defaults).
const ConfigSchema& datagen_config_keys();
/// Their defaults document.
const nlohmann::json& datagen_defaults();

/// What a datagen config says, each member filled by its one bound key (datagen_bound_keys);
/// the defaults are the declared ones (a test holds them to it).
struct DatagenOptions {
  std::uint64_t seed = 0;
  double rate_hz = 53.0;
  PlantParams plant;  ///< the model keys (plant_keys.hpp); dt is 1 / rate_hz
  Eigen::VectorXd workspace_x = Eigen::Vector2d(-1.0, 2.0), workspace_y = Eigen::Vector2d(-1.0, 3.0);
  double workspace_margin = 0.5;
  double v_max = 1.2, omega_max = 2.0;
  double episode_seconds = 8.0;
  long long examples_random_walk = 22000, examples_teleop = 22000;
  Eigen::VectorXd pose_noise_std = Eigen::Vector3d::Zero();
  long long previous_rates = 0;  ///< 1: Example::prev and dt filled (difference_quotients)
  Eigen::VectorXd random_walk_step_std = Eigen::Vector2d(0.08, 0.2);
  double random_walk_jump_probability = 0.01;
  Eigen::VectorXd teleop_segment_seconds = Eigen::Vector2d(0.5, 2.5);
  Eigen::VectorXd teleop_accel = Eigen::Vector2d(1.5, 4.0);
};
const BoundSchema<DatagenOptions>& datagen_bound_keys();
/// Reads and checks a merged datagen config; `origin` names it in errors.
DatagenOptions datagen_options_from_json(const nlohmann::json& config, const std::string& origin);

struct DatagenSummary {
  std::size_t random_walk = 0, teleop = 0, episodes = 0;
};

/// Generates the examples of a merged datagen config; `origin` names it in errors.
std::vector<Example> generate_data(const nlohmann::json& config, const std::string& origin, DatagenSummary* summary);

}  // namespace dmpc
