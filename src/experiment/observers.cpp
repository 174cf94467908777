#include "dropout_mpc/experiment/observers.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

#include "dropout_mpc/experiment/run_directory.hpp"
#include "dropout_mpc/util/angles.hpp"

namespace dmpc {

using nlohmann::json;

TrajectoryLog::TrajectoryLog(ControllerMetrics& m) : m(m), csv(run_dir::trajectory_columns()) {}

void TrajectoryLog::on_state(long long step, double t, const Vec3& x) {
  csv.row({static_cast<double>(step), t, x[0], x[1], x[2]});
  // The reached test's distance (closed_loop.cpp), against twice the tolerance.
  const bool inside = pose_difference(x, m.goal).norm() <= 2.0 * m.tolerance;
  if (!inside)
    m.settle_from = NAN;
  else if (std::isnan(m.settle_from))
    m.settle_from = t;
  m.settling_time = m.settle_from;  // the last state's verdict stands
}

void TrajectoryLog::on_step(const StepRecord& r) { m.path_length += (r.x_next.head<2>() - r.x.head<2>()).norm(); }

InputLog::InputLog(ControllerMetrics& m) : m(m), csv(run_dir::inputs_columns()) {}

void InputLog::on_step(const StepRecord& r) {
  const StepOutcome& o = *r.out;
  csv.row({static_cast<double>(r.step), r.t, o.u[0], o.u[1], o.u_nn[0], o.u_nn[1], o.u_ens[0], o.u_ens[1]});
  m.control_effort += o.u.squaredNorm() * m.period;
  if (!std::isnan(m.last_u[0])) {
    m.input_tv += (o.u - m.last_u).cwiseAbs();
    for (int i = 0; i < 2; ++i) m.sign_flips[i] += o.u[i] * m.last_u[i] < 0.0;
  }
  m.last_u = o.u;
  ++m.input_steps;
  if (m.has_range) {
    bool any = false;
    for (int i = 0; i < 2; ++i) {
      const bool out = o.u[i] < m.range_lo[i] || o.u[i] > m.range_hi[i];
      m.outside[i] += out;
      any = any || out;
    }
    m.outside_any += any;
  }
}

namespace {
std::vector<std::string> with(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}
}  // namespace

SolveLog::SolveLog(ControllerMetrics& m, std::string solve_name, run_dir::SolvedFrom layout)
    : m(m),
      solves(with(run_dir::solves_columns(), run_dir::solves_from_columns(layout))),
      members(run_dir::members_columns()),
      horizons(layout == run_dir::SolvedFrom::Velocity
                   ? with(run_dir::horizons_columns(), run_dir::horizons_velocity_columns())
                   : run_dir::horizons_columns()),
      nn_name_(std::move(solve_name)),
      from_(layout) {
  for (auto s : {SolveStatus::Ok, SolveStatus::MaxEval, SolveStatus::MaxTime, SolveStatus::Roundoff,
                 SolveStatus::Infeasible, SolveStatus::Failed, SolveStatus::NonFinite})
    m.by_status[status_name(s)] = 0;
}

void SolveLog::solve_row(long long s, double t, const std::string& member, const MemberOutcome& o) {
  solves.field(s).field(t).field(member).field(status_name(o.status)).field(static_cast<long long>(o.evaluations));
  solves.field(o.cost).field(o.terminal_violation).field(static_cast<long long>(o.terminal_met ? 1 : 0));
  solves.field(o.obstacle_violation).field(o.margin_scale);
  if (from_ != run_dir::SolvedFrom::Measured) {
    solves.field(from_pose_[0]).field(from_pose_[1]).field(from_pose_[2]);
    if (from_ == run_dir::SolvedFrom::Velocity) solves.field(from_velocity_[0]).field(from_velocity_[1]);
  }
  solves.end_row();
  m.backed_off += o.margin_scale < 1.0;
  m.max_obstacle_violation = std::max(m.max_obstacle_violation, o.obstacle_violation);
  ++m.by_status[status_name(o.status)];
  ++m.solves;
  m.terminal_met_all += o.terminal_met;
}

void SolveLog::horizon_rows(long long s, const std::string& member, const MemberOutcome& o) {
  for (std::size_t k = 0; k < o.horizon.size(); ++k) {
    horizons.field(s)
        .field(member)
        .field(static_cast<long long>(k))
        .field(o.horizon[k][0])
        .field(o.horizon[k][1])
        .field(o.horizon[k][2]);
    if (from_ == run_dir::SolvedFrom::Velocity)
      horizons.field(o.horizon_velocity[k][0]).field(o.horizon_velocity[k][1]);
    horizons.end_row();
  }
}

void SolveLog::on_step(const StepRecord& r) {
  const StepOutcome& out = *r.out;
  from_pose_ = out.solved_pose;
  from_velocity_ = out.velocity;
  solve_row(r.step, r.t, nn_name_, out.nn);
  m.terminal_met_nn += out.nn.terminal_met;
  if (r.keep_horizons) horizon_rows(r.step, nn_name_, out.nn);
  if (!out.margins.empty()) {
    m.margin_sum += out.margins[1];
    m.margin_max = std::max(m.margin_max, *std::max_element(out.margins.begin(), out.margins.end()));
    ++m.margin_steps;
  }
  for (std::size_t i = 0; i < out.members.size(); ++i) {
    const MemberOutcome& mo = out.members[i];
    members.field(r.step)
        .field(r.t)
        .field(static_cast<long long>(i))
        .field(mo.cost)
        .field(mo.weight)
        .field(mo.u0[0])
        .field(mo.u0[1])
        .field(status_name(mo.status))
        .end_row();
    solve_row(r.step, r.t, std::to_string(i), mo);
    if (r.keep_horizons) horizon_rows(r.step, std::to_string(i), mo);
  }
}

void VoteLog::on_step(const StepRecord& r) {
  const StepOutcome& out = *r.out;
  if (out.members.empty()) return;
  m.excluded_member_votes += static_cast<long long>(out.members.size()) - out.voters;
  m.steps_without_voters += out.voters == 0;
  // Split vote: the members that carry weight propose speeds of both signs.
  bool fwd = false, rev = false;
  double min_speed = INFINITY;
  for (const MemberOutcome& mo : out.members)
    if (mo.weight > 0.0) {
      fwd = fwd || mo.u0[0] > 0.0;
      rev = rev || mo.u0[0] < 0.0;
      min_speed = std::min(min_speed, std::abs(mo.u0[0]));
    }
  if (std::isfinite(min_speed)) ++m.vote_steps;
  if (fwd && rev) {
    ++m.split_steps;
    m.split_ens_slower += std::abs(out.u_ens[0]) < min_speed;
    m.split_as_nn += (out.u[0] > 0.0) == (out.u_nn[0] > 0.0);
  }
}

namespace {

/// "68" for 0.68, "99.5" for 0.995: a level's tag in uncertainty.csv's interval columns.
std::string level_tag(double a) {
  std::ostringstream o;
  o << std::setprecision(6) << std::round(a * 1e4) / 1e2;
  return o.str();
}

/// uncertainty.csv's columns. With a calibrated std whose file has conformal multiples q:
/// lo_<level>_<c>, hi_<level>_<c> = mean -+ q std per level and component (the heading's
/// interval is not wrapped).
std::vector<std::string> uncertainty_columns(const UncertaintyReport& u, bool velocity_state) {
  std::vector<std::string> c = run_dir::uncertainty_fixed_columns();
  for (double a : u.interval_levels)
    for (const char* comp : {"x", "y", "theta"})
      for (const char* side : {"lo_", "hi_"}) c.push_back(side + level_tag(a) + "_" + comp);
  if (velocity_state)
    c.insert(c.end(), run_dir::uncertainty_velocity_columns().begin(), run_dir::uncertainty_velocity_columns().end());
  return c;
}

json calibration_json(const CalibrationStats& cs, const std::vector<double>& levels) {
  json j = {{"coverage_1sigma", vec_json(cs.coverage1)},
            {"coverage_2sigma", vec_json(cs.coverage2)},
            {"coverage_3sigma", vec_json(cs.coverage3)},
            {"mean_nll", vec_json(cs.nll)},
            {"bias", vec_json(cs.bias)},
            {"rmse", vec_json(cs.rmse)},
            {"mean_std", vec_json(cs.mean_std)},
            {"z_excess_kurtosis", vec_json(cs.z_kurtosis)},
            {"steps", {cs.n[0], cs.n[1], cs.n[2]}},
            {"zero_std_steps", {cs.n_zero[0], cs.n_zero[1], cs.n_zero[2]}},
            {"nll_floored_steps", {cs.n_floored[0], cs.n_floored[1], cs.n_floored[2]}}};
  if (!levels.empty()) {
    j["interval_levels"] = levels;
    json cov = json::array();
    for (const auto& c : cs.interval_coverage) cov.push_back(vec_json(c));
    j["interval_coverage"] = cov;
  }
  return j;
}

}  // namespace

UncertaintyLog::UncertaintyLog(ControllerMetrics& m, bool velocity_state)
    : m(m),
      unc(uncertainty_columns(m.uncertainty, velocity_state)),
      calib(run_dir::calibration_columns()),
      velocity_state_(velocity_state) {}

void UncertaintyLog::on_step(const StepRecord& r) {
  if (!r.prediction) return;  // the first control.delay periods: no prediction of their next state
  const NextStatePrediction& out = *r.prediction;
  const Vec3& sd = out.sd;
  unc.field(static_cast<double>(r.step)).field(r.t);
  for (double v : {out.mean[0], out.mean[1], out.mean[2], sd[0], sd[1], sd[2], out.std[0], out.std[1], out.std[2]})
    unc.field(v);
  for (const Vec3& q : m.uncertainty.interval_q)
    for (int j = 0; j < 3; ++j) unc.field(out.mean[j] - q[j] * sd[j]).field(out.mean[j] + q[j] * sd[j]);
  if (velocity_state_)
    unc.field(out.mean_velocity[0]).field(out.mean_velocity[1]).field(out.std_velocity[0]).field(out.std_velocity[1]);
  unc.end_row();
  if (sd.allFinite()) {
    m.std_sum += sd;
    m.std_max = m.std_max.cwiseMax(sd);
    ++m.std_n;
  }
  const Vec3 err = pose_difference(r.x_next, out.mean);
  calib.row({static_cast<double>(r.step), r.t, err[0], err[1], err[2], err[0] / sd[0], err[1] / sd[1], err[2] / sd[2]});
  pred_err_.push_back(err);
  epi_std_.push_back(out.std);
  pose_input_.push_back({r.x[2], out.u[0], out.u[1]});
}

void UncertaintyLog::finish() {
  // The reported std's calibration, and that of every model the weights file supports, so one run
  // compares them (the errors are the same; only the std differs).
  const UncertaintyReport& ureport = m.uncertainty;
  m.calibration_by_model = json::object();
  for (UncertaintyModel um :
       {UncertaintyModel::Epistemic, UncertaintyModel::Predictive, UncertaintyModel::Calibrated}) {
    if (um > ureport.model) break;
    UncertaintyReport u = ureport;
    u.model = um;
    std::vector<Vec3> sd(epi_std_.size());
    for (std::size_t i = 0; i < sd.size(); ++i) {
      const Vec3& q = pose_input_[i];
      sd[i] = reported_std(u, epi_std_[i], q[0], q[1], q[2]);
    }
    const bool iv = um == UncertaintyModel::Calibrated;  // the intervals are the calibrated std's
    m.calibration_by_model[uncertainty_model_name(um)] =
        calibration_json(calibration_stats(pred_err_, sd, iv ? ureport.interval_q : std::vector<Vec3>{}),
                         iv ? ureport.interval_levels : std::vector<double>{});
  }
}

}  // namespace dmpc
