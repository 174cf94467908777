#pragma once
/// @file predict.hpp
/// `dropout_mpc predict`: evaluates a weights file on a CSV of inputs.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace dmpc {

struct PredictOptions {
  std::string weights;
  std::string input;
  std::string out;
  int samples = 0;  ///< K > 0 adds MC-dropout mean_<name> and std_<name> over K masks
  std::uint64_t seed = 0;
};

class Mlp;

/// What `predict` computes for one row, for the CLI and the Python package alike. A kinematics
/// model reads the state and command columns of its map (model/kinematics_map.hpp) and gives
/// world-frame rates, exactly as the controller's dynamics; any other network reads its named
/// inputs as they are and gives its named outputs. Not thread-safe (one workspace).
class Predictor {
 public:
  explicit Predictor(const Mlp& mlp);  ///< keeps a reference to mlp
  ~Predictor();
  Predictor(const Predictor&) = delete;
  Predictor& operator=(const Predictor&) = delete;
  /// The columns a row holds, in order, and the outputs' names.
  const std::vector<std::string>& columns() const;
  const std::vector<std::string>& outputs() const;
  /// Row r (values of columns()): the full network's outputs into `full`, and for samples K > 0
  /// the MC-dropout mean and population std over K masks (mask k of row r drawn from (seed, r, k))
  /// into `mean` and `std`; each of outputs().size() numbers.
  void predict(const double* row, std::uint64_t r, int samples, std::uint64_t seed, double* full, double* mean,
               double* std);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Reads rows whose columns include what the model reads (others are ignored). A kinematics model
/// reads the state and command columns of its map (model/kinematics_map.hpp) and gives world-frame
/// rates, exactly as the controller's dynamics; any other network gets its named input columns as
/// they are and gives its named outputs. Writes one row per
/// input row with the full network's outputs and, for K > 0, the MC-dropout mean and population
/// std over K masks (mask k of row r is drawn from (seed, r, k)). Returns the number of rows.
std::size_t run_predict(const PredictOptions& opt);

}  // namespace dmpc
