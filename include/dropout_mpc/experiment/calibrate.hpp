#pragma once
/// @file calibrate.hpp
/// `dropout_mpc calibrate`: fits the uncertainty calibration of a weights file (docs/uncertainty.md
/// "Uncertainty"; the formulas are in control/calibration.hpp) and stores it, with what it was
/// fitted on, in the file's optional "calibration" field.
///
/// Residual (--data): on held-out one-period transitions, i.e. the rows of a dataset CSV that the
/// model was not trained on (the trainer's test split when the file is the model's training data,
/// recognized by training.data_sha256; every row otherwise), the members' rates f_k (M masks as the
/// controller draws them, from (ensemble.seed, row, k)) give a mean and a population std s_epi per
/// output; residual_std_j^2 is the maximum-likelihood r_j of d_j - mean_j ~ N(0, s_epi_j^2 + r_j)
/// for the logged rate d. Over one control period T this is first order: the next state's error
/// is T (d - mean) and its spread T s_epi, so s_res = T residual_std.
///
/// Scale (--runs): on finished calibration runs (made with this network, their seeds and goals
/// kept apart from any evaluation), per component c_j = sqrt(mean e_j^2 / s_j^2) with the
/// predictive s_j = sqrt(s_epi_j^2 + (T residual_std_j)^2) of each step and its realized error e_j
/// (uncertainty.csv's epistemic_std_*, calibration.csv's err_*).
///
/// Intervals (with --runs, docs/uncertainty.md): on the same steps, per component
/// and level a (--levels, default 0.68 and 0.95), the split-conformal multiple q_a = the
/// ceil((n+1) a)-th smallest of |e_j| / (c_j s_j) over the n steps (conformal_quantile), so
/// mean +- q_a c_j s_j covers a new exchangeable step with probability >= a whatever the errors'
/// shape. Stored in the file's calibration.intervals; runs with uncertainty.model = calibrated
/// write the intervals into uncertainty.csv.
#include <cstddef>
#include <iosfwd>
#include <string>
#include <vector>

namespace dmpc {

struct CalibrateOptions {
  std::string config;                  ///< experiment config: ensemble M, dropout_p and seed
  std::vector<std::string> overrides;  ///< "dotted.key=value"
  std::string weights;                 ///< non-empty: overrides model.weights
  std::string data;                    ///< dataset CSV for the residual (empty: keep the file's)
  std::vector<std::string> runs;       ///< calibration run directories for the scale
  std::string controller = "dropout_mpc";
  std::string out;                            ///< the calibrated weights file (may be the input)
  std::size_t min_rows = 200;                 ///< fewer held-out rows or calibration steps is an error
  std::vector<double> levels = {0.68, 0.95};  ///< conformal interval levels, increasing, in (0, 1)
};

/// Fits, writes `out` and returns a summary of the fit (several lines).
std::string run_calibrate(const CalibrateOptions& opt);

}  // namespace dmpc
