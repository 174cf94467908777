#include "dropout_mpc/experiment/data_commands.hpp"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <ostream>
#include <sstream>

#include "dropout_mpc/data/datagen.hpp"
#include "dropout_mpc/data/dataset.hpp"
#include "dropout_mpc/model/mlp_io.hpp"
#include "dropout_mpc/model/trainer.hpp"
#include "dropout_mpc/util/config_json.hpp"
#include "dropout_mpc/util/csv.hpp"
#include "dropout_mpc/util/error.hpp"
#include "dropout_mpc/util/fileio.hpp"
#include "dropout_mpc/util/sha256.hpp"

namespace dmpc {

using nlohmann::json;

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

std::string run_dataset(const DatasetOptions& opt) {
  if (!(opt.max_gap > 0.0)) throw InputError("--max-gap: expected a positive number of seconds");
  const auto log = read_pose_log(opt.log);
  std::vector<Example> data;
  const DifferenceStats st = difference_quotients(log, opt.max_gap, data);
  if (data.empty()) throw InputError(opt.log + ": no two consecutive samples within --max-gap; no examples");
  write_dataset(data, opt.out);
  std::ostringstream msg;
  msg << "dataset: wrote " << data.size() << " examples from " << log.size() << " samples in " << st.segments
      << " segment(s) (" << st.gaps << " gap(s) > " << opt.max_gap << " s) to " << opt.out;
  return msg.str();
}

std::string run_train(const TrainCommandOptions& opt, std::ostream& log) {
  json cfg = train_defaults();
  if (!opt.config.empty()) cfg = merge_strict(train_defaults(), read_json_file(opt.config), opt.config);
  if (opt.epochs > 0) cfg["epochs"] = opt.epochs;
  if (opt.seed_set) cfg["seed"] = opt.seed;
  const TrainOptions to = train_options_from_json(cfg, opt.config.empty() ? "(train defaults)" : opt.config);
  const std::string text = read_file(opt.data);  // read once: hashed and parsed
  const auto data = dataset_from_table(parse_csv(text, opt.data));
  Eigen::MatrixXd X(data.size(), 5), Y(data.size(), 3);
  for (std::size_t i = 0; i < data.size(); ++i) {
    const auto& e = data[i];
    X.row(i) << e.x, e.y, e.theta, e.v, e.omega;
    Y.row(i) << e.xdot, e.ydot, e.thetadot;
  }
  double last_print = -1e9;
  auto progress = [&](const EpochReport& r) {
    if (r.seconds - last_print < 5.0 && r.epoch != to.epochs && r.epoch != 1) return;
    last_print = r.seconds;
    const double left = r.seconds / r.epoch * (to.epochs - r.epoch);
    log << "train: epoch " << r.epoch << "/" << to.epochs << "  train MSE " << std::setprecision(4) << r.train_mse
        << "  test MSE " << r.test_mse << " (scaled)  " << std::fixed << std::setprecision(0) << r.seconds
        << " s elapsed, " << left << " s left" << std::defaultfloat << "\n"
        << std::flush;
  };
  const auto t0 = std::chrono::steady_clock::now();
  TrainResult res = train_mlp(X, Y, {"x", "y", "theta", "v", "omega"}, {"xdot", "ydot", "thetadot"}, to, progress);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  auto vec = [](const Eigen::VectorXd& v) { return std::vector<double>(v.data(), v.data() + v.size()); };
  res.mlp.training = {
      {"note", "trained by `dropout_mpc train`"},
      {"data", std::filesystem::path(opt.data).filename().string()},
      {"data_sha256", sha256_hex(text)},
      {"examples", data.size()},
      {"n_train", res.n_train},
      {"n_test", res.n_test},
      {"config", cfg},
      {"train_mse", vec(res.train_mse)},
      {"test_mse", vec(res.test_mse)},
  };
  save_mlp(res.mlp, opt.out);
  std::ostringstream msg;
  msg << "train: wrote " << opt.out << " after " << to.epochs << " epochs in " << std::fixed << std::setprecision(1)
      << secs << " s; test MSE per output (xdot, ydot, thetadot) = " << std::scientific << std::setprecision(3)
      << res.test_mse[0] << ", " << res.test_mse[1] << ", " << res.test_mse[2];
  return msg.str();
}

}  // namespace dmpc
