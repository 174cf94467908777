#include "dropout_mpc/data/kinematic_fit.hpp"

#include <algorithm>
#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <Eigen/QR>

#include <cmath>

#include "dropout_mpc/util/error.hpp"

namespace dmpc {

double forward_rate(const Example& e) { return e.xdot * std::cos(e.theta) + e.ydot * std::sin(e.theta); }

SlipFit fit_unicycle_slip(const std::vector<Example>& data) {
  double nv = 0, dv = 0, nw = 0, dw = 0;
  for (const auto& e : data) {
    nv += e.v * forward_rate(e);
    dv += e.v * e.v;
    nw += e.omega * e.thetadot;
    dw += e.omega * e.omega;
  }
  SlipFit f;
  f.slip_v = dv > 0 ? nv / dv : 0.0;
  f.slip_omega = dw > 0 ? nw / dw : 0.0;
  return f;
}

SlipFit fit_unicycle_slip_bias(const std::vector<Example>& data) {
  SlipFit f = fit_unicycle_slip(data);
  Eigen::Matrix2d A = Eigen::Matrix2d::Zero();
  Eigen::Vector2d b = Eigen::Vector2d::Zero();
  for (const auto& e : data) {
    const Eigen::Vector2d z(e.omega, 1.0);
    A += z * z.transpose();
    b += z * e.thetadot;
  }
  const Eigen::Vector2d c = A.completeOrthogonalDecomposition().solve(b);
  f.slip_omega = c[0];
  f.omega_bias = c[1];
  return f;
}

Eigen::Vector3d unicycle_rates(const SlipFit& f, const Example& e) {
  const double turn = f.slip_omega * e.omega;
  return {f.slip_v * e.v * std::cos(e.theta), f.slip_v * e.v * std::sin(e.theta),
          f.omega_bias != 0.0 ? turn + f.omega_bias : turn};
}

LagLine fit_lag_line(const std::vector<Example>& data, const std::string& origin) {
  Eigen::Matrix2d Av = Eigen::Matrix2d::Zero(), Aw = Av;
  Eigen::Vector2d bv = Eigen::Vector2d::Zero(), bw = bv;
  LagLine f;
  for (const auto& e : data) {
    if (!e.prev.known) continue;
    const Eigen::Vector2d zv(e.prev.forward, e.v), zw(e.prev.heading, e.omega);
    Av += zv * zv.transpose();
    bv += zv * forward_rate(e);
    Aw += zw * zw.transpose();
    bw += zw * e.thetadot;
    ++f.rows;
  }
  if (f.rows == 0)
    throw InputError(origin +
                     ": no example knows its previous rates (make the dataset with `dataset --previous-rates`)");
  // The minimum-norm solution where a channel's regressors are collinear (a command that never moves).
  const Eigen::Vector2d cv = Av.completeOrthogonalDecomposition().solve(bv),
                        cw = Aw.completeOrthogonalDecomposition().solve(bw);
  f.pole = Eigen::Vector2d(cv[0], cw[0]);
  f.input = Eigen::Vector2d(cv[1], cw[1]);
  return f;
}

Eigen::Vector3d lag_line_rates(const LagLine& f, const Example& e) {
  const double forward = f.pole[0] * e.prev.forward + f.input[0] * e.v;
  return {forward * std::cos(e.theta), forward * std::sin(e.theta), f.pole[1] * e.prev.heading + f.input[1] * e.omega};
}

FitQuality fit_quality(const std::vector<Example>& data, const std::vector<Eigen::Vector3d>& predicted) {
  FitQuality q;
  const double n = static_cast<double>(data.size());
  if (data.empty()) return q;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero(), sst = mean;
  for (const auto& e : data) mean += Eigen::Vector3d(e.xdot, e.ydot, e.thetadot) / n;
  for (std::size_t i = 0; i < data.size(); ++i) {
    const Eigen::Vector3d y(data[i].xdot, data[i].ydot, data[i].thetadot);
    q.mse += (y - predicted[i]).cwiseAbs2() / n;
    sst += (y - mean).cwiseAbs2() / n;
  }
  for (int j = 0; j < 3; ++j) q.r2[j] = sst[j] > 0 ? 1.0 - q.mse[j] / sst[j] : NAN;
  return q;
}

NoiseSplit split_residual_noise(const std::vector<Example>& data, const std::vector<Eigen::Vector3d>& model,
                                const std::vector<std::size_t>& segment, const std::vector<double>& h, double dt_p) {
  NoiseSplit s;
  const std::size_t n = data.size();
  Eigen::Vector3d e2 = Eigen::Vector3d::Zero(), lag = e2, r2 = e2;
  double hsum = 0;
  auto e = [&](std::size_t i) -> Eigen::Vector3d {
    return Eigen::Vector3d(data[i].xdot, data[i].ydot, data[i].thetadot) - model[i];
  };
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d r = e(i);
    r2 += r.cwiseAbs2();
    e2 += (h[i] * r).cwiseAbs2();
    hsum += h[i];
    if (i + 1 < n && segment[i + 1] == segment[i]) {
      lag += (h[i] * r).cwiseProduct(h[i + 1] * e(i + 1));
      ++s.pairs;
    }
  }
  if (n == 0) return s;
  s.residual_std = (r2 / static_cast<double>(n)).cwiseSqrt();
  const Eigen::Vector3d m2 = s.pairs ? Eigen::Vector3d(-lag / static_cast<double>(s.pairs)) : Eigen::Vector3d::Zero();
  const Eigen::Vector3d pose_var = m2.cwiseMax(0.0);
  const Eigen::Vector3d proc = (e2 / static_cast<double>(n) - 2.0 * pose_var) / (dt_p * hsum / static_cast<double>(n));
  s.pose_std = pose_var.cwiseSqrt();
  s.process_std = proc.cwiseMax(0.0).cwiseSqrt();
  return s;
}

namespace {

/// Least squares of y_next = a y + b1 u_new + b0 u_old over the rows (y, u_new, u_old, y_next):
/// (a, b1, b0) into c and, with a = 0 (the inputs alone), into c0; with the residual sums of
/// squares of both and the total sum of squares of y_next. One pass builds the normal equations
/// that both fits share, one more sums the residuals.
void lag_lines(const std::vector<Eigen::Vector4d>& rows, Eigen::Vector3d& c, Eigen::Vector3d& c0, double& sse,
               double& sse0, double& sst) {
  Eigen::Matrix3d AtA = Eigen::Matrix3d::Zero();
  Eigen::Vector3d Aty = Eigen::Vector3d::Zero();
  double mean = 0.0;
  for (const auto& r : rows) {
    const Eigen::Vector3d x = r.head<3>();
    AtA += x * x.transpose();
    Aty += x * r[3];
    mean += r[3];
  }
  mean /= static_cast<double>(rows.size());
  c = AtA.ldlt().solve(Aty);
  c0.setZero();
  c0.tail<2>() = AtA.bottomRightCorner<2, 2>().ldlt().solve(Aty.tail<2>());
  sse = sse0 = sst = 0.0;
  for (const auto& r : rows) {
    const double e = r[3] - c.dot(r.head<3>()), e0 = r[3] - c0.dot(r.head<3>());
    sse += e * e;
    sse0 += e0 * e0;
    sst += (r[3] - mean) * (r[3] - mean);
  }
}

}  // namespace

namespace {

/// The rows of the lag fit at delay d: per channel (y_i, u_{i+1-d}, u_{i-d}, y_{i+1}), with `at`
/// the example i of each row. The same rows for every d (those whose max_delay history is regular
/// and in one segment), so that the delays compare on one set.
struct LagRows {
  std::vector<std::size_t> at;
  std::vector<Eigen::Vector4d> ch[2];
};

LagRows lag_rows(const std::vector<Example>& data, const std::vector<std::size_t>& segment,
                 const std::vector<char>& regular, int max_delay, int d) {
  LagRows r;
  for (std::size_t i = static_cast<std::size_t>(max_delay); i + 1 < data.size(); ++i) {
    const std::size_t first = i - static_cast<std::size_t>(max_delay), j = i - static_cast<std::size_t>(d);
    bool run = segment[first] == segment[i + 1];
    for (std::size_t k = first; run && k <= i + 1; ++k) run = regular[k] != 0;
    if (!run) continue;
    const Example &a = data[i], &b = data[i + 1], &c = data[j], &n = data[j + 1];
    r.at.push_back(i);
    r.ch[0].emplace_back(forward_rate(a), n.v, c.v, forward_rate(b));
    r.ch[1].emplace_back(a.thetadot, n.omega, c.omega, b.thetadot);
  }
  return r;
}

/// One channel's (a, b1, b0) on the rows where `use` holds, by least squares, with the rules of
/// fit_first_order_lag: a = 0 when y_i adds less than 1e-4 of R^2 or a comes out below 0 (then
/// `lag` is false). sse and sst over the rows.
Eigen::Vector3d lag_least_squares(const LagRows& r, int ch, const std::vector<char>& use, double& sse, double& sst,
                                  bool& lag) {
  const auto& all = r.ch[ch];
  std::vector<Eigen::Vector4d> rows;
  for (std::size_t k = 0; k < all.size(); ++k)
    if (use[k]) rows.push_back(all[k]);
  // Without a lag, y_i is a multiple of the inputs and a is not identifiable: when the fit with
  // a = 0 (y_i left out) is as good, there is no lag. a < 0 is no lag the form expresses at this
  // step: the least squares with a >= 0 then has its minimum on a = 0 (a convex quadratic).
  Eigen::Vector3d c, c0;
  double sse0 = 0.0;
  lag_lines(rows, c, c0, sse, sse0, sst);
  lag = !(sse0 - sse <= 1e-4 * sst || c[0] < 0.0);
  if (lag) return c;
  sse = sse0;
  return c0;
}

/// Where there is a lag, the least squares c is biased: y_i is a measured rate, its noise is in the
/// regressor, and a (so the time constant and the gain) come out low. This refines it by
/// instrumental variables (Young's refined IV, simplified): the instrument for y_i is the current
/// model's own rollout along the row's run from the run's first measured rate, which depends on the
/// commands only; three passes, each kept only if its pole stays in [0, 1).
Eigen::Vector3d lag_refined(const LagRows& r, int ch, const std::vector<char>& use, Eigen::Vector3d c) {
  const auto& all = r.ch[ch];
  for (int pass = 0; pass < 3; ++pass) {
    Eigen::Matrix3d ZX = Eigen::Matrix3d::Zero();
    Eigen::Vector3d Zy = Eigen::Vector3d::Zero();
    double rollout = 0.0;
    for (std::size_t k = 0; k < all.size(); ++k) {
      if (!use[k]) continue;
      const Eigen::Vector4d& x = all[k];
      const bool first = k == 0 || !use[k - 1] || r.at[k] != r.at[k - 1] + 1;
      if (first) {
        rollout = x[0];
      } else {
        const Eigen::Vector3d z(rollout, x[1], x[2]);
        ZX += z * x.head<3>().transpose();
        Zy += z * x[3];
      }
      rollout = c[0] * rollout + c[1] * x[1] + c[2] * x[2];
    }
    const Eigen::Vector3d next = ZX.fullPivLu().solve(Zy);
    if (!next.allFinite() || !(next[0] >= 0.0 && next[0] < 1.0)) break;
    c = next;
  }
  return c;
}

/// The channel's lag on the rows where `use` holds: the least squares, refined (`refine`) where
/// there is a lag; sse and sst over the rows.
Eigen::Vector3d lag_channel(const LagRows& r, int ch, const std::vector<char>& use, bool refine, double& sse,
                            double& sst) {
  bool lag = false;
  Eigen::Vector3d c = lag_least_squares(r, ch, use, sse, sst, lag);
  if (!lag) return c;
  if (refine) c = lag_refined(r, ch, use, c);
  sse = 0.0;
  for (std::size_t k = 0; k < r.ch[ch].size(); ++k) {
    if (!use[k]) continue;
    const Eigen::Vector4d& x = r.ch[ch][k];
    sse += (x[3] - c.dot(x.head<3>())) * (x[3] - c.dot(x.head<3>()));
  }
  return c;
}

/// The lag's simulated rate over up to `horizon` steps from each row where `start` holds (from the
/// row's measured y_i, under the logged commands; a rollout stops where the rows stop being
/// consecutive or leave the `start` rows): the summed squared error and the number of predicted steps.
void rollout_error(const LagRows& r, int ch, const Eigen::Vector3d& c, int horizon, const std::vector<char>& start,
                   double& sum, std::size_t& count) {
  const auto& rows = r.ch[ch];
  for (std::size_t s = 0; s < rows.size(); ++s) {
    if (!start[s]) continue;
    double y = rows[s][0];
    for (std::size_t k = s; k < rows.size() && k < s + static_cast<std::size_t>(horizon); ++k) {
      if (r.at[k] != r.at[s] + (k - s) || !start[k]) break;  // consecutive, and in the held-out fold
      y = c[0] * y + c[1] * rows[k][1] + c[2] * rows[k][2];
      sum += (y - rows[k][3]) * (y - rows[k][3]);
      ++count;
    }
  }
}

}  // namespace

LagFit fit_first_order_lag(const std::vector<Example>& data, const std::vector<std::size_t>& segment,
                           const std::vector<double>& step, int max_delay, double horizon_s, int folds) {
  LagFit best;
  if (data.size() < 3) return best;
  std::vector<double> h = step;
  std::nth_element(h.begin(), h.begin() + static_cast<long>(h.size() / 2), h.end());
  const double hm = h[h.size() / 2];
  std::vector<char> regular(data.size());
  for (std::size_t i = 0; i < data.size(); ++i) regular[i] = std::abs(step[i] - hm) <= 0.1 * hm;
  const int horizon = std::max(1, static_cast<int>(std::lround(horizon_s / hm)));
  double best_score = INFINITY;
  for (int d = 0; d <= max_delay; ++d) {
    const LagRows r = lag_rows(data, segment, regular, max_delay, d);
    if (r.at.size() < 20) continue;
    // Folds by segment (in order of appearance), so that a held-out rollout never shares a segment
    // with the rows it was fitted on; segments cut after 30 s of rows (a long continuous log is
    // not one unit).
    std::vector<int> fold(r.at.size());
    std::size_t blocks = 0, units = 0;
    double held = 0.0;
    for (std::size_t k = 0; k < r.at.size(); ++k) {
      const bool new_segment = k == 0 || segment[r.at[k]] != segment[r.at[k - 1]];
      if (new_segment) ++blocks;
      if (new_segment || held >= 30.0) {
        ++units;
        held = 0.0;
      }
      held += step[r.at[k]];
      fold[k] = static_cast<int>((units - 1) % static_cast<std::size_t>(std::max(1, folds)));
    }
    const int nf = static_cast<int>(std::min<std::size_t>(units, static_cast<std::size_t>(std::max(1, folds))));
    LagFit f;
    f.delay_steps = d;
    f.step = hm;
    f.rows = r.at.size();
    f.segments = blocks;
    f.horizon_steps = horizon;
    f.heldout = nf >= 2;
    f.ok = true;
    for (std::size_t k = 0; k < r.at.size(); ++k)
      if (k > 0 && r.at[k] == r.at[k - 1] + 1 &&
          (r.ch[0][k][1] != r.ch[0][k - 1][1] || r.ch[1][k][1] != r.ch[1][k - 1][1]))
        ++f.command_changes;
    double score = 0.0;
    const std::vector<char> every(r.at.size(), 1);
    // Per fold, the rows fitted and the rows held out (every row both, in-sample, with one unit).
    std::vector<std::vector<char>> train(nf, std::vector<char>(r.at.size())), test = train;
    for (int g = 0; g < nf; ++g)
      for (std::size_t k = 0; k < r.at.size(); ++k) {
        test[g][k] = !f.heldout || fold[k] == g;
        train[g][k] = !f.heldout || fold[k] != g;
      }
    for (int ch = 0; ch < 2; ++ch) {
      // Per channel, the least squares or its refined IV, and the delay, by the rollouts' error on
      // held-out segments over `horizon` steps (in-sample when there are fewer than two segments),
      // relative to the channel's variance: on a robot the lag form does not describe exactly, the
      // consistent estimate of the form is not always the one that predicts best.
      // The variance of the channel's next rate over every row (lag_line's sst / n).
      double mean = 0.0, var = 0.0;
      for (const auto& x : r.ch[ch]) mean += x[3];
      mean /= static_cast<double>(r.at.size());
      for (const auto& x : r.ch[ch]) var += (x[3] - mean) * (x[3] - mean);
      var /= static_cast<double>(r.at.size());
      // Per fold, the least squares (e = 0) and its refinement (e = 1), which starts from it.
      std::vector<Eigen::Vector3d> coef[2] = {std::vector<Eigen::Vector3d>(nf), std::vector<Eigen::Vector3d>(nf)};
      for (int g = 0; g < nf; ++g) {
        double s1 = 0.0, s2 = 0.0;
        bool lag = false;
        coef[0][g] = lag_least_squares(r, ch, train[g], s1, s2, lag);
        coef[1][g] = lag ? lag_refined(r, ch, train[g], coef[0][g]) : coef[0][g];
      }
      double nmse[2] = {INFINITY, INFINITY};
      for (int e = 0; e < 2; ++e) {
        double sum = 0.0;
        std::size_t count = 0;
        for (int g = 0; g < nf; ++g) rollout_error(r, ch, coef[e][g], horizon, test[g], sum, count);
        nmse[e] = count > 0 && var > 0.0 ? sum / static_cast<double>(count) / var : 0.0;
      }
      f.refined[ch] = nmse[1] < nmse[0];
      f.rollout_nmse[ch] = std::min(nmse[0], nmse[1]);
      score += f.rollout_nmse[ch];
      double sse = 0.0, sst = 0.0;
      const Eigen::Vector3d c = lag_channel(r, ch, every, f.refined[ch], sse, sst);
      f.r2[ch] = sst > 0.0 ? 1.0 - sse / sst : 0.0;
      f.pole[ch] = c[0];
      f.gain[ch] = (c[1] + c[2]) / (1.0 - c[0]);
      if (c[0] == 0.0) continue;  // no lag: time constant 0
      if (!(c[0] > 0.0 && c[0] < 1.0)) {
        f.ok = false;
        continue;
      }
      f.time_constant[ch] = -hm / std::log(c[0]);
    }
    if (score < best_score) {
      best_score = score;
      best = f;
    }
  }
  return best;
}

}  // namespace dmpc
