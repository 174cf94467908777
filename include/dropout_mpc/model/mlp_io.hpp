#pragma once
/// @file mlp_io.hpp
/// The weights file "dropout-mpc-mlp/1" (design.md §1): read with full validation, written so
/// that reading it back gives the same doubles.
#include <nlohmann/json_fwd.hpp>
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

/// Writes a weights file atomically.
void save_mlp(const Mlp& mlp, const std::string& path);

}  // namespace dmpc
