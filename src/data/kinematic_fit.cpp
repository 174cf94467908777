#include "dropout_mpc/data/kinematic_fit.hpp"

#include <algorithm>
#include <Eigen/Cholesky>
#include <Eigen/QR>

#include <cmath>

#include "dropout_mpc/util/error.hpp"

namespace dmpc {

namespace {
/// The body-frame forward rate of an example's target: its world-frame velocity along the heading.
double forward_rate(const Example& e) { return e.xdot * std::cos(e.theta) + e.ydot * std::sin(e.theta); }
}  // namespace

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

Eigen::Vector3d unicycle_rates(const SlipFit& f, const Example& e) {
  return {f.slip_v * e.v * std::cos(e.theta), f.slip_v * e.v * std::sin(e.theta), f.slip_omega * e.omega};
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
    throw InputError(origin + ": no example knows its previous rates (make the dataset with `dataset --previous-rates`)");
  // The minimum-norm solution where a channel's regressors are collinear (a command that never moves).
  const Eigen::Vector2d cv = Av.completeOrthogonalDecomposition().solve(bv), cw = Aw.completeOrthogonalDecomposition().solve(bw);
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
/// (a, b1, b0), with the residual and total sums of squares of y_next; without_y: a = 0.
Eigen::Vector3d lag_line(const std::vector<Eigen::Vector4d>& rows, double& sse, double& sst, bool without_y = false) {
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
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  if (without_y)  // a = 0: the inputs alone
    c.tail<2>() = AtA.bottomRightCorner<2, 2>().ldlt().solve(Aty.tail<2>());
  else
    c = AtA.ldlt().solve(Aty);
  sse = sst = 0.0;
  for (const auto& r : rows) {
    const double e = r[3] - c.dot(r.head<3>());
    sse += e * e;
    sst += (r[3] - mean) * (r[3] - mean);
  }
  return c;
}

}  // namespace

LagFit fit_first_order_lag(const std::vector<Example>& data, const std::vector<std::size_t>& segment,
                           const std::vector<double>& step, int max_delay) {
  LagFit best;
  if (data.size() < 3) return best;
  std::vector<double> h = step;
  std::nth_element(h.begin(), h.begin() + static_cast<long>(h.size() / 2), h.end());
  const double hm = h[h.size() / 2];
  auto regular = [&](std::size_t i) { return std::abs(step[i] - hm) <= 0.1 * hm; };
  double best_score = INFINITY;
  for (int d = 0; d <= max_delay; ++d) {
    std::vector<Eigen::Vector4d> rows[2];  // per channel: (y_i, u_{i+1-d}, u_{i-d}, y_{i+1})
    // The same rows for every d (those whose max_delay history is regular), so that the delays
    // compare on one set.
    for (std::size_t i = static_cast<std::size_t>(max_delay); i + 1 < data.size(); ++i) {
      const std::size_t first = i - static_cast<std::size_t>(max_delay), j = i - static_cast<std::size_t>(d);
      bool run = segment[first] == segment[i + 1];
      for (std::size_t k = first; run && k <= i + 1; ++k) run = regular(k);
      if (!run) continue;
      const Example &a = data[i], &b = data[i + 1], &c = data[j], &n = data[j + 1];
      rows[0].emplace_back(forward_rate(a), n.v, c.v, forward_rate(b));
      rows[1].emplace_back(a.thetadot, n.omega, c.omega, b.thetadot);
    }
    if (rows[0].size() < 20) continue;
    LagFit f;
    f.delay_steps = d;
    f.step = hm;
    f.rows = rows[0].size();
    f.ok = true;
    double score = 0.0;
    for (int ch = 0; ch < 2; ++ch) {
      double sse = 0.0, sst = 0.0;
      Eigen::Vector3d c = lag_line(rows[ch], sse, sst);
      // Without a lag, y_i is a multiple of the inputs and a is not identifiable: when the fit
      // with a = 0 (y_i left out) is as good, there is no lag.
      double sse0 = 0.0, sst0 = 0.0;
      const Eigen::Vector3d c0 = lag_line(rows[ch], sse0, sst0, true);  // c0[0] = 0: y_i is not read
      if (sse0 - sse <= 1e-4 * sst) {  // y_i adds less than 1e-4 of R^2
        c = c0;
        sse = sse0;
      }
      // a < 0 is no lag the form expresses at this step; the least squares with a >= 0 then has
      // its minimum on a = 0 (the objective is a convex quadratic): the fit without y_i, no lag.
      if (c[0] < 0.0) {
        c = c0;
        sse = sse0;
      }
      f.r2[ch] = sst > 0.0 ? 1.0 - sse / sst : 0.0;
      score += sst > 0.0 ? sse / sst : 0.0;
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
