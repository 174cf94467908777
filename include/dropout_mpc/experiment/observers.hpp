#pragma once
/// @file observers.hpp
/// The closed loop's observers of a run (closed_loop.hpp): each writes one or more files of the
/// controller's directory (run_directory.hpp's columns) and fills its group of the controller's
/// metrics (metrics.hpp's ControllerMetrics).
#include <string>
#include <vector>

#include "dropout_mpc/experiment/closed_loop.hpp"
#include "dropout_mpc/experiment/metrics.hpp"
#include "dropout_mpc/experiment/run_directory.hpp"
#include "dropout_mpc/util/csv.hpp"

namespace dmpc {

/// trajectory.csv; the path length.
struct TrajectoryLog : LoopObserver {
  explicit TrajectoryLog(ControllerMetrics& m);
  void on_state(long long step, double t, const Vec3& x) override;
  void on_step(const StepRecord& r) override;
  ControllerMetrics& m;
  CsvWriter csv;
};

/// inputs.csv; the control effort.
struct InputLog : LoopObserver {
  explicit InputLog(ControllerMetrics& m);
  void on_step(const StepRecord& r) override;
  ControllerMetrics& m;
  CsvWriter csv;
};

/// solves.csv, members.csv, horizons.csv; the solves by status, the terminal constraint, the
/// obstacle violations and the cautious margins.
struct SolveLog : LoopObserver {
  /// solve_name: the controller's own solve in the member column ("nn"; oracle_mpc, on the plant's
  /// model: "plant"; scenario_mpc: "scenario").
  /// layout: which state the solves start from, and so the trailing columns of solves.csv and
  /// horizons.csv (run_dir::solves_from_columns, horizons_velocity_columns).
  SolveLog(ControllerMetrics& m, std::string solve_name, run_dir::SolvedFrom layout = run_dir::SolvedFrom::Measured);
  void on_step(const StepRecord& r) override;
  ControllerMetrics& m;
  CsvWriter solves, members, horizons;

 private:
  void solve_row(long long s, double t, const std::string& member, const MemberOutcome& o);
  void horizon_rows(long long s, const std::string& member, const MemberOutcome& o);
  std::string nn_name_;
  run_dir::SolvedFrom from_;
  Vec3 from_pose_ = Vec3::Constant(NAN);
  Vec2 from_velocity_ = Vec2::Constant(NAN);
};

/// The vote: members left out of it, and the split votes.
struct VoteLog : LoopObserver {
  explicit VoteLog(ControllerMetrics& m) : m(m) {}
  void on_step(const StepRecord& r) override;
  ControllerMetrics& m;
};

/// uncertainty.csv and calibration.csv; the reported std over the steps. finish() computes the
/// calibration of every uncertainty model the weights file supports on the same errors.
struct UncertaintyLog : LoopObserver {
  /// velocity_state: the controller's state carries (v_b, omega_b), whose members' mean and std
  /// end each row (run_dir::uncertainty_velocity_columns).
  explicit UncertaintyLog(ControllerMetrics& m, bool velocity_state = false);
  void on_step(const StepRecord& r) override;
  void finish();
  ControllerMetrics& m;
  CsvWriter unc, calib;

 private:
  std::vector<Vec3> pred_err_, epi_std_;  ///< realized next state against the predicted mean; members' spread
  std::vector<Vec3> pose_input_;          ///< (theta, v, omega) of each step, for the residual term
  bool velocity_state_;
};

}  // namespace dmpc
