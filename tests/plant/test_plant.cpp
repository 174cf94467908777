#include <gtest/gtest.h>

#include "dropout_mpc/plant/plant.hpp"
#include "support/test_util.hpp"

namespace dmpc {
namespace {

TEST(Jackal, StraightLineMatchesClosedForm) {
  PlantParams p = test::ideal_plant();
  p.dt = 0.01;
  p.slip_v = 0.9;
  const Vec3 x0(0.5, -0.25, 0.3);
  const Vec3 x = plant_advance(p, x0, Vec2(1.2, 0.0), 0, 100);  // 1 s
  const double d = 0.9 * 1.2 * 1.0;
  EXPECT_NEAR(x[0], 0.5 + d * std::cos(0.3), 1e-12);
  EXPECT_NEAR(x[1], -0.25 + d * std::sin(0.3), 1e-12);
  EXPECT_NEAR(x[2], 0.3, 1e-15);
}

TEST(Jackal, CircleOfRadiusVOverOmega) {
  PlantParams p = test::ideal_plant();
  p.dt = 0.01;
  const double v = 0.8, w = 0.5, T = 3.0;
  const Vec3 x = plant_advance(p, Vec3::Zero(), Vec2(v, w), 0, 300);
  // From the origin heading +x: centre (0, R); x(t) = R sin(wt), y(t) = R (1 - cos(wt)).
  const double R = v / w;
  EXPECT_NEAR(x[0], R * std::sin(w * T), 1e-9);
  EXPECT_NEAR(x[1], R * (1.0 - std::cos(w * T)), 1e-9);
  EXPECT_NEAR(x[2], w * T, 1e-12);
  // RK4 is fourth order: halving the step cuts the error ~16x.
  PlantParams coarse = p;
  coarse.dt = 0.1;
  PlantParams fine = p;
  fine.dt = 0.05;
  const Vec3 xe(R * std::sin(w * T), R * (1.0 - std::cos(w * T)), w * T);
  const double ec = (plant_advance(coarse, Vec3::Zero(), Vec2(v, w), 0, 30) - xe).norm();
  const double ef = (plant_advance(fine, Vec3::Zero(), Vec2(v, w), 0, 60) - xe).norm();
  EXPECT_NEAR(ec / ef, 16.0, 2.0);
}

TEST(Jackal, SlipOnTurnRateShrinksTheTurn) {
  PlantParams p = test::ideal_plant();
  p.slip_omega = 0.5;
  const Vec3 x = plant_advance(p, Vec3::Zero(), Vec2(0.0, 1.0), 0, 100);
  EXPECT_NEAR(x[2], 0.5, 1e-12);
  EXPECT_NEAR(x.head<2>().norm(), 0.0, 1e-15);
}

TEST(Jackal, InputSaturatesAtJackalLimits) {
  PlantParams p = test::ideal_plant();                                    // the limits: 2.0 m/s, 4.0 rad/s
  const Vec3 x = plant_advance(p, Vec3::Zero(), Vec2(5.0, -9.0), 0, 10);  // 0.1 s
  const Vec3 x_lim = plant_advance(p, Vec3::Zero(), Vec2(2.0, -4.0), 0, 10);
  EXPECT_EQ(x, x_lim);
  EXPECT_NEAR(x[2], -0.4, 1e-12);
}

TEST(Jackal, NoiseIsSeededAndHasTheConfiguredStd) {
  PlantParams p = test::ideal_plant();
  p.noise_std = Vec3(0.1, 0.2, 0.05);
  p.seed = 42;
  EXPECT_EQ(plant_noise(p, 17), plant_noise(p, 17));
  PlantParams q = p;
  q.seed = 43;
  EXPECT_NE(plant_noise(p, 17), plant_noise(q, 17));
  Vec3 sum = Vec3::Zero(), sumsq = Vec3::Zero();
  const int n = 20000;
  for (int k = 0; k < n; ++k) {
    const Vec3 w = plant_noise(p, k);
    sum += w;
    sumsq += w.cwiseAbs2();
  }
  const Vec3 mean = sum / n;
  const Vec3 sd = (sumsq / n - mean.cwiseAbs2()).cwiseSqrt();
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(mean[i], 0.0, 4 * p.noise_std[i] / std::sqrt(n));
    EXPECT_NEAR(sd[i] / p.noise_std[i], 1.0, 0.03);
  }
  // Noise of std s on xdot over a held step moves x by s*dt per step.
  PlantParams still = p;
  still.noise_std = Vec3(0.1, 0.0, 0.0);
  const Vec3 x1 = plant_step(still, Vec3::Zero(), Vec2::Zero(), Vec3(0.1, 0, 0));
  EXPECT_NEAR(x1[0], 0.1 * still.dt, 1e-15);
}

}  // namespace
}  // namespace dmpc
