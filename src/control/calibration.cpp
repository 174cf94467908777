#include "dropout_mpc/control/calibration.hpp"

#include <algorithm>
#include <cmath>
#include <nlopt.hpp>

namespace dmpc {

CalibrationStats calibration_stats(const std::vector<Eigen::Vector3d>& err, const std::vector<Eigen::Vector3d>& std,
                                   const std::vector<Eigen::Vector3d>& interval_q) {
  CalibrationStats c;
  c.interval_coverage.assign(interval_q.size(), Eigen::Vector3d::Constant(NAN));
  for (int j = 0; j < 3; ++j) {
    double in1 = 0, in2 = 0, in3 = 0, nll = 0, sum = 0, sq = 0, ssum = 0;
    std::vector<double> inq(interval_q.size(), 0.0), z;
    int n = 0;
    for (std::size_t i = 0; i < err.size() && i < std.size(); ++i) {
      const double e = err[i][j], s = std[i][j];
      if (std::isfinite(e) && s == 0.0) ++c.n_zero[j];
      if (!std::isfinite(e) || !std::isfinite(s) || !(s > 0.0)) continue;
      ++n;
      const double f = std::max(s, kNllStdFloor);
      c.n_floored[j] += s < kNllStdFloor;
      z.push_back(e / s);
      for (std::size_t l = 0; l < interval_q.size(); ++l) inq[l] += std::abs(e) <= interval_q[l][j] * s;
      in1 += std::abs(e) <= s;
      in2 += std::abs(e) <= 2 * s;
      in3 += std::abs(e) <= 3 * s;
      nll += 0.5 * std::log(2 * M_PI * f * f) + e * e / (2 * f * f);
      sum += e;
      sq += e * e;
      ssum += s;
    }
    c.n[j] = n;
    if (n == 0) continue;
    c.coverage1[j] = in1 / n;
    c.coverage2[j] = in2 / n;
    c.coverage3[j] = in3 / n;
    c.nll[j] = nll / n;
    c.bias[j] = sum / n;
    c.rmse[j] = std::sqrt(sq / n);
    c.mean_std[j] = ssum / n;
    c.z_kurtosis[j] = excess_kurtosis(z);
    for (std::size_t l = 0; l < interval_q.size(); ++l) c.interval_coverage[l][j] = inq[l] / n;
  }
  return c;
}

double conformal_quantile(std::vector<double> scores, double a) {
  scores.erase(std::remove_if(scores.begin(), scores.end(), [](double s) { return !std::isfinite(s); }), scores.end());
  const auto n = static_cast<long long>(scores.size());
  const long long k = static_cast<long long>(std::ceil((static_cast<double>(n) + 1.0) * a - 1e-12));
  if (n == 0 || k > n) return INFINITY;
  if (k < 1) return 0.0;
  std::nth_element(scores.begin(), scores.begin() + (k - 1), scores.end());
  return scores[static_cast<std::size_t>(k - 1)];
}

double excess_kurtosis(const std::vector<double>& v) {
  double sum = 0.0;
  long long n = 0;
  for (double x : v)
    if (std::isfinite(x)) sum += x, ++n;
  if (n < 2) return NAN;
  const double mean = sum / static_cast<double>(n);
  double m2 = 0.0, m4 = 0.0;
  for (double x : v)
    if (std::isfinite(x)) {
      const double d2 = (x - mean) * (x - mean);
      m2 += d2;
      m4 += d2 * d2;
    }
  m2 /= static_cast<double>(n);
  m4 /= static_cast<double>(n);
  return m2 > 0.0 ? m4 / (m2 * m2) - 3.0 : NAN;
}

const char* uncertainty_model_name(UncertaintyModel m) {
  switch (m) {
    case UncertaintyModel::Epistemic:
      return "epistemic";
    case UncertaintyModel::Predictive:
      return "predictive";
    case UncertaintyModel::Calibrated:
      return "calibrated";
  }
  return "?";
}

Eigen::Vector3d residual_state_variance(const ResidualModel& r, double period, double theta, double v, double omega) {
  const Eigen::Vector3d q = r.variance(v, omega);
  const double c = std::cos(theta), s = std::sin(theta), T2 = period * period;
  return T2 * Eigen::Vector3d(c * c * q[0] + s * s * q[1], s * s * q[0] + c * c * q[1], q[2]);
}

Eigen::Vector3d reported_std(const UncertaintyReport& u, const Eigen::Vector3d& epistemic, double theta, double v,
                             double omega) {
  if (u.model == UncertaintyModel::Epistemic) return epistemic;
  const Eigen::Vector3d s =
      (epistemic.array().square() + residual_state_variance(u.residual, u.period, theta, v, omega).array()).sqrt();
  return u.model == UncertaintyModel::Calibrated ? Eigen::Vector3d(u.scale.cwiseProduct(s)) : s;
}

double residual_nll(const Eigen::Vector3d& p, const std::vector<double>& err, const std::vector<double>& epi_var,
                    const std::vector<Eigen::Vector3d>& phi, Eigen::Vector3d* grad) {
  double L = 0.0;
  if (grad) grad->setZero();
  for (std::size_t i = 0; i < err.size(); ++i) {
    const double s2 = epi_var[i] + p.dot(phi[i]), e2 = err[i] * err[i];
    L += std::log(s2) + e2 / s2;
    if (grad) *grad += (1.0 / s2 - e2 / (s2 * s2)) * phi[i];
  }
  return L;
}

namespace {
struct NllData {
  std::vector<double> err, var;
  std::vector<Eigen::Vector3d> phi;
  double unit;  // parameters are optimized in units of mean e^2
};
double nll_objective(const std::vector<double>& x, std::vector<double>& g, void* data) {
  const NllData& d = *static_cast<const NllData*>(data);
  const Eigen::Vector3d p = d.unit * Eigen::Vector3d(x[0], x[1], x[2]);
  Eigen::Vector3d grad;
  const double L = residual_nll(p, d.err, d.var, d.phi, g.empty() ? nullptr : &grad);
  const double n = static_cast<double>(d.err.size());
  if (!g.empty())
    for (int k = 0; k < 3; ++k) g[k] = grad[k] * d.unit / n;
  return L / n;
}
}  // namespace

Eigen::Vector3d fit_residual_variance(const std::vector<double>& err, const std::vector<double>& epi_var,
                                      const std::vector<Eigen::Vector3d>& phi) {
  NllData d;
  double e2sum = 0.0;
  for (std::size_t i = 0; i < err.size() && i < epi_var.size() && i < phi.size(); ++i) {
    if (!std::isfinite(err[i]) || !std::isfinite(epi_var[i]) || epi_var[i] < 0 || !phi[i].allFinite()) continue;
    d.err.push_back(err[i]);
    d.var.push_back(epi_var[i]);
    d.phi.push_back(phi[i]);
    e2sum += err[i] * err[i];
  }
  if (d.err.empty() || e2sum == 0.0) return Eigen::Vector3d::Zero();
  d.unit = e2sum / static_cast<double>(d.err.size());
  nlopt::opt opt(nlopt::LD_LBFGS, 3);
  // a > 0 keeps every variance positive where the epistemic spread is zero.
  opt.set_lower_bounds({1e-9, 0.0, 0.0});
  opt.set_upper_bounds({1e3, 1e3, 1e3});
  opt.set_min_objective(nll_objective, &d);
  opt.set_ftol_rel(1e-12);
  opt.set_xtol_rel(1e-10);
  opt.set_maxeval(2000);
  std::vector<double> x = {0.5, 0.0, 0.0};
  double f = 0.0;
  try {
    opt.optimize(x, f);
  } catch (const nlopt::roundoff_limited&) {
    // The last iterate is kept: it is as good as floating point allows.
  }
  return d.unit * Eigen::Vector3d(x[0], x[1], x[2]);
}

double fit_std_scale(const std::vector<double>& err, const std::vector<double>& std) {
  double sum = 0.0;
  long long n = 0;
  for (std::size_t i = 0; i < err.size() && i < std.size(); ++i) {
    if (!std::isfinite(err[i]) || !std::isfinite(std[i]) || !(std[i] > 0.0)) continue;
    sum += err[i] * err[i] / (std[i] * std[i]);
    ++n;
  }
  return n ? std::sqrt(sum / static_cast<double>(n)) : NAN;
}

}  // namespace dmpc
