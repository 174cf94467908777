#pragma once
/// @file calibration.hpp
/// How well the reported next-state uncertainty describes what the plant did (docs/uncertainty.md,
/// "Calibration metrics per component"). For each step, the error e = realized - predicted mean
/// (heading wrapped to (-pi, pi]: pose_difference in util/angles.hpp) and the z-score z = e / s with the reported std
/// s.
///
/// What the reported std s is (uncertainty.model), per state component j = x, y, theta:
///   epistemic:  s_epi, the members' spread of the predicted next state (population std over M masks;
///               the dynamics' own step: RK4 for the pose model, one Euler step for the velocity state);
///   predictive: sqrt(s_epi^2 + T^2 q_j), where q = the model's residual rate variance in the
///               robot's body frame, r(u) = a + b v^2 + c omega^2 (along-track, cross-track,
///               heading rate), turned to the world frame at the step's heading theta:
///                 q_x = cos^2 r_along + sin^2 r_cross, q_y = sin^2 r_along + cos^2 r_cross,
///                 q_theta = r_heading.
///               It is the data-driven, input-dependent counterpart of Gal & Ghahramani's 1/tau,
///               fitted on held-out data (experiment/calibrate.hpp); first order over one period T.
///   calibrated: scale_j * predictive, one scale per component fitted on calibration runs.
#include <Eigen/Core>
#include <vector>

#include "dropout_mpc/model/mlp.hpp"  // ResidualModel, stored with the network

namespace dmpc {

/// The smallest std the NLL takes [m or rad]: a std that is positive but below it (a member
/// spread that nearly vanishes, e.g. ReLU units all off) counts as kNllStdFloor in the NLL, so
/// that one such step cannot make the mean 1e29.
inline constexpr double kNllStdFloor = 1e-4;

/// Per-component summary over the steps whose std is finite and > 0 (others are not counted;
/// those with std 0 are counted in n_zero):
///   coverage_k = share of |e| <= k s (k = 1, 2, 3),
///   nll = mean of 1/2 log(2 pi f^2) + e^2 / (2 f^2), f = max(s, kNllStdFloor) (Gaussian negative
///   log-likelihood; n_floored steps had s < kNllStdFloor),
///   bias = mean e, rmse = sqrt(mean e^2), mean_std = mean s, n = steps counted.
///   z_kurtosis = excess kurtosis of z = e / s (0 for a Gaussian: the shape the std cannot fix);
///   interval_coverage[l] = share of |e| <= q[l] s for the conformal multiples q (if given).
struct CalibrationStats {
  Eigen::Vector3d coverage1 = Eigen::Vector3d::Constant(NAN), coverage2 = coverage1, coverage3 = coverage1;
  Eigen::Vector3d nll = coverage1, bias = coverage1, rmse = coverage1, mean_std = coverage1;
  Eigen::Vector3d z_kurtosis = coverage1;
  std::vector<Eigen::Vector3d> interval_coverage;
  Eigen::Vector3i n = Eigen::Vector3i::Zero();
  Eigen::Vector3i n_zero = Eigen::Vector3i::Zero(), n_floored = Eigen::Vector3i::Zero();
};

CalibrationStats calibration_stats(const std::vector<Eigen::Vector3d>& err, const std::vector<Eigen::Vector3d>& std,
                                   const std::vector<Eigen::Vector3d>& interval_q = {});

/// Split-conformal multiple at level a of the scores (|e| / s of the calibration steps; non-finite
/// ones are skipped): the ceil((n + 1) a)-th smallest of the n scores, which covers a new
/// exchangeable step with probability >= a. +inf when ceil((n + 1) a) > n (too few steps).
double conformal_quantile(std::vector<double> scores, double a);

/// Excess kurtosis m4 / m2^2 - 3 of the finite values (moments about their mean); NaN for < 2.
double excess_kurtosis(const std::vector<double>& v);

enum class UncertaintyModel { Epistemic, Predictive, Calibrated };
const char* uncertainty_model_name(UncertaintyModel m);

/// The residual's variance of the next state (x, y, theta) over one period T at heading theta.
Eigen::Vector3d residual_state_variance(const ResidualModel& r, double period, double theta, double v, double omega);

/// What a run reports as std_*.
struct UncertaintyReport {
  UncertaintyModel model = UncertaintyModel::Epistemic;
  ResidualModel residual;
  double period = 0.0;
  Eigen::Vector3d scale = Eigen::Vector3d::Ones();
  /// Calibrated model only, when the file has them: the interval at level interval_levels[l] is
  /// mean +- interval_q[l] std.
  std::vector<double> interval_levels;
  std::vector<Eigen::Vector3d> interval_q;
};

/// The reported std for the members' spread s_epi at heading theta under the input (v, omega).
Eigen::Vector3d reported_std(const UncertaintyReport& u, const Eigen::Vector3d& epistemic, double theta, double v,
                             double omega);

/// Negative log-likelihood (up to constants) of errors e_i ~ N(0, w_i + p . phi_i) with epistemic
/// variance w_i and features phi_i = (1, v_i^2, omega_i^2); `grad` (if non-null) gets dL/dp.
double residual_nll(const Eigen::Vector3d& p, const std::vector<double>& err, const std::vector<double>& epi_var,
                    const std::vector<Eigen::Vector3d>& phi, Eigen::Vector3d* grad);

/// The maximum-likelihood p = (a, b, c) >= 0 of residual_nll (pairs with a non-finite value are
/// skipped), by NLopt's bound-constrained L-BFGS in units of mean e^2. Zeros when every error is 0.
Eigen::Vector3d fit_residual_variance(const std::vector<double>& err, const std::vector<double>& epi_var,
                                      const std::vector<Eigen::Vector3d>& phi);

/// Maximum-likelihood scale c of errors e_i ~ N(0, (c s_i)^2): c = sqrt(mean e_i^2 / s_i^2) over
/// the pairs with finite e and finite s > 0; NaN when none.
double fit_std_scale(const std::vector<double>& err, const std::vector<double>& std);

}  // namespace dmpc
