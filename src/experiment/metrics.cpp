#include "dropout_mpc/experiment/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "dropout_mpc/util/angles.hpp"
#include "dropout_mpc/util/stats.hpp"

namespace dmpc {

using nlohmann::json;

const std::vector<MetricField>& metric_fields() {
  static const std::vector<MetricField> f = {
      {"reached", "reached_goal", "reached goal", 0, true},
      {"time_to_goal", "time_to_goal", "time to goal [s]", 2, true},
      {"collided", "collided", "collided", 0, true},
      {"contact_time", "contact_time", "first contact [s]", 2, true},
      {"min_clearance", "min_clearance", "min clearance [m]", 3, true},
      {"final_position_error", "final_error.position", "final position error [m]", 4, true},
      {"final_heading_error", "final_error.heading", "final heading error [rad]", 4, true},
      {"final_error_norm", "final_error.norm", "", 0, true},
      {"path_length", "path_length", "path length [m]", 3, true},
      {"control_effort", "control_effort", "control effort", 3, true},
      {"input_tv_v", "smoothness.input_tv.v", "input TV of v [m/s]", 2, true},
      {"input_tv_omega", "smoothness.input_tv.omega", "input TV of omega [rad/s]", 2, true},
      {"sign_flips_per_s_v", "smoothness.sign_flips_per_s.v", "v sign flips [1/s]", 2, true},
      {"sign_flips_per_s_omega", "smoothness.sign_flips_per_s.omega", "omega sign flips [1/s]", 2, true},
      {"settling_time", "smoothness.settling_time", "settling time (2 tol) [s]", 2, true},
      {"outside_model_range", "model_range.share_outside", "share outside model range", 3, true},
      {"step_median_ms", "step_time_ms.median", "step time median [ms]", 2, true},
      {"step_p95_ms", "step_time_ms.p95", "step time p95 [ms]", 2, true},
      {"real_time_factor", "real_time_factor", "real-time factor", 1, false},
      {"converged_share", "converged_share", "converged solves (share)", 3, true},
      {"solver_failures", "solver_failures", "", 0, true},
      {"max_obstacle_violation", "max_obstacle_violation", "", 0, true},
  };
  return f;
}

const MetricField& metric_field(const std::string& column) {
  for (const auto& f : metric_fields())
    if (f.column == column) return f;
  throw std::logic_error("no metric named " + column);
}

double metric_value(const json& controller_summary, const MetricField& f) {
  const json* v = json_at(controller_summary, f.path);
  if (!v) return NAN;
  if (v->is_boolean()) return v->get<bool>() ? 1.0 : 0.0;
  if (v->is_number()) return v->get<double>();
  return NAN;
}

}  // namespace dmpc

namespace dmpc {

json vec_json(const Eigen::VectorXd& v) {
  json j = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) j.push_back(finite_or_null(v[i]));
  return j;
}

namespace {

json step_time_json(const std::vector<double>& step_ms) {
  return {{"median", finite_or_null(percentile(step_ms, 0.5))},
          {"p95", finite_or_null(percentile(step_ms, 0.95))},
          {"max", finite_or_null(step_ms.empty() ? NAN : *std::max_element(step_ms.begin(), step_ms.end()))},
          {"per_step", step_ms}};
}

json model_range_json(const ControllerMetrics& c) {
  if (!c.has_range) return nullptr;
  const double n = static_cast<double>(c.input_steps);
  return {{"v", {c.range_lo[0], c.range_hi[0]}},
          {"omega", {c.range_lo[1], c.range_hi[1]}},
          {"share_outside", finite_or_null(static_cast<double>(c.outside_any) / n)},
          {"share_outside_v", finite_or_null(c.outside[0] / n)},
          {"share_outside_omega", finite_or_null(c.outside[1] / n)},
          {"definition",
           "the share of steps whose applied input lies outside the commands the network was trained "
           "on (the weights file's training.ranges), in either input and per input"}};
}

json solves_json(const ControllerMetrics& c) {
  const long long ok = c.by_status.at("ok");
  return {{"total", c.solves},
          {"by_status", c.by_status},
          {"converged", ok},
          {"converged_share", finite_or_null(c.solves ? static_cast<double>(ok) / static_cast<double>(c.solves) : NAN)},
          {"solver", c.solver_method},
          {"budgeted", c.solver_budget > 0},
          {"budget_evaluations", c.solver_budget > 0 ? json(c.solver_budget) : json(nullptr)},
          {"definition",
           "converged: status ok, the solver's own stopping test met (box_ddp: a first-order test, the "
           "KKT residual with rate limits; SLSQP: NLopt's tolerances); a budgeted solver (SLSQP at "
           "mpc.solver.slsqp.maxeval) is not run to convergence by design"},
          {"failures", c.by_status.at("failed") + c.by_status.at("nonfinite")},
          {"excluded_member_votes", c.excluded_member_votes},
          {"steps_without_voters", c.steps_without_voters},
          {"max_obstacle_violation", c.max_obstacle_violation}};
}

json cautious_margins_json(const ControllerMetrics& c) {
  return {{"definition",
           "margin_k = ensemble.cautious_k x the members' largest position std at knot k of their rollouts "
           "under the warm start; mean of knot 1's, largest of any knot"},
          {"mean_knot1", c.margin_sum / static_cast<double>(c.margin_steps)},
          {"max", c.margin_max},
          {"solves_backed_off", c.backed_off},
          {"backoff", "a solve infeasible with the full margins is solved again with them halved, then with none"}};
}

json split_votes_json(const ControllerMetrics& c) {
  return {{"definition",
           "a step's vote is split when the members with weight > 0 propose first speeds v of both "
           "signs; ens_slower_than_every_voter: |v_ens| below every such member's |v| (an input none "
           "proposed); applied_sign_as_nn: the applied v has the sign of u_nn's"},
          {"steps_with_voters", c.vote_steps},
          {"split_steps", c.split_steps},
          {"share",
           finite_or_null(c.vote_steps ? static_cast<double>(c.split_steps) / static_cast<double>(c.vote_steps) : NAN)},
          {"ens_slower_than_every_voter", c.split_ens_slower},
          {"applied_sign_as_nn", c.split_as_nn}};
}

json uncertainty_json(const ControllerMetrics& c) {
  const UncertaintyReport& u = c.uncertainty;
  const bool any = c.std_n > 0;
  return {{"members", c.members},
          {"model", uncertainty_model_name(u.model)},
          {"residual",
           {{"a", vec_json(u.residual.a)}, {"b_v2", vec_json(u.residual.b)}, {"c_omega2", vec_json(u.residual.c)}}},
          {"scale", vec_json(u.scale)},
          {"mean_std", any ? vec_json(c.std_sum / static_cast<double>(c.std_n)) : vec_json(Vec3::Constant(NAN))},
          {"max_std", any ? vec_json(c.std_max) : vec_json(Vec3::Constant(NAN))}};
}

}  // namespace

json metrics_json(const ControllerMetrics& c) {
  const LoopResult& loop = c.loop;
  const Vec3 e = pose_difference(loop.final_state, c.goal);
  json m;
  m["controller"] = c.controller;
  m["reached_goal"] = loop.reached;
  m["time_to_goal"] = finite_or_null(loop.time_to_goal);
  m["steps"] = loop.steps;
  m["final_state"] = vec_json(loop.final_state);
  m["final_error"] = {{"position", e.head<2>().norm()}, {"heading", std::abs(e[2])}, {"norm", e.norm()}};
  m["collided"] = loop.collided;
  m["contact_time"] = finite_or_null(loop.contact_time);
  m["min_clearance"] = finite_or_null(loop.min_clearance);
  m["path_length"] = c.path_length;
  m["control_effort"] = c.control_effort;
  m["control_effort_definition"] = "sum over steps of (v^2 + omega^2) * period";
  const double seconds = static_cast<double>(loop.step_ms.size()) * c.period;
  m["smoothness"] = {
      {"input_tv", {{"v", c.input_tv[0]}, {"omega", c.input_tv[1]}}},
      {"sign_flips", {{"v", c.sign_flips[0]}, {"omega", c.sign_flips[1]}}},
      {"sign_flips_per_s",
       {{"v", finite_or_null(c.sign_flips[0] / seconds)}, {"omega", finite_or_null(c.sign_flips[1] / seconds)}}},
      {"settling_time", finite_or_null(c.settling_time)},
      {"definition",
       "input_tv: sum over steps k >= 1 of |u_k - u_{k-1}| of the applied input; sign_flips: steps "
       "with u_k u_{k-1} < 0, per second of the run; settling_time: the first time after which every "
       "state is within 2 x scenario.tolerance of the goal (null: the last state is not)"}};
  m["model_range"] = model_range_json(c);
  m["step_time_ms"] = step_time_json(loop.step_ms);
  m["real_time_factor"] = finite_or_null(c.period * 1000.0 / percentile(loop.step_ms, 0.5));
  m["threads"] = c.threads;
  m["input_bounds"] = c.input_bounds;
  m["solves"] = solves_json(c);
  if (c.margin_steps > 0) m["cautious_margins"] = cautious_margins_json(c);
  if (c.split_votes) m["split_votes"] = split_votes_json(c);
  m["terminal_constraint"] = {{"type", c.terminal_constraint_type},
                              {"steps_met_nn", c.terminal_met_nn},
                              {"solves_met", c.terminal_met_all},
                              {"solves", c.solves},
                              {"steps", static_cast<long long>(loop.step_ms.size())}};
  m["terminal_cost"] = c.terminal_cost;
  m["uncertainty"] = uncertainty_json(c);
  const std::string model = uncertainty_model_name(c.uncertainty.model);
  m["calibration"] = c.calibration_by_model.at(model);
  m["calibration"]["model"] = model;
  m["calibration"]["scale_in_sample"] = c.scale_in_sample;
  m["calibration"]["definition"] =
      "per component (x, y, theta): error = realized next state - predicted mean (heading wrapped), "
      "z = error / reported std; steps with std 0 are not counted (zero_std_steps counts them); the NLL takes a std "
      "below 1e-4 as 1e-4 (nll_floored_steps counts them)";
  m["calibration_by_model"] = c.calibration_by_model;
  return m;
}

json summary_entry(const json& m) {
  json s;
  for (const char* k : {"reached_goal", "time_to_goal", "collided", "contact_time", "min_clearance", "steps",
                        "final_error", "path_length", "control_effort", "real_time_factor", "threads"})
    s[k] = m[k];
  for (const char* k : {"input_tv", "sign_flips_per_s", "settling_time"}) s["smoothness"][k] = m["smoothness"][k];
  s["model_range"] =
      m["model_range"].is_null() ? json(nullptr) : json{{"share_outside", m["model_range"]["share_outside"]}};
  s["step_time_ms"] = {{"median", m["step_time_ms"]["median"]}, {"p95", m["step_time_ms"]["p95"]}};
  s["solver_failures"] = m["solves"]["failures"];
  s["converged_share"] = m["solves"]["converged_share"];
  s["infeasible_solves"] = m["solves"]["by_status"]["infeasible"];
  s["solver"] = {{"method", m["solves"]["solver"]}, {"budget_evaluations", m["solves"]["budget_evaluations"]}};
  s["max_obstacle_violation"] = m["solves"]["max_obstacle_violation"];
  s["terminal_constraint"] = m["terminal_constraint"];
  s["mean_uncertainty_std"] = m["uncertainty"]["mean_std"];
  s["calibration"] = {{"model", m["calibration"]["model"]},
                      {"coverage_1sigma", m["calibration"]["coverage_1sigma"]},
                      {"coverage_2sigma", m["calibration"]["coverage_2sigma"]},
                      {"mean_nll", m["calibration"]["mean_nll"]}};
  return s;
}

}  // namespace dmpc
