#pragma once
/// @file datagen.hpp
/// Simulated training data: the plant driven at the logging rate (53 Hz in the paper) by random
/// walks and teleoperation-like command profiles, logged as poses and turned into
/// difference-quotient examples exactly as a real log is (dataset.hpp).
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "dropout_mpc/data/dataset.hpp"
#include "dropout_mpc/util/config_keys.hpp"

namespace dmpc {

/// The generator's config keys (`generate-data --config`; configs/datagen.json overrides the defaults).
const ConfigSchema& datagen_config_keys();
/// Their defaults document.
const nlohmann::json& datagen_defaults();

struct DatagenSummary {
  std::size_t random_walk = 0, teleop = 0, episodes = 0;
};

/// Generates the examples of a merged datagen config; `origin` names it in errors.
std::vector<Example> generate_data(const nlohmann::json& config, const std::string& origin, DatagenSummary* summary);

}  // namespace dmpc
