#include "dropout_mpc/experiment/config.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "dropout_mpc/mpc/box_ddp.hpp"

#include "dropout_mpc/util/config_json.hpp"
#include "dropout_mpc/util/error.hpp"
#include "dropout_mpc/util/fileio.hpp"

namespace dmpc {

using nlohmann::json;

const json& run_defaults() {
  static const json d = json::parse(R"({
    "model": { "weights": "data/jackal_mlp.json" },
    "scenario": { "name": "custom", "start": [0.0, 0.0, 0.0], "goal": [0.0, 1.0, 0.0],
                  "tolerance": 0.05, "max_time": 20.0 },
    "plant": { "dt": 0.01, "slip_v": 0.95, "slip_omega": 0.9, "noise_std": [0.01, 0.01, 0.02],
               "u_limit": [2.0, 4.0], "seed": 0 },
    "control": { "period": 0.1 },
    "mpc": {
      "horizon": 20, "dt": 0.1, "integrator": "euler",
      "Q": [10.0, 10.0, 1.0], "R": [0.1, 0.1],
      "terminal_cost": { "type": "dare", "scale": 50.0, "max_ratio": 100.0 },
      "terminal_constraint": { "type": "none", "radius": 0.05, "tol": 0.0001 },
      "u_min": [-1.0, -1.5], "u_max": [1.0, 1.5],
      "x_min": [null, null, null], "x_max": [null, null, null],
      "initial_guess": [0.3, 0.3],
      "solver": { "method": "box_ddp",
                  "slsqp": { "xtol_rel": 1e-6, "ftol_rel": 1e-8, "maxeval": 15, "maxtime": 0.0, "objective_scale": 1.0,
                             "blocking": { "free": 8, "length": 3 } },
                  "box_ddp": { "hessian": "exact", "max_iter": 100, "grad_tol": 1e-6, "ftol_rel": 1e-9, "accept": 0.1,
                               "line_search_steps": 10, "reg_min": 1e-3, "reg_max": 1e8 } }
    },
    "ensemble": { "M": 10, "dropout_p": null, "kappa": 1.0, "lambda": 0.7, "xi": null, "seed": 0, "threads": 0,
                  "warm_start": "own" },
    "controllers": ["neural_mpc", "dropout_mpc"],
    "uncertainty": { "model": null },
    "output": { "dir": "results/run", "horizons": [] }
  })");
  return d;
}

namespace {
// Keys that moved under their solver's name (issue 23): old dotted key -> new one.
const std::vector<std::pair<std::string, std::string>> kMovedKeys = {
    {"mpc.blocking", "mpc.solver.slsqp.blocking"},
    {"mpc.solver.xtol_rel", "mpc.solver.slsqp.xtol_rel"},
    {"mpc.solver.ftol_rel", "mpc.solver.slsqp.ftol_rel"},
    {"mpc.solver.maxeval", "mpc.solver.slsqp.maxeval"},
    {"mpc.solver.maxtime", "mpc.solver.slsqp.maxtime"},
    {"mpc.solver.objective_scale", "mpc.solver.slsqp.objective_scale"},
};

[[noreturn]] void moved(const std::string& origin, const std::string& key, const std::string& old_key,
                        const std::string& new_key) {
  throw InputError(origin + ": " + key + ": moved to " + new_key + key.substr(old_key.size()) +
                   " (each solver's options sit under its name)");
}

// A config file or override that names a moved key gets the key that replaced it.
void reject_moved_keys(const json& doc, const std::string& origin) {
  for (const auto& [old_key, new_key] : kMovedKeys) {
    const json* j = &doc;
    std::stringstream ss(old_key);
    std::string part;
    bool found = true;
    while (found && std::getline(ss, part, '.')) {
      found = j->is_object() && j->contains(part);
      if (found) j = &(*j)[part];
    }
    if (found) moved(origin, old_key, old_key, new_key);
  }
}

void reject_moved_override(const std::string& assignment) {
  const std::string key = assignment.substr(0, assignment.find('='));
  for (const auto& [old_key, new_key] : kMovedKeys)
    if (key == old_key || key.rfind(old_key + ".", 0) == 0) moved("--set", key, old_key, new_key);
}
}  // namespace

ExperimentConfig experiment_config_from_json(const json& doc, const std::string& origin) {
  const ConfigReader r(doc, origin);
  ExperimentConfig c;
  c.resolved = doc;
  c.weights = r.string("model.weights");
  if (c.weights.empty()) r.fail("model.weights", "expected a path to a weights file");
  c.scenario = r.string("scenario.name");
  c.start = r.vector("scenario.start", 3);
  c.goal = r.vector("scenario.goal", 3);
  c.tolerance = r.positive("scenario.tolerance");
  c.max_time = r.positive("scenario.max_time");

  c.plant.dt = r.positive("plant.dt");
  c.plant.slip_v = r.positive("plant.slip_v");
  c.plant.slip_omega = r.positive("plant.slip_omega");
  c.plant.noise_std = r.vector("plant.noise_std", 3, 0.0);
  c.plant.u_limit = r.vector("plant.u_limit", 2, 0.0, true);
  c.plant.seed = static_cast<std::uint64_t>(r.integer("plant.seed", 0, INT64_MAX));

  c.period = r.positive("control.period");
  const double ratio = c.period / c.plant.dt;
  c.plant_steps_per_period = static_cast<int>(std::llround(ratio));
  if (c.plant_steps_per_period < 1 || std::abs(ratio - c.plant_steps_per_period) > 1e-9 * ratio)
    r.fail("control.period", "expected an integer multiple of plant.dt (" + std::to_string(c.plant.dt) + ")");

  MpcSettings& m = c.mpc;
  m.N = static_cast<int>(r.integer("mpc.horizon", 1, 1000));
  m.dt = r.positive("mpc.dt");
  m.integrator = r.choice("mpc.integrator", {"euler", "rk4"}) == "rk4" ? Integrator::RK4 : Integrator::Euler;
  m.Q = r.vector("mpc.Q", 3, 0.0, true);
  m.R = r.vector("mpc.R", 2, 0.0, true);
  const std::string tct = r.choice("mpc.terminal_cost.type", {"dare", "scaled_Q"});
  c.terminal_cost.type = tct == "dare" ? TerminalCostSettings::Type::Dare : TerminalCostSettings::Type::ScaledQ;
  c.terminal_cost.scale = r.positive("mpc.terminal_cost.scale");
  c.terminal_cost.max_ratio = r.positive("mpc.terminal_cost.max_ratio");
  const std::string tc = r.choice("mpc.terminal_constraint.type", {"none", "equality", "ball"});
  m.terminal = tc == "none" ? TerminalConstraint::None
               : tc == "equality" ? TerminalConstraint::Equality
                                  : TerminalConstraint::Ball;
  m.ball_radius = r.positive("mpc.terminal_constraint.radius");
  m.terminal_tol = r.positive("mpc.terminal_constraint.tol");
  m.u_min = r.vector("mpc.u_min", 2);
  m.u_max = r.vector("mpc.u_max", 2);
  for (int i = 0; i < 2; ++i)
    if (!(m.u_min[i] < m.u_max[i]))
      r.fail("mpc.u_min", "expected u_min < u_max per component, got u_min[" + std::to_string(i) + "] = " +
                              std::to_string(m.u_min[i]) + " >= u_max[" + std::to_string(i) + "] = " +
                              std::to_string(m.u_max[i]));
  m.x_min = r.bound_vector("mpc.x_min", 3, -INFINITY);
  m.x_max = r.bound_vector("mpc.x_max", 3, INFINITY);
  for (int i = 0; i < 3; ++i)
    if (!(m.x_min[i] < m.x_max[i])) r.fail("mpc.x_min", "expected x_min < x_max per component");
  for (int i = 0; i < 3; ++i)
    if (c.start[i] < m.x_min[i] || c.start[i] > m.x_max[i])
      r.fail("scenario.start", "outside the state box mpc.x_min/x_max");
  const Eigen::VectorXd guess = r.vector("mpc.initial_guess", 2);
  // SLSQP's own options: stopping criteria, objective scale and move blocking.
  m.xtol_rel = r.nonnegative("mpc.solver.slsqp.xtol_rel");
  m.ftol_rel = r.nonnegative("mpc.solver.slsqp.ftol_rel");
  m.maxeval = static_cast<int>(r.integer("mpc.solver.slsqp.maxeval", 0, 100000000));
  m.maxtime = r.nonnegative("mpc.solver.slsqp.maxtime");
  m.objective_scale = r.positive("mpc.solver.slsqp.objective_scale");
  if (m.xtol_rel == 0 && m.ftol_rel == 0 && m.maxeval == 0 && m.maxtime == 0)
    r.fail("mpc.solver.slsqp", "expected at least one stopping criterion (xtol_rel, ftol_rel, maxeval or maxtime)");
  m.block_free = static_cast<int>(r.integer("mpc.solver.slsqp.blocking.free", 0, 1000000));
  m.block_length = static_cast<int>(r.integer("mpc.solver.slsqp.blocking.length", 1, 1000000));
  m.method = r.choice("mpc.solver.method", {"slsqp", "box_ddp"}) == "box_ddp" ? SolverMethod::BoxDdp : SolverMethod::Slsqp;
  // box_ddp solves DESIGN.md's unblocked NLP: the blocking above is SLSQP's alone.
  if (m.method == SolverMethod::BoxDdp) m.block_length = 1;
  m.ddp.hessian = r.choice("mpc.solver.box_ddp.hessian", {"exact", "gauss_newton"}) == "exact"
                      ? BoxDdpSettings::Hessian::Exact
                      : BoxDdpSettings::Hessian::GaussNewton;
  m.ddp.max_iter = static_cast<int>(r.integer("mpc.solver.box_ddp.max_iter", 1, 100000000));
  m.ddp.grad_tol = r.nonnegative("mpc.solver.box_ddp.grad_tol");
  m.ddp.ftol_rel = r.nonnegative("mpc.solver.box_ddp.ftol_rel");
  m.ddp.accept = r.number_in("mpc.solver.box_ddp.accept", 0.0, 1.0, true, true);
  m.ddp.line_search_steps = static_cast<int>(r.integer("mpc.solver.box_ddp.line_search_steps", 1, 60));
  m.ddp.reg_min = r.positive("mpc.solver.box_ddp.reg_min");
  m.ddp.reg_max = r.positive("mpc.solver.box_ddp.reg_max");
  if (!(m.ddp.reg_min < m.ddp.reg_max)) r.fail("mpc.solver.box_ddp.reg_min", "expected reg_min < reg_max");
  // What the chosen solver cannot solve is stated by the solver, in one place.
  if (m.method == SolverMethod::BoxDdp)
    if (const std::string why = box_ddp_unsupported(m); !why.empty()) r.fail("mpc.solver.method", why);

  EnsembleSettings& e = c.ensemble;
  e.M = static_cast<int>(r.integer("ensemble.M", 0, 10000));
  // null: the weights file's dropout.p, filled in by apply_model_defaults once it is loaded.
  e.dropout_p = doc["ensemble"]["dropout_p"].is_null() ? NAN : r.number_in("ensemble.dropout_p", 0.0, 1.0, false, true);
  e.kappa = r.positive("ensemble.kappa");
  e.lambda = r.nonnegative("ensemble.lambda");
  // xi defaults to 1 - lambda, so that lambda = 1 is plain neural MPC.
  if (doc["ensemble"]["xi"].is_null()) {
    if (e.lambda > 1.0) r.fail("ensemble.lambda", "expected lambda <= 1 when xi is not set (xi = 1 - lambda)");
    e.xi = 1.0 - e.lambda;
    c.resolved["ensemble"]["xi"] = e.xi;
  } else {
    e.xi = r.nonnegative("ensemble.xi");
  }
  e.seed = static_cast<std::uint64_t>(r.integer("ensemble.seed", 0, INT64_MAX));
  e.threads = static_cast<int>(r.integer("ensemble.threads", 0, 1024));
  const std::string warm = r.choice("ensemble.warm_start", {"own", "full_network", "feedback"});
  e.warm_start = warm == "own" ? WarmStart::Own : warm == "full_network" ? WarmStart::FullNetwork : WarmStart::Feedback;
  if (e.warm_start == WarmStart::Feedback && m.method != SolverMethod::BoxDdp)
    r.fail("ensemble.warm_start", "feedback needs mpc.solver.method = box_ddp (it uses box_ddp's feedback gains)");
  e.initial_guess = guess;
  e.period = c.period;

  const json& ctrls = doc["controllers"];
  if (!ctrls.is_array() || ctrls.empty()) r.fail("controllers", "expected a non-empty array of controller names");
  for (const auto& n : ctrls) {
    if (!n.is_string() ||
        std::find(kControllerNames.begin(), kControllerNames.end(), n.get<std::string>()) == kControllerNames.end())
      r.fail("controllers", "expected names from neural_mpc, dropout_mpc, oracle_mpc, got " + n.dump());
    if (std::find(c.controllers.begin(), c.controllers.end(), n.get<std::string>()) != c.controllers.end())
      r.fail("controllers", "duplicate " + n.dump());
    c.controllers.push_back(n.get<std::string>());
  }
  // null: the best model the weights file supports, resolved when the run loads it.
  if (!doc["uncertainty"]["model"].is_null())
    c.uncertainty_model = r.choice("uncertainty.model", {"epistemic", "predictive", "calibrated"});

  c.out_dir = r.string("output.dir");
  if (c.out_dir.empty()) r.fail("output.dir", "expected a directory path");
  c.horizon_steps = r.integer_list("output.horizons", 0);
  return c;
}

void apply_model_defaults(ExperimentConfig& cfg, const Mlp& mlp) {
  if (std::isnan(cfg.ensemble.dropout_p)) {
    cfg.ensemble.dropout_p = mlp.dropout_p;
    cfg.resolved["ensemble"]["dropout_p"] = mlp.dropout_p;
  }
}

ExperimentConfig load_experiment_config(const std::string& path, const std::vector<std::string>& overrides) {
  json doc = run_defaults();
  if (!path.empty()) {
    const json user = read_json_file(path);
    reject_moved_keys(user, path);
    doc = merge_strict(run_defaults(), user, path);
  }
  for (const auto& o : overrides) {
    reject_moved_override(o);
    apply_override(doc, run_defaults(), o);
  }
  std::string origin = path.empty() ? "(defaults)" : path;
  if (!overrides.empty()) origin += " with --set";
  return experiment_config_from_json(doc, origin);
}

}  // namespace dmpc
