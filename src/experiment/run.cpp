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
#include "dropout_mpc/experiment/observers.hpp"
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

const std::string& terminal_cost_source(const RunTerminalCost& tc) {
  return std::visit([](const auto& t) -> const std::string& { return t.source; }, tc);
}

nlohmann::json terminal_cost_json(const RunTerminalCost& tc) {
  return std::visit([](const auto& t) { return terminal_cost_json(t); }, tc);
}

namespace {
std::unique_ptr<DynamicsT<5>> lag_plant_model(const ExperimentConfig& cfg) {
  return std::make_unique<LagUnicycleDynamics>(cfg.plant.slip_v, cfg.plant.slip_omega, cfg.plant.time_constant,
                                               cfg.mpc.dt, cfg.plant.omega_bias);
}
}  // namespace

RunTerminalCost run_terminal_cost(const ExperimentConfig& cfg, const Mlp& mlp, const std::string& name) {
  const bool on_plant = controller_spec(name).traits.on_plant_model;
  if (KinematicsMap::velocity_state(mlp, cfg.weights)) {
    std::unique_ptr<DynamicsT<5>> model =
        on_plant ? lag_plant_model(cfg) : std::make_unique<VelocityNetworkDynamics>(mlp, cfg.weights);
    return terminal_cost<5>(*model, cfg.mpc.integrator, cfg.mpc.dt, OcpT<5>::padded(cfg.goal, cfg.goal_velocity),
                            OcpT<5>::padded(cfg.mpc.Q, cfg.mpc.Q_velocity), cfg.mpc.R, cfg.terminal_cost);
  }
  std::unique_ptr<Dynamics> model;
  if (on_plant)
    model = std::make_unique<UnicycleDynamics>(cfg.plant.slip_v, cfg.plant.slip_omega, cfg.plant.omega_bias);
  else
    model = std::make_unique<NetworkDynamics>(mlp);
  return terminal_cost(*model, cfg.mpc.integrator, cfg.mpc.dt, cfg.goal, cfg.mpc.Q, cfg.mpc.R, cfg.terminal_cost);
}

std::unique_ptr<Controller> make_controller(const ExperimentConfig& cfg, const Mlp& mlp, const RunTerminalCost& tc,
                                            const std::string& name) {
  ControllerContext c{mlp, cfg.mpc, cfg.ensemble, cfg.goal};
  if (const auto* t3 = std::get_if<TerminalCostT<3>>(&tc)) c.mpc.P = t3->P;
  if (const auto* t5 = std::get_if<TerminalCostT<5>>(&tc)) c.P_velocity = t5->P;
  c.goal_velocity = cfg.goal_velocity;
  c.plant_model = [&cfg] {
    return std::make_unique<UnicycleDynamics>(cfg.plant.slip_v, cfg.plant.slip_omega, cfg.plant.omega_bias);
  };
  c.plant_model_velocity = [&cfg] { return lag_plant_model(cfg); };
  c.delay_periods = cfg.delay_periods;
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
    throw InputError(fail + "was fitted at control.period = " + std::to_string(cal->scale_period) +
                     " s, this run uses " + std::to_string(cfg.period) +
                     " s (use \"predictive\", or recalibrate at this period)");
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

void require_run_layout(const ExperimentConfig& cfg, const Mlp& mlp) {
  if (KinematicsMap::velocity_state(mlp, cfg.weights)) VelocityNetworkDynamics::require(mlp, cfg.weights);
}

RunSetup setup_run(ExperimentConfig cfg) {
  Mlp mlp = load_mlp(cfg.weights);
  std::vector<std::string> notes = apply_model_defaults(cfg, mlp);
  require_run_layout(cfg, mlp);
  return {std::move(cfg), std::move(mlp), std::move(notes)};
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
      if (!run_defaults()["plant"].contains(it.key()))
        throw InputError(opt.plant + ": plant." + it.key() + ": unknown key");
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

/// True when a calibrated std's scale was fitted on runs with this run's seed and goal: its
/// calibration figures are then in-sample.
bool scale_in_sample(const ExperimentConfig& cfg, const Mlp& mlp, const UncertaintyReport& u) {
  if (u.model != UncertaintyModel::Calibrated || !mlp.calibration) return false;
  const json& f = mlp.calibration->scale_fit;
  if (!f.contains("seeds") || !f.contains("goals")) return false;
  bool seed = false, goal = false;
  for (const auto& s : f["seeds"])
    seed = seed || (s.is_number_integer() && s.get<long long>() == static_cast<long long>(cfg.plant.seed));
  for (const auto& g : f["goals"]) {
    if (!g.is_array() || g.size() != 3) continue;
    bool same = true;
    for (int j = 0; j < 3; ++j) same = same && g[j].is_number() && std::abs(g[j].get<double>() - cfg.goal[j]) <= 1e-9;
    goal = goal || same;
  }
  return seed && goal;
}

/// What a user must see about a run: the config's notes on the model (apply_model_defaults, with
/// input bounds cut below half the robot's), each controller that did not reach the goal (the
/// oracle's miss named as the plant's: a plant the oracle cannot drive there says little about
/// any model), each controller run to convergence whose solves ended unconverged in more than
/// 1 % of cases, and each controller whose applied inputs left the network's training range at
/// more than 5 % of its steps.
json run_warnings(const std::vector<std::string>& notes, const json& summary) {
  json w = json::array();
  for (const std::string& n : notes) w.push_back(n);
  auto fixed = [](double v, int p) {
    std::ostringstream o;
    o << std::fixed << std::setprecision(p) << v;
    return o.str();
  };
  for (const std::string& name : controller_names()) {
    if (!summary["controllers"].contains(name)) continue;
    const json& c = summary["controllers"][name];
    if (!c["reached_goal"].get<bool>()) {
      const json& e = c["final_error"];
      std::string how = c["collided"].get<bool>()
                            ? "it collided at t = " + fixed(c["contact_time"].get<double>(), 2) + " s"
                            : "final position error " + fixed(e["position"].get<double>(), 3) + " m, heading error " +
                                  fixed(e["heading"].get<double>(), 3) + " rad";
      if (controller_spec(name).traits.on_plant_model)
        w.push_back(name + ", which knows the plant, did not reach the goal (" + how +
                    "): even a perfect model cannot drive this plant to the goal within scenario.max_time and "
                    "tolerance, so the other controllers' misses say little about their models");
      else
        w.push_back(name + ": did not reach the goal (" + how + ")");
    }
    const json& share = c["converged_share"];
    if (c["solver"]["budget_evaluations"].is_null() && share.is_number() && share.get<double>() < 0.99) {
      const long long infeasible = c.value("infeasible_solves", 0LL);
      w.push_back(name + ": " + fixed(100.0 * (1.0 - share.get<double>()), 1) + " % of its solves did not converge" +
                  (infeasible > 0 ? ", " + std::to_string(infeasible) +
                                        " of them infeasible (no plan within mpc.obstacle_tol of the margins found)"
                                  : std::string()) +
                  " (metrics.json solves.by_status; solves.csv has each one's status)");
    }
  }
  for (const auto& [name, c] : summary["controllers"].items()) {
    const json& r = c["model_range"];
    if (r.is_null() || !r["share_outside"].is_number() || r["share_outside"].get<double>() <= 0.05) continue;
    std::ostringstream o;
    o << name << ": " << std::fixed << std::setprecision(1) << 100.0 * r["share_outside"].get<double>()
      << " % of the applied inputs lie outside the commands the network was trained on (mpc.input_bounds = "
         "\"model_range\" keeps them inside)";
    w.push_back(o.str());
  }
  return w;
}

/// The input box every solve obeyed (after model_range) and where it came from: summary.json's
/// and each metrics.json's input_bounds.
/// With model_range, the training rows near each of the model's bounds (training.ranges'
/// rows_near_bound) where the weights file records them.
json input_bounds_json(const ExperimentConfig& cfg, const Mlp& mlp) {
  json b = {{"v", {cfg.mpc.u_min[0], cfg.mpc.u_max[0]}},
            {"omega", {cfg.mpc.u_min[1], cfg.mpc.u_max[1]}},
            {"source", enum_name(input_bounds_names(), cfg.input_bounds)}};
  if (cfg.input_bounds != ExperimentConfig::InputBounds::ModelRange) return b;
  const std::optional<CommandRange> r = trained_command_range(mlp, cfg.weights);
  if (!r || !r->known_support) return b;
  b["model_range"] = {{"v", {r->lo[0], r->hi[0]}},
                      {"omega", {r->lo[1], r->hi[1]}},
                      {"rows_near_bound",
                       {{"v", {std::lround(r->near_lo[0]), std::lround(r->near_hi[0])}},
                        {"omega", {std::lround(r->near_lo[1]), std::lround(r->near_hi[1])}}}}};
  return b;
}

/// Runs one controller in closed loop and writes its directory; returns its metrics.
json run_controller(const ExperimentConfig& cfg, const Mlp& mlp, const RunTerminalCost& tc,
                    const UncertaintyReport& ureport, const std::string& name, const std::string& dir,
                    const std::function<void(const Progress&)>& progress) {
  const std::unique_ptr<Controller> ctrl = make_controller(cfg, mlp, tc, name);
  const ControllerTraits& traits = controller_spec(name).traits;
  ControllerMetrics metrics;
  metrics.controller = name;
  metrics.goal = cfg.goal;
  metrics.tolerance = cfg.tolerance;
  if (const std::optional<CommandRange> r = trained_command_range(mlp, cfg.weights)) {
    metrics.has_range = true;
    metrics.range_lo = r->lo;
    metrics.range_hi = r->hi;
  }
  metrics.period = cfg.period;
  metrics.threads = ctrl->threads();
  const bool slsqp = traits.slsqp_own_solve || cfg.mpc.solver.method == SolverMethod::Slsqp;
  metrics.solver_method = slsqp ? "slsqp" : "box_ddp";
  metrics.solver_budget = slsqp ? cfg.mpc.solver.slsqp.maxeval : 0;
  metrics.input_bounds = input_bounds_json(cfg, mlp);
  metrics.split_votes = traits.split_votes;
  metrics.terminal_constraint_type = cfg.resolved["mpc"]["terminal_constraint"]["type"];
  metrics.terminal_cost = terminal_cost_json(tc);
  metrics.members = cfg.ensemble.M;
  metrics.uncertainty = ureport;
  metrics.scale_in_sample = scale_in_sample(cfg, mlp, ureport);
  TrajectoryLog traj(metrics);
  InputLog inputs(metrics);
  const run_dir::SolvedFrom from = KinematicsMap::velocity_state(mlp, cfg.weights) ? run_dir::SolvedFrom::Velocity
                                   : cfg.delay_periods > 0                         ? run_dir::SolvedFrom::Delayed
                                                                                   : run_dir::SolvedFrom::Measured;
  SolveLog solves(metrics, traits.solve_name, from);
  VoteLog votes(metrics);
  UncertaintyLog unc(metrics, KinematicsMap::velocity_state(mlp, cfg.weights));
  metrics.loop = run_closed_loop(cfg, *ctrl, ureport, {&traj, &inputs, &solves, &votes, &unc},
                                 [&](long long step, double t, double dist, double ms) {
                                   if (progress) progress(Progress{name, step, t, dist, ms});
                                 });
  unc.finish();
  const json m = metrics_json(metrics);

  make_directories(dir);
  auto write = [&](const char* file, const std::string& text) { write_file_atomic(dir + "/" + file, text); };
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
              const std::vector<std::string>& notes, const std::function<void(const Progress&)>& progress);

}  // namespace

json run_experiment(const ExperimentConfig& cfg, bool force, const std::function<void(const Progress&)>& progress,
                    const std::string& force_hint) {
  RunSetup s = setup_run(cfg);
  const UncertaintyReport ureport = resolve_uncertainty(s.cfg, s.mlp);
  s.cfg.resolved["uncertainty"]["model"] = uncertainty_model_name(ureport.model);
  const fs::path dir(cfg.out_dir);
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_empty(dir, ec)) {
    if (!force)
      throw InputError(cfg.out_dir + ": run directory exists and is not empty (use " + force_hint + " to replace it)");
    fs::remove_all(dir, ec);
    if (ec) throw RuntimeFailure(cfg.out_dir + ": cannot remove (" + ec.message() + ")");
  }
  make_directories(cfg.out_dir);
  try {
    return run_into(s.cfg, s.mlp, ureport, s.notes, progress);
  } catch (...) {
    // Interrupted or failed: leave no partial run directory that could look complete.
    fs::remove_all(dir, ec);
    throw;
  }
}

namespace {
json run_into(const ExperimentConfig& cfg, const Mlp& mlp, const UncertaintyReport& ureport,
              const std::vector<std::string>& notes, const std::function<void(const Progress&)>& progress) {
  write_file_atomic(run_dir::file(cfg.out_dir, run_dir::kConfig), cfg.resolved.dump(2) + "\n");

  const RunTerminalCost tc = run_terminal_cost(cfg, mlp);

  json summary;
  summary["format_version"] = run_dir::kFormatVersion;  // completeness is judged by it (run_directory.hpp)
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
  summary["terminal_cost_source"] = terminal_cost_source(tc);
  summary["input_bounds"] = input_bounds_json(cfg, mlp);
  for (const std::string& name : cfg.controllers) {
    const RunTerminalCost tcn = controller_spec(name).traits.on_plant_model ? run_terminal_cost(cfg, mlp, name) : tc;
    const json m = run_controller(cfg, mlp, tcn, ureport, name, cfg.out_dir + "/" + name, progress);
    summary["controllers"][name] = summary_entry(m);
  }
  summary["warnings"] = run_warnings(notes, summary);
  write_file_atomic(run_dir::file(cfg.out_dir, run_dir::kSummary),
                    summary.dump(2) + "\n");  // last: the run is complete
  return summary;
}
}  // namespace

std::string format_summary(const json& s) {
  std::ostringstream o;
  o << "scenario " << s["scenario"].get<std::string>() << ": start " << s["start"].dump() << " -> goal "
    << s["goal"].dump() << ", tolerance " << s["tolerance"].get<double>()
    << " (P: " << s["terminal_cost_source"].get<std::string>() << ")\n";
  if (const json* b = json_at(s, "input_bounds")) {
    o << "input bounds: v " << (*b)["v"].dump() << ", omega " << (*b)["omega"].dump()
      << " (mpc.input_bounds = " << (*b)["source"].dump();
    if (const json* m = json_at(*b, "model_range")) {
      const json& n = (*m)["rows_near_bound"];
      o << "; the model's range v " << (*m)["v"].dump() << ", omega " << (*m)["omega"].dump()
        << " with training rows near each bound v " << n["v"][0] << ", " << n["v"][1] << "; omega " << n["omega"][0]
        << ", " << n["omega"][1];
    }
    o << ")\n";
  }
  std::vector<std::string> names;  // the run's controllers, in the usual order
  for (const std::string& n : controller_names())
    if (s["controllers"].contains(n)) names.push_back(n);
  auto solver_cell = [](const json& c) {
    const json* m = json_at(c, "solver");
    if (!m) return std::string("-");
    const json& b = (*m)["budget_evaluations"];
    return (*m)["method"].get<std::string>() + (b.is_null() ? "" : " (" + std::to_string(b.get<int>()) + ")");
  };
  std::size_t width = 16;  // every column as wide as its longest cell (name, solver) and two spaces
  for (const auto& n : names) width = std::max({width, n.size() + 2, solver_cell(s["controllers"][n]).size() + 2});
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
  row("solver (eval budget)", solver_cell);
  if (s["controllers"][names.front()]["terminal_constraint"]["type"] != "none")
    row("terminal met (solves)", [&](const json& c) {
      const json& t = c["terminal_constraint"];
      return std::to_string(t["solves_met"].get<long long>()) + "/" + std::to_string(t["solves"].get<long long>());
    });
  return o.str();
}

}  // namespace dmpc
