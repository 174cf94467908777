#pragma once
/// @file dataset.hpp
/// Training examples from pose logs: the paper's difference-quotient targets.
///
/// For consecutive samples i, i+1 of one segment, h = t_{i+1} - t_i:
///   xdot_i = (x_{i+1} - x_i) / h,  ydot_i = (y_{i+1} - y_i) / h,
///   thetadot_i = wrap(theta_{i+1} - theta_i) / h      (heading unwrapped across +-pi)
/// paired with the pose and the command (v_i, omega_i) held over [t_i, t_{i+1}).
/// A step longer than max_gap starts a new segment: no derivative is taken across it.
#include <string>
#include <vector>

namespace dmpc {

/// One pose sample of a log.
struct PoseSample {
  double t, x, y, theta, v, omega;
};

/// One example: inputs (x, y, theta, v, omega) and targets (xdot, ydot, thetadot).
struct Example {
  double x, y, theta, v, omega, xdot, ydot, thetadot;
};

inline const std::vector<std::string> kDatasetColumns = {"x", "y", "theta", "v", "omega", "xdot", "ydot", "thetadot"};

struct DifferenceStats {
  std::size_t segments = 0;
  std::size_t gaps = 0;
};

/// Appends the examples of `log` to `out`. Timestamps must increase strictly (checked by the
/// caller, who knows the line numbers). The example's theta is wrapped to (-pi, pi].
DifferenceStats difference_quotients(const std::vector<PoseSample>& log, double max_gap, std::vector<Example>& out);

/// Reads a log CSV with columns t,x,y,theta,v,omega (others ignored). Throws InputError naming
/// the line of a row whose time does not increase.
std::vector<PoseSample> read_pose_log(const std::string& path);

struct CsvTable;
/// The examples of a parsed dataset table, with read_dataset's checks.
std::vector<Example> dataset_from_table(const CsvTable& t);
/// The pose log of a parsed table (columns t,x,y,theta,v,omega), with read_pose_log's checks.
std::vector<PoseSample> pose_log_from_table(const CsvTable& t);

/// Writes examples as CSV with kDatasetColumns, numbers round-trip exact.
void write_dataset(const std::vector<Example>& data, const std::string& path);

/// Reads a dataset CSV (kDatasetColumns; others ignored).
std::vector<Example> read_dataset(const std::string& path);

}  // namespace dmpc
