// The plant's optional actuator dynamics (issue 37): a first-order lag per channel after a pure
// delay, both after the saturation; and none by default, bit for bit the kinematic plant.
#include <gtest/gtest.h>

#include <cmath>

#include "dropout_mpc/experiment/config.hpp"
#include "dropout_mpc/plant/plant.hpp"
#include "dropout_mpc/util/error.hpp"
#include "support/test_util.hpp"

namespace dmpc {
namespace {

TEST(Actuator, NoneIsTheKinematicPlantBitForBit) {
  PlantParams p;  // the run defaults: slip and noise on, no actuator dynamics
  p.seed = 7;
  Plant plant(p, Vec3(0.1, -0.2, 0.3));
  Vec3 x = plant.state();
  for (int s = 0; s < 20; ++s) {
    const Vec2 u(std::sin(0.3 * s) * 3.0, std::cos(0.2 * s) * 5.0);  // beyond the limits at times
    plant.advance(u, static_cast<std::uint64_t>(10 * s), 10);
    x = plant_advance(p, x, u, static_cast<std::uint64_t>(10 * s), 10);
    ASSERT_EQ(plant.state(), x) << s;
    EXPECT_EQ(plant.realized(), saturate(u, p.u_limit));
  }
}

TEST(Actuator, TheLagIsFirstOrderAndTheDelayHoldsTheCommandBack) {
  PlantParams p = test::ideal_plant();
  p.dt = 0.01;
  p.time_constant = Vec2(0.3, 0.0);  // v lags, omega does not
  Plant plant(p, Vec3::Zero());
  plant.advance(Vec2(1.0, 0.0), 0, 30);  // t = tau
  EXPECT_NEAR(plant.realized()[0], 1.0 - std::exp(-1.0), 1e-12);
  // The distance: each plant step moves r_k dt, r_k = 1 - a^k, a = exp(-dt / tau), so n dt -
  // dt a (1 - a^n) / (1 - a); the continuous t - tau (1 - exp(-t / tau)) is within a step of it.
  const double a = std::exp(-0.01 / 0.3);
  const double travelled = 0.3 - 0.01 * a * (1.0 - std::pow(a, 30)) / (1.0 - a);
  EXPECT_NEAR(plant.state()[0], travelled, 1e-12);
  EXPECT_NEAR(travelled, 0.3 - 0.3 * (1.0 - std::exp(-1.0)), 0.01);
  // omega has no lag: it acts at once.
  Plant turn(p, Vec3::Zero());
  turn.advance(Vec2(0.0, 0.5), 0, 1);
  EXPECT_EQ(turn.realized()[1], 0.5);
  // A delay of 5 plant steps: nothing moves for 5 steps; then it is the undelayed plant, late.
  PlantParams d = test::ideal_plant();
  d.dt = 0.01;
  d.delay = 0.05;
  Plant late(d, Vec3::Zero()), now(test::ideal_plant(), Vec3::Zero());
  late.advance(Vec2(1.0, 0.2), 0, 5);
  EXPECT_EQ(late.state(), Vec3::Zero());
  late.advance(Vec2(1.0, 0.2), 5, 20);
  PlantParams ideal = test::ideal_plant();
  ideal.dt = 0.01;
  Plant prompt(ideal, Vec3::Zero());
  prompt.advance(Vec2(1.0, 0.2), 0, 20);
  EXPECT_EQ(late.state(), prompt.state());
  // The saturation comes before the lag: a command beyond the limit is cut, then lagged.
  PlantParams sat = test::ideal_plant();
  sat.dt = 0.01;
  sat.time_constant = Vec2(0.1, 0.1);
  Plant s(sat, Vec3::Zero());
  s.advance(Vec2(10.0, -10.0), 0, 1000);
  EXPECT_NEAR(s.realized()[0], sat.u_limit[0], 1e-12);
  EXPECT_NEAR(s.realized()[1], -sat.u_limit[1], 1e-12);
}

TEST(Actuator, TheConfigRefusesADelayThatIsNotWholePlantStepsAndANegativeTimeConstant) {
  EXPECT_EQ(test::error_of([] { load_experiment_config("", {"plant.delay=0.015"}); }),
            "(defaults) with --set: plant.delay: expected a whole number of plant steps (0.01 s each), got 0.015 s");
  EXPECT_NE(test::error_of([] {
              load_experiment_config("", {"plant.time_constant=[-0.1, 0.0]"});
            }).find("plant.time_constant"),
            std::string::npos);
  const ExperimentConfig c = load_experiment_config("", {"plant.delay=0.05", "plant.time_constant=[0.34, 0.34]"});
  EXPECT_EQ(c.plant.delay_steps(), 5);
  EXPECT_EQ(c.plant.time_constant, Vec2(0.34, 0.34));
}

}  // namespace
}  // namespace dmpc
