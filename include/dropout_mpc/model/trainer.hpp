#pragma once
/// @file trainer.hpp
/// Minibatch Adam training of an MLP with dropout under the MSE loss (the paper's recipe:
/// 5-30-3 sigmoid, dropout 0.2 at every site, seeded 80/20 split, Adam, MSE, 600 epochs).
///
/// Loss on a batch of B examples with standardized targets t: L = 1/(B*n_out) sum (z_L - t)^2,
/// i.e. PyTorch's MSELoss on the scaled outputs. Adam as torch.optim.Adam (beta = 0.9, 0.999,
/// eps = 1e-8, no weight decay unless set). Initialisation as torch.nn.Linear: W, b ~ U(-k, k),
/// k = 1/sqrt(fan_in). The input and output scaling are the mean and std of the training split.
#include <Eigen/Core>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "dropout_mpc/model/kinematics_map.hpp"
#include "dropout_mpc/model/mlp.hpp"
#include "dropout_mpc/util/config_keys.hpp"

namespace dmpc {

/// The trainer's config keys (`train --config`; configs/train.json overrides the defaults).
const ConfigSchema& train_config_keys();
/// Their defaults document.
const nlohmann::json& train_defaults();

struct TrainOptions {
  std::vector<int> hidden = {30};
  Activation activation = Activation::Sigmoid;
  double dropout_p = 0.2;
  std::vector<int> dropout_sites;  ///< empty: every layer
  double learning_rate = 1e-3;
  int batch_size = 64;
  int epochs = 600;
  double test_fraction = 0.2;
  /// random: a seeded permutation (rows of one log are neighbours, so this leaks between the
  /// splits); time: the last test_fraction of the rows in file order (a log's later part).
  /// session: the rows of the logging sessions test_sessions (default: the last one) are the test
  /// split, whole (a dataset made with `dataset --session-gap`); the others train.
  enum class SplitKind { Random, Time, Session } split = SplitKind::Random;
  std::vector<int> test_sessions;  ///< session split: held-out sessions (empty: the last)
  /// The network's input features (model/kinematics_map.hpp) and its output frame.
  std::vector<std::string> inputs = {"x", "y", "theta", "v", "omega"};
  OutputFrame frame = OutputFrame::World;
  /// K > 0: K rotated copies of every training row (heading, position and world-frame velocity
  /// turned by a seeded random angle, rotate_example; the test split is left as it is).
  int rotations = 0;
  /// < 1: train (and test) on a seeded subset of this fraction of the rows, in file order
  /// (`train` draws it; data-scarce models).
  double subsample = 1.0;
  double weight_decay = 0.0;
  /// lag_line: the network learns the residual of the first-order lag line, fitted on the training
  /// split, which the weights file keeps as its prior (mlp.hpp, LinearPrior).
  enum class Prior { None, LagLine } prior = Prior::None;
  std::uint64_t seed = 0;
  std::string robot;  ///< the robot the data come from ("": not named), recorded as training.robot
};

/// Reads TrainOptions from a merged config; `origin` names it in errors.
TrainOptions train_options_from_json(const nlohmann::json& config, const std::string& origin);
/// The options a weights file was trained with: its training.config, read through the same keys.
TrainOptions model_train_options(const Mlp& mlp, const std::string& origin);
/// The keys bound to the TrainOptions members they fill, and the enum name tables.
const BoundSchema<TrainOptions>& train_bound_keys();
const EnumNames<TrainOptions::SplitKind>& split_names();
const EnumNames<OutputFrame>& frame_names();
const EnumNames<TrainOptions::Prior>& prior_names();

struct EpochReport {
  int epoch;         ///< 1-based
  double train_mse;  ///< mean over the epoch's minibatches (with dropout), scaled units
  double test_mse;   ///< full network on the test split, scaled units
  double seconds;    ///< elapsed since the start
};

/// The trainer's split of n examples, n_test = max(1, round(test_fraction n)): Random is a
/// Fisher-Yates permutation (Stream::Training of `seed`), the first n - n_test for training;
/// Time keeps the order, the last n_test rows for testing. `calibrate` and `evaluate` use it to
/// find the rows a model was not trained on.
struct Split {
  std::vector<Eigen::Index> train, test;
};

struct TrainResult {
  Mlp mlp;
  Eigen::VectorXd train_mse, test_mse;  ///< per output, original units, full network
  std::size_t n_train = 0, n_test = 0;
  Split split;  ///< the rows of X that trained and tested it (before augmentation)
};

Split holdout_split(Eigen::Index n, double test_fraction, std::uint64_t seed, TrainOptions::SplitKind kind);

/// The session split: rows whose session is in `test` (empty: the largest session id) are the test
/// split. Throws InputError when a row has no session or the split leaves a side empty.
Split session_split(const std::vector<int>& sessions, const std::vector<int>& test);

/// The split that options o (a weights file's: model_train_options) draw over n rows; `sessions`
/// (per row) for a session split.
Split model_holdout_split(const TrainOptions& o, Eigen::Index n, const std::vector<int>& sessions = {});

/// Adds rows to the training split after it is drawn (train_idx: the split's rows of X, in the
/// order of Xtr), drawing from the training stream; train's rotation augmentation.
using Augment = std::function<void(const std::vector<Eigen::Index>& train_idx, Rng& rng, Eigen::MatrixXd& Xtr,
                                   Eigen::MatrixXd& Ytr)>;

/// Trains on X (n x n_in) -> Y (n x n_out). `progress` is called after every epoch (may be empty);
/// `augment` (may be empty) extends the training split.
TrainResult train_mlp(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y, const std::vector<std::string>& input_names,
                      const std::vector<std::string>& output_names, const TrainOptions& opt,
                      const std::function<void(const EpochReport&)>& progress, const Augment& augment = {},
                      const std::vector<int>& sessions = {});

/// Per-output MSE of the full network on (X, Y), original units.
Eigen::VectorXd evaluate_mse(const Mlp& mlp, const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y);

}  // namespace dmpc
