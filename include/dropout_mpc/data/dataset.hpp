#pragma once
/// @file dataset.hpp
/// Training examples from pose logs: the paper's difference-quotient targets.
///
/// For consecutive samples i, i+1 of one segment, h = t_{i+1} - t_i:
///   xdot_i = (x_{i+1} - x_i) / h,  ydot_i = (y_{i+1} - y_i) / h,
///   thetadot_i = wrap(theta_{i+1} - theta_i) / h      (heading unwrapped across +-pi)
/// paired with the pose and the command (v_i, omega_i) held over [t_i, t_{i+1}).
/// A step longer than max_gap starts a new segment: no derivative is taken across it.
#include <cmath>
#include <string>
#include <vector>

namespace dmpc {

/// One pose sample of a log.
struct PoseSample {
  double t, x, y, theta, v, omega;
};

/// The robot's body rates measured over the step before an example's (the velocity state a
/// model of inertia needs): the previous pose's step, by the same window as the example's
/// target, rotated into the body frame at that step's start heading, so that they are the
/// previous row's targets as a body-frame model sees them. known is false where that step is not
/// inside the example's segment (a segment's first row, or its first window/2 rows): never
/// across a gap or a dropped spike.
struct PreviousRates {
  double forward = 0.0, lateral = 0.0, heading = 0.0;  ///< [m/s, m/s, rad/s]
  bool known = false;
};

/// One example: inputs (x, y, theta, v, omega) and targets (xdot, ydot, thetadot).
struct Example {
  double x, y, theta, v, omega, xdot, ydot, thetadot;
  /// The logging session (0, 1, ... in log order; `dataset --session-gap`), or -1: not known.
  /// A dataset CSV carries it in an optional `session` column.
  int session = -1;
  /// `dataset --previous-rates`; a dataset CSV carries them in the optional kPreviousRateColumns.
  PreviousRates prev{};
  /// [s] the step the targets are over (t_{i+1} - t_i), with the previous rates (column `dt`): a
  /// velocity-state model's sample period is its training rows' median (NaN: not known).
  double dt = NAN;
};

inline const std::vector<std::string> kDatasetColumns = {"x", "y", "theta", "v", "omega", "xdot", "ydot", "thetadot"};
/// The optional previous-rate columns (all five or none): prev_known is 1 or 0 (then the rates
/// are written 0 and mean nothing), dt the example's own step.
inline const std::vector<std::string> kPreviousRateColumns = {"prev_known", "prev_xdot_body", "prev_ydot_body",
                                                              "prev_thetadot", "dt"};

struct DifferenceStats {
  std::size_t segments = 0;
  std::size_t gaps = 0;
};

/// Appends the examples of `log` to `out`. Timestamps must increase strictly (checked by the
/// caller, who knows the line numbers). The example's theta is wrapped to (-pi, pi]. With
/// previous_rates, each example's step dt, and its prev (the previous example's targets in the body
/// frame at that step's start heading) where the step before is in the same segment.
DifferenceStats difference_quotients(const std::vector<PoseSample>& log, double max_gap, std::vector<Example>& out,
                                     bool previous_rates = false);

/// How `dataset` turns a real log into examples (docs/subcommands.md, `dataset`). Before any derivative is
/// taken the log is cut into segments:
///   - at gaps: a step longer than max_gap (default gap_factor x the log's median step);
///   - at outliers: a step whose implied speed |dp|/h exceeds max_speed or whose implied turn
///     rate |wrap(dtheta)|/h exceeds max_turn (defaults: the log's largest |command| plus
///     speed_margin, turn_margin). When skipping 1..max_spike poses gives a step within the
///     bounds (and max_gap), those poses are a spike and are dropped; otherwise the segment is
///     split there.
/// Targets, for pose i of a segment and the command u_i held over [t_i, t_{i+1}): window = 2 is
/// the difference quotient over that interval; window = 2k (k >= 2) is a local quadratic
/// least-squares fit (Savitzky-Golay on the uneven times) to the poses i-k+1 .. i+k, its slope
/// at the interval's midpoint (heading unwrapped within the window). A row whose window leaves
/// its segment, or spans a change of command (the target must belong to one held command), gets
/// no example.
struct DatasetSettings {
  double max_gap = 0.0;  ///< [s] > 0: given; 0: gap_factor x median step
  double gap_factor = 2.5;
  double max_speed = 0.0;  ///< [m/s] > 0: given; 0: max |v| + speed_margin
  double speed_margin = 0.5;
  double max_turn = 0.0;  ///< [rad/s] > 0: given; 0: max |omega| + turn_margin
  double turn_margin = 1.0;
  int max_spike = 3;  ///< longest run of poses dropped as one spike
  int window = 2;     ///< poses per target (even, >= 2)
  double settle =
      0.0;  ///< [s] > 0: no example within this time after a command change (the robot's response to the step)
  /// [s] > 0: a step longer than this starts a new logging session (Example::session); 0: none.
  double session_gap = 0.0;
  bool previous_rates = false;    ///< fill Example::prev (`dataset --previous-rates`)
  std::size_t min_examples = 50;  ///< fewer is an error: too little for a model
};

/// Where every row of the log went: examples + segment_ends + outlier_poses + window_short +
/// command_changes + unsettled = samples.
struct DatasetReport {
  std::size_t samples = 0, examples = 0, segments = 0;
  double median_step = 0.0, max_gap = 0.0, max_speed = 0.0, max_turn = 0.0;
  std::size_t gaps = 0;              ///< segment splits at a gap
  std::size_t outlier_splits = 0;    ///< segment splits at a jump within the bounds' reach
  std::size_t outlier_poses = 0;     ///< rows dropped as spikes
  std::size_t segment_ends = 0;      ///< rows that end a segment (no step after them)
  std::size_t window_short = 0;      ///< rows whose smoothing window leaves the segment
  std::size_t command_changes = 0;   ///< rows whose window spans a change of command
  std::size_t unsettled = 0;         ///< rows within `settle` of a command change
  std::size_t previous_unknown = 0;  ///< with previous_rates: examples whose previous step is outside their segment
  std::vector<std::size_t> example_segment;  ///< per example: its segment
  std::vector<double> example_step;          ///< per example: t_{i+1} - t_i
  std::vector<double> example_settled;       ///< per example: time since its command began (or its segment)
};

/// Builds the examples of a log (at least 2 samples). Throws InputError naming `origin` when
/// fewer than settings.min_examples remain.
std::vector<Example> build_dataset(const std::vector<PoseSample>& log, const DatasetSettings& settings,
                                   const std::string& origin, DatasetReport& report);

/// Reads a log CSV with columns t,x,y,theta,v,omega (others ignored). Throws InputError naming
/// the line of a row whose time does not increase.
std::vector<PoseSample> read_pose_log(const std::string& path);

struct CsvTable;
/// The examples of a parsed dataset table, with read_dataset's checks.
std::vector<Example> dataset_from_table(const CsvTable& t);
/// The pose log of a parsed table (columns t,x,y,theta,v,omega), with read_pose_log's checks.
std::vector<PoseSample> pose_log_from_table(const CsvTable& t);

/// Writes examples as CSV with kDatasetColumns (and `session` when the examples know theirs,
/// kPreviousRateColumns when any knows its previous rates), numbers round-trip exact.
void write_dataset(const std::vector<Example>& data, const std::string& path);

/// Reads a dataset CSV (kDatasetColumns, the optional `session` and kPreviousRateColumns; others
/// ignored).
std::vector<Example> read_dataset(const std::string& path);

}  // namespace dmpc
