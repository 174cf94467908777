#pragma once
/// @file data_commands.hpp
/// `generate-data`, `dataset` and `train`: the learning pipeline behind the shipped model.
#include <cstdint>
#include <iosfwd>
#include <string>

#include "dropout_mpc/data/dataset.hpp"
#include "dropout_mpc/model/kinematics_map.hpp"
#include "dropout_mpc/model/trainer.hpp"

namespace dmpc {

struct GenerateDataOptions {
  std::string config;  ///< datagen JSON (strict; see datagen_defaults())
  std::string out;
};
/// Returns a one-line summary for the user.
std::string run_generate_data(const GenerateDataOptions& opt);

struct DatasetOptions {
  /// CSVs t,x,y,theta,v,omega. Several logs: each is a session (numbered in the given order), or
  /// with settings.session_gap, its sessions follow the previous log's.
  std::vector<std::string> logs;
  std::string out;
  DatasetSettings settings;  ///< data/dataset.hpp
};

std::string run_dataset(const DatasetOptions& opt);

struct TrainCommandOptions {
  std::string data;
  std::string config;  ///< empty: the paper's defaults
  std::string out;
  int epochs = -1;  ///< > 0 overrides the config
  std::uint64_t seed = 0;
  bool seed_set = false;
};
/// `fit-plant` (src/experiment/fit_plant.cpp; data/plant_identification.hpp): the unicycle with
/// slip fitted to a log by least squares, its residual split into pose noise and process noise,
/// the actuators' first-order lag and delay, each with a block-bootstrap interval over the log's
/// segments; the slip plant and the lag plant replayed under the log's commands on held-out
/// segments; written as a `plant` config fragment {"plant": {"dt", "slip_v", "slip_omega",
/// "noise_std"}} for plant.dt = plant_dt (the lag plant also "time_constant" and "delay").
/// Slip and noise are fitted on the settled rows only: at least `settle` seconds after the
/// command last changed (or the segment began), so that the robot's response to a command step,
/// which the slip plant does not model, is counted neither as slip nor as noise. A slip that is
/// not identified, or --form lag with a lag that is not, is refused and nothing is written.
struct FitPlantOptions {
  std::string log;
  std::string out;
  DatasetSettings settings;  ///< segmentation as `dataset` (window must stay 2)
  double plant_dt = 0.01;
  double settle = 1.0;       ///< [s]
  double lag_horizon = 3.0;  ///< [s] the lag's delay and estimator are chosen by rollouts this long
  /// Which plant is written: "best" (the bias or lag plant when it is identified and replays
  /// better than the slip plant beyond its interval, else the slip plant), "slip", "bias" or
  /// "lag" (`--lag`).
  std::string form = "best";
  std::string report;      ///< non-empty: also write what was printed as JSON (docs/formats.md)
  std::string replay;      ///< non-empty: also write every held-out replay window's path as CSV
  bool force = false;      ///< with form "bias" or "lag": write it even when it is not identified (and say so)
  int bootstrap = 200;     ///< segment-bootstrap draws
  std::uint64_t seed = 0;  ///< of the draws
};
std::string run_fit_plant(const FitPlantOptions& opt);

/// `evaluate`: a weights file on its own training data: per output, the test-split MSE and R^2
/// of the full network against two baselines fitted on the same training split, the zero model
/// and the unicycle with slip. The data must be the model's (training.data_sha256).
struct EvaluateOptions {
  std::string weights;
  std::string data;      ///< the dataset scored
  std::string fit_data;  ///< the dataset the baselines are fitted on ("": see run_evaluate)
  std::string sessions;  ///< score only these sessions of `data` ("0,2", "1-3"; "": every one)
  std::string rows;      ///< score only rows FIRST:LAST of `data` (0-based, LAST excluded, file order; "": all)
  std::string out;       ///< optional JSON report
};
/// Scores a network on a dataset, or a subset of its rows, against the zero model and the
/// unicycle with slip, in the world frame; on a dataset with previous rates, on the rows that
/// know theirs, and beside the first-order lag line (fit_lag_line) too. Which rows and which fit:
/// - data is the network's own training data (training.data_sha256) and no subset is named: its
///   test split, with the baselines fitted on its training split (the trainer's own split);
/// - otherwise the rows named (every row by default), with the baselines fitted on fit_data, or
///   on the training split of the network's own data, or else on the scored rows themselves
///   (in-sample: the baselines' best case), as the report says.
/// Each MSE ratio (network over baseline, per output) gets a 5-95 % block-bootstrap interval over
/// the scored rows and a verdict (better, worse, not distinguishable); warnings name an R^2 below
/// 0, scored rows outside the model's training range (with the share) and fewer than
/// kMinDistinctCommands distinct commands.
std::string run_evaluate(const EvaluateOptions& opt);
inline constexpr std::size_t kMinDistinctCommands = 10;

/// The rows of `all` (file order) that a network with map `map` can read: every row, or for a
/// velocity-state map only those that know their previous rates.
std::vector<std::size_t> readable_rows(const std::vector<Example>& all, const KinematicsMap& map);

/// The rows of `all` (file order) that a network with options `to` and map `map` trains on: its
/// readable_rows, then train's seeded `subsample`.
std::vector<std::size_t> training_rows(const std::vector<Example>& all, const TrainOptions& to,
                                       const KinematicsMap& map);

/// A network's own split of its training data `data`, as `train` made it (training_rows, then the
/// recorded split): the rows it trained on and the ones held out, as indices into `data`.
struct OwnSplit {
  TrainOptions options;  ///< the weights file's training.config
  std::vector<std::size_t> train, test;
};
OwnSplit own_split(const Mlp& mlp, const std::string& origin, const std::vector<Example>& data);

/// Progress lines (at most one every few seconds) go to `log`.
std::string run_train(const TrainCommandOptions& opt, std::ostream& log);

}  // namespace dmpc
