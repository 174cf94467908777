#pragma once
/// @file mlp_io.hpp
/// The weights file "dropout-mpc-mlp/1" (design.md §1): read with full validation, written so
/// that reading it back gives the same doubles.
#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <string>

#include "dropout_mpc/model/mlp.hpp"

namespace dmpc {

inline constexpr const char* kWeightsFormat = "dropout-mpc-mlp/1";

/// Builds an Mlp from parsed JSON. Every failure throws InputError "<origin>: <field>: <what>",
/// e.g. "w.json: layers[1].weight: expected 3 rows of 30, got 3 rows of 29". An optional
/// "calibration" must name the network's inputs, outputs and network_sha256: a calibration
/// fitted for another network is refused, not ignored.
Mlp mlp_from_json(const nlohmann::json& j, const std::string& origin);

/// Loads and validates a weights file.
Mlp load_mlp(const std::string& path);

nlohmann::json mlp_to_json(const Mlp& mlp);

/// SHA-256 of the network alone (format, names, activation, dropout, scaling, layers; not the
/// training or calibration metadata): a calibration is valid for the network with this hash.
std::string network_sha256(const Mlp& mlp);

/// The box of commands (v, omega) a network was trained on: training.ranges, which `train`
/// records over its training split. nullopt when the file does not record it (files made before
/// it did); InputError "<origin>: training.ranges.<key>: ..." when it is malformed.
/// Since issue 50 `train` also records, per bound, the training rows within kNearBound of the
/// range's width of it (rows_near_bound), and the range of every example it read, its test split's
/// too (all_examples); files made before have neither (known = false).
struct CommandRange {
  Eigen::Vector2d lo, hi;
  bool known_support = false;
  Eigen::Vector2d near_lo = Eigen::Vector2d::Zero(), near_hi = Eigen::Vector2d::Zero();  ///< rows near lo, hi
  Eigen::Vector2d all_lo = Eigen::Vector2d::Zero(), all_hi = Eigen::Vector2d::Zero();    ///< every example's range
};
/// A bound "near" which a training row lies: within this fraction of the range's width.
constexpr double kNearBound = 0.05;
/// A model_range bound with fewer training rows near it than this is reported as thin.
constexpr int kMinRowsNearBound = 10;
std::optional<CommandRange> trained_command_range(const Mlp& mlp, const std::string& origin);
/// training.robot, the robot a network's data came from ("" when not recorded).
std::string trained_robot(const Mlp& mlp);

/// Writes a weights file atomically.
void save_mlp(const Mlp& mlp, const std::string& path);

}  // namespace dmpc
