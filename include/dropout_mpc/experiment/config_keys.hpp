#pragma once
/// @file config_keys.hpp
/// Every key of an experiment config, declared once (util/config_keys.hpp): the run config's
/// schema, from which run_defaults, experiment_config_from_json's typed reads, `dropout_mpc config
/// --list` and docs/config.md come. docs/config.md also holds the schemas of `train` and
/// `generate-data`, declared beside their parsers (train_config_keys, datagen_config_keys).
#include <string>
#include <vector>

#include "dropout_mpc/experiment/config.hpp"
#include "dropout_mpc/plant/obstacles.hpp"
#include "dropout_mpc/util/config_keys.hpp"

namespace dmpc {

/// The experiment (run) config's keys, each bound to the ExperimentConfig member it fills, in the
/// order of the reference. experiment_config_from_json reads every bound key through its
/// binding; the unbound ones (their value depends on another key or on the weights file) and
/// the checks that relate two keys are the parser's.
const BoundSchema<ExperimentConfig>& bound_config_keys();
/// Their declarations.
const ConfigSchema& config_keys();
/// The run key named `key`; throws std::logic_error for a name that is not declared (a bug).
const ConfigKey& config_key(const std::string& key);
/// Every schema's reference, run config first, as aligned text (`config --list`) or as Markdown
/// (docs/config.md).
std::string config_keys_text();
std::string config_keys_markdown();

/// A list of {"center": [x, y], "radius": r}: finite numbers, r > 0, no other keys.
std::vector<Obstacle> read_obstacles(const KeyedReader& k, const std::string& key);

}  // namespace dmpc
