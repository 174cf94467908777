// `fit-plant`: the plant fitted to a log, every parameter with its segment-bootstrap interval,
// the candidates replayed on held-out segments, and the one written that the data support.
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

#include "dropout_mpc/data/plant_identification.hpp"
#include "dropout_mpc/experiment/data_commands.hpp"
#include "dropout_mpc/util/config_json.hpp"
#include "dropout_mpc/util/csv.hpp"
#include "dropout_mpc/util/error.hpp"
#include "dropout_mpc/util/fileio.hpp"
#include "dropout_mpc/util/stats.hpp"

namespace dmpc {

using nlohmann::json;

namespace {

/// "0.942 [0.93, 0.95]", or with " (not identified)".
std::string with_interval(const Interval& i, const std::string& unit = "") {
  std::ostringstream o;
  o << std::setprecision(3) << i.estimate << unit << " [" << i.lo << ", " << i.hi << "]"
    << (i.identified ? "" : " (not identified)");
  return o.str();
}

/// The durations [s] of the log's command holds, per segment (a hold cut by a segment's end counts as it was seen).
std::vector<double> hold_lengths(const LogRows& rows) {
  std::vector<double> out;
  double held = 0.0;
  for (std::size_t i = 0; i < rows.data.size(); ++i) {
    held += rows.step[i];
    const bool ends = i + 1 == rows.data.size() || rows.segment[i + 1] != rows.segment[i] ||
                      rows.data[i + 1].v != rows.data[i].v || rows.data[i + 1].omega != rows.data[i].omega;
    if (ends) {
      out.push_back(held);
      held = 0.0;
    }
  }
  return out;
}

/// Why the lag is not identified, in one line, and what data would identify it.
std::string lag_refusal(const PlantEstimate& e, const PlantIntervals& iv, std::size_t rows, double median_hold) {
  std::ostringstream o;
  o << std::setprecision(3);
  std::vector<std::string> which;
  const char* ch[2] = {"v", "omega"};
  for (int c = 0; c < 2; ++c) {
    if (!iv.time_constant[c].identified)
      which.push_back(std::string("time constant (") + ch[c] + ") " + with_interval(iv.time_constant[c], " s"));
    if (!iv.gain[c].identified) which.push_back(std::string("gain (") + ch[c] + ") " + with_interval(iv.gain[c]));
  }
  if (!iv.delay.identified) which.push_back("delay " + with_interval(iv.delay, " s"));
  for (std::size_t k = 0; k < which.size(); ++k) o << (k ? "; " : "") << which[k];
  const double tau = std::max(iv.time_constant[0].hi, iv.time_constant[1].hi);
  o << ": "
    << (iv.lag_failed * 20 > iv.draws
            ? std::to_string(iv.lag_failed) + " of " + std::to_string(iv.draws) + " draws fit no lag (more than 5 %); "
            : std::string())
    << "the lag is fitted on the " << e.lag.rows << " of " << rows << " rows that have " << 7
    << " consecutive steps within 10 % of the median step, in " << e.lag.segments << " segments, " << iv.lag_blocks
    << " bootstrap blocks of at most " << kBlockSeconds << " s"
    << (iv.lag_blocks < kMinSegments ? " (the bootstrap needs " + std::to_string(kMinSegments) + ")" : "") << ", with "
    << e.lag.command_changes << " command changes (median hold " << median_hold
    << " s); to identify it, log at a steady step, with more command changes each held at least "
    << std::max(3.0 * tau, 1.0) << " s (3x the longest time constant in the interval)";
  return o.str();
}

bool lag_identified(const PlantIntervals& iv) {
  return iv.time_constant[0].identified && iv.time_constant[1].identified && iv.gain[0].identified &&
         iv.gain[1].identified && iv.delay.identified;
}

json interval_json(const Interval& i) {
  return {{"estimate", i.estimate}, {"lo", i.lo}, {"hi", i.hi}, {"identified", i.identified}};
}

/// fit-plant --report: what it printed, as JSON (docs/formats.md, "fit-plant's report").
json report_json(const FitPlantOptions& opt, const LogRows& rows, const PlantEstimate& est, const PlantIntervals& iv,
                 const std::vector<ReplayScore>& replay, bool lag_ok, const std::string& reason,
                 const std::string& chosen, const std::string& why) {
  const LagFit& lag = est.lag;
  json r = {{"format", "dropout-mpc-fit-plant/1"},
            {"log", opt.log},
            {"rows", rows.data.size()},
            {"settled_rows", est.settled_rows},
            {"segments", segment_count(rows)},
            {"draws", iv.draws},
            {"blocks", iv.blocks},
            {"seed", opt.seed},
            {"slip_v", interval_json(iv.slip_v)},
            {"slip_omega", interval_json(iv.slip_omega)},
            {"bias", {{"slip_omega", interval_json(iv.bias_slip_omega)}, {"omega_bias", interval_json(iv.omega_bias)}}},
            {"noise_std", json::array()},
            {"lag",
             {{"ok", lag.ok},
              {"identified", lag_ok},
              {"reason", reason},
              {"rows", lag.rows},
              {"segments", lag.segments},
              {"blocks", iv.lag_blocks},
              {"command_changes", lag.command_changes},
              {"step", lag.step},
              {"delay_steps", lag.delay_steps},
              {"estimator", {lag.refined[0] ? "iv" : "least_squares", lag.refined[1] ? "iv" : "least_squares"}},
              {"rollout_nmse", {lag.rollout_nmse[0], lag.rollout_nmse[1]}},
              {"rollout_steps", lag.horizon_steps},
              {"time_constant", {interval_json(iv.time_constant[0]), interval_json(iv.time_constant[1])}},
              {"gain", {interval_json(iv.gain[0]), interval_json(iv.gain[1])}},
              {"delay", interval_json(iv.delay)},
              {"failed_draws", iv.lag_failed}}},
            {"replay", json::array()},
            {"written", {{"form", chosen}, {"why", why}, {"out", opt.out}}}};
  for (const auto& n : iv.noise) r["noise_std"].push_back(interval_json(n));
  for (const ReplayScore& s : replay)
    r["replay"].push_back({{"plant", s.name},
                           {"windows", {s.windows[0], s.windows[1]}},
                           {"position_rms", {s.pos_rms[0], s.pos_rms[1]}},
                           {"heading_rms", {s.heading_rms[0], s.heading_rms[1]}},
                           {"heading_ratio_3s", s.name == "slip" ? json(nullptr) : interval_json(s.heading_ratio)}});
  return r;
}

void print_replay(std::ostream& o, const std::vector<ReplayScore>& scores, int folds) {
  o << "  replay on held-out segments (" << folds << " folds by segment; a window from every whole second, "
    << "the logged commands, noise off): RMS error after 1 s / 3 s";
  for (const ReplayScore& s : scores)
    o << "\n    " << s.name << ": position " << s.pos_rms[0] << " / " << s.pos_rms[1] << " m, heading "
      << s.heading_rms[0] << " / " << s.heading_rms[1] << " rad (" << s.windows[0] << " / " << s.windows[1]
      << " windows)";
  for (const ReplayScore& s : scores)
    if (s.name != "slip")
      o << "\n    3 s heading RMS, " << s.name << " over slip: " << s.heading_ratio.estimate << " ["
        << s.heading_ratio.lo << ", " << s.heading_ratio.hi << "] (5-95 %, segments resampled)";
  o << "\n";
}

}  // namespace

std::string run_fit_plant(const FitPlantOptions& opt) {
  if (opt.settings.window != 2)
    throw InputError("fit-plant: --window: the noise split needs difference quotients (window 2)");
  if (opt.settings.settle != 0) throw InputError("fit-plant: use --settle, not the dataset's settle");
  if (!(opt.plant_dt > 0)) throw InputError("fit-plant: --plant-dt: expected a positive step [s]");
  if (!(opt.settle >= 0)) throw InputError("fit-plant: --settle: expected a time >= 0 [s]");
  if (!(opt.lag_horizon > 0)) throw InputError("fit-plant: --lag-horizon: expected a positive time [s]");
  if (opt.form != "best" && opt.form != "slip" && opt.form != "bias" && opt.form != "lag")
    throw InputError("fit-plant: --form: expected best, slip, bias or lag, not '" + opt.form + "'");
  if (opt.bootstrap < 20) throw InputError("fit-plant: --bootstrap: expected at least 20 draws");
  const auto log = read_pose_log(opt.log);
  DatasetReport rep;
  LogRows rows;
  rows.data = build_dataset(log, opt.settings, opt.log, rep);
  rows.segment = rep.example_segment;
  rows.step = rep.example_step;
  rows.settled = rep.example_settled;
  const PlantFitSettings fit{opt.settle, opt.plant_dt, opt.lag_horizon};
  const PlantEstimate est = estimate_plant(rows, fit);
  if (est.settled_rows < opt.settings.min_examples)
    throw InputError(
        opt.log + ": " + std::to_string(est.settled_rows) + " settled examples (>= " + format_double(opt.settle) +
        " s after a command change); fit-plant needs at least " + std::to_string(opt.settings.min_examples));
  const std::size_t segments = segment_count(rows);
  const PlantIntervals iv = bootstrap_plant(rows, est, fit, opt.bootstrap, opt.seed);
  if (!iv.slip_v.identified || !iv.slip_omega.identified)
    throw InputError("fit-plant: " + opt.log + ": the slip is not identified (slip_v " + with_interval(iv.slip_v) +
                     ", slip_omega " + with_interval(iv.slip_omega) + " over " + std::to_string(iv.blocks) +
                     " blocks of at most " + format_double(kBlockSeconds) + " s in " + std::to_string(segments) +
                     " segments; the bootstrap needs at least " + std::to_string(kMinSegments) + " blocks" +
                     "): wrote nothing; log more segments that hold each command for more than " +
                     format_double(opt.settle) + " s");
  const int folds = 5;
  const std::vector<ReplayScore> replay = cross_validated_replay(rows, fit, folds, opt.bootstrap, opt.seed);
  const double median_hold = percentile(hold_lengths(rows), 0.5);
  const bool lag_ok = est.lag.ok && lag_identified(iv);
  const std::string lag_no = lag_ok ? "" : lag_refusal(est, iv, rows.data.size(), median_hold);
  const bool bias_ok = iv.omega_bias.identified && iv.bias_slip_omega.identified;
  // Why a candidate beyond the slip plant cannot be written ("": it can, if it replays better).
  auto reason = [&](const std::string& name) -> std::string {
    if (name == "bias") {
      if (!bias_ok) return "the bias is not identified (omega_bias " + with_interval(iv.omega_bias, " rad/s") + ")";
      if (!(iv.omega_bias.lo > 0.0 || iv.omega_bias.hi < 0.0) || std::abs(iv.omega_bias.estimate) < kBiasResolution)
        return "the bias is not distinguishable from 0 at " + format_double(kBiasResolution) + " rad/s (omega_bias " +
               with_interval(iv.omega_bias, " rad/s") + ")";
      return "";
    }
    if (!lag_ok) return "the lag is not identified";
    if (!lag_plant(est, opt.plant_dt).has_actuator()) return "the lag fit finds no lag and no delay";
    return "";
  };
  auto score_of = [&](const std::string& name) -> const ReplayScore* {
    for (const ReplayScore& r : replay)
      if (r.name == name) return &r;
    return nullptr;
  };
  // Which plant is written. --form bias or lag asks for one (refused when it is not identified,
  // unless --force); best writes the candidate that is identified, is more than the slip plant,
  // and replays better than it beyond the interval (the 3 s heading RMS ratio's upper bound below
  // 1), the lowest 3 s heading RMS of those; otherwise the slip plant, saying why for each.
  std::string chosen = "slip", why;
  if (opt.form == "lag" && !est.lag.ok)
    throw InputError("fit-plant --form lag: " + opt.log + ": no first-order lag the form expresses (" +
                     std::to_string(est.lag.rows) + " rows fit; fewer than 20, or a pole of 1 or more): wrote nothing");
  if (opt.form == "bias" || opt.form == "lag") {
    const bool ok = opt.form == "lag" ? lag_ok : bias_ok;
    if (!ok && !opt.force)
      throw InputError("fit-plant --form " + opt.form + ": " + opt.log + ": " +
                       (opt.form == "lag" ? "the lag is not identified: " + lag_no : reason("bias")) +
                       "; wrote nothing (use --form slip, or --force to write it regardless)");
    chosen = opt.form;
    why = ok ? "asked for (--form " + opt.form + ")"
             : "asked for (--form " + opt.form + " --force), NOT IDENTIFIED: its intervals above";
  } else if (opt.form == "slip") {
    why = "asked for (--form slip)";
  } else {
    std::vector<std::string> not_written;
    for (const std::string& name : {std::string("bias"), std::string("lag")}) {
      const ReplayScore* r = score_of(name);
      std::string no = reason(name);
      if (no.empty() && !r) no = "the " + name + " plant could not be fitted on every fold, so it was not replayed";
      if (no.empty() && !(r->heading_ratio.hi < 1.0))
        no = "the " + name + " plant does not replay better beyond its interval";
      if (!no.empty()) {
        not_written.push_back(no);
        continue;
      }
      if (chosen == "slip" || r->heading_rms[1] < score_of(chosen)->heading_rms[1]) {
        chosen = name;
        std::ostringstream w;
        w << std::setprecision(3) << "it replays better: 3 s heading RMS " << name << " over slip "
          << r->heading_ratio.estimate << " [" << r->heading_ratio.lo << ", " << r->heading_ratio.hi << "]";
        why = w.str();
      }
    }
    if (chosen == "slip")
      for (std::size_t k = 0; k < not_written.size(); ++k) why += (k ? "; " : "") + not_written[k];
  }
  const PlantParams written = candidate_plant(est, chosen, opt.plant_dt);
  json fragment = {{"plant",
                    {{"dt", opt.plant_dt},
                     {"slip_v", written.slip_v},
                     {"slip_omega", written.slip_omega},
                     {"noise_std", json_array(est.noise.process_std)}}}};
  if (chosen == "bias") fragment["plant"]["omega_bias"] = written.omega_bias;
  if (chosen == "lag") {
    fragment["plant"]["time_constant"] = {written.time_constant[0], written.time_constant[1]};
    fragment["plant"]["delay"] = written.delay;
  }
  // The fitted quality of the slip plant's rates (as before), on the settled rows and on all.
  std::vector<Example> settled;
  std::vector<Eigen::Vector3d> pred, pred_all;
  for (std::size_t i = 0; i < rows.data.size(); ++i) {
    pred_all.push_back(unicycle_rates(est.slip, rows.data[i]));
    if (rows.settled[i] < opt.settle) continue;
    settled.push_back(rows.data[i]);
    pred.push_back(pred_all.back());
  }
  const FitQuality q = fit_quality(settled, pred), qa = fit_quality(rows.data, pred_all);
  // How fast the log's commands change, over steps no longer than the segmentation's gap: the
  // rate limits a controller of this robot may ask for (mpc.du_max).
  std::vector<double> dv, dw;
  for (std::size_t i = 1; i < log.size(); ++i) {
    const double step = log[i].t - log[i - 1].t;
    if (!(step > 0.0) || step > rep.max_gap) continue;
    dv.push_back(std::abs(log[i].v - log[i - 1].v) / step);
    dw.push_back(std::abs(log[i].omega - log[i - 1].omega) / step);
  }
  write_file_atomic(opt.out, fragment.dump(2) + "\n");
  if (!opt.replay.empty()) {
    // Every held-out replay window of every plant, for a figure (tool.py plot_replay).
    std::ostringstream csv;
    csv << "plant,segment,window,t,x_log,y_log,theta_log,x,y,theta\n";
    for (const ReplayScore& s : replay)
      for (std::size_t w = 0; w < s.windows_replayed.size(); ++w) {
        const ReplayWindow& rw = s.windows_replayed[w];
        for (std::size_t k = 0; k < rw.t.size(); ++k)
          csv << s.name << "," << rw.segment << "," << w << "," << format_double(rw.t[k]) << ","
              << format_double(rw.logged[k][0]) << "," << format_double(rw.logged[k][1]) << ","
              << format_double(rw.logged[k][2]) << "," << format_double(rw.replayed[k][0]) << ","
              << format_double(rw.replayed[k][1]) << "," << format_double(rw.replayed[k][2]) << "\n";
      }
    write_file_atomic(opt.replay, csv.str());
  }
  if (!opt.report.empty())
    write_file_atomic(opt.report, report_json(opt, rows, est, iv, replay, lag_ok, lag_no, chosen, why).dump(2) + "\n");
  const NoiseSplit& ns = est.noise;
  const LagFit& lag = est.lag;
  std::ostringstream o;
  o << std::setprecision(3) << "fit-plant: " << est.settled_rows << " settled of " << rows.data.size()
    << " difference-quotient examples of " << opt.log << " (" << segments
    << " segments with examples, median command hold " << median_hold << " s; settled: >= " << opt.settle
    << " s after a command change); intervals: 5-95 % of " << iv.draws << " draws with replacement of " << iv.blocks
    << " blocks (the segments, cut at " << kBlockSeconds << " s; seed " << opt.seed << ")\n"
    << "  slip_v = " << with_interval(iv.slip_v) << ", slip_omega = " << with_interval(iv.slip_omega) << "\n"
    << "  with a yaw-rate bias (thetadot = slip_omega omega + omega_bias): slip_omega = "
    << with_interval(iv.bias_slip_omega) << ", omega_bias = " << with_interval(iv.omega_bias, " rad/s") << "\n"
    << "  fit on the settled rows (xdot, ydot, thetadot): R^2 = " << q.r2[0] << ", " << q.r2[1] << ", " << q.r2[2]
    << "; MSE = " << q.mse[0] << ", " << q.mse[1] << ", " << q.mse[2] << "; residual std = " << ns.residual_std[0]
    << ", " << ns.residual_std[1] << ", " << ns.residual_std[2] << "\n"
    << "  on every row: R^2 = " << qa.r2[0] << ", " << qa.r2[1] << ", " << qa.r2[2] << "; MSE = " << qa.mse[0] << ", "
    << qa.mse[1] << ", " << qa.mse[2] << "\n"
    << "  residual split over " << ns.pairs << " neighbouring pairs: pose noise std " << ns.pose_std[0] << " m, "
    << ns.pose_std[1] << " m, " << ns.pose_std[2] << " rad; process noise std at plant.dt " << opt.plant_dt
    << " s: " << with_interval(iv.noise[0]) << ", " << with_interval(iv.noise[1]) << ", " << with_interval(iv.noise[2])
    << " (plant.noise_std)\n"
    << "  first-order lag and delay (y_next = a y + b1 u + b0 u_before, u delayed; log step " << lag.step << " s; "
    << lag.rows << " rows in " << lag.segments << " segments, " << lag.command_changes << " command changes; delay "
    << "chosen by " << lag.horizon_steps << "-step rollouts on "
    << (lag.heldout ? "held-out segments" : "the fitted rows (one 30 s unit)")
    << "): " << (lag.ok ? "" : "(not a lag the form expresses) ") << "time constant "
    << with_interval(iv.time_constant[0], " s") << " (v), " << with_interval(iv.time_constant[1], " s")
    << " (omega); gain " << with_interval(iv.gain[0]) << ", " << with_interval(iv.gain[1]) << "; delay "
    << with_interval(iv.delay, " s") << " (" << lag.delay_steps << " log steps); rollout MSE / variance "
    << lag.rollout_nmse[0] << ", " << lag.rollout_nmse[1]
    << " (estimator: " << (lag.refined[0] ? "IV" : "least squares") << ", " << (lag.refined[1] ? "IV" : "least squares")
    << "); one-step R^2 " << lag.r2[0] << ", " << lag.r2[1] << "\n";
  for (int j = 0; j < 3; ++j)
    if (!iv.noise[j].identified)
      o << "  warning: plant.noise_std[" << j << "] " << with_interval(iv.noise[j])
        << ": written as fitted (it sets the simulated disturbance only); a longer log narrows it\n";
  if (!lag_ok) o << "  the lag is not identified: " << lag_no << "\n";
  print_replay(o, replay, folds);
  o << "  command rates of the log (|dv/dt|, |domega/dt| over " << dv.size() << " steps): 99th percentile "
    << percentile(dv, 0.99) << " m/s^2, " << percentile(dw, 0.99) << " rad/s^2; largest "
    << (dv.empty() ? NAN : *std::max_element(dv.begin(), dv.end())) << ", "
    << (dw.empty() ? NAN : *std::max_element(dw.begin(), dw.end())) << " (for mpc.du_max)\n"
    << "fit-plant: wrote " << opt.out << ": the " << chosen << " plant"
    << (chosen == "lag"    ? " (slip = the lag's gains, plant.time_constant, plant.delay)"
        : chosen == "bias" ? " (plant.omega_bias, with its own slip_omega)"
                           : "")
    << ", because " << why << " (a plant config fragment; the simulated plant has no pose noise)";
  return o.str();
}

}  // namespace dmpc
