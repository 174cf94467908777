#include "dropout_mpc/data/dataset.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "dropout_mpc/util/angles.hpp"
#include "dropout_mpc/util/csv.hpp"
#include "dropout_mpc/util/error.hpp"
#include "dropout_mpc/util/fileio.hpp"
#include "dropout_mpc/util/stats.hpp"

namespace dmpc {

DifferenceStats difference_quotients(const std::vector<PoseSample>& log, double max_gap, std::vector<Example>& out,
                                     bool previous_rates) {
  DifferenceStats st;
  bool in_segment = false;
  for (std::size_t i = 0; i + 1 < log.size(); ++i) {
    const PoseSample& a = log[i];
    const PoseSample& b = log[i + 1];
    const double h = b.t - a.t;
    if (h > max_gap) {
      if (in_segment) ++st.gaps;
      in_segment = false;
      continue;
    }
    const bool first = !in_segment;  // else example i - 1 is the last one pushed
    if (first) {
      ++st.segments;
      in_segment = true;
    }
    out.push_back(Example{a.x, a.y, wrap_angle(a.theta), a.v, a.omega, (b.x - a.x) / h, (b.y - a.y) / h,
                          wrap_angle(b.theta - a.theta) / h});
    if (!previous_rates) continue;
    out.back().dt = h;
    if (!first) {
      // The previous example's targets in the body frame at its start heading (dataset.hpp).
      const Example& p = out[out.size() - 2];
      const Eigen::Vector3d body = unrotate_planar(Eigen::Vector3d(p.xdot, p.ydot, p.thetadot), log[i - 1].theta);
      out.back().prev = PreviousRates{body[0], body[1], body[2], true};
    }
  }
  return st;
}

namespace {

// Slope at t0 of the least-squares polynomial of degree <= 2 through (t_j, y_j).
double local_slope(const std::vector<double>& t, const std::vector<double>& y, double t0) {
  const int n = static_cast<int>(t.size());
  const int deg = std::min(2, n - 1);
  Eigen::MatrixXd A(n, deg + 1);
  Eigen::VectorXd b(n);
  double scale = 0.0;
  for (int j = 0; j < n; ++j) scale = std::max(scale, std::abs(t[j] - t0));
  for (int j = 0; j < n; ++j) {
    const double s = (t[j] - t0) / scale;  // scaled for a well-conditioned fit
    for (int d = 0; d <= deg; ++d) A(j, d) = std::pow(s, d);
    b[j] = y[j];
  }
  const Eigen::VectorXd c = A.colPivHouseholderQr().solve(b);
  return c[1] / scale;
}

}  // namespace

namespace {

/// The thresholds (gap, speed, turn) from the settings or the log, and the log split into
/// segments of kept poses: split at gaps and at jumps, spikes dropped.
std::vector<std::vector<std::size_t>> segment_log(const std::vector<PoseSample>& log, const DatasetSettings& set,
                                                  DatasetReport& rep) {
  std::vector<double> steps;
  double vmax = 0.0, wmax = 0.0;
  for (std::size_t i = 0; i < log.size(); ++i) {
    if (i) steps.push_back(log[i].t - log[i - 1].t);
    vmax = std::max(vmax, std::abs(log[i].v));
    wmax = std::max(wmax, std::abs(log[i].omega));
  }
  rep.median_step = percentile(steps, 0.5);
  rep.max_gap = set.max_gap > 0 ? set.max_gap : set.gap_factor * rep.median_step;
  rep.max_speed = set.max_speed > 0 ? set.max_speed : vmax + set.speed_margin;
  rep.max_turn = set.max_turn > 0 ? set.max_turn : wmax + set.turn_margin;
  auto within = [&](const PoseSample& a, const PoseSample& b) {
    const double h = b.t - a.t;
    return std::hypot(b.x - a.x, b.y - a.y) <= rep.max_speed * h &&
           std::abs(wrap_angle(b.theta - a.theta)) <= rep.max_turn * h;
  };
  std::vector<std::vector<std::size_t>> segments(1, {0});
  for (std::size_t j = 1; j < log.size();) {
    const std::size_t k = segments.back().back();
    if (log[j].t - log[k].t > rep.max_gap) {
      ++rep.gaps;
      segments.push_back({j++});
      continue;
    }
    if (within(log[k], log[j])) {
      segments.back().push_back(j++);
      continue;
    }
    std::size_t skip = 0;
    for (std::size_t m = 1; m <= static_cast<std::size_t>(set.max_spike) && j + m < log.size(); ++m) {
      if (log[j + m].t - log[k].t > rep.max_gap) break;
      if (within(log[k], log[j + m])) {
        skip = m;
        break;
      }
    }
    if (skip) {
      rep.outlier_poses += skip;
      j += skip;
    } else {
      ++rep.outlier_splits;
      segments.push_back({j++});
    }
  }
  rep.segments = segments.size();
  return segments;
}

/// The rates of the step seg[i] -> seg[i + 1]: the difference quotient (window 2), or the slope
/// of a local quadratic fit over the window's poses, the heading unwrapped along it.
void window_rates(const std::vector<PoseSample>& log, const std::vector<std::size_t>& seg, int i, int half,
                  Example& e) {
  const PoseSample& a = log[seg[i]];
  const PoseSample& b = log[seg[i + 1]];
  if (half == 1) {
    const double h = b.t - a.t;
    e.xdot = (b.x - a.x) / h;
    e.ydot = (b.y - a.y) / h;
    e.thetadot = wrap_angle(b.theta - a.theta) / h;
    return;
  }
  std::vector<double> tw, xw, yw, hw;
  for (int j = i - half + 1; j <= i + half; ++j) {
    const PoseSample& p = log[seg[j]];
    tw.push_back(p.t);
    xw.push_back(p.x);
    yw.push_back(p.y);
    hw.push_back(a.theta + wrap_angle(p.theta - a.theta));
  }
  // Unwrap along the window so that a turn through +-pi stays continuous.
  for (std::size_t j = 1; j < hw.size(); ++j) hw[j] = hw[j - 1] + wrap_angle(hw[j] - hw[j - 1]);
  const double tm = 0.5 * (a.t + b.t);
  e.xdot = local_slope(tw, xw, tm);
  e.ydot = local_slope(tw, yw, tm);
  e.thetadot = local_slope(tw, hw, tm);
}

/// e.prev: the rates of the step seg[i-1] -> seg[i] by the same window, in the body frame at
/// pose seg[i-1]'s heading, when that window lies inside the segment.
void previous_rates(const std::vector<PoseSample>& log, const std::vector<std::size_t>& seg, int i, int half,
                    Example& e, DatasetReport& rep) {
  if (i < half) {
    ++rep.previous_unknown;
    return;
  }
  Example before{};
  window_rates(log, seg, i - 1, half, before);
  const Eigen::Vector3d body =
      unrotate_planar(Eigen::Vector3d(before.xdot, before.ydot, before.thetadot), log[seg[i - 1]].theta);
  e.prev = PreviousRates{body[0], body[1], body[2], true};
}

/// The examples of segment si: every step whose window holds one command, settled long enough.
void segment_examples(const std::vector<PoseSample>& log, const std::vector<std::size_t>& seg, std::size_t si,
                      const std::vector<int>& session, const DatasetSettings& set, std::vector<Example>& out,
                      DatasetReport& rep) {
  const int n = static_cast<int>(seg.size());
  const int half = set.window / 2;
  ++rep.segment_ends;            // the last pose has no step after it
  double since = log[seg[0]].t;  // when the current command began (or the segment)
  for (int i = 0; i + 1 < n; ++i) {
    if (i > 0 && (log[seg[i - 1]].v != log[seg[i]].v || log[seg[i - 1]].omega != log[seg[i]].omega))
      since = log[seg[i]].t;
    if (i - half + 1 < 0 || i + half > n - 1) {
      ++rep.window_short;
      continue;
    }
    const PoseSample& a = log[seg[i]];
    const PoseSample& b = log[seg[i + 1]];
    bool same = true;
    for (int j = i - half + 1; j <= i + half - 1; ++j)
      same = same && log[seg[j]].v == a.v && log[seg[j]].omega == a.omega;
    if (!same) {
      ++rep.command_changes;
      continue;
    }
    if (a.t - since < set.settle) {
      ++rep.unsettled;
      continue;
    }
    Example e{a.x, a.y, wrap_angle(a.theta), a.v, a.omega, 0, 0, 0, session[seg[i]]};
    e.dt = b.t - a.t;
    window_rates(log, seg, i, half, e);
    if (set.previous_rates) previous_rates(log, seg, i, half, e, rep);
    out.push_back(e);
    rep.example_segment.push_back(si);
    rep.example_step.push_back(b.t - a.t);
    rep.example_settled.push_back(a.t - since);
  }
}

}  // namespace

std::vector<Example> build_dataset(const std::vector<PoseSample>& log, const DatasetSettings& set,
                                   const std::string& origin, DatasetReport& rep) {
  rep = DatasetReport{};
  rep.samples = log.size();
  if (log.size() < 2)
    throw InputError(origin + ": " + std::to_string(log.size()) + " sample(s); a dataset needs steps");
  if (set.window < 2 || set.window % 2) throw InputError("--window: expected an even number of poses >= 2");
  const std::vector<std::vector<std::size_t>> segments = segment_log(log, set, rep);
  // Sessions: a step longer than session_gap starts the next one.
  std::vector<int> session(log.size(), -1);
  if (set.session_gap > 0) {
    session[0] = 0;
    for (std::size_t i = 1; i < log.size(); ++i)
      session[i] = session[i - 1] + (log[i].t - log[i - 1].t > set.session_gap);
  }
  std::vector<Example> out;
  for (std::size_t si = 0; si < segments.size(); ++si) segment_examples(log, segments[si], si, session, set, out, rep);
  rep.examples = out.size();
  if (out.size() < set.min_examples)
    throw InputError(origin + ": " + std::to_string(out.size()) + " usable examples of " + std::to_string(log.size()) +
                     " rows; a model needs at least " + std::to_string(set.min_examples) + " (--min-examples)");
  return out;
}

std::vector<PoseSample> read_pose_log(const std::string& path) { return pose_log_from_table(read_csv(path)); }

std::vector<PoseSample> pose_log_from_table(const CsvTable& t) {
  const std::string& path = t.path;
  const std::size_t ct = t.column("t"), cx = t.column("x"), cy = t.column("y"), ch = t.column("theta"),
                    cv = t.column("v"), cw = t.column("omega");
  std::vector<PoseSample> log;
  log.reserve(t.rows.size());
  for (std::size_t i = 0; i < t.rows.size(); ++i) {
    const auto& r = t.rows[i];
    if (!log.empty() && !(r[ct] > log.back().t))
      throw InputError(path + ":" + std::to_string(t.line_numbers[i]) + ": column 't': time " + format_double(r[ct]) +
                       " does not increase (previous " + format_double(log.back().t) + ")");
    log.push_back(PoseSample{r[ct], r[cx], r[cy], r[ch], r[cv], r[cw]});
  }
  return log;
}

void write_dataset(const std::vector<Example>& data, const std::string& path) {
  const bool sessions = std::any_of(data.begin(), data.end(), [](const Example& e) { return e.session >= 0; });
  const bool prev = std::any_of(data.begin(), data.end(), [](const Example& e) { return e.prev.known; });
  std::vector<std::string> cols = kDatasetColumns;
  if (sessions) cols.push_back("session");
  if (prev) cols.insert(cols.end(), kPreviousRateColumns.begin(), kPreviousRateColumns.end());
  CsvWriter w(cols);
  for (const auto& e : data) {
    for (double v : {e.x, e.y, e.theta, e.v, e.omega, e.xdot, e.ydot, e.thetadot}) w.field(v);
    if (sessions) w.field(static_cast<long long>(e.session));
    if (prev) {
      w.field(static_cast<long long>(e.prev.known));
      for (double v : {e.prev.forward, e.prev.lateral, e.prev.heading, e.dt}) w.field(v);
    }
    w.end_row();
  }
  write_file_atomic(path, w.text());
}

std::vector<Example> read_dataset(const std::string& path) { return dataset_from_table(read_csv(path)); }

std::vector<Example> dataset_from_table(const CsvTable& t) {
  const std::string& path = t.path;
  std::size_t c[8];
  for (int i = 0; i < 8; ++i) c[i] = t.column(kDatasetColumns[i]);
  std::vector<Example> out;
  out.reserve(t.rows.size());
  const bool sessions = t.has_column("session");
  const std::size_t cs = sessions ? t.column("session") : 0;
  // The previous rates: all four columns or none (t.column names the first one missing).
  const bool prev = std::any_of(kPreviousRateColumns.begin(), kPreviousRateColumns.end(),
                                [&](const std::string& n) { return t.has_column(n); });
  std::size_t cp[5] = {0, 0, 0, 0, 0};
  for (int k = 0; prev && k < 5; ++k) cp[k] = t.column(kPreviousRateColumns[k]);
  for (std::size_t i = 0; i < t.rows.size(); ++i) {
    const auto& r = t.rows[i];
    out.push_back(Example{r[c[0]], r[c[1]], r[c[2]], r[c[3]], r[c[4]], r[c[5]], r[c[6]], r[c[7]]});
    const std::string where = path + ":" + std::to_string(t.line_numbers[i]);
    if (sessions) {
      if (!(r[cs] >= 0 && r[cs] == std::floor(r[cs]) && r[cs] < 1e9))
        throw InputError(where + ": column 'session': expected an integer >= 0");
      out.back().session = static_cast<int>(r[cs]);
    }
    if (prev) {
      if (r[cp[0]] != 0 && r[cp[0]] != 1) throw InputError(where + ": column 'prev_known': expected 0 or 1");
      out.back().prev = PreviousRates{r[cp[1]], r[cp[2]], r[cp[3]], r[cp[0]] == 1};
      if (!(r[cp[4]] > 0.0)) throw InputError(where + ": column 'dt': expected a step > 0 [s]");
      out.back().dt = r[cp[4]];
    }
  }
  if (out.empty()) throw InputError(path + ": no examples (only a header)");
  return out;
}

}  // namespace dmpc
