#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "dropout_mpc/control/calibration.hpp"
#include "dropout_mpc/util/angles.hpp"
#include "dropout_mpc/util/rng.hpp"

namespace dmpc {
namespace {

using V = Eigen::Vector3d;

TEST(Calibration, ErrorWrapsTheHeading) {
  const V e = pose_difference(V(1.0, 2.0, 3.1), V(0.5, 2.5, -3.1));
  EXPECT_DOUBLE_EQ(e[0], 0.5);
  EXPECT_DOUBLE_EQ(e[1], -0.5);
  EXPECT_NEAR(e[2], 6.2 - 2 * M_PI, 1e-15);  // 3.1 - (-3.1) wrapped
}

TEST(Calibration, CoverageNllBiasRmseByHand) {
  // Component x: errors 0.5, -1.5, 2.5, -3.5 with std 1 -> within 1: 1/4, 2: 2/4, 3: 3/4.
  const std::vector<V> err = {V(0.5, 0.1, 0.0), V(-1.5, 0.1, 0.0), V(2.5, 0.1, 0.0), V(-3.5, 0.1, 0.0)};
  const std::vector<V> sd = {V(1, 0.2, 0), V(1, 0.2, 0), V(1, 0.2, 0), V(1, 0.2, 0)};
  const CalibrationStats c = calibration_stats(err, sd);
  EXPECT_DOUBLE_EQ(c.coverage1[0], 0.25);
  EXPECT_DOUBLE_EQ(c.coverage2[0], 0.5);
  EXPECT_DOUBLE_EQ(c.coverage3[0], 0.75);
  EXPECT_DOUBLE_EQ(c.bias[0], -0.5);
  EXPECT_DOUBLE_EQ(c.rmse[0], std::sqrt((0.25 + 2.25 + 6.25 + 12.25) / 4));
  EXPECT_NEAR(c.nll[0], 0.5 * std::log(2 * M_PI) + (0.25 + 2.25 + 6.25 + 12.25) / 8, 1e-15);
  EXPECT_DOUBLE_EQ(c.mean_std[0], 1.0);
  EXPECT_EQ(c.n[0], 4);
  // Component y: every error inside 1 std.
  EXPECT_DOUBLE_EQ(c.coverage1[1], 1.0);
  EXPECT_NEAR(c.nll[1], 0.5 * std::log(2 * M_PI * 0.04) + 0.01 / 0.08, 1e-14);
  // Component theta: std 0 everywhere -> nothing counted, NaN figures.
  EXPECT_EQ(c.n[2], 0);
  EXPECT_TRUE(std::isnan(c.coverage1[2]));
}

TEST(Uncertainty, ResidualIsRotatedFromTheBodyFrameByTheHeading) {
  ResidualModel r;
  r.a = V(0.01, 0.0004, 0.002);
  r.b = V(0.04, 0.0, 0.0);
  r.c = V(0.0, 0.001, 0.003);
  const double T = 0.1, v = -0.5, w = 1.2;
  const V q = r.a + r.b * (v * v) + r.c * (w * w);
  // Heading 0: along-track is x; heading pi/2: along-track is y; the heading rate is unrotated.
  const V at0 = residual_state_variance(r, T, 0.0, v, w), at90 = residual_state_variance(r, T, M_PI / 2, v, w);
  EXPECT_NEAR(at0[0], T * T * q[0], 1e-17);
  EXPECT_NEAR(at0[1], T * T * q[1], 1e-17);
  EXPECT_NEAR(at90[0], T * T * q[1], 1e-17);
  EXPECT_NEAR(at90[1], T * T * q[0], 1e-17);
  EXPECT_NEAR(at0[2], T * T * q[2], 1e-17);
  // Any heading: the trace of the position block is kept (a rotation).
  const V at = residual_state_variance(r, T, 2.3, v, w);
  EXPECT_NEAR(at[0] + at[1], T * T * (q[0] + q[1]), 1e-17);
  EXPECT_NEAR(at[0], T * T * (std::cos(2.3) * std::cos(2.3) * q[0] + std::sin(2.3) * std::sin(2.3) * q[1]), 1e-17);
}

TEST(Uncertainty, ReportedStdOfEachModel) {
  UncertaintyReport u;
  u.residual.a = V(0.04, 0.09, 0.16);  // rate std 0.2, 0.3, 0.4 at u = 0
  u.period = 0.5;
  u.scale = V(2.0, 0.5, 1.0);
  const V epi(0.3, 0.4, 0.0);
  u.model = UncertaintyModel::Epistemic;
  EXPECT_EQ(reported_std(u, epi, 0.0, 0.0, 0.0), epi);
  u.model = UncertaintyModel::Predictive;
  const V p = reported_std(u, epi, 0.0, 0.0, 0.0);  // sqrt(epi^2 + (0.5 * rate std)^2)
  EXPECT_NEAR(p[0], std::sqrt(0.09 + 0.01), 1e-15);
  EXPECT_NEAR(p[1], std::sqrt(0.16 + 0.0225), 1e-15);
  EXPECT_NEAR(p[2], 0.2, 1e-15);
  u.model = UncertaintyModel::Calibrated;
  const V c = reported_std(u, epi, 0.0, 0.0, 0.0);
  EXPECT_NEAR(c[0], 2.0 * p[0], 1e-15);
  EXPECT_NEAR(c[1], 0.5 * p[1], 1e-15);
  EXPECT_NEAR(c[2], p[2], 1e-15);
}

struct ResidualData {
  std::vector<double> err, var;
  std::vector<V> phi;
};

// Errors drawn from N(0, w_i + a + b v^2 + c omega^2) with known (a, b, c).
ResidualData synthetic_residuals(const V& p, std::size_t n, std::uint64_t seed) {
  Rng rng(seed);
  ResidualData d;
  for (std::size_t i = 0; i < n; ++i) {
    const double v = rng.uniform(-1.0, 1.0), w = rng.uniform(-1.5, 1.5), epi = rng.uniform(0.0, 0.05);
    d.phi.emplace_back(1.0, v * v, w * w);
    d.var.push_back(epi * epi);
    d.err.push_back(std::sqrt(epi * epi + p.dot(d.phi.back())) * rng.normal());
  }
  return d;
}

TEST(Uncertainty, ResidualNllGradientMatchesFiniteDifferencesAndAWrongOneIsCaught) {
  const ResidualData d = synthetic_residuals(V(1e-3, 4e-2, 2e-3), 200, 3);
  const V p(2e-3, 3e-2, 1e-3);
  V g;
  residual_nll(p, d.err, d.var, d.phi, &g);
  V fd;
  for (int k = 0; k < 3; ++k) {
    const double h = 1e-7 * std::max(1e-3, p[k]);
    V pp = p, pm = p;
    pp[k] += h;
    pm[k] -= h;
    fd[k] = (residual_nll(pp, d.err, d.var, d.phi, nullptr) - residual_nll(pm, d.err, d.var, d.phi, nullptr)) / (2 * h);
  }
  const double scale = std::max(1.0, fd.cwiseAbs().maxCoeff());
  EXPECT_LT((g - fd).cwiseAbs().maxCoeff() / scale, 1e-6) << g.transpose() << " vs " << fd.transpose();
  // The same check flags a gradient that forgets the e^2 / s^4 term.
  V wrong = V::Zero();
  for (std::size_t i = 0; i < d.err.size(); ++i) wrong += d.phi[i] / (d.var[i] + p.dot(d.phi[i]));
  EXPECT_GT((wrong - fd).cwiseAbs().maxCoeff() / scale, 1e-3);
}

TEST(Uncertainty, ResidualFitRecoversTheGeneratingVariances) {
  const V truth(1e-3, 4e-2, 2e-3);
  const ResidualData d = synthetic_residuals(truth, 40000, 11);
  const V fit = fit_residual_variance(d.err, d.var, d.phi);
  // 40,000 draws: each coefficient within 10 % (its sampling std is ~3-5 %).
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(fit[k], truth[k], 0.1 * truth[k]) << k << ": " << fit.transpose();
  // It is the likelihood's minimum: no nearby feasible point is lower.
  const double L = residual_nll(fit, d.err, d.var, d.phi, nullptr);
  for (int k = 0; k < 3; ++k)
    for (double f : {0.97, 1.03}) {
      V q = fit;
      q[k] *= f;
      EXPECT_GE(residual_nll(q, d.err, d.var, d.phi, nullptr), L - 1e-9 * std::abs(L));
    }
  // No residual when the epistemic spread explains the errors.
  const ResidualData e = synthetic_residuals(V(0, 0, 0), 20000, 12);
  const V none = fit_residual_variance(e.err, e.var, e.phi);
  const double mean_var = std::accumulate(e.var.begin(), e.var.end(), 0.0) / e.var.size();
  EXPECT_LT(none.sum(), 0.05 * mean_var) << none.transpose();
}

TEST(Uncertainty, ScaleIsTheRmsZ) {
  EXPECT_NEAR(fit_std_scale({1.0, -2.0, 3.0}, {1.0, 1.0, 2.0}), std::sqrt((1.0 + 4.0 + 2.25) / 3.0), 1e-15);
  EXPECT_TRUE(std::isnan(fit_std_scale({1.0}, {0.0})));  // a zero std does not count
}

}  // namespace
}  // namespace dmpc

namespace dmpc {
namespace {

TEST(Conformal, TheQuantileIsTheCeilNPlusOneAThSmallestScore) {
  std::vector<double> s;
  for (int i = 9; i >= 1; --i) s.push_back(i);           // 9 .. 1, unsorted on purpose
  EXPECT_EQ(conformal_quantile(s, 0.5), 5.0);            // ceil(10 * 0.5) = 5
  EXPECT_EQ(conformal_quantile(s, 0.9), 9.0);            // ceil(10 * 0.9) = 9
  EXPECT_TRUE(std::isinf(conformal_quantile(s, 0.95)));  // ceil(9.5) = 10 > 9: too few scores
  s.push_back(NAN);                                      // non-finite scores are skipped
  EXPECT_EQ(conformal_quantile(s, 0.5), 5.0);
  std::vector<double> h(99);
  std::iota(h.begin(), h.end(), 1.0);
  EXPECT_EQ(conformal_quantile(h, 0.95), 95.0);  // (99 + 1) 0.95 = 95 despite 0.95's rounding
  // Negative control: with 10 scores the plain empirical median (the ceil(n a) = 5th) is 5; the
  // conformal one is the ceil(11 / 2) = 6th.
  std::vector<double> ten(10);
  std::iota(ten.begin(), ten.end(), 1.0);
  EXPECT_EQ(conformal_quantile(ten, 0.5), 6.0);
}

TEST(Conformal, CoversNewExchangeableStepsAtTheLevelWhateverTheShape) {
  // Heavy-tailed errors (Laplace) with a wrong std: the Gaussian 1 and 2 std shares miss 0.68 and
  // 0.95, the conformal multiples fitted on 300 calibration steps cover new steps at the level,
  // averaged over 400 seeded repetitions: within [a, a + 1/(n+1)] up to the simulation's spread.
  Rng rng(7);
  const int n = 300, reps = 400, m = 200;
  for (double a : {0.68, 0.95}) {
    double covered = 0.0, gauss = 0.0;
    for (int r = 0; r < reps; ++r) {
      auto draw = [&] {
        const double u = rng.uniform() - 0.5;
        return -std::copysign(std::log(1.0 - 2.0 * std::abs(u)), u) * 0.7;  // Laplace, scale 0.7
      };
      std::vector<double> scores(n);
      for (double& s : scores) s = std::abs(draw());  // |e| / s with s = 1
      const double q = conformal_quantile(scores, a);
      for (int k = 0; k < m; ++k) {
        const double e = std::abs(draw());
        covered += e <= q;
        gauss += e <= (a < 0.9 ? 1.0 : 2.0);
      }
    }
    covered /= reps * m;
    gauss /= reps * m;
    EXPECT_GE(covered, a - 0.005) << a;
    EXPECT_LE(covered, a + 1.0 / (n + 1) + 0.005) << a;
    EXPECT_GT(std::abs(gauss - (a < 0.9 ? 0.683 : 0.954)), 0.008) << "the Gaussian reading is off for Laplace errors";
  }
}

TEST(Conformal, ExcessKurtosisAndIntervalCoverageByHand) {
  EXPECT_NEAR(excess_kurtosis({-1.0, 1.0, -1.0, 1.0}), -2.0, 1e-15);  // two points: m4 / m2^2 = 1
  EXPECT_TRUE(std::isnan(excess_kurtosis({3.0})));
  Rng rng(3);
  std::vector<double> g(200000);
  for (double& v : g) v = rng.normal();
  EXPECT_NEAR(excess_kurtosis(g), 0.0, 0.05);
  // calibration_stats: the share of |e| <= q s per level and component, and z's kurtosis.
  const std::vector<Eigen::Vector3d> err = {{0.5, 1.0, 0.0}, {1.5, -1.0, 0.2}, {-3.0, 0.5, 0.1}, {0.1, 0.0, -0.3}};
  const std::vector<Eigen::Vector3d> sd(4, Eigen::Vector3d(1.0, 1.0, 0.1));
  const CalibrationStats c =
      calibration_stats(err, sd, {Eigen::Vector3d(1.0, 0.9, 2.0), Eigen::Vector3d(2.0, 2.0, 2.5)});
  ASSERT_EQ(c.interval_coverage.size(), 2u);
  EXPECT_EQ(c.interval_coverage[0], Eigen::Vector3d(0.5, 0.5, 0.75));
  EXPECT_EQ(c.interval_coverage[1], Eigen::Vector3d(0.75, 1.0, 0.75));  // |-0.3| > 2.5 x 0.1
  EXPECT_TRUE(std::isfinite(c.z_kurtosis[0]));
}

}  // namespace
}  // namespace dmpc
