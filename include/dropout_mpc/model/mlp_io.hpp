#pragma once
/// @file mlp_io.hpp
/// The weights file "dropout-mpc-mlp/1" (DESIGN.md §1): read with full validation, written so
/// that reading it back gives the same doubles.
#include <nlohmann/json_fwd.hpp>
#include <string>

#include "dropout_mpc/model/mlp.hpp"

namespace dmpc {

inline constexpr const char* kWeightsFormat = "dropout-mpc-mlp/1";

/// Builds an Mlp from parsed JSON. Every failure throws InputError "<origin>: <field>: <what>",
/// e.g. "w.json: layers[1].weight: expected 3 rows of 30, got 3 rows of 29".
Mlp mlp_from_json(const nlohmann::json& j, const std::string& origin);

/// Loads and validates a weights file.
Mlp load_mlp(const std::string& path);

nlohmann::json mlp_to_json(const Mlp& mlp);

/// Writes a weights file atomically.
void save_mlp(const Mlp& mlp, const std::string& path);

}  // namespace dmpc
