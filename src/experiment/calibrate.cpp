#include "dropout_mpc/experiment/calibrate.hpp"
#include "dropout_mpc/util/angles.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iterator>
#include <set>
#include <sstream>

#include "dropout_mpc/control/calibration.hpp"
#include "dropout_mpc/control/controller.hpp"
#include "dropout_mpc/control/voting.hpp"
#include "dropout_mpc/data/dataset.hpp"
#include "dropout_mpc/experiment/config.hpp"
#include "dropout_mpc/experiment/data_commands.hpp"
#include "dropout_mpc/experiment/run.hpp"
#include "dropout_mpc/experiment/run_directory.hpp"
#include "dropout_mpc/experiment/run_series.hpp"
#include "dropout_mpc/model/mlp_io.hpp"
#include "dropout_mpc/model/trainer.hpp"
#include "dropout_mpc/mpc/dynamics.hpp"
#include "dropout_mpc/util/csv.hpp"
#include "dropout_mpc/util/error.hpp"
#include "dropout_mpc/util/fileio.hpp"
#include "dropout_mpc/util/sha256.hpp"

namespace dmpc {

using nlohmann::json;

namespace {

std::string fmt3(const Eigen::Vector3d& v, int prec = 3) {
  std::ostringstream o;
  o << std::setprecision(prec) << "(" << v[0] << ", " << v[1] << ", " << v[2] << ")";
  return o.str();
}

/// Coverage at 1 and 2 sigma and mean NLL of errors against stds, as one text fragment.
std::string coverage_text(const std::vector<Eigen::Vector3d>& err, const std::vector<Eigen::Vector3d>& sd) {
  const CalibrationStats cs = calibration_stats(err, sd);
  std::string t =
      "1-sigma " + fmt3(cs.coverage1, 2) + ", 2-sigma " + fmt3(cs.coverage2, 2) + ", NLL " + fmt3(cs.nll, 3);
  if (cs.n_zero.sum() > 0 || cs.n_floored.sum() > 0)
    t += " (zero std: " + std::to_string(cs.n_zero[0]) + ", " + std::to_string(cs.n_zero[1]) + ", " +
         std::to_string(cs.n_zero[2]) +
         " rows, not counted; std < 1e-4, taken as 1e-4 in the NLL: " + std::to_string(cs.n_floored[0]) + ", " +
         std::to_string(cs.n_floored[1]) + ", " + std::to_string(cs.n_floored[2]) + ")";
  return t;
}

constexpr std::size_t kFolds = 5, kBlockRows = 50;

/// The residual per body-frame component j fitted by maximum likelihood (fit_residual_variance)
/// to the errors e[j], the members' variances v[j] and the features phi of the same rows.
ResidualModel residual_model(const std::array<std::vector<double>, 3>& e, const std::array<std::vector<double>, 3>& v,
                             const std::vector<Eigen::Vector3d>& phi) {
  ResidualModel m;
  for (int j = 0; j < 3; ++j) {
    const Eigen::Vector3d p = fit_residual_variance(e[j], v[j], phi);
    m.a[j] = p[0];
    m.b[j] = p[1];
    m.c[j] = p[2];
  }
  return m;
}

struct ResidualFit {
  ResidualModel model;
  json record;
  std::string text;
};

/// The rows of `data` that the model was not trained on: its trainer's test split when `data` is
/// its training data (by SHA-256), else every row. Returns what they are, in words.
std::string held_out_rows(const Mlp& mlp, const std::vector<Example>& data, const std::string& data_sha,
                          std::vector<std::size_t>& rows) {
  const json& tr = mlp.training;
  // A velocity-state model reads the previous rates: only the rows that know them (as `train`).
  const KinematicsMap map = KinematicsMap::of(mlp, "the weights file");
  const bool velocity = map.has_velocity();
  rows = readable_rows(data, map);
  if (tr.contains("data_sha256") && tr["data_sha256"] == data_sha) {
    // The model's own training data: every readable row it did not train on, its test split and,
    // for a model trained on a subsample, the rows the subsample left out.
    const OwnSplit split = own_split(mlp, "the weights file", data);
    const TrainOptions& to = split.options;
    // The test split in the trainer's order (the fit's sums, to the last digit, as before subsamples
    // counted), then the rows neither split holds, in file order.
    std::vector<std::size_t> seen = split.train;
    seen.insert(seen.end(), split.test.begin(), split.test.end());
    std::sort(seen.begin(), seen.end());
    std::vector<std::size_t> unseen = split.test;
    std::set_difference(rows.begin(), rows.end(), seen.begin(), seen.end(), std::back_inserter(unseen));
    rows = std::move(unseen);
    std::string what = "the trainer's test split of the training data (" + enum_name(split_names(), to.split) +
                       ", seed " + std::to_string(to.seed) + ", test_fraction " + json(to.test_fraction).dump() + ")";
    if (rows.size() > split.test.size())
      what += " and the " + std::to_string(rows.size() - split.test.size()) + " rows its subsample (" +
              json(to.subsample).dump() + ") left out";
    return what;
  }
  return std::string("every row") + (velocity ? " that knows its previous rates" : "") +
         " (the file is not the model's training data: its SHA-256 differs from training.data_sha256)";
}

ResidualFit fit_residual(const CalibrateOptions& opt, const ExperimentConfig& cfg, const Mlp& mlp) {
  const std::vector<Example> data = read_dataset(opt.data);
  const std::string data_sha = sha256_hex(read_file(opt.data));
  std::vector<std::size_t> rows;
  const std::string held_out = held_out_rows(mlp, data, data_sha, rows);
  if (rows.size() < opt.min_rows)
    throw InputError(opt.data + ": " + std::to_string(rows.size()) + " held-out rows (" + held_out +
                     "); calibrate needs at least " + std::to_string(opt.min_rows) + " (--min-rows)");

  const int M = cfg.ensemble.M;
  if (M < 2)
    throw InputError(opt.config + ": ensemble.M: calibrate needs at least 2 members for a spread, got " +
                     std::to_string(M));
  NetworkDynamics net(mlp);
  std::vector<DropoutMask> masks(M);
  for (auto& mk : masks) init_mask(mlp, mk);
  // Everything in the body frame at the row's heading: along-track, cross-track, heading rate.
  auto body = [](const Eigen::Vector3d& r, double th) { return unrotate_planar(r, th); };
  std::vector<Eigen::Vector3d> rates(M), err(rows.size()), epi(rows.size()), phi(rows.size());
  std::array<std::vector<double>, 3> e_j, v_j;
  for (std::size_t r = 0; r < rows.size(); ++r) {
    const Example& ex = data[rows[r]];
    const Vec3 x(ex.x, ex.y, ex.theta);
    const Vec2 u(ex.v, ex.omega);
    for (int k = 0; k < M; ++k) {
      // Mask k of held-out row r: the controller's rule (seed, index, member) on its own stream.
      Rng rng(cfg.ensemble.seed, static_cast<std::uint64_t>(Stream::Calibrate), static_cast<std::uint64_t>(rows[r]),
              static_cast<std::uint64_t>(k + 1));
      draw_mask(mlp, cfg.ensemble.dropout_p, rng, masks[k]);
      net.set_mask(&masks[k]);
      // (v_b, omega_b) = the row's previous rates, read by a velocity-state model only.
      rates[k] = body(net.rates(x, u, Vec2(ex.prev.forward, ex.prev.heading)), ex.theta);
    }
    Eigen::Vector3d mean, sd;
    mean_and_std(rates, mean, sd);
    err[r] = body(Eigen::Vector3d(ex.xdot, ex.ydot, ex.thetadot), ex.theta) - mean;
    epi[r] = sd;
    phi[r] = Eigen::Vector3d(1.0, ex.v * ex.v, ex.omega * ex.omega);
    for (int j = 0; j < 3; ++j) {
      e_j[j].push_back(err[r][j]);
      v_j[j].push_back(sd[j] * sd[j]);
    }
  }
  ResidualFit fit;
  fit.model = residual_model(e_j, v_j, phi);
  std::vector<Eigen::Vector3d> pred(rows.size()), crossed(rows.size());
  for (std::size_t r = 0; r < rows.size(); ++r) {
    const Example& ex = data[rows[r]];
    pred[r] = (epi[r].array().square() + fit.model.variance(ex.v, ex.omega).array()).sqrt();
  }
  // The coverage of the residual on rows that fitted nothing: cross-fitted over kFolds folds of
  // blocks of kBlockRows consecutive held-out rows (the residual of each fold fitted on the others).
  auto fold_of = [](std::size_t r) { return static_cast<int>((r / kBlockRows) % kFolds); };
  for (int g = 0; g < static_cast<int>(kFolds); ++g) {
    std::vector<Eigen::Vector3d> phi_g;
    std::array<std::vector<double>, 3> e_g, v_g;
    for (std::size_t r = 0; r < rows.size(); ++r) {
      if (fold_of(r) == g) continue;
      phi_g.push_back(phi[r]);
      for (int j = 0; j < 3; ++j) {
        e_g[j].push_back(e_j[j][r]);
        v_g[j].push_back(v_j[j][r]);
      }
    }
    const ResidualModel m = residual_model(e_g, v_g, phi_g);
    for (std::size_t r = 0; r < rows.size(); ++r)
      if (fold_of(r) == g)
        crossed[r] = (epi[r].array().square() + m.variance(data[rows[r]].v, data[rows[r]].omega).array()).sqrt();
  }
  fit.record = {{"data", opt.data},
                {"data_sha256", data_sha},
                {"rows", rows.size()},
                {"held_out", held_out},
                {"members", M},
                {"dropout_p", cfg.ensemble.dropout_p},
                {"mask_seed", cfg.ensemble.seed},
                {"method",
                 "maximum likelihood, per body-frame component j, of (logged rate - members' mean rate) ~ "
                 "N(0, s_epi_j^2 + a_j + b_j v^2 + c_j omega^2), a, b, c >= 0"}};
  std::ostringstream o;
  o << std::setprecision(4) << "residual: " << rows.size() << " held-out rows of " << opt.data << ", " << held_out
    << "\n  body frame (along, cross, heading): a = " << fmt3(fit.model.a, 4) << ", b_v2 = " << fmt3(fit.model.b, 4)
    << ", c_omega2 = " << fmt3(fit.model.c, 4) << "\n  held-out (body frame), epistemic:  " << coverage_text(err, epi)
    << "\n  held-out (body frame), predictive, cross-fitted (" << kFolds << " folds of " << kBlockRows
    << "-row blocks; the residual scored on rows it was not fitted on): " << coverage_text(err, crossed)
    << "\n  the same rows, predictive with the written residual (in-sample: fitted on them): "
    << coverage_text(err, pred) << "\n";
  fit.text = o.str();
  return fit;
}

struct ScaleFit {
  Eigen::Vector3d scale;
  std::vector<Eigen::Vector3d> interval_q;  ///< per level of opt.levels
  double period = 0.0;
  json record;
  std::string text;
};

/// A calibration run's config.json, after checking that the run is complete, used the network
/// being calibrated, and ran at the control period of the others (period: 0 before the first).
json calibration_run_config(const std::string& dir, const std::string& net, const std::string& weights,
                            double& period) {
  run_dir::require_complete(dir);
  const std::string summary_path = run_dir::file(dir, run_dir::kSummary);
  const json summary = read_json_file(summary_path);
  if (!summary.contains("model") || !summary["model"].contains("network_sha256"))
    throw InputError(summary_path + ": model.network_sha256: missing (the run predates calibration: rerun it)");
  if (summary["model"]["network_sha256"] != net)
    throw InputError(summary_path + ": model.network_sha256: the run used another network than " + weights);
  const json cfg = read_json_file(run_dir::file(dir, run_dir::kConfig));
  const double T = cfg.at("control").at("period").get<double>();
  if (period == 0.0) period = T;
  if (std::abs(T - period) > 1e-12 * T)
    throw InputError(dir + "/config.json: control.period: " + std::to_string(T) + " s, the other runs use " +
                     std::to_string(period) + " s (a scale is fitted at one period)");
  return cfg;
}

/// Split-conformal multiples q of the calibrated std, per level and component: |e| <= q s on the
/// level's share of the calibration steps.
std::vector<Eigen::Vector3d> conformal_multiples(const std::vector<Eigen::Vector3d>& err,
                                                 const std::vector<Eigen::Vector3d>& calibrated,
                                                 const std::vector<double>& levels) {
  std::array<std::vector<double>, 3> score;
  for (std::size_t i = 0; i < err.size(); ++i)
    for (int j = 0; j < 3; ++j)
      if (calibrated[i][j] > 0.0) score[j].push_back(std::abs(err[i][j]) / calibrated[i][j]);
  std::vector<Eigen::Vector3d> out;
  for (double a : levels) {
    Eigen::Vector3d q;
    for (int j = 0; j < 3; ++j) q[j] = conformal_quantile(score[j], a);
    if (!q.allFinite())
      throw InputError("calibrate: --levels " + format_double(a) + ": " + std::to_string(score[0].size()) +
                       " calibration steps are too few for a conformal interval at this level");
    out.push_back(q);
  }
  return out;
}

ScaleFit fit_scale(const CalibrateOptions& opt, const Mlp& mlp, const ResidualModel& residual) {
  const std::string net = network_sha256(mlp);
  std::vector<Eigen::Vector3d> err, pred, epi;
  std::array<std::vector<double>, 3> e_j, s_j;
  std::set<long long> seeds;
  std::set<std::string> goals, scenarios;
  ScaleFit fit;
  for (const std::string& dir : opt.runs) {
    const json cfg = calibration_run_config(dir, net, opt.weights, fit.period);
    const double T = cfg.at("control").at("period").get<double>();  // this run's own (within 1e-12 of the others)
    const std::string cdir = dir + "/" + opt.controller;
    const run_dir::UncertaintySeries unc =
        run_dir::read_uncertainty(run_dir::controller_file(dir, opt.controller, run_dir::kUncertainty));
    const run_dir::CalibrationSeries cal =
        run_dir::read_calibration_series(run_dir::controller_file(dir, opt.controller, run_dir::kCalibration));
    const run_dir::Trajectory traj =
        run_dir::read_trajectory(run_dir::controller_file(dir, opt.controller, run_dir::kTrajectory));
    const run_dir::Inputs inp = run_dir::read_inputs(run_dir::controller_file(dir, opt.controller, run_dir::kInputs));
    if (unc.size() != cal.size() || inp.size() != cal.size() || traj.size() < cal.size())
      throw InputError(cdir + ": uncertainty.csv, calibration.csv, inputs.csv and trajectory.csv do not match in rows");
    for (std::size_t i = 0; i < unc.size(); ++i) {
      if (unc.step[i] != cal.step[i]) throw InputError(cal.where(i) + ": step differs from uncertainty.csv");
      UncertaintyReport predictive;
      predictive.model = UncertaintyModel::Predictive;
      predictive.residual = residual;
      predictive.period = T;
      const Eigen::Vector3d s = reported_std(predictive, unc.epistemic_std[i], traj.x[i][2], inp.u[i][0], inp.u[i][1]);
      err.push_back(cal.err[i]);
      epi.push_back(unc.epistemic_std[i]);
      pred.push_back(s);
      for (int j = 0; j < 3; ++j) e_j[j].push_back(cal.err[i][j]), s_j[j].push_back(s[j]);
    }
    seeds.insert(cfg.at("plant").at("seed").get<long long>());
    goals.insert(cfg.at("scenario").at("goal").dump());
    scenarios.insert(cfg.at("scenario").at("name").get<std::string>());
  }
  if (err.size() < opt.min_rows)
    throw InputError("calibrate: --runs: " + std::to_string(err.size()) + " calibration steps in " +
                     std::to_string(opt.runs.size()) + " runs; calibrate needs at least " +
                     std::to_string(opt.min_rows) + " (--min-rows)");
  for (int j = 0; j < 3; ++j) fit.scale[j] = fit_std_scale(e_j[j], s_j[j]);
  if (!fit.scale.allFinite() || !(fit.scale.array() > 0).all())
    throw InputError("calibrate: --runs: no usable steps (the reported spread is zero or not finite)");
  std::vector<Eigen::Vector3d> calibrated(pred.size());
  for (std::size_t i = 0; i < pred.size(); ++i) calibrated[i] = fit.scale.cwiseProduct(pred[i]);
  fit.interval_q = conformal_multiples(err, calibrated, opt.levels);
  const CalibrationStats in_sample = calibration_stats(err, calibrated, fit.interval_q);
  json goal_list = json::array();
  for (const auto& g : goals) goal_list.push_back(json::parse(g));
  fit.record = {{"controller", opt.controller},
                {"runs", opt.runs.size()},
                {"scenarios", scenarios},
                {"seeds", seeds},
                {"goals", goal_list},
                {"steps", err.size()},
                {"method", "maximum likelihood of the realized next-state error ~ N(0, (c s_pred)^2) per component"}};
  std::ostringstream o;
  o << "scale: " << err.size() << " steps of " << opt.controller << " in " << opt.runs.size()
    << " calibration runs, control period " << fit.period << " s\n"
    << "  scale (x, y, theta) = " << fmt3(fit.scale, 4) << "\n"
    << "  calibration runs, epistemic:  " << coverage_text(err, epi) << "\n"
    << "  calibration runs, predictive: " << coverage_text(err, pred) << "\n"
    << "  calibration runs, calibrated: " << coverage_text(err, calibrated) << " (in-sample)\n"
    << "  z = e / s kurtosis (excess, x, y, theta) = " << fmt3(in_sample.z_kurtosis, 3) << "\n";
  for (std::size_t l = 0; l < opt.levels.size(); ++l)
    o << "  conformal interval " << opt.levels[l] << ": mean +- " << fmt3(fit.interval_q[l], 4)
      << " x calibrated std (in-sample coverage " << fmt3(in_sample.interval_coverage[l], 3) << ")\n";
  fit.text = o.str();
  return fit;
}

}  // namespace

std::string run_calibrate(const CalibrateOptions& opt) {
  std::vector<std::string> ov = opt.overrides;
  if (!opt.weights.empty()) ov.push_back("model.weights=" + opt.weights);
  RunSetup setup = setup_run(load_experiment_config(opt.config, ov));
  ExperimentConfig& cfg = setup.cfg;
  Mlp& mlp = setup.mlp;
  CalibrateOptions o = opt;
  o.weights = cfg.weights;
  if (opt.data.empty() && opt.runs.empty()) throw InputError("calibrate: give --data (held-out rows) and/or --runs");
  std::string calibrating;  // the controllers whose steps may fit a scale
  bool known = false;
  for (const ControllerSpec& s : controller_registry())
    if (s.traits.calibrates) {
      calibrating += (calibrating.empty() ? "" : " or ") + s.name;
      known = known || s.name == opt.controller;
    }
  if (!known) throw InputError("calibrate: --controller: expected " + calibrating + ", got \"" + opt.controller + "\"");

  UncertaintyCalibration cal;
  std::string text;
  if (!opt.data.empty()) {
    const ResidualFit r = fit_residual(o, cfg, mlp);
    cal.residual = r.model;
    cal.residual_fit = r.record;
    text += r.text;
  } else {
    if (!mlp.calibration)
      throw InputError(cfg.weights + ": has no residual to scale: give --data (held-out rows) as well as --runs");
    cal = *mlp.calibration;  // keep the residual, refit the scale
    text += "residual: kept from " + cfg.weights + "\n";
  }
  cal.network_sha256 = network_sha256(mlp);
  cal.scale.resize(0);
  cal.scale_fit = json();
  cal.interval_levels.clear();
  cal.interval_q.clear();
  for (std::size_t l = 0; l < opt.levels.size(); ++l)
    if (!(opt.levels[l] > 0.0 && opt.levels[l] < 1.0) || (l > 0 && !(opt.levels[l] > opt.levels[l - 1])))
      throw InputError("calibrate: --levels: expected increasing levels in (0, 1), got " +
                       format_double(opt.levels[l]));
  if (!opt.runs.empty()) {
    const ScaleFit s = fit_scale(o, mlp, cal.residual);
    cal.scale = s.scale;
    cal.scale_period = s.period;
    cal.scale_fit = s.record;
    cal.interval_levels = o.levels;
    cal.interval_q = s.interval_q;
    text += s.text;
  }
  mlp.calibration = cal;
  save_mlp(mlp, opt.out);
  text += "calibrate: wrote " + opt.out + " (uncertainty.model supported: epistemic, predictive" +
          std::string(cal.has_scale() ? ", calibrated" : "") + ")";
  return text;
}

}  // namespace dmpc
