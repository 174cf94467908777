#include "dropout_mpc/data/plant_identification.hpp"

#include <algorithm>
#include <cmath>

#include "dropout_mpc/util/angles.hpp"
#include "dropout_mpc/util/rng.hpp"
#include "dropout_mpc/util/stats.hpp"

namespace dmpc {

namespace {

/// Per example: its segment's rank (order of appearance).
std::vector<std::size_t> segment_ranks(const LogRows& rows) {
  std::vector<std::size_t> rank(rows.data.size());
  std::size_t r = 0;
  for (std::size_t i = 0; i < rows.data.size(); ++i) {
    if (i > 0 && rows.segment[i] != rows.segment[i - 1]) ++r;
    rank[i] = r;
  }
  return rank;
}

Interval interval_of(double estimate, std::vector<double> draws, double resolution) {
  Interval i;
  i.estimate = estimate;
  i.lo = percentile(draws, 0.05);
  i.hi = percentile(draws, 0.95);
  i.identified = std::isfinite(i.lo) && identified_by_width(estimate, i.lo, i.hi, resolution);
  return i;
}

/// Example k+1 is the pose that example k's step ends at (no pose dropped between them).
bool continues(const Example& a, double h, const Example& b) {
  const double tol = 1e-9 * (1.0 + std::abs(a.x) + std::abs(a.y));
  return std::abs(a.x + h * a.xdot - b.x) <= tol && std::abs(a.y + h * a.ydot - b.y) <= tol &&
         std::abs(wrap_angle(a.theta + h * a.thetadot - b.theta)) <= 1e-9;
}

}  // namespace

std::size_t segment_count(const LogRows& rows) { return rows.data.empty() ? 0 : segment_ranks(rows).back() + 1; }

LogRows pick_segments(const LogRows& rows, const std::vector<std::size_t>& picks) {
  const std::vector<std::size_t> rank = segment_ranks(rows);
  std::vector<std::size_t> begin(segment_count(rows) + 1, rows.data.size());
  for (std::size_t i = rows.data.size(); i-- > 0;) begin[rank[i]] = i;
  LogRows out;
  for (std::size_t n = 0; n < picks.size(); ++n)
    for (std::size_t i = begin[picks[n]]; i < begin[picks[n] + 1]; ++i) {
      out.data.push_back(rows.data[i]);
      out.segment.push_back(n);
      out.step.push_back(rows.step[i]);
      out.settled.push_back(rows.settled[i]);
    }
  return out;
}

PlantEstimate estimate_plant(const LogRows& rows, const PlantFitSettings& fit) {
  PlantEstimate e;
  std::vector<Example> data;
  std::vector<std::size_t> seg;
  std::vector<double> h;
  for (std::size_t i = 0; i < rows.data.size(); ++i)
    if (rows.settled[i] >= fit.settle) {
      data.push_back(rows.data[i]);
      seg.push_back(rows.segment[i]);
      h.push_back(rows.step[i]);
    }
  e.settled_rows = data.size();
  e.slip = fit_unicycle_slip(data);
  e.bias = fit_unicycle_slip_bias(data);
  std::vector<Eigen::Vector3d> pred;
  for (const auto& x : data) pred.push_back(unicycle_rates(e.slip, x));
  e.noise = split_residual_noise(data, pred, seg, h, fit.plant_dt);
  // The actuators' lag and delay, on every row (the settled rows hide the response).
  e.lag = fit_first_order_lag(rows.data, rows.segment, rows.step, 5, fit.lag_horizon);
  return e;
}

bool identified_by_width(double estimate, double lo, double hi, double resolution) {
  return hi - lo <= std::max(std::abs(estimate), resolution);
}

LogRows in_blocks(const LogRows& rows, double max_seconds) {
  LogRows out = rows;
  std::size_t id = 0;
  double held = 0.0;
  for (std::size_t i = 0; i < rows.data.size(); ++i) {
    if (i > 0 && (rows.segment[i] != rows.segment[i - 1] || held >= max_seconds)) {
      ++id;
      held = 0.0;
    }
    out.segment[i] = id;
    held += rows.step[i];
  }
  return out;
}

PlantIntervals bootstrap_plant(const LogRows& segmented, const PlantEstimate& est, const PlantFitSettings& fit,
                               int draws, std::uint64_t seed) {
  PlantIntervals out;
  out.draws = draws;
  const LogRows rows = in_blocks(segmented, kBlockSeconds);
  const std::size_t S = segment_count(rows);
  out.blocks = S;
  out.lag_blocks = fit_first_order_lag(rows.data, rows.segment, rows.step, 5, fit.lag_horizon).segments;
  std::vector<double> sv, sw, bsw, bias, noise[3], tau[2], gain[2], delay;
  for (int b = 0; b < draws; ++b) {
    Rng rng(seed, static_cast<std::uint64_t>(Stream::PlantFit), static_cast<std::uint64_t>(b));
    std::vector<std::size_t> picks(S);
    for (auto& p : picks) p = static_cast<std::size_t>(rng.below(S));
    const PlantEstimate e = estimate_plant(pick_segments(rows, picks), fit);
    sv.push_back(e.slip.slip_v);
    sw.push_back(e.slip.slip_omega);
    bsw.push_back(e.bias.slip_omega);
    bias.push_back(e.bias.omega_bias);
    for (int j = 0; j < 3; ++j) noise[j].push_back(e.noise.process_std[j]);
    if (!e.lag.ok) {
      ++out.lag_failed;
      continue;
    }
    for (int c = 0; c < 2; ++c) {
      tau[c].push_back(e.lag.time_constant[c]);
      gain[c].push_back(e.lag.gain[c]);
    }
    delay.push_back(e.lag.delay_steps * e.lag.step);
  }
  // Fewer blocks than kMinSegments give no interval to act on: a resample of one block is itself.
  const bool enough = S >= kMinSegments;
  out.slip_v = interval_of(est.slip.slip_v, sv, 0.05);
  out.slip_omega = interval_of(est.slip.slip_omega, sw, 0.05);
  out.bias_slip_omega = interval_of(est.bias.slip_omega, bsw, 0.05);
  out.omega_bias = interval_of(est.bias.omega_bias, bias, kBiasResolution);
  out.slip_v.identified &= enough;
  out.slip_omega.identified &= enough;
  out.bias_slip_omega.identified &= enough;
  out.omega_bias.identified &= enough;
  for (int j = 0; j < 3; ++j) {
    out.noise[j] = interval_of(est.noise.process_std[j], noise[j], 1e-3);
    out.noise[j].identified &= enough;
  }
  const double h = est.lag.step;
  const bool lag_usable = est.lag.ok && out.lag_blocks >= kMinSegments && out.lag_failed * 20 <= draws;
  for (int c = 0; c < 2; ++c) {
    out.time_constant[c] = interval_of(est.lag.time_constant[c], tau[c], h);
    out.gain[c] = interval_of(est.lag.gain[c], gain[c], 0.05);
    out.time_constant[c].identified &= lag_usable;
    out.gain[c].identified &= lag_usable;
  }
  out.delay = interval_of(est.lag.delay_steps * h, delay, h);
  out.delay.identified &= lag_usable;
  return out;
}

PlantParams slip_plant(const PlantEstimate& e, double plant_dt) {
  PlantParams p;
  p.dt = plant_dt;
  p.slip_v = e.slip.slip_v;
  p.slip_omega = e.slip.slip_omega;
  p.noise_std = Vec3::Zero();
  p.u_limit = Vec2::Constant(INFINITY);
  return p;
}

PlantParams bias_plant(const PlantEstimate& e, double plant_dt) {
  PlantParams p = slip_plant(e, plant_dt);
  p.slip_omega = e.bias.slip_omega;
  p.omega_bias = e.bias.omega_bias;
  return p;
}

PlantParams candidate_plant(const PlantEstimate& e, const std::string& name, double plant_dt) {
  if (name == "bias") return bias_plant(e, plant_dt);
  if (name == "lag") return lag_plant(e, plant_dt);
  return slip_plant(e, plant_dt);
}

PlantParams lag_plant(const PlantEstimate& e, double plant_dt) {
  PlantParams p = slip_plant(e, plant_dt);
  p.slip_v = e.lag.gain[0];
  p.slip_omega = e.lag.gain[1];
  p.time_constant = e.lag.time_constant;
  p.delay = static_cast<double>(std::llround(e.lag.delay_steps * e.lag.step / plant_dt)) * plant_dt;
  return p;
}

std::vector<ReplayWindow> replay_windows(const LogRows& rows, const PlantParams& p, int lead) {
  std::vector<ReplayWindow> out;
  const std::vector<std::size_t> rank = segment_ranks(rows);
  const std::size_t n = rows.data.size();
  std::size_t begin = 0;
  while (begin < n) {
    // A run: consecutive examples of one segment, each starting where the one before ended.
    std::size_t end = begin + 1;
    while (end < n && rank[end] == rank[begin] && continues(rows.data[end - 1], rows.step[end - 1], rows.data[end]))
      ++end;
    // Start times of the run's examples.
    std::vector<double> t(end - begin + 1, 0.0);
    for (std::size_t k = begin; k < end; ++k) t[k - begin + 1] = t[k - begin] + rows.step[k];
    double next_start = t[std::min<std::size_t>(static_cast<std::size_t>(lead), end - begin)];
    for (std::size_t j = begin + static_cast<std::size_t>(lead); j + 1 < end; ++j) {
      if (t[j - begin] + 1e-9 < next_start) continue;
      next_start = t[j - begin] + 1.0;
      const Example& s = rows.data[j];
      Plant plant(p, Vec3(s.x, s.y, s.theta));
      // The actuator as the robot was: the rates measured over the step before, and the commands
      // sent over the delay before the window (the run's first command before its first row).
      const Example& before = rows.data[j - 1];
      Vec2 realized(p.slip_v != 0.0 ? forward_rate(before) / p.slip_v : 0.0,
                    p.slip_omega != 0.0 ? before.thetadot / p.slip_omega : 0.0);
      std::vector<Vec2> line(static_cast<std::size_t>(std::max(0, p.delay_steps())));
      std::size_t k = j;
      for (std::size_t q = line.size(); q-- > 0;) {  // plant step q before the window's start, newest first
        const double at = t[j - begin] - static_cast<double>(line.size() - q) * p.dt;
        while (k > begin && t[k - begin] > at + 1e-12) --k;
        line[q] = Vec2(rows.data[k].v, rows.data[k].omega);
      }
      if (p.has_actuator()) plant.prime(realized, line);
      ReplayWindow w;
      w.segment = rank[j];
      w.t.push_back(0.0);
      w.logged.push_back(Vec3(s.x, s.y, s.theta));
      w.replayed.push_back(plant.state());
      for (std::size_t m = j; m + 1 < end; ++m) {
        const Example& e = rows.data[m];
        plant.advance(Vec2(e.v, e.omega), 0, static_cast<int>(std::lround(rows.step[m] / p.dt)));
        const double elapsed = t[m + 1 - begin] - t[j - begin];
        const Example& logged = rows.data[m + 1];
        w.t.push_back(elapsed);
        w.logged.push_back(Vec3(logged.x, logged.y, logged.theta));
        w.replayed.push_back(plant.state());
        for (int c = 0; c < 2; ++c) {
          if (!std::isnan(w.pos[c]) || elapsed + 1e-9 < (c == 0 ? 1.0 : 3.0)) continue;
          w.pos[c] = std::hypot(plant.state()[0] - logged.x, plant.state()[1] - logged.y);
          w.heading[c] = std::abs(wrap_angle(plant.state()[2] - logged.theta));
        }
        if (!std::isnan(w.pos[1])) break;
      }
      if (!std::isnan(w.pos[0])) out.push_back(w);
    }
    begin = end;
  }
  return out;
}

namespace {

/// The RMS over the windows that reach horizon c (1 s, 3 s) of their position or heading error.
double rms(const std::vector<ReplayWindow>& w, int c, bool heading) {
  double s = 0.0;
  std::size_t n = 0;
  for (const ReplayWindow& x : w) {
    const double v = heading ? x.heading[c] : x.pos[c];
    if (std::isnan(v)) continue;
    s += v * v;
    ++n;
  }
  return n ? std::sqrt(s / static_cast<double>(n)) : NAN;
}

}  // namespace

std::vector<ReplayScore> cross_validated_replay(const LogRows& segmented, const PlantFitSettings& fit, int folds,
                                                int draws, std::uint64_t seed) {
  // The folds' units: the segments, cut at kReplayBlockSeconds (a long continuous log is not one unit).
  const LogRows rows = in_blocks(segmented, kReplayBlockSeconds);
  const std::size_t S = segment_count(rows);
  const std::size_t K = std::min<std::size_t>(S, static_cast<std::size_t>(std::max(2, folds)));
  const std::size_t C = kPlantCandidates.size();
  std::vector<std::vector<ReplayWindow>> win(C);
  std::vector<char> ok(C, K >= 2);
  const int lead = 6;  // rows before a window: the lag fit's longest delay (5 log steps) and one
  for (std::size_t g = 0; g < K && ok[0]; ++g) {
    std::vector<std::size_t> train, test;
    for (std::size_t r = 0; r < S; ++r) (r % K == g ? test : train).push_back(r);
    const PlantEstimate e = estimate_plant(pick_segments(rows, train), fit);
    const LogRows held = pick_segments(rows, test);
    for (std::size_t c = 0; c < C; ++c) {
      if (kPlantCandidates[c] == "lag" && !e.lag.ok) ok[c] = false;
      if (!ok[c]) continue;
      for (ReplayWindow w : replay_windows(held, candidate_plant(e, kPlantCandidates[c], fit.plant_dt), lead)) {
        w.segment = test[w.segment];
        win[c].push_back(w);
      }
    }
  }
  std::vector<ReplayScore> out;
  std::vector<std::vector<std::size_t>> by_segment(S);
  for (std::size_t i = 0; i < win[0].size(); ++i) by_segment[win[0][i].segment].push_back(i);
  for (std::size_t c = 0; c < C; ++c) {
    if (!ok[c]) continue;
    ReplayScore s;
    s.name = kPlantCandidates[c];
    for (int h = 0; h < 2; ++h) {
      for (const auto& w : win[c]) s.windows[h] += std::isnan(w.pos[h]) ? 0 : 1;
      s.pos_rms[h] = rms(win[c], h, false);
      s.heading_rms[h] = rms(win[c], h, true);
    }
    s.windows_replayed = win[c];
    if (c == 0) {
      s.heading_ratio = Interval{1.0, 1.0, 1.0, true};
    } else if (win[c].size() == win[0].size()) {
      // This candidate's 3 s heading RMS over the slip plant's on the same windows, resampled by
      // segment: the square root of a ratio of sums of squares, as both plants' windows are the
      // same and end before 3 s alike (those count 0 in both).
      std::vector<double> a(win[c].size()), b(win[0].size());
      for (std::size_t i = 0; i < a.size(); ++i) {
        a[i] = std::isnan(win[c][i].heading[1]) ? 0.0 : win[c][i].heading[1] * win[c][i].heading[1];
        b[i] = std::isnan(win[0][i].heading[1]) ? 0.0 : win[0][i].heading[1] * win[0][i].heading[1];
      }
      const RatioInterval r =
          block_ratio_interval(a, b, by_segment, draws, seed, static_cast<std::uint64_t>(Stream::PlantFit) * 16 + c);
      s.heading_ratio = Interval{std::sqrt(r.estimate), std::sqrt(r.lo), std::sqrt(r.hi), false};
      s.heading_ratio.identified =
          std::isfinite(s.heading_ratio.lo) &&
          identified_by_width(s.heading_ratio.estimate, s.heading_ratio.lo, s.heading_ratio.hi, 0.0);
    }
    out.push_back(s);
  }
  return out;
}

}  // namespace dmpc
