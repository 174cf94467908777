#include "dropout_mpc/experiment/config.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "dropout_mpc/experiment/config_keys.hpp"
#include "dropout_mpc/model/mlp_io.hpp"
#include "dropout_mpc/mpc/box_ddp.hpp"
#include "dropout_mpc/plant/plant_keys.hpp"

#include "dropout_mpc/util/config_json.hpp"
#include "dropout_mpc/util/csv.hpp"
#include "dropout_mpc/util/error.hpp"
#include "dropout_mpc/util/fileio.hpp"
#include "dropout_mpc/util/text.hpp"

namespace dmpc {

using nlohmann::json;

const json& run_defaults() {
  static const json d = defaults_of(config_keys());  // every key, once, as declared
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
  for (const auto& [old_key, new_key] : kMovedKeys)
    if (json_at(doc, old_key)) moved(origin, old_key, old_key, new_key);
}

void reject_moved_override(const std::string& assignment, const std::string& flag) {
  const std::string key = assignment.substr(0, assignment.find('='));
  for (const auto& [old_key, new_key] : kMovedKeys)
    if (key == old_key || key.rfind(old_key + ".", 0) == 0) moved(flag, key, old_key, new_key);
}
}  // namespace

namespace {

/// The checks that relate two keys, and what follows from them.
void check_scenario(const ConfigReader& r, ExperimentConfig& c) {
  // Start and goal must be clear: a run cannot start in contact, and a goal in contact is unreachable.
  for (const char* which : {"scenario.start", "scenario.goal"}) {
    const Vec3& p = std::string(which) == "scenario.start" ? c.start : c.goal;
    for (std::size_t j = 0; j < c.obstacles.size(); ++j) {
      const double cl = clearance(p.head<2>(), c.plant_radius, {c.obstacles[j]});
      if (cl < 0.0)
        r.fail(which, "the robot (plant.radius " + std::to_string(c.plant_radius) + " m) overlaps scenario.obstacles[" +
                          std::to_string(j) + "] there (clearance " + std::to_string(cl) + " m)");
    }
  }
  const double ratio = c.period / c.plant.dt;
  c.plant_steps_per_period = static_cast<int>(std::llround(ratio));
  if (c.plant_steps_per_period < 1 || std::abs(ratio - c.plant_steps_per_period) > 1e-9 * ratio)
    r.fail("control.period", "expected an integer multiple of plant.dt (" + std::to_string(c.plant.dt) + ")");
  const double delay = c.control_delay / c.period;
  c.delay_periods = static_cast<int>(std::llround(delay));
  if (std::abs(delay - c.delay_periods) > 1e-9 * std::max(1.0, delay))
    r.fail("control.delay", "expected a whole number of control periods (" + format_double(c.period) +
                                " s each), got " + format_double(c.control_delay) + " s");
  check_plant_model(r, c.plant);
}

void check_mpc(const ConfigReader& r, ExperimentConfig& c) {
  MpcSettings& m = c.mpc;
  for (int i = 0; i < 2; ++i)
    if (!(m.u_min[i] < m.u_max[i]))
      r.fail("mpc.u_min", "expected u_min < u_max per component, got u_min[" + std::to_string(i) +
                              "] = " + std::to_string(m.u_min[i]) + " >= u_max[" + std::to_string(i) +
                              "] = " + std::to_string(m.u_max[i]));
  for (int i = 0; i < 3; ++i)
    if (!(m.x_min[i] < m.x_max[i])) r.fail("mpc.x_min", "expected x_min < x_max per component");
  for (int i = 0; i < 2; ++i)
    if (!(m.du_max[i] > 0.0)) r.fail("mpc.du_max", "expected rate limits > 0 (null: none)");
  for (int i = 0; i < 3; ++i)
    if (c.start[i] < m.x_min[i] || c.start[i] > m.x_max[i])
      r.fail("scenario.start", "outside the state box mpc.x_min/x_max");
  m.obstacles = c.obstacles;
  m.robot_radius = c.plant_radius;
  const SlsqpOptions& sq = m.solver.slsqp;
  if (sq.xtol_rel == 0 && sq.ftol_rel == 0 && sq.maxeval == 0 && sq.maxtime == 0)
    r.fail("mpc.solver.slsqp", "expected at least one stopping criterion (xtol_rel, ftol_rel, maxeval or maxtime)");
  const BoxDdpOptions& bd = m.solver.box_ddp;
  if (!(bd.reg_min < bd.reg_max)) r.fail("mpc.solver.box_ddp.reg_min", "expected reg_min < reg_max");
  // What the chosen solver cannot solve is stated by the solver, in one place.
  if (const std::string why = solver_unsupported(m, m.solver); !why.empty()) r.fail("mpc.solver.method", why);
}

/// The ensemble keys whose null default depends on another key or on the weights file.
void read_ensemble(const json& doc, const KeyedReader& k, ExperimentConfig& c) {
  const ConfigReader& r = k.reader();
  EnsembleSettings& e = c.ensemble;
  // null: the weights file's dropout.p, filled in by apply_model_defaults once it is loaded.
  e.dropout_p = doc["ensemble"]["dropout_p"].is_null() ? NAN : k.number("ensemble.dropout_p");
  // xi defaults to 1 - lambda, so that lambda = 1 is plain neural MPC.
  if (doc["ensemble"]["xi"].is_null()) {
    if (e.lambda > 1.0) r.fail("ensemble.lambda", "expected lambda <= 1 when xi is not set (xi = 1 - lambda)");
    e.xi = 1.0 - e.lambda;
    c.resolved["ensemble"]["xi"] = e.xi;
  } else {
    e.xi = k.number("ensemble.xi");
  }
  // null: the feedback warm start where the solver gives gains (measured faster, and as good or
  // better: docs/solvers.md), else each solve's own previous solution; the run records which.
  const bool gains = solver_capabilities(c.mpc.solver.method).feedback_gains;
  const std::string warm =
      doc["ensemble"]["warm_start"].is_null() ? (gains ? "feedback" : "own") : k.choice("ensemble.warm_start");
  c.resolved["ensemble"]["warm_start"] = warm;
  e.warm_start = enum_value(warm_start_names(), warm);
  if (e.warm_start == WarmStart::Feedback && !gains)
    r.fail("ensemble.warm_start",
           "feedback needs mpc.solver.method = box_ddp (the one solver that gives feedback gains)");
  e.period = c.period;
}

}  // namespace

json with_added_keys(json doc) {
  for (const ConfigKey& k : config_keys()) {
    if (!k.added_later || json_at(doc, k.key)) continue;
    json* at = &doc;
    std::size_t start = 0;
    for (std::size_t dot = k.key.find('.'); dot != std::string::npos; dot = k.key.find('.', start = dot + 1)) {
      const std::string part = k.key.substr(start, dot - start);
      if (!at->contains(part) || !(*at)[part].is_object()) return doc;  // not a config a run wrote: the reader says so
      at = &(*at)[part];
    }
    (*at)[k.key.substr(start)] = json::parse(k.def);
  }
  return doc;
}

ExperimentConfig experiment_config_from_json(const json& doc, const std::string& origin) {
  const ConfigReader r(doc, origin);
  const KeyedReader k(r, config_keys());  // types and ranges as declared in config_keys.cpp
  ExperimentConfig c;
  c.resolved = doc;
  // Every bound key into the member its declaration names.
  for (const BoundKey<ExperimentConfig>& b : bound_config_keys())
    if (b.read) b.read(k, c);
  check_scenario(r, c);
  check_mpc(r, c);
  read_ensemble(doc, k, c);
  // null: the best model the weights file supports, resolved when the run loads it.
  if (!doc["uncertainty"]["model"].is_null()) c.uncertainty_model = k.choice("uncertainty.model");
  return c;
}

const EnumNames<ExperimentConfig::InputBounds>& input_bounds_names() {
  using B = ExperimentConfig::InputBounds;
  static const EnumNames<B> n = {{"config", B::Config}, {"model_range", B::ModelRange}};
  return n;
}

std::vector<std::string> apply_model_defaults(ExperimentConfig& cfg, const Mlp& mlp) {
  std::vector<std::string> notes;
  if (std::isnan(cfg.ensemble.dropout_p)) {
    cfg.ensemble.dropout_p = mlp.dropout_p;
    cfg.resolved["ensemble"]["dropout_p"] = mlp.dropout_p;
  } else if (cfg.ensemble.dropout_p != mlp.dropout_p) {
    notes.push_back("ensemble.dropout_p = " + format_double(cfg.ensemble.dropout_p) + " replaces " + cfg.weights +
                    "'s dropout.p = " + format_double(mlp.dropout_p) + " (null: the file's)");
  }
  const std::string robot = trained_robot(mlp);
  if (!robot.empty() && robot != cfg.robot)
    notes.push_back("plant.robot = \"" + cfg.robot + "\", but " + cfg.weights + " was trained on data of \"" + robot +
                    "\"");
  if (cfg.input_bounds == ExperimentConfig::InputBounds::ModelRange) {
    const std::optional<CommandRange> r = trained_command_range(mlp, cfg.weights);
    if (!r)
      throw InputError(cfg.weights +
                       ": mpc.input_bounds = \"model_range\" needs training.ranges (retrain with "
                       "`dropout_mpc train`, which records it, or use \"config\")");
    const Vec2 lo = cfg.mpc.u_min.cwiseMax(r->lo), hi = cfg.mpc.u_max.cwiseMin(r->hi);
    if (!(lo.array() < hi.array()).all())
      throw InputError(cfg.weights +
                       ": mpc.input_bounds = \"model_range\": training.ranges does not overlap "
                       "mpc.u_min/u_max");
    // The robot's own limits (mpc.u_min/u_max) against what the training data covers: a bound cut
    // below half of the robot's leaves the controller a fraction of the robot.
    const char* name[2] = {"v", "omega"};
    std::vector<std::string> thin, held;  // bounds with few training rows near them; with data beyond them
    for (int i = 0; i < 2; ++i) {
      const bool lo_cut = cfg.mpc.u_min[i] < 0.0 && lo[i] > 0.5 * cfg.mpc.u_min[i];
      const bool hi_cut = cfg.mpc.u_max[i] > 0.0 && hi[i] < 0.5 * cfg.mpc.u_max[i];
      if (lo_cut || hi_cut)
        notes.push_back("mpc.input_bounds = \"model_range\" bounds " + std::string(name[i]) + " to [" +
                        format_double(lo[i]) + ", " + format_double(hi[i]) + "], below half of the robot's limits [" +
                        format_double(cfg.mpc.u_min[i]) + ", " + format_double(cfg.mpc.u_max[i]) +
                        "] (mpc.u_min/u_max): " + cfg.weights +
                        "'s training data covers no more; log the robot over its full range, or use \"config\"");
      if (!r->known_support) continue;
      // Each bound the model's range set: the training rows behind it, and commands the data holds
      // beyond it that the network was not trained on (the test split's).
      for (int side = 0; side < 2; ++side) {
        if (!(side == 0 ? r->lo[i] > cfg.mpc.u_min[i] : r->hi[i] < cfg.mpc.u_max[i])) continue;
        const std::string at =
            std::string(name[i]) + (side == 0 ? " >= " : " <= ") + format_double(side == 0 ? lo[i] : hi[i]);
        const double rows = side == 0 ? r->near_lo[i] : r->near_hi[i], beyond = side == 0 ? r->all_lo[i] : r->all_hi[i];
        if (rows < kMinRowsNearBound) thin.push_back(at + " (" + format_double(rows) + " rows)");
        if (side == 0 ? beyond < r->lo[i] : beyond > r->hi[i])
          held.push_back(at + " (the data reaches " + format_double(beyond) + ")");
      }
    }
    if (!thin.empty())
      notes.push_back("mpc.input_bounds = \"model_range\": fewer than " + std::to_string(kMinRowsNearBound) + " of " +
                      cfg.weights + "'s training rows lie within " + format_double(100.0 * kNearBound) +
                      " % of the range's width of " + join(thin, ", ") +
                      ": the network has barely seen commands there");
    if (!held.empty())
      notes.push_back(
          "mpc.input_bounds = \"model_range\" bounds " + join(held, ", ") + " in rows " + cfg.weights +
          " was not trained on (its test split): train on them too to let the controller use them, or use \"config\"");
    cfg.mpc.u_min = lo;
    cfg.mpc.u_max = hi;
    cfg.resolved["mpc"]["u_min"] = {lo[0], lo[1]};
    cfg.resolved["mpc"]["u_max"] = {hi[0], hi[1]};
  }
  return notes;
}

namespace {

/// The merged document with the overrides applied in order, validated.
ExperimentConfig with_overrides(json doc, const std::string& origin, const std::vector<std::string>& overrides,
                                const std::string& flag) {
  for (const auto& o : overrides) {
    reject_moved_override(o, flag);
    apply_override(doc, run_defaults(), o, flag);
  }
  return experiment_config_from_json(doc, overrides.empty() ? origin : origin + " with " + flag);
}

}  // namespace

ExperimentConfig load_experiment_config(const nlohmann::json& user, const std::string& origin,
                                        const std::vector<std::string>& overrides, const std::string& flag) {
  reject_moved_keys(user, origin);
  return with_overrides(merge_strict(run_defaults(), user, origin), origin, overrides, flag);
}

ExperimentConfig load_experiment_config(const std::string& path, const std::vector<std::string>& overrides,
                                        const std::string& flag) {
  if (path.empty()) return with_overrides(run_defaults(), "(defaults)", overrides, flag);
  return load_experiment_config(read_json_file(path), path, overrides, flag);
}

}  // namespace dmpc
