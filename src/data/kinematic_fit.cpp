#include "dropout_mpc/data/kinematic_fit.hpp"

#include <cmath>

namespace dmpc {

SlipFit fit_unicycle_slip(const std::vector<Example>& data) {
  double nv = 0, dv = 0, nw = 0, dw = 0;
  for (const auto& e : data) {
    nv += e.v * (e.xdot * std::cos(e.theta) + e.ydot * std::sin(e.theta));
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

}  // namespace dmpc
