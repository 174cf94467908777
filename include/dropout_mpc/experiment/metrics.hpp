#pragma once
/// @file metrics.hpp
/// The per-controller metrics of a run. One typed record per controller (ControllerMetrics),
/// filled by the closed loop and its observers (observers.hpp); metrics.json and the controller's
/// summary.json entry are generated from it. The printed run table (format_summary), the sweep's
/// summary.csv columns and its headline table read summary.json by name through the field
/// descriptors below, never by position.
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "dropout_mpc/control/calibration.hpp"
#include "dropout_mpc/experiment/closed_loop.hpp"
#include "dropout_mpc/util/config_json.hpp"  // json_at

namespace dmpc {

/// One controller's metrics; each group is filled by the observer named beside it.
struct ControllerMetrics {
  std::string controller;
  LoopResult loop;  ///< run_closed_loop: reached, time to goal, contact, steps, step times
  Vec3 goal = Vec3::Zero();
  double period = 0.0;  ///< the control period (real-time factor, control effort)
  int threads = 0;
  double tolerance = 0.0;    ///< scenario.tolerance (the settling band is twice it)
  double path_length = 0.0;  ///< TrajectoryLog
  /// TrajectoryLog: the time of the first state after which every state is within 2 x tolerance
  /// of the goal (NaN: the last state is not); settle_from is that candidate while the loop runs.
  double settling_time = NAN, settle_from = NAN;
  double control_effort = 0.0;  ///< InputLog: sum over steps of (v^2 + omega^2) period
  /// InputLog: the applied input's total variation sum_k |u_k - u_{k-1}| and its sign flips
  /// (u_k u_{k-1} < 0), per input (v, omega), over the steps after the first.
  Vec2 input_tv = Vec2::Zero(), sign_flips = Vec2::Zero();
  Vec2 last_u = Vec2::Constant(NAN);
  /// InputLog: the applied inputs outside the commands the network was trained on (the weights
  /// file's training.ranges; has_range false when it records none), per input and in either.
  bool has_range = false;
  Vec2 range_lo = Vec2::Zero(), range_hi = Vec2::Zero();
  Vec2 outside = Vec2::Zero();
  long long outside_any = 0, input_steps = 0;
  // SolveLog: every solve by status; the terminal constraint; obstacles; cautious margins.
  /// The solver of every solve and its budget: box_ddp runs to convergence (budget 0: none, its
  /// max_iter is a safeguard); SLSQP stops at mpc.solver.slsqp.maxeval evaluations (budgeted).
  std::string solver_method;
  int solver_budget = 0;
  /// The input bounds every solve and the applied input obey (mpc.u_min/u_max, after
  /// mpc.input_bounds = "model_range" cut them to the network's training range where asked):
  /// the run's input_bounds_json, as summary.json has it.
  nlohmann::json input_bounds;
  std::map<std::string, long long> by_status;
  long long solves = 0, terminal_met_nn = 0, terminal_met_all = 0;
  double max_obstacle_violation = 0.0;
  long long margin_steps = 0, backed_off = 0;
  double margin_sum = 0.0, margin_max = 0.0;
  // VoteLog: members left out of the vote, and split votes (reported where the traits say so).
  long long excluded_member_votes = 0, steps_without_voters = 0;
  bool split_votes = false;
  long long vote_steps = 0, split_steps = 0, split_ens_slower = 0, split_as_nn = 0;
  // The run's settings the figures depend on.
  nlohmann::json terminal_constraint_type;  ///< mpc.terminal_constraint.type, as resolved
  nlohmann::json terminal_cost;             ///< terminal_cost_json of the P used
  int members = 0;                          ///< ensemble.M
  UncertaintyReport uncertainty;            ///< what std_* reports
  // UncertaintyLog: the reported std over the steps, and its calibration by model.
  Vec3 std_sum = Vec3::Zero(), std_max = Vec3::Zero();
  long long std_n = 0;
  nlohmann::json calibration_by_model;  ///< model name -> its calibration figures
  bool scale_in_sample = false;         ///< the calibrated std's scale was fitted on this seed and goal
};

/// metrics.json of a controller.
nlohmann::json metrics_json(const ControllerMetrics& m);
/// Its entry in summary.json's controllers, from its metrics.json.
nlohmann::json summary_entry(const nlohmann::json& metrics);
/// A vector as a JSON array, non-finite entries null.
nlohmann::json vec_json(const Eigen::VectorXd& v);

struct MetricField {
  std::string column;  ///< summary.csv column suffix: <controller>_<column>
  std::string path;    ///< dotted path in summary.json's controllers.<name> entry
  std::string label;   ///< the printed run table's row label ("" = not printed)
  int precision = 0;   ///< decimals in the printed table
  bool in_csv = true;  ///< a summary.csv column
};

/// In the order of summary.csv's columns (then the three mean_std_* columns) and of the table.
const std::vector<MetricField>& metric_fields();
/// The field with this column name; throws std::logic_error for an unknown one (a bug).
const MetricField& metric_field(const std::string& column);
/// The field's value in a controller's summary entry as a number (true/false as 1/0); NaN when
/// absent or null.
double metric_value(const nlohmann::json& controller_summary, const MetricField& f);

}  // namespace dmpc
