// The smoothness metrics on a known input and state sequence: total variation, sign flips and the
// settling time, by hand.
#include <gtest/gtest.h>

#include <cmath>

#include "dropout_mpc/experiment/observers.hpp"

namespace dmpc {
namespace {

TEST(Smoothness, TotalVariationSignFlipsAndSettlingTimeByHand) {
  ControllerMetrics m;
  m.period = 0.1;
  m.tolerance = 0.05;
  m.goal = Vec3::Zero();
  InputLog inputs(m);
  TrajectoryLog traj(m);
  const double v[4] = {1.0, -1.0, 1.0, 0.5}, w[4] = {0.0, 0.2, 0.1, 0.1};
  for (int k = 0; k < 4; ++k) {
    StepOutcome o;
    o.u = Vec2(v[k], w[k]);
    StepRecord r;
    r.step = k;
    r.out = &o;
    inputs.on_step(r);
  }
  EXPECT_DOUBLE_EQ(m.input_tv[0], 2.0 + 2.0 + 0.5);
  EXPECT_DOUBLE_EQ(m.input_tv[1], 0.2 + 0.1 + 0.0);
  EXPECT_EQ(m.sign_flips[0], 2.0);  // 1 -> -1 -> 1
  EXPECT_EQ(m.sign_flips[1], 0.0);  // 0 -> 0.2 is no flip
  // Distances 0.5, 0.08, 0.2, 0.09, 0.04 (band 0.1): within it from t = 0.3 on.
  const double d[5] = {0.5, 0.08, 0.2, 0.09, 0.04};
  for (int k = 0; k < 5; ++k) traj.on_state(k, 0.1 * k, Vec3(d[k], 0.0, 0.0));
  EXPECT_DOUBLE_EQ(m.settling_time, 0.3);
  // A last state outside the band: not settled.
  traj.on_state(5, 0.5, Vec3(0.0, 0.11, 0.0));
  EXPECT_TRUE(std::isnan(m.settling_time));
  // The heading counts, wrapped: 2 pi - 0.05 is 0.05 away.
  traj.on_state(6, 0.6, Vec3(0.0, 0.0, 2.0 * M_PI - 0.05));
  EXPECT_DOUBLE_EQ(m.settling_time, 0.6);
}

}  // namespace
}  // namespace dmpc
