#pragma once
/// @file run_series.hpp
/// Typed readers of a controller's CSV series in a run directory (docs/formats.md): each reads
/// its file's header through the column lists of run_directory.hpp, so that no reader names a
/// column. Errors name the file and line.
#include <Eigen/Core>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace dmpc::run_dir {

/// What every series has: the file, each row's file line, step and time.
struct Series {
  std::string path;
  std::vector<std::size_t> line;  ///< 1-based file line of each row
  std::vector<long long> step;
  std::vector<double> t;
  std::size_t size() const { return step.size(); }
  /// "<path>:<line of row i>", for an error about row i.
  std::string where(std::size_t i) const;
};

/// trajectory.csv: the measured state (x, y, theta) at each step.
struct Trajectory : Series {
  std::vector<Eigen::Vector3d> x;
};
/// inputs.csv: the applied input and its parts (the full network's and the ensemble's).
struct Inputs : Series {
  std::vector<Eigen::Vector2d> u, u_nn, u_ens;
};
/// calibration.csv: the realized next-state error and its z-score.
struct CalibrationSeries : Series {
  std::vector<Eigen::Vector3d> err, z;
};
/// uncertainty.csv's fixed columns: the predicted next-state mean, its reported std and the
/// members' (epistemic) std.
struct UncertaintySeries : Series {
  std::vector<Eigen::Vector3d> mean, std, epistemic_std;
};

Trajectory read_trajectory(const std::string& path);
Inputs read_inputs(const std::string& path);
CalibrationSeries read_calibration_series(const std::string& path);
UncertaintySeries read_uncertainty(const std::string& path);
/// solves.csv as (step, member) -> the recorded cost; the member is "nn" or a member index.
std::map<std::pair<long long, std::string>, double> read_solve_costs(const std::string& path);

}  // namespace dmpc::run_dir
