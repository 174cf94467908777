// fit_first_order_lag (fit-plant's lag and delay) recovers a known lag, gain and delay from the log
// of a simulated lagged plant, and finds no delay where there is none.
#include <gtest/gtest.h>

#include <cmath>

#include "dropout_mpc/data/dataset.hpp"
#include "dropout_mpc/data/kinematic_fit.hpp"
#include "dropout_mpc/plant/jackal.hpp"
#include "dropout_mpc/util/rng.hpp"
#include "support/test_util.hpp"

namespace dmpc {
namespace {

/// 600 s at 10 Hz of piecewise-constant commands (held 1-2 s) through the plant, noise-free.
std::vector<PoseSample> lagged_log(const PlantParams& p) {
  Plant plant(p, Vec3::Zero());
  Rng rng(3);
  std::vector<PoseSample> log;
  Vec2 u = Vec2::Zero();
  int hold = 0;
  for (int k = 0; k < 6000; ++k) {
    if (hold-- <= 0) {
      u = Vec2(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0));
      hold = 10 + static_cast<int>(rng.below(11));
    }
    const Vec3& x = plant.state();
    log.push_back({0.1 * k, x[0], x[1], x[2], u[0], u[1]});
    plant.advance(u, static_cast<std::uint64_t>(10 * k), 10);
  }
  return log;
}

LagFit fit_of(const PlantParams& p) {
  DatasetSettings set;
  set.max_speed = 5.0;
  set.max_turn = 5.0;
  DatasetReport rep;
  const std::vector<Example> data = build_dataset(lagged_log(p), set, "lagged", rep);
  return fit_first_order_lag(data, rep.example_segment, rep.example_step);
}

TEST(LagFit, RecoversTheLagGainAndDelayOfASimulatedPlant) {
  PlantParams p = test::ideal_plant();
  p.dt = 0.01;
  p.slip_v = 0.9;
  p.slip_omega = 0.8;
  p.time_constant = Vec2(0.3, 0.5);
  p.delay = 0.2;
  const LagFit f = fit_of(p);
  ASSERT_TRUE(f.ok);
  EXPECT_NEAR(f.step, 0.1, 1e-9);
  EXPECT_EQ(f.delay_steps, 2);
  EXPECT_NEAR(f.time_constant[0], 0.3, 0.03);
  EXPECT_NEAR(f.time_constant[1], 0.5, 0.05);
  EXPECT_NEAR(f.gain[0], 0.9, 0.02);
  EXPECT_NEAR(f.gain[1], 0.8, 0.02);
  EXPECT_GT(f.r2[0], 0.99);
  // The negative control: the kinematic plant (no lag, no delay) gives delay 0, no time constant
  // and its gain.
  PlantParams k = test::ideal_plant();
  k.dt = 0.01;
  const LagFit g = fit_of(k);
  EXPECT_EQ(g.delay_steps, 0);
  EXPECT_EQ(g.time_constant, Vec2::Zero());
  EXPECT_NEAR(g.gain[0], 1.0, 0.01);
}

}  // namespace
}  // namespace dmpc
