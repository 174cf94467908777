#include "dropout_mpc/experiment/run.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <map>
#include <sstream>

#include "dropout_mpc/control/calibration.hpp"
#include "dropout_mpc/experiment/closed_loop.hpp"
#include "dropout_mpc/experiment/metrics.hpp"
#include "dropout_mpc/experiment/run_directory.hpp"
#include "dropout_mpc/model/mlp_io.hpp"
#include "dropout_mpc/util/angles.hpp"
#include "dropout_mpc/util/config_json.hpp"
#include "dropout_mpc/util/csv.hpp"
#include "dropout_mpc/util/error.hpp"
#include "dropout_mpc/util/fileio.hpp"
#include "dropout_mpc/util/interrupt.hpp"
#include "dropout_mpc/util/sha256.hpp"
#include "dropout_mpc/util/stats.hpp"

namespace dmpc {

using nlohmann::json;
namespace fs = std::filesystem;

TerminalCost run_terminal_cost(const ExperimentConfig& cfg, const Mlp& mlp, const std::string& name) {
  std::unique_ptr<Dynamics> model;
  if (controller_spec(name).traits.on_plant_model)
    model = std::make_unique<UnicycleDynamics>(cfg.plant.slip_v, cfg.plant.slip_omega);
  else
    model = std::make_unique<NetworkDynamics>(mlp);
  return terminal_cost(*model, cfg.mpc.integrator, cfg.mpc.dt, cfg.goal, cfg.mpc.Q, cfg.mpc.R, cfg.terminal_cost);
}

std::unique_ptr<Controller> make_controller(const ExperimentConfig& cfg, const Mlp& mlp, const TerminalCost& tc,
                                            const std::string& name) {
  ControllerContext c{mlp, cfg.mpc, cfg.ensemble, cfg.goal, nullptr};
  c.mpc.P = tc.P;
  c.plant_model = [&cfg] { return std::make_unique<UnicycleDynamics>(cfg.plant.slip_v, cfg.plant.slip_omega); };
  return controller_spec(name).make(c);
}

UncertaintyReport resolve_uncertainty(const ExperimentConfig& cfg, const Mlp& mlp) {
  UncertaintyReport u;
  const std::optional<UncertaintyCalibration>& cal = mlp.calibration;
  const bool scale_here = cal && cal->has_scale() && std::abs(cal->scale_period - cfg.period) <= 1e-12 * cfg.period;
  const std::string& want = cfg.uncertainty_model;
  const std::string fail = cfg.weights + ": uncertainty.model = \"" + want + "\" ";
  if (want == "predictive" && !cal)
    throw InputError(fail + "needs a calibration in the weights file (fit one with `dropout_mpc calibrate`)");
  if (want == "calibrated" && !(cal && cal->has_scale()))
    throw InputError(fail + "needs a fitted scale in the weights file (`dropout_mpc calibrate --runs ...`)");
  if (want == "calibrated" && !scale_here)
    throw InputError(fail + "was fitted at control.period = " + std::to_string(cal->scale_period) + " s, this run uses " +
                     std::to_string(cfg.period) + " s (use \"predictive\", or recalibrate at this period)");
  if (want == "epistemic" || (want.empty() && !cal)) return u;
  u.model = (want == "calibrated" || (want.empty() && scale_here)) ? UncertaintyModel::Calibrated
                                                                   : UncertaintyModel::Predictive;
  u.residual = cal->residual;
  u.period = cfg.period;
  if (u.model == UncertaintyModel::Calibrated) {
    u.scale = cal->scale;
    u.interval_levels = cal->interval_levels;
    u.interval_q = cal->interval_q;
  }
  return u;
}

ExperimentConfig resolve_run_config(const RunOptions& opt) {
  std::vector<std::string> ov;
  if (!opt.weights.empty()) ov.push_back("model.weights=" + opt.weights);
  if (!opt.out.empty()) ov.push_back("output.dir=" + opt.out);
  if (!opt.plant.empty()) {
    // A plant fragment (fit-plant's output): each plant.* key becomes an override, checked as one.
    const json frag = read_json_file(opt.plant);
    if (!frag.is_object() || frag.size() != 1 || !frag.contains("plant") || !frag["plant"].is_object())
      throw InputError(opt.plant + ": expected a plant fragment {\"plant\": {...}} (as fit-plant writes)");
    for (auto it = frag["plant"].begin(); it != frag["plant"].end(); ++it) {
      if (!run_defaults()["plant"].contains(it.key())) throw InputError(opt.plant + ": plant." + it.key() + ": unknown key");
      ov.push_back("plant." + it.key() + "=" + it.value().dump());
    }
  }
  if (opt.seed >= 0) {
    ov.push_back("plant.seed=" + std::to_string(opt.seed));
    ov.push_back("ensemble.seed=" + std::to_string(opt.seed));
  }
  ov.insert(ov.end(), opt.overrides.begin(), opt.overrides.end());
  return load_experiment_config(opt.config, ov);
}

namespace {

json vec_json(const Eigen::VectorXd& v) {
  json j = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) j.push_back(finite_or_null(v[i]));
  return j;
}

/// True when a calibrated std's scale was fitted on runs with this run's seed and goal: its
/// calibration figures are then in-sample.
bool scale_in_sample(const ExperimentConfig& cfg, const Mlp& mlp, const UncertaintyReport& u) {
  if (u.model != UncertaintyModel::Calibrated || !mlp.calibration) return false;
  const json& f = mlp.calibration->scale_fit;
  if (!f.contains("seeds") || !f.contains("goals")) return false;
  bool seed = false, goal = false;
  for (const auto& s : f["seeds"]) seed = seed || (s.is_number_integer() && s.get<long long>() == static_cast<long long>(cfg.plant.seed));
  for (const auto& g : f["goals"]) {
    if (!g.is_array() || g.size() != 3) continue;
    bool same = true;
    for (int j = 0; j < 3; ++j) same = same && g[j].is_number() && std::abs(g[j].get<double>() - cfg.goal[j]) <= 1e-9;
    goal = goal || same;
  }
  return seed && goal;
}

json calibration_json(const CalibrationStats& cs, const std::vector<double>& levels = {}) {
  json j = {{"coverage_1sigma", vec_json(cs.coverage1)}, {"coverage_2sigma", vec_json(cs.coverage2)},
            {"coverage_3sigma", vec_json(cs.coverage3)}, {"mean_nll", vec_json(cs.nll)},
            {"bias", vec_json(cs.bias)}, {"rmse", vec_json(cs.rmse)}, {"mean_std", vec_json(cs.mean_std)},
            {"z_excess_kurtosis", vec_json(cs.z_kurtosis)}, {"steps", {cs.n[0], cs.n[1], cs.n[2]}}};
  if (!levels.empty()) {
    j["interval_levels"] = levels;
    json cov = json::array();
    for (const auto& c : cs.interval_coverage) cov.push_back(vec_json(c));
    j["interval_coverage"] = cov;
  }
  return j;
}

/// "68" for 0.68, "99.5" for 0.995: a level's tag in uncertainty.csv's interval columns.
std::string level_tag(double a) {
  std::ostringstream o;
  o << std::setprecision(6) << std::round(a * 1e4) / 1e2;
  return o.str();
}


/// trajectory.csv and the path length.
struct TrajectoryLog : LoopObserver {
  CsvWriter csv{run_dir::trajectory_columns()};
  double path_length = 0.0;
  void on_state(long long step, double t, const Vec3& x) override {
    csv.row({static_cast<double>(step), t, x[0], x[1], x[2]});
  }
  void on_step(const StepRecord& r) override { path_length += (r.x_next.head<2>() - r.x.head<2>()).norm(); }
};

/// inputs.csv and the control effort.
struct InputLog : LoopObserver {
  explicit InputLog(double period) : period(period) {}
  double period;
  CsvWriter csv{run_dir::inputs_columns()};
  double effort = 0.0;
  void on_step(const StepRecord& r) override {
    const StepOutcome& o = *r.out;
    csv.row({static_cast<double>(r.step), r.t, o.u[0], o.u[1], o.u_nn[0], o.u_nn[1], o.u_ens[0], o.u_ens[1]});
    effort += o.u.squaredNorm() * period;
  }
};

/// solves.csv, members.csv, horizons.csv; the solves by status and the terminal constraint.
struct SolveLog : LoopObserver {
  CsvWriter solves{run_dir::solves_columns()};
  CsvWriter members{run_dir::members_columns()};
  CsvWriter horizons{run_dir::horizons_columns()};
  std::map<std::string, long long> status_count;
  double margin_sum = 0.0, margin_max = 0.0;  ///< cautious_dropout_mpc's margins
  long long margin_steps = 0;
  long long total = 0, terminal_met_nn = 0, terminal_met_all = 0;
  double max_obstacle_violation = 0.0;
  long long backed_off = 0;  ///< cautious solves whose margins were backed off
  std::string nn_name;  ///< the full network's solve ("nn"; scenario_mpc: its one solve, "scenario")
  explicit SolveLog(std::string nn) : nn_name(std::move(nn)) {
    for (auto s : {SolveStatus::Ok, SolveStatus::MaxEval, SolveStatus::MaxTime, SolveStatus::Roundoff,
                   SolveStatus::Failed, SolveStatus::NonFinite})
      status_count[status_name(s)] = 0;
  }
  void solve_row(long long s, double t, const std::string& member, const MemberOutcome& o) {
    solves.field(s).field(t).field(member).field(status_name(o.status)).field(static_cast<long long>(o.evaluations));
    solves.field(o.cost).field(o.terminal_violation).field(static_cast<long long>(o.terminal_met ? 1 : 0));
    solves.field(o.obstacle_violation).field(o.margin_scale).end_row();
    backed_off += o.margin_scale < 1.0;
    max_obstacle_violation = std::max(max_obstacle_violation, o.obstacle_violation);
    ++status_count[status_name(o.status)];
    ++total;
    terminal_met_all += o.terminal_met;
  }
  void horizon_rows(long long s, const std::string& member, const MemberOutcome& o) {
    for (std::size_t k = 0; k < o.horizon.size(); ++k)
      horizons.field(s).field(member).field(static_cast<long long>(k)).field(o.horizon[k][0]).field(o.horizon[k][1])
          .field(o.horizon[k][2]).end_row();
  }
  void on_step(const StepRecord& r) override {
    const StepOutcome& out = *r.out;
    solve_row(r.step, r.t, nn_name, out.nn);
    terminal_met_nn += out.nn.terminal_met;
    if (r.keep_horizons) horizon_rows(r.step, nn_name, out.nn);
    if (!out.margins.empty()) {
      margin_sum += out.margins[1];
      margin_max = std::max(margin_max, *std::max_element(out.margins.begin(), out.margins.end()));
      ++margin_steps;
    }
    for (std::size_t i = 0; i < out.members.size(); ++i) {
      const MemberOutcome& m = out.members[i];
      members.field(r.step).field(r.t).field(static_cast<long long>(i)).field(m.cost).field(m.weight).field(m.u0[0])
          .field(m.u0[1]).field(status_name(m.status)).end_row();
      solve_row(r.step, r.t, std::to_string(i), m);
      if (r.keep_horizons) horizon_rows(r.step, std::to_string(i), m);
    }
  }
};

/// The vote: members left out of it, and the split votes.
struct VoteLog : LoopObserver {
  long long excluded = 0, steps_without_voters = 0, vote_steps = 0, split_steps = 0, split_ens_slower = 0,
            split_as_nn = 0;
  void on_step(const StepRecord& r) override {
    const StepOutcome& out = *r.out;
    if (out.members.empty()) return;
    excluded += static_cast<long long>(out.members.size()) - out.voters;
    steps_without_voters += out.voters == 0;
    // Split vote: the members that carry weight propose speeds of both signs.
    bool fwd = false, rev = false;
    double min_speed = INFINITY;
    for (const MemberOutcome& mo : out.members)
      if (mo.weight > 0.0) {
        fwd = fwd || mo.u0[0] > 0.0;
        rev = rev || mo.u0[0] < 0.0;
        min_speed = std::min(min_speed, std::abs(mo.u0[0]));
      }
    if (std::isfinite(min_speed)) ++vote_steps;
    if (fwd && rev) {
      ++split_steps;
      split_ens_slower += std::abs(out.u_ens[0]) < min_speed;
      split_as_nn += (out.u[0] > 0.0) == (out.u_nn[0] > 0.0);
    }
  }
};

/// uncertainty.csv and calibration.csv; what the calibration figures need.
struct UncertaintyLog : LoopObserver {
  explicit UncertaintyLog(const UncertaintyReport& u) : ureport(u), unc(columns(u)) {}
  // With a calibrated std whose file has conformal multiples q: lo_<level>_<c>, hi_<level>_<c> =
  // mean -+ q std per level and component (the heading's interval is not wrapped).
  static std::vector<std::string> columns(const UncertaintyReport& u) {
    std::vector<std::string> c = run_dir::uncertainty_fixed_columns();
    for (double a : u.interval_levels)
      for (const char* comp : {"x", "y", "theta"})
        for (const char* side : {"lo_", "hi_"}) c.push_back(side + level_tag(a) + "_" + comp);
    return c;
  }
  const UncertaintyReport& ureport;
  CsvWriter unc;
  CsvWriter calib{run_dir::calibration_columns()};
  std::vector<Vec3> pred_err, epi_std;  // realized next state against the predicted mean; members' spread
  std::vector<Vec3> pose_input;         // (theta, v, omega) of each step, for the residual term
  Eigen::Vector3d std_sum = Eigen::Vector3d::Zero(), std_max = Eigen::Vector3d::Zero();
  long long std_n = 0;
  void on_step(const StepRecord& r) override {
    const StepOutcome& out = *r.out;
    const Vec3& sd = r.sd;
    unc.field(static_cast<double>(r.step)).field(r.t);
    for (double v : {out.mean[0], out.mean[1], out.mean[2], sd[0], sd[1], sd[2], out.std[0], out.std[1], out.std[2]})
      unc.field(v);
    for (const Vec3& q : ureport.interval_q)
      for (int j = 0; j < 3; ++j) unc.field(out.mean[j] - q[j] * sd[j]).field(out.mean[j] + q[j] * sd[j]);
    unc.end_row();
    if (sd.allFinite()) {
      std_sum += sd;
      std_max = std_max.cwiseMax(sd);
      ++std_n;
    }
    const Vec3 err = pose_difference(r.x_next, out.mean);
    calib.row({static_cast<double>(r.step), r.t, err[0], err[1], err[2], err[0] / sd[0], err[1] / sd[1], err[2] / sd[2]});
    pred_err.push_back(err);
    epi_std.push_back(out.std);
    pose_input.push_back({r.x[2], out.u[0], out.u[1]});
  }
};

/// Runs one controller in closed loop and writes its directory; returns its metrics.
json run_controller(const ExperimentConfig& cfg, const Mlp& mlp, const TerminalCost& tc, const UncertaintyReport& ureport,
                    const std::string& name, const std::string& dir,
                    const std::function<void(const Progress&)>& progress) {
  const std::unique_ptr<Controller> controller = make_controller(cfg, mlp, tc, name);
  Controller& ctrl = *controller;
  const ControllerTraits& traits = controller_spec(name).traits;
  TrajectoryLog traj;
  InputLog inputs(cfg.period);
  SolveLog solves(traits.solve_name);
  VoteLog votes;
  UncertaintyLog unc(ureport);
  const LoopResult loop = run_closed_loop(cfg, ctrl, ureport, {&traj, &inputs, &solves, &votes, &unc},
                                          [&](long long step, double t, double dist, double ms) {
                                            if (progress) progress(Progress{name, step, t, dist, ms});
                                          });
  const Vec3& x = loop.final_state;
  const long long step = loop.steps;
  const bool reached = loop.reached;
  const double time_to_goal = loop.time_to_goal;
  const std::vector<double>& step_ms = loop.step_ms;
  const double path_length = traj.path_length, effort = inputs.effort;
  std::map<std::string, long long>& status_count = solves.status_count;
  const long long solves_total = solves.total, terminal_met_nn = solves.terminal_met_nn,
                  terminal_met_all = solves.terminal_met_all;
  const long long excluded_votes = votes.excluded, steps_without_voters = votes.steps_without_voters,
                  vote_steps = votes.vote_steps, split_steps = votes.split_steps,
                  split_ens_slower = votes.split_ens_slower, split_as_nn = votes.split_as_nn;
  const Eigen::Vector3d &std_sum = unc.std_sum, &std_max = unc.std_max;
  const long long std_n = unc.std_n;
  const std::vector<Vec3>&pred_err = unc.pred_err, &epi_std = unc.epi_std, &step_pose_input = unc.pose_input;

  const Vec3 e = pose_difference(x, cfg.goal);
  json m;
  m["controller"] = name;
  m["reached_goal"] = reached;
  m["time_to_goal"] = finite_or_null(time_to_goal);
  m["steps"] = step;
  m["final_state"] = vec_json(x);
  m["final_error"] = {{"position", e.head<2>().norm()}, {"heading", std::abs(e[2])}, {"norm", e.norm()}};
  m["collided"] = loop.collided;
  m["contact_time"] = finite_or_null(loop.contact_time);
  m["min_clearance"] = finite_or_null(loop.min_clearance);
  m["path_length"] = path_length;
  m["control_effort"] = effort;
  m["control_effort_definition"] = "sum over steps of (v^2 + omega^2) * period";
  const double med = percentile(step_ms, 0.5);
  m["step_time_ms"] = {{"median", finite_or_null(med)},
                       {"p95", finite_or_null(percentile(step_ms, 0.95))},
                       {"max", finite_or_null(step_ms.empty() ? NAN : *std::max_element(step_ms.begin(), step_ms.end()))},
                       {"per_step", step_ms}};
  m["real_time_factor"] = finite_or_null(cfg.period * 1000.0 / med);
  m["threads"] = ctrl.threads();
  m["solves"] = {{"total", solves_total},
                 {"by_status", status_count},
                 {"failures", status_count["failed"] + status_count["nonfinite"]},
                 {"excluded_member_votes", excluded_votes},
                 {"steps_without_voters", steps_without_voters},
                 {"max_obstacle_violation", solves.max_obstacle_violation}};
  if (solves.margin_steps > 0)
    m["cautious_margins"] = {
        {"definition", "margin_k = ensemble.cautious_k x the members' largest position std at knot k of their rollouts "
                       "under the warm start; mean of knot 1's, largest of any knot"},
        {"mean_knot1", solves.margin_sum / static_cast<double>(solves.margin_steps)},
        {"max", solves.margin_max},
        {"solves_backed_off", solves.backed_off},
        {"backoff", "a solve infeasible with the full margins is solved again with them halved, then with none"}};
  if (traits.split_votes)
    m["split_votes"] = {
        {"definition", "a step's vote is split when the members with weight > 0 propose first speeds v of both "
                       "signs; ens_slower_than_every_voter: |v_ens| below every such member's |v| (an input none "
                       "proposed); applied_sign_as_nn: the applied v has the sign of u_nn's"},
        {"steps_with_voters", vote_steps},
        {"split_steps", split_steps},
        {"share", finite_or_null(vote_steps ? static_cast<double>(split_steps) / static_cast<double>(vote_steps) : NAN)},
        {"ens_slower_than_every_voter", split_ens_slower},
        {"applied_sign_as_nn", split_as_nn}};
  m["terminal_constraint"] = {{"type", cfg.resolved["mpc"]["terminal_constraint"]["type"]},
                              {"steps_met_nn", terminal_met_nn},
                              {"solves_met", terminal_met_all},
                              {"solves", solves_total},
                              {"steps", static_cast<long long>(step_ms.size())}};
  m["terminal_cost"] = terminal_cost_json(tc);
  m["uncertainty"] = {{"members", cfg.ensemble.M},
                      {"model", uncertainty_model_name(ureport.model)},
                      {"residual", {{"a", vec_json(ureport.residual.a)}, {"b_v2", vec_json(ureport.residual.b)},
                                    {"c_omega2", vec_json(ureport.residual.c)}}},
                      {"scale", vec_json(ureport.scale)},
                      {"mean_std", std_n ? vec_json(std_sum / static_cast<double>(std_n)) : vec_json(Vec3::Constant(NAN))},
                      {"max_std", std_n ? vec_json(std_max) : vec_json(Vec3::Constant(NAN))}};

  // The reported std's calibration, and that of every model the weights file supports, so one run
  // compares them (the errors are the same; only the std differs).
  json by_model;
  for (UncertaintyModel um : {UncertaintyModel::Epistemic, UncertaintyModel::Predictive, UncertaintyModel::Calibrated}) {
    if (um > ureport.model) break;
    UncertaintyReport u = ureport;
    u.model = um;
    std::vector<Vec3> sd(epi_std.size());
    for (std::size_t i = 0; i < sd.size(); ++i) {
      const Vec3& q = step_pose_input[i];
      sd[i] = reported_std(u, epi_std[i], q[0], q[1], q[2]);
    }
    const bool iv = um == UncertaintyModel::Calibrated;  // the intervals are the calibrated std's
    by_model[uncertainty_model_name(um)] =
        calibration_json(calibration_stats(pred_err, sd, iv ? ureport.interval_q : std::vector<Vec3>{}),
                         iv ? ureport.interval_levels : std::vector<double>{});
  }
  m["calibration"] = by_model[uncertainty_model_name(ureport.model)];
  m["calibration"]["model"] = uncertainty_model_name(ureport.model);
  m["calibration"]["scale_in_sample"] = scale_in_sample(cfg, mlp, ureport);
  m["calibration"]["definition"] =
      "per component (x, y, theta): error = realized next state - predicted mean (heading wrapped), "
      "z = error / reported std; steps with std 0 are not counted";
  m["calibration_by_model"] = by_model;

  make_directories(dir);
  auto write = [&](const char* name, const std::string& text) { write_file_atomic(dir + "/" + name, text); };
  write(run_dir::kTrajectory, traj.csv.text());
  write(run_dir::kInputs, inputs.csv.text());
  write(run_dir::kMembers, solves.members.text());
  write(run_dir::kUncertainty, unc.unc.text());
  write(run_dir::kCalibration, unc.calib.text());
  write(run_dir::kSolves, solves.solves.text());
  if (!cfg.horizon_steps.empty()) write(run_dir::kHorizons, solves.horizons.text());
  write(run_dir::kMetrics, m.dump(2) + "\n");  // last: marks the directory complete
  return m;
}

json run_into(const ExperimentConfig& cfg, const Mlp& mlp, const UncertaintyReport& ureport,
              const std::function<void(const Progress&)>& progress);

json summary_entry(const json& m) {
  json s;
  for (const char* k : {"reached_goal", "time_to_goal", "collided", "contact_time", "min_clearance", "steps",
                        "final_error", "path_length", "control_effort", "real_time_factor", "threads"})
    s[k] = m[k];
  s["step_time_ms"] = {{"median", m["step_time_ms"]["median"]}, {"p95", m["step_time_ms"]["p95"]}};
  s["solver_failures"] = m["solves"]["failures"];
  s["max_obstacle_violation"] = m["solves"]["max_obstacle_violation"];
  s["terminal_constraint"] = m["terminal_constraint"];
  s["mean_uncertainty_std"] = m["uncertainty"]["mean_std"];
  s["calibration"] = {{"model", m["calibration"]["model"]},
                      {"coverage_1sigma", m["calibration"]["coverage_1sigma"]},
                      {"coverage_2sigma", m["calibration"]["coverage_2sigma"]},
                      {"mean_nll", m["calibration"]["mean_nll"]}};
  return s;
}

}  // namespace

json run_experiment(const ExperimentConfig& cfg, bool force, const std::function<void(const Progress&)>& progress) {
  const Mlp mlp = load_mlp(cfg.weights);
  KinematicsMap::of(mlp, cfg.weights);
  ExperimentConfig run_cfg = cfg;
  apply_model_defaults(run_cfg, mlp);
  const UncertaintyReport ureport = resolve_uncertainty(run_cfg, mlp);
  run_cfg.resolved["uncertainty"]["model"] = uncertainty_model_name(ureport.model);
  const fs::path dir(cfg.out_dir);
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_empty(dir, ec)) {
    if (!force)
      throw InputError(cfg.out_dir + ": run directory exists and is not empty (use --force to replace it)");
    fs::remove_all(dir, ec);
    if (ec) throw RuntimeFailure(cfg.out_dir + ": cannot remove (" + ec.message() + ")");
  }
  make_directories(cfg.out_dir);
  try {
    return run_into(run_cfg, mlp, ureport, progress);
  } catch (...) {
    // Interrupted or failed: leave no partial run directory that could look complete.
    fs::remove_all(dir, ec);
    throw;
  }
}

namespace {
json run_into(const ExperimentConfig& cfg, const Mlp& mlp, const UncertaintyReport& ureport,
              const std::function<void(const Progress&)>& progress) {
  write_file_atomic(run_dir::file(cfg.out_dir, run_dir::kConfig), cfg.resolved.dump(2) + "\n");

  const TerminalCost tc = run_terminal_cost(cfg, mlp);

  json summary;
  summary["scenario"] = cfg.scenario;
  // The weights' hash lets `audit` refuse a run whose model file has changed since.
  // network_sha256 lets `calibrate` check that calibration runs used the network it calibrates.
  summary["model"] = {{"weights", cfg.weights},
                      {"sha256", sha256_hex(read_file(cfg.weights))},
                      {"network_sha256", network_sha256(mlp)}};
  summary["uncertainty_model"] = uncertainty_model_name(ureport.model);
  summary["start"] = vec_json(cfg.start);
  summary["goal"] = vec_json(cfg.goal);
  summary["tolerance"] = cfg.tolerance;
  summary["terminal_cost_source"] = tc.source;
  for (const std::string& name : cfg.controllers) {
    const TerminalCost tcn = controller_spec(name).traits.on_plant_model ? run_terminal_cost(cfg, mlp, name) : tc;
    const json m = run_controller(cfg, mlp, tcn, ureport, name, cfg.out_dir + "/" + name, progress);
    summary["controllers"][name] = summary_entry(m);
  }
  write_file_atomic(run_dir::file(cfg.out_dir, run_dir::kSummary), summary.dump(2) + "\n");  // last: the run is complete
  return summary;
}
}  // namespace

std::string format_summary(const json& s) {
  std::ostringstream o;
  o << "scenario " << s["scenario"].get<std::string>() << ": start " << s["start"].dump() << " -> goal "
    << s["goal"].dump() << ", tolerance " << s["tolerance"].get<double>() << " (P: "
    << s["terminal_cost_source"].get<std::string>() << ")\n";
  std::vector<std::string> names;  // the run's controllers, in the usual order
  for (const std::string& n : controller_names())
    if (s["controllers"].contains(n)) names.push_back(n);
  std::size_t width = 16;  // every column as wide as the longest controller name and two spaces
  for (const auto& n : names) width = std::max(width, n.size() + 2);
  const int w = static_cast<int>(width);
  o << std::left << std::setw(26) << "";
  for (const auto& n : names) o << std::setw(w) << n;
  o << "\n";
  auto num = [](const json& v, int prec) {
    if (v.is_null()) return std::string("-");
    std::ostringstream t;
    t << std::fixed << std::setprecision(prec) << v.get<double>();
    return t.str();
  };
  auto row = [&](const std::string& label, const std::function<std::string(const json&)>& f) {
    o << std::left << std::setw(26) << label;
    for (const auto& n : names) o << std::setw(w) << f(s["controllers"][n]);
    o << "\n";
  };
  for (const MetricField& f : metric_fields()) {
    if (f.label.empty()) continue;
    row(f.label, [&](const json& c) {
      const json* v = json_at(c, f.path);
      if (v && v->is_boolean()) return std::string(v->get<bool>() ? "yes" : "no");
      return v ? num(*v, f.precision) : std::string("-");
    });
  }
  if (s["controllers"][names.front()]["terminal_constraint"]["type"] != "none")
    row("terminal met (solves)", [&](const json& c) {
      const json& t = c["terminal_constraint"];
      return std::to_string(t["solves_met"].get<long long>()) + "/" + std::to_string(t["solves"].get<long long>());
    });
  return o.str();
}

}  // namespace dmpc
