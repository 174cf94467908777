#pragma once
/// @file predict.hpp
/// `dropout_mpc predict`: evaluates a weights file on a CSV of inputs.
#include <cstdint>
#include <string>

namespace dmpc {

struct PredictOptions {
  std::string weights;
  std::string input;
  std::string out;
  int samples = 0;  ///< K > 0 adds MC-dropout mean_<name> and std_<name> over K masks
  std::uint64_t seed = 0;
};

/// Reads rows whose columns include what the model reads (others are ignored). A kinematics model
/// reads the state and command columns of its map (model/kinematics_map.hpp) and gives world-frame
/// rates, exactly as the controller's dynamics; any other network gets its named input columns as
/// they are and gives its named outputs. Writes one row per
/// input row with the full network's outputs and, for K > 0, the MC-dropout mean and population
/// std over K masks (mask k of row r is drawn from (seed, r, k)). Returns the number of rows.
std::size_t run_predict(const PredictOptions& opt);

}  // namespace dmpc
