#pragma once
/// @file plant_identification.hpp
/// What `fit-plant` can stand behind: each fitted plant parameter with a block-bootstrap interval
/// over the log's segments (neighbouring rows are not independent; segments are), the rule that
/// calls a parameter not identified, and the candidate plants validated by replaying the log's own
/// commands on segments held out from their fit (docs/robot_logs.md, "Can I trust the fitted plant?").
#include <cstdint>
#include <string>
#include <vector>

#include "dropout_mpc/data/dataset.hpp"
#include "dropout_mpc/data/kinematic_fit.hpp"
#include "dropout_mpc/plant/plant.hpp"

namespace dmpc {

/// A log's rows as fit-plant uses them: every difference-quotient example with its segment, its
/// step [s] and the time since its command began [s] (DatasetReport's per-example fields).
struct LogRows {
  std::vector<Example> data;
  std::vector<std::size_t> segment;
  std::vector<double> step, settled;
};

/// How a plant is fitted: slip and noise on the rows settled for `settle` seconds, the noise at
/// the plant step `plant_dt`, the lag's delay and estimator chosen by `lag_horizon` seconds of
/// held-out rollouts (fit_first_order_lag's horizon_s).
struct PlantFitSettings {
  double settle = 1.0, plant_dt = 0.01, lag_horizon = 3.0;
};

/// The plant's parameters fitted to rows: the slip and noise on the settled rows, the first-order
/// lag and delay on every row.
struct PlantEstimate {
  SlipFit slip;
  SlipFit bias;  ///< the slip with a yaw-rate bias (fit_unicycle_slip_bias), on the same rows
  NoiseSplit noise;
  LagFit lag;
  std::size_t settled_rows = 0;
};
PlantEstimate estimate_plant(const LogRows& rows, const PlantFitSettings& fit);

/// The rows of the segments `picks` (segment ranks in order of appearance, repeats allowed),
/// renumbered so that a repeated segment is a segment of its own.
LogRows pick_segments(const LogRows& rows, const std::vector<std::size_t>& picks);
/// The number of segments of `rows` (in order of appearance).
std::size_t segment_count(const LogRows& rows);

/// A fitted number, its 5-95 % block-bootstrap interval, and whether it is identified.
struct Interval {
  double estimate = 0.0, lo = 0.0, hi = 0.0;
  bool identified = false;
};
/// The identification rule (docs/robot_logs.md): a parameter is identified when its 5-95 %
/// interval is no wider than its own estimate, or than `resolution` where the estimate is smaller
/// (a time constant below one log step is no lag at the log's resolution).
bool identified_by_width(double estimate, double lo, double hi, double resolution);

/// The rows with each segment cut into blocks of at most `max_seconds` (the bootstrap's units:
/// a long continuous log is not one block).
LogRows in_blocks(const LogRows& rows, double max_seconds);
inline constexpr double kBlockSeconds = 5.0;
inline constexpr double kReplayBlockSeconds = 30.0;
/// [rad/s] a yaw-rate bias smaller than this is none (the bias plant is then not written).
inline constexpr double kBiasResolution = 0.01;

struct PlantIntervals {
  Interval slip_v, slip_omega;
  Interval bias_slip_omega, omega_bias;  ///< the bias plant's (omega_bias [rad/s], resolution 0.01)
  Interval noise[3];
  Interval time_constant[2], gain[2], delay;  ///< delay [s]
  int draws = 0;
  int lag_failed = 0;                      ///< draws whose lag fit had too few rows or a pole of 1 or more
  std::size_t blocks = 0, lag_blocks = 0;  ///< bootstrap blocks, and those holding the lag's rows
};
/// `draws` resamples with replacement (seeded on its own stream) of the log's blocks (segments cut
/// at kBlockSeconds), each fitted as `estimate_plant`; the lag's parameters are not identified when
/// more than 5 % of the draws fail or the lag's rows lie in fewer than kMinSegments blocks; nothing
/// is identified when the log has fewer than kMinSegments blocks.
PlantIntervals bootstrap_plant(const LogRows& rows, const PlantEstimate& est, const PlantFitSettings& fit, int draws,
                               std::uint64_t seed);
inline constexpr std::size_t kMinSegments = 10;

/// The candidate plants: "slip" (the slip of the settled rows, no actuator) and "lag" (the lag
/// fit's steady-state gains as the slip, its time constants, its delay rounded to plant steps).
/// Noise off and no saturation: a replay drives the plant with the commands the robot was sent.
/// "bias": the slip with a yaw-rate bias (plant.omega_bias), no actuator.
PlantParams slip_plant(const PlantEstimate& e, double plant_dt);
PlantParams bias_plant(const PlantEstimate& e, double plant_dt);
PlantParams lag_plant(const PlantEstimate& e, double plant_dt);
/// The candidates by name: "slip", "bias", "lag".
PlantParams candidate_plant(const PlantEstimate& e, const std::string& name, double plant_dt);
inline const std::vector<std::string> kPlantCandidates = {"slip", "bias", "lag"};

/// One replay window: the plant started at a logged pose (its actuator primed with the measured
/// rates and the commands sent before), driven by the logged commands; its pose error after 1 s
/// and 3 s (NaN where the window's segment ends first).
struct ReplayWindow {
  std::size_t segment = 0;                              ///< segment rank
  double pos[2] = {NAN, NAN}, heading[2] = {NAN, NAN};  ///< [m], |wrapped| [rad] at 1 s, 3 s
  /// The path, from the start to 3 s (or the run's end): time since the start [s], the logged and
  /// the replayed pose at each logged row.
  std::vector<double> t;
  std::vector<Vec3> logged, replayed;
};
/// The replay of `p` over every window of the segments of `rows`: a window starts at every whole
/// second of a segment, from the segment's `lead`-th row (the rows before it prime the delay line).
std::vector<ReplayWindow> replay_windows(const LogRows& rows, const PlantParams& p, int lead);

/// Per candidate: the RMS of the replay errors at 1 s and 3 s over held-out windows.
struct ReplayScore {
  std::string name;
  std::vector<ReplayWindow> windows_replayed;  ///< every held-out window, in one order for every plant
  std::size_t windows[2] = {0, 0};
  double pos_rms[2] = {NAN, NAN}, heading_rms[2] = {NAN, NAN};
  /// This candidate's 3 s heading RMS over the slip plant's, with its 5-95 % segment-bootstrap interval.
  Interval heading_ratio;
};
/// Cross-validated replay: `folds` folds by segment (segments cut at kReplayBlockSeconds); each
/// candidate is fitted (estimate_plant) on the other folds and replayed on the fold's windows.
/// Returns the kPlantCandidates in order (lag only when every fold's lag fit is ok).
std::vector<ReplayScore> cross_validated_replay(const LogRows& rows, const PlantFitSettings& fit, int folds, int draws,
                                                std::uint64_t seed);

}  // namespace dmpc
