#include "dropout_mpc/control/voting.hpp"

#include <algorithm>
#include <cmath>

namespace dmpc {

bool is_voter(bool usable, double cost, const Eigen::Vector2d& u0) {
  return usable && std::isfinite(cost) && u0.allFinite();
}

std::vector<double> vote_weights(const std::vector<double>& costs, const std::vector<bool>& voters, double kappa) {
  const std::size_t M = costs.size();
  std::vector<double> w(M, 0.0);
  double sum = 0.0;
  int n = 0;
  for (std::size_t i = 0; i < M; ++i)
    if (voters[i]) {
      sum += costs[i];
      ++n;
    }
  if (n == 0) return w;
  const double mean = sum / n;
  double var = 0.0;
  for (std::size_t i = 0; i < M; ++i)
    if (voters[i]) var += (costs[i] - mean) * (costs[i] - mean);
  const double sd = std::sqrt(var / n);
  double wmin = INFINITY, wmax = -INFINITY;
  for (std::size_t i = 0; i < M; ++i) {
    if (!voters[i]) continue;
    const double z = (n > 1 && sd > 0.0) ? (costs[i] - mean) / sd : 0.0;
    w[i] = std::exp(-z / kappa);
    wmin = std::min(wmin, w[i]);
    wmax = std::max(wmax, w[i]);
  }
  for (std::size_t i = 0; i < M; ++i) {
    if (!voters[i]) continue;
    w[i] = (wmax > wmin) ? (w[i] - wmin) / (wmax - wmin) : 1.0;
  }
  return w;
}

Vote vote(const std::vector<double>& costs, const std::vector<bool>& usable, const std::vector<Eigen::Vector2d>& u0,
          double kappa, const Eigen::Vector2d& u_nn) {
  std::vector<bool> voters(costs.size());
  Vote v;
  for (std::size_t i = 0; i < costs.size(); ++i) {
    voters[i] = is_voter(usable[i], costs[i], u0[i]);
    v.voters += voters[i];
  }
  v.weights = vote_weights(costs, voters, kappa);
  Eigen::Vector2d num = Eigen::Vector2d::Zero();
  double den = 0.0;
  for (std::size_t i = 0; i < costs.size(); ++i) {
    if (!voters[i]) continue;
    num += v.weights[i] * u0[i];
    den += v.weights[i];
  }
  // The max-weight voter always has weight 1, so den > 0 whenever someone votes.
  v.u_ens = (den > 0.0) ? Eigen::Vector2d(num / den) : u_nn;
  return v;
}

Eigen::Vector2d blend(const Eigen::Vector2d& u_nn, const Eigen::Vector2d& u_ens, double lambda, double xi,
                      const Eigen::Vector2d& u_min, const Eigen::Vector2d& u_max) {
  const Eigen::Vector2d u = lambda * u_nn + xi * u_ens;
  return u.cwiseMax(u_min).cwiseMin(u_max);
}

template <class V>
void mean_and_std(const std::vector<V>& xs, V& mean, V& std) {
  if (xs.empty()) {
    mean.setConstant(NAN);
    std.setConstant(NAN);
    return;
  }
  mean.setZero();
  for (const auto& x : xs) mean += x;
  mean /= static_cast<double>(xs.size());
  V var = V::Zero();
  for (const auto& x : xs) var += (x - mean).cwiseAbs2();
  std = (var / static_cast<double>(xs.size())).cwiseSqrt();
}
template void mean_and_std<Eigen::Vector3d>(const std::vector<Eigen::Vector3d>&, Eigen::Vector3d&, Eigen::Vector3d&);
template void mean_and_std<Eigen::Vector2d>(const std::vector<Eigen::Vector2d>&, Eigen::Vector2d&, Eigen::Vector2d&);

double position_spread(const std::vector<Eigen::Vector2d>& ps) {
  if (ps.size() < 2) return 0.0;
  Eigen::Vector2d m = Eigen::Vector2d::Zero();
  for (const auto& p : ps) m += p;
  m /= static_cast<double>(ps.size());
  double sxx = 0.0, syy = 0.0, sxy = 0.0;
  for (const auto& p : ps) {
    const Eigen::Vector2d d = p - m;
    sxx += d[0] * d[0];
    syy += d[1] * d[1];
    sxy += d[0] * d[1];
  }
  const double n = static_cast<double>(ps.size());
  sxx /= n;
  syy /= n;
  sxy /= n;
  // Largest eigenvalue of [[sxx, sxy], [sxy, syy]].
  const double half_tr = 0.5 * (sxx + syy), det = sxx * syy - sxy * sxy;
  const double lmax = half_tr + std::sqrt(std::max(0.0, half_tr * half_tr - det));
  return std::sqrt(std::max(0.0, lmax));
}

}  // namespace dmpc
