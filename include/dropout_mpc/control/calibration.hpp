#pragma once
/// @file calibration.hpp
/// How well the reported next-state uncertainty describes what the plant did (DESIGN.md §5,
/// "Calibration metrics per component"). For each step, the error e = realized - predicted mean
/// (heading wrapped to (-pi, pi]: pose_difference in util/angles.hpp) and the z-score z = e / s with the reported std s.
#include <Eigen/Core>
#include <vector>

namespace dmpc {

/// Per-component summary over the steps whose std is finite and > 0 (others are not counted):
///   coverage_k = share of |e| <= k s (k = 1, 2, 3),
///   nll = mean of 1/2 log(2 pi s^2) + e^2 / (2 s^2) (Gaussian negative log-likelihood),
///   bias = mean e, rmse = sqrt(mean e^2), mean_std = mean s, n = steps counted.
struct CalibrationStats {
  Eigen::Vector3d coverage1 = Eigen::Vector3d::Constant(NAN), coverage2 = coverage1, coverage3 = coverage1;
  Eigen::Vector3d nll = coverage1, bias = coverage1, rmse = coverage1, mean_std = coverage1;
  Eigen::Vector3i n = Eigen::Vector3i::Zero();
};

CalibrationStats calibration_stats(const std::vector<Eigen::Vector3d>& err, const std::vector<Eigen::Vector3d>& std);

}  // namespace dmpc
