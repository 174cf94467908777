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

/// Reads rows whose columns include the model's inputs (others are ignored). A kinematics model's
/// input is built as the controller builds it (mpc/dynamics.hpp: the heading wrapped to
/// (-pi, pi]); any other network gets the columns as they are. Writes one row per
/// input row with the full network's outputs and, for K > 0, the MC-dropout mean and population
/// std over K masks (mask k of row r is drawn from (seed, r, k)). Returns the number of rows.
std::size_t run_predict(const PredictOptions& opt);

}  // namespace dmpc
