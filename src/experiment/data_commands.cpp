#include "dropout_mpc/experiment/data_commands.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <numeric>
#include <ostream>
#include <sstream>

#include "dropout_mpc/data/datagen.hpp"
#include "dropout_mpc/data/dataset.hpp"
#include "dropout_mpc/data/kinematic_fit.hpp"
#include "dropout_mpc/mpc/dynamics.hpp"
#include "dropout_mpc/model/mlp_io.hpp"
#include "dropout_mpc/model/trainer.hpp"
#include "dropout_mpc/util/config_json.hpp"
#include "dropout_mpc/util/csv.hpp"
#include "dropout_mpc/util/error.hpp"
#include "dropout_mpc/util/fileio.hpp"
#include "dropout_mpc/util/rng.hpp"
#include "dropout_mpc/util/sha256.hpp"
#include "dropout_mpc/util/stats.hpp"

namespace dmpc {

using nlohmann::json;

namespace {}  // namespace

std::string run_generate_data(const GenerateDataOptions& opt) {
  const json cfg = merge_strict(datagen_defaults(), read_json_file(opt.config), opt.config);
  DatagenSummary s;
  const auto data = generate_data(cfg, opt.config, &s);
  write_dataset(data, opt.out);
  std::ostringstream msg;
  msg << "generate-data: wrote " << data.size() << " examples (" << s.random_walk << " random-walk, " << s.teleop
      << " teleop, " << s.episodes << " episodes) to " << opt.out;
  return msg.str();
}

namespace {

/// One log's line of `dataset`'s report.
std::string dataset_report(const std::string& log, const DatasetSettings& set, const DatasetReport& r, std::size_t n) {
  std::ostringstream msg;
  msg << std::setprecision(3) << n << " examples from " << r.samples << " rows of " << log << "; " << r.segments
      << " segments: " << r.gaps << " gap splits (step > " << r.max_gap << " s"
      << (set.max_gap > 0 ? "" : " = " + format_double(set.gap_factor) + " x median step") << " " << r.median_step
      << " s), " << r.outlier_splits << " outlier splits; outlier bounds " << r.max_speed << " m/s, " << r.max_turn
      << " rad/s" << (set.max_speed > 0 && set.max_turn > 0 ? "" : " (largest command + margin)")
      << "; rows without an example: " << r.segment_ends << " segment ends, " << r.outlier_poses
      << " outlier poses dropped, " << r.window_short << " windows leaving a segment, " << r.command_changes
      << " windows spanning a command change, " << r.unsettled << " within " << set.settle << " s of a command change";
  if (set.previous_rates)
    msg << "; previous rates known for " << n - r.previous_unknown << " of " << n
        << " examples (the others begin their segment)";
  return msg.str();
}

}  // namespace

std::string run_dataset(const DatasetOptions& opt) {
  const DatasetSettings& set = opt.settings;
  if (set.max_gap < 0 || set.max_speed < 0 || set.max_turn < 0)
    throw InputError(
        "dataset: --max-gap, --max-speed and --max-turn expect positive numbers (0 or unset: from the log)");
  if (!(set.gap_factor > 1.0)) throw InputError("--gap-factor: expected a number > 1 (a multiple of the median step)");
  if (opt.logs.empty()) throw InputError("dataset: --log: expected at least one pose log");
  std::vector<Example> data;
  std::vector<std::string> lines;
  int next_session = 0;  // several logs: log k's sessions follow log k-1's
  for (const std::string& path : opt.logs) {
    DatasetReport r;
    std::vector<Example> part = build_dataset(read_pose_log(path), set, path, r);
    if (opt.logs.size() > 1) {
      int top = next_session;
      for (Example& e : part) {
        e.session = next_session + std::max(0, e.session);
        top = std::max(top, e.session);
      }
      // (Appended piece by piece: GCC 12 warns falsely (-Wrestrict) on "s " + std::to_string(...).)
      std::string label = top > next_session ? " (sessions " : " (session ";
      label += std::to_string(next_session);
      if (top > next_session) label.append("-").append(std::to_string(top));
      lines.push_back(dataset_report(path, set, r, part.size()) + label + ")");
      next_session = top + 1;
    } else {
      lines.push_back(dataset_report(path, set, r, part.size()));
    }
    data.insert(data.end(), part.begin(), part.end());
  }
  write_dataset(data, opt.out);
  std::string msg = "dataset: wrote " + std::to_string(data.size()) + " examples to " + opt.out + "; targets: " +
                    (set.window == 2 ? std::string("difference quotients")
                                     : "local quadratic fit over " + std::to_string(set.window) + " poses");
  for (const std::string& l : lines) msg += "\n  " + l;
  return msg;
}

std::vector<std::size_t> readable_rows(const std::vector<Example>& all, const KinematicsMap& map) {
  std::vector<std::size_t> idx;
  for (std::size_t i = 0; i < all.size(); ++i)
    if (!map.has_velocity() || all[i].prev.known) idx.push_back(i);
  return idx;
}

std::vector<std::size_t> training_rows(const std::vector<Example>& all, const TrainOptions& to,
                                       const KinematicsMap& map) {
  std::vector<std::size_t> idx = readable_rows(all, map);
  if (!(to.subsample < 1.0)) return idx;
  // A seeded subset of round(subsample n) rows, kept in file order (so that split: time still
  // means "the latest part"), drawn on its own stream: the split and initialisation are unchanged.
  Rng rng(to.seed, static_cast<std::uint64_t>(Stream::Training), 2);
  const std::size_t k = std::max<std::size_t>(2, static_cast<std::size_t>(std::llround(to.subsample * idx.size())));
  for (std::size_t i = 0; i < k && i + 1 < idx.size(); ++i)
    std::swap(idx[i], idx[i + rng.below(static_cast<std::uint64_t>(idx.size() - i))]);
  idx.resize(std::min(k, idx.size()));
  std::sort(idx.begin(), idx.end());
  return idx;
}

OwnSplit own_split(const Mlp& mlp, const std::string& origin, const std::vector<Example>& data) {
  OwnSplit o;
  o.options = model_train_options(mlp, origin);
  const KinematicsMap map = KinematicsMap::of(mlp, origin);
  const std::vector<std::size_t> rows = training_rows(data, o.options, map);
  std::vector<int> sessions;
  for (std::size_t i : rows) sessions.push_back(data[i].session);
  const Split split = model_holdout_split(o.options, static_cast<Eigen::Index>(rows.size()), sessions);
  for (Eigen::Index i : split.train) o.train.push_back(rows[static_cast<std::size_t>(i)]);
  for (Eigen::Index i : split.test) o.test.push_back(rows[static_cast<std::size_t>(i)]);
  return o;
}

namespace {

/// The network's inputs and targets, through the one kinematics map: features of (x, y, theta,
/// v, omega) and, for a body-frame model, the rates rotated into the body frame; with each row's
/// state, command and rates, which the rotation augmentation rotates.
struct NetworkRows {
  Eigen::MatrixXd X, Y;
  std::vector<Vec3> states, rates;
  std::vector<Vec2> commands, velocities;  ///< velocities: the body velocity state (v_b, omega_b), the previous rates
  NetworkRows(const std::vector<Example>& data, const KinematicsMap& map)
      : X(data.size(), map.n_in()),
        Y(data.size(), 3),
        states(data.size()),
        rates(data.size()),
        commands(data.size()),
        velocities(data.size()) {
    for (std::size_t i = 0; i < data.size(); ++i) {
      const auto& e = data[i];
      const auto r = static_cast<Eigen::Index>(i);
      states[i] = Vec3(e.x, e.y, e.theta);
      commands[i] = Vec2(e.v, e.omega);
      velocities[i] = Vec2(e.prev.forward, e.prev.heading);
      rates[i] = Vec3(e.xdot, e.ydot, e.thetadot);
      map.input(states[i], commands[i], velocities[i], X.row(r).transpose());
      Y.row(r) = map.to_network(rates[i], e.theta).transpose();
    }
  }
};

/// Rotation augmentation: K rotated copies of every training row, rotated in the state and rate
/// space and then mapped, so that every feature and frame sees the same rotation. Empty for K = 0.
Augment rotation_augment(const TrainOptions& to, const KinematicsMap& map, const NetworkRows& rows,
                         const std::string& origin) {
  if (to.rotations <= 0) return Augment{};
  // A rotated row must be a true row of the same model: a world-frame model sees the heading,
  // and x and y turn together.
  const auto& f = map.features();
  auto has = [&](Feature k) { return std::find(f.begin(), f.end(), k) != f.end(); };
  if (map.frame() == OutputFrame::World && !has(Feature::Theta) && !has(Feature::SinTheta) && !has(Feature::CosTheta))
    throw InputError(origin + ": rotations: a world-frame model needs a heading input (theta, sin_theta, cos_theta)");
  if (has(Feature::X) != has(Feature::Y))
    throw InputError(origin + ": rotations: needs x with y among the inputs, or neither");
  return [&to, &map, &rows](const std::vector<Eigen::Index>& train_idx, Rng& rng, Eigen::MatrixXd& Xtr,
                            Eigen::MatrixXd& Ytr) {
    const Eigen::Index n = Xtr.rows();
    Xtr.conservativeResize(n * (to.rotations + 1), Eigen::NoChange);
    Ytr.conservativeResize(n * (to.rotations + 1), Eigen::NoChange);
    for (int k = 1; k <= to.rotations; ++k)
      for (Eigen::Index i = 0; i < n; ++i) {
        const auto src = static_cast<std::size_t>(train_idx[static_cast<std::size_t>(i)]);
        Vec3 x = rows.states[src], rt = rows.rates[src];
        rotate_example(rng.uniform(-M_PI, M_PI), x, rt);
        map.input(x, rows.commands[src], rows.velocities[src],
                  Xtr.row(k * n + i).transpose());  // v_b, omega_b: body frame, unrotated
        Ytr.row(k * n + i) = map.to_network(rt, x[2]).transpose();
      }
  };
}

}  // namespace

namespace {

/// The first-order lag line fitted on the training split rows of `data` (the trainer's own split),
/// as a prior on the network's raw inputs: forward rate a_v v_b + b_v v, cross-track 0, heading
/// rate a_w omega_b + b_w omega, in the body frame.
/// The training config as the weights file records it: whole, but without "prior" where it is
/// "none", so files trained without one stay as they were before the key (the default reads them).
json recorded_config(json cfg, const TrainOptions& to) {
  if (to.prior == TrainOptions::Prior::None) cfg.erase("prior");
  return cfg;
}

LinearPrior lag_line_prior(const std::vector<Example>& data, const Split& split, const TrainOptions& to,
                           const std::string& origin, const std::string& data_path) {
  const auto at = [&](const char* name) {
    const auto it = std::find(to.inputs.begin(), to.inputs.end(), name);
    return it == to.inputs.end() ? Eigen::Index(-1) : static_cast<Eigen::Index>(it - to.inputs.begin());
  };
  const Eigen::Index iv = at("v"), iw = at("omega"), ivb = at("v_b"), iwb = at("omega_b");
  if (iv < 0 || iw < 0 || ivb < 0 || iwb < 0 || to.frame != OutputFrame::Body || to.rotations != 0)
    throw InputError(origin +
                     ": prior: \"lag_line\" needs the inputs v, omega, v_b, omega_b, frame \"body\" and "
                     "rotations 0");
  std::vector<Example> fit;
  for (Eigen::Index i : split.train) fit.push_back(data[static_cast<std::size_t>(i)]);
  const LagLine line = fit_lag_line(fit, data_path);
  LinearPrior p;
  p.type = "lag_line";
  p.W = Eigen::MatrixXd::Zero(3, static_cast<Eigen::Index>(to.inputs.size()));
  p.b = Eigen::VectorXd::Zero(3);
  p.W(0, ivb) = line.pole[0];
  p.W(0, iv) = line.input[0];
  p.W(2, iwb) = line.pole[1];
  p.W(2, iw) = line.input[1];
  p.fit = {{"rows", "the training split"},
           {"n", line.rows},
           {"pole", {line.pole[0], line.pole[1]}},
           {"input", {line.input[0], line.input[1]}}};
  return p;
}

/// [min, max] of each state and command over the training rows: the range the model has data in.
/// Beside it, per bound, the training rows within kNearBound of the range's width of it (a bound
/// that one row sets is no range the network has learned), and the range of every example train
/// read, the test split's too (a split can leave the log's largest commands out of training).
json training_ranges(const std::vector<Example>& data, const std::vector<Eigen::Index>& rows) {
  json r = {{"rows", "the training split"}, {"n", rows.size()}};
  json near = {
      {"rule", "training rows within " + format_double(100.0 * kNearBound) + " % of the range's width of each bound"}};
  json all = {{"rows", "every example train read, training and test split"}, {"n", data.size()}};
  const char* names[5] = {"x", "y", "theta", "v", "omega"};
  auto value = [](const Example& e, int j) {
    const double v[5] = {e.x, e.y, e.theta, e.v, e.omega};
    return v[j];
  };
  for (int j = 0; j < 5; ++j) {
    double lo = INFINITY, hi = -INFINITY, all_lo = INFINITY, all_hi = -INFINITY;
    for (Eigen::Index i : rows) {
      lo = std::min(lo, value(data[static_cast<std::size_t>(i)], j));
      hi = std::max(hi, value(data[static_cast<std::size_t>(i)], j));
    }
    for (const Example& e : data) {
      all_lo = std::min(all_lo, value(e, j));
      all_hi = std::max(all_hi, value(e, j));
    }
    const double band = kNearBound * (hi - lo);
    std::size_t n_lo = 0, n_hi = 0;
    for (Eigen::Index i : rows) {
      const double v = value(data[static_cast<std::size_t>(i)], j);
      n_lo += v <= lo + band;
      n_hi += v >= hi - band;
    }
    r[names[j]] = {lo, hi};
    near[names[j]] = {n_lo, n_hi};
    all[names[j]] = {all_lo, all_hi};
  }
  r["rows_near_bound"] = near;
  r["all_examples"] = all;
  return r;
}

}  // namespace

std::string run_train(const TrainCommandOptions& opt, std::ostream& log) {
  json cfg = train_defaults();
  if (!opt.config.empty()) cfg = merge_strict(train_defaults(), read_json_file(opt.config), opt.config);
  if (opt.epochs > 0) cfg["epochs"] = opt.epochs;
  if (opt.seed_set) cfg["seed"] = opt.seed;
  const TrainOptions to = train_options_from_json(cfg, opt.config.empty() ? "(train defaults)" : opt.config);
  const std::string text = read_file(opt.data);  // read once: hashed and parsed
  const std::vector<Example> all = dataset_from_table(parse_csv(text, opt.data));
  const KinematicsMap map = KinematicsMap::of(to.inputs, to.frame, opt.config);
  std::vector<Example> data;
  for (std::size_t i : training_rows(all, to, map)) data.push_back(all[i]);
  if (map.has_velocity() && std::none_of(all.begin(), all.end(), [](const Example& e) { return e.prev.known; }))
    throw InputError(opt.data +
                     ": the inputs v_b, omega_b read the previous rates: make the dataset with `dataset "
                     "--previous-rates`");
  const NetworkRows rows(data, map);
  const Augment augment = rotation_augment(to, map, rows, opt.config);
  double last_print = -1e9;
  // The learning curve, 50 points (scaled units: the epoch's minibatch loss with dropout, the
  // full network's test MSE), for spotting over-training.
  const int every = std::max(1, to.epochs / 50);
  json history = {
      {"every", every}, {"epoch", json::array()}, {"train_loss", json::array()}, {"test_mse", json::array()}};
  auto progress = [&](const EpochReport& r) {
    if (r.epoch % every == 0 || r.epoch == to.epochs) {
      history["epoch"].push_back(r.epoch);
      history["train_loss"].push_back(r.train_mse);
      history["test_mse"].push_back(r.test_mse);
    }
    if (r.seconds - last_print < 5.0 && r.epoch != to.epochs && r.epoch != 1) return;
    last_print = r.seconds;
    const double left = r.seconds / r.epoch * (to.epochs - r.epoch);
    log << "train: epoch " << r.epoch << "/" << to.epochs << "  train MSE " << std::setprecision(4) << r.train_mse
        << "  test MSE " << r.test_mse << " (scaled)  " << std::fixed << std::setprecision(0) << r.seconds
        << " s elapsed, " << left << " s left" << std::defaultfloat << "\n"
        << std::flush;
  };
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<int> sessions;
  for (const auto& e : data) sessions.push_back(e.session);
  // With a prior, the network's targets are what the prior misses.
  Eigen::MatrixXd Y = rows.Y;
  LinearPrior prior;
  if (to.prior == TrainOptions::Prior::LagLine) {
    prior = lag_line_prior(data, model_holdout_split(to, rows.X.rows(), sessions), to, opt.config, opt.data);
    Y.noalias() -= rows.X * prior.W.transpose();
    Y.rowwise() -= prior.b.transpose();
  }
  TrainResult res = train_mlp(rows.X, Y, to.inputs, map.output_names(), to, progress, augment, sessions);
  res.mlp.prior = prior;
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  res.mlp.training = {
      {"note", "trained by `dropout_mpc train`"},
      {"data", std::filesystem::path(opt.data).filename().string()},
      {"data_sha256", sha256_hex(text)},
      {"examples", data.size()},
      {"rows_in_file", all.size()},
      {"n_train", res.n_train},
      {"n_test", res.n_test},
      {"config", recorded_config(cfg, to)},
      {"train_mse", json_array(res.train_mse)},
      {"test_mse", json_array(res.test_mse)},
      {"test_mse_frame", enum_name(frame_names(), to.frame) + " (the network's own outputs)"},
      {"history", history},
      {"ranges", training_ranges(data, res.split.train)},
  };
  if (!to.robot.empty()) res.mlp.training["robot"] = to.robot;
  if (map.has_velocity()) {
    // The period the network predicts over and its v_b, omega_b were measured over: the MPC's
    // velocity state relaxes at it (mpc/dynamics.hpp, VelocityNetworkDynamics).
    std::vector<double> dt;
    for (const auto& e : data) dt.push_back(e.dt);
    res.mlp.training["sample_period"] = percentile(dt, 0.5);
  }
  save_mlp(res.mlp, opt.out);
  std::ostringstream msg;
  msg << "train: wrote " << opt.out << " after " << to.epochs << " epochs in " << std::fixed << std::setprecision(1)
      << secs << " s; test MSE in the " << enum_name(frame_names(), to.frame) << " frame per output ("
      << map.output_names()[0] << ", " << map.output_names()[1] << ", " << map.output_names()[2]
      << ") = " << std::scientific << std::setprecision(3) << res.test_mse[0] << ", " << res.test_mse[1] << ", "
      << res.test_mse[2];
  return msg.str();
}

}  // namespace dmpc
