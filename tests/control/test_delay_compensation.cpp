// control.delay: the controller predicts the measured state forward over the declared delay with
// the commands already sent and its own model (DelayPrediction), and solves from there; the closed loop scores each
// prediction against the state it is of. On a plant with that delay, the uncompensated controllers
// fail and the compensated ones reach the goal.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "dropout_mpc/control/delay_compensation.hpp"
#include "dropout_mpc/mpc/dynamics.hpp"
#include "support/test_util.hpp"

namespace dmpc {
namespace {

using nlohmann::json;

TEST(DelayPrediction, PredictsUnderTheCommandsAlreadySentOldestFirst) {
  const double T = 0.1;
  DelayPredictionT<3> d(std::make_unique<UnicycleDynamics>(0.9, 0.8), Integrator::RK4, T, 2);
  UnicycleDynamics model(0.9, 0.8);
  const Vec3 x0(0.2, -0.1, 0.4), x1(0.3, 0.0, 0.5), x2(0.35, 0.1, 0.45);
  const Vec2 u0(0.5, 0.3), u1(0.6, 0.1);
  // Step 0: at rest before the first command, so two periods of zero command: no motion.
  EXPECT_EQ(d.predict(x0), x0);
  d.sent(u0);
  // Step 1: the commands in flight are (0, u_0), oldest first.
  Vec3 want = model.step(Integrator::RK4, T, x1, Vec2::Zero(), nullptr, nullptr);
  want = model.step(Integrator::RK4, T, want, u0, nullptr, nullptr);
  EXPECT_EQ(d.predict(x1), want);
  d.sent(u1);
  // Step 2: (u_0, u_1).
  want = model.step(Integrator::RK4, T, model.step(Integrator::RK4, T, x2, u0, nullptr, nullptr), u1, nullptr, nullptr);
  EXPECT_EQ(d.predict(x2), want);
  // The negative control: the other order of the commands is a different state.
  const Vec3 swapped =
      model.step(Integrator::RK4, T, model.step(Integrator::RK4, T, x2, u1, nullptr, nullptr), u0, nullptr, nullptr);
  EXPECT_GT((swapped - want).norm(), 1e-6);
  // reset: the commands in flight are zero again.
  d.reset();
  EXPECT_EQ(d.predict(x2), x2);
}

// Over (x, y, theta, v_b, omega_b) the velocity state moves too: a robot at rest under commands
// in flight speeds up through its lag, and one already moving keeps moving under zero commands.
TEST(DelayPrediction, CarriesTheVelocityStateOverTheDelay) {
  const double T = 0.1;
  const Vec2 tau(0.2, 0.4);
  DelayPredictionT<5> d(std::make_unique<LagUnicycleDynamics>(1.0, 1.0, tau, T), Integrator::Euler, T, 3);
  LagUnicycleDynamics model(1.0, 1.0, tau, T);
  Vec5 moving;
  moving << 0.0, 0.0, 0.0, 0.8, 0.5;
  // Three zero commands in flight: the lag decays the velocity state, the pose moves with it.
  Vec5 want = moving;
  for (int i = 0; i < 3; ++i) want = model.step(Integrator::Euler, T, want, Vec2::Zero(), nullptr, nullptr);
  const Vec5 got = d.predict(moving);
  EXPECT_EQ(got, want);
  EXPECT_GT(got[0], 0.1);
  EXPECT_LT(got[3], 0.8);
  EXPECT_GT(got[3], 0.0);
  const Vec2 u(1.0, -0.5);
  for (int i = 0; i < 3; ++i) d.sent(u);
  Vec5 rest = Vec5::Zero();
  want = rest;
  for (int i = 0; i < 3; ++i) want = model.step(Integrator::Euler, T, want, u, nullptr, nullptr);
  EXPECT_EQ(d.predict(rest), want);
  EXPECT_GT(want[3], 0.5);
  EXPECT_LT(want[4], -0.1);
}

TEST(DelayCompensated, ReachesTheGoalOnADelayedPlantWhereTheUncompensatedControllersFail) {
  const std::string dir = test::temp_dir("delay");
  const std::string run =
      "run --config configs/point_goal.json --set plant.delay=0.3 --set "
      "'controllers=[\"neural_mpc\",\"dropout_mpc\",\"oracle_mpc\"]' ";
  auto r = test::run_dmpc(run + "--out " + dir + "/plain");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = test::run_dmpc(run + "--set control.delay=0.3 --out " + dir + "/compensated");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json plain = json::parse(test::slurp(dir + "/plain/summary.json"));
  const json comp = json::parse(test::slurp(dir + "/compensated/summary.json"));
  for (const char* c : {"neural_mpc", "dropout_mpc", "oracle_mpc"}) {
    EXPECT_FALSE(plain["controllers"][c]["reached_goal"].get<bool>()) << c;
    EXPECT_TRUE(comp["controllers"][c]["reached_goal"].get<bool>()) << c;
    // Each prediction is scored against the state it is of (the state one period after its
    // command acts): the oracle's and the ensemble's errors stay at the noise's scale, far below
    // the 0.2 m the robot moves over the delay and the step after it.
    const json m = json::parse(test::slurp(dir + "/compensated/" + c + "/metrics.json"));
    const json& rmse = m["calibration"]["rmse"];
    if (std::string(c) != "neural_mpc") {
      for (int j = 0; j < 2; ++j) EXPECT_LT(rmse[j].get<double>(), 0.02) << c << " " << j;
    }
    // The first three steps predict no state of the run (the commands before it were rest).
    const auto traj = test::read_text_csv(dir + "/compensated/" + std::string(c) + "/trajectory.csv");
    const auto unc = test::read_text_csv(dir + "/compensated/" + std::string(c) + "/uncertainty.csv");
    EXPECT_EQ(unc.rows.size() + 3, traj.rows.size() - 1) << c;
    EXPECT_EQ(unc.rows.front()[unc.col("step")], "3") << c;
  }
  // A delay that is not whole control periods is refused, naming the key.
  r = test::run_dmpc(run + "--set control.delay=0.15 --out " + dir + "/bad");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("control.delay: expected a whole number of control periods (0.1 s each), got 0.15 s"),
            std::string::npos)
      << r.output;
  // audit replays the compensated run (the replay reproduces every recorded cost) and re-solves
  // each solve from the state it solved from, the prediction over the delay: the references meet
  // the run's converged solves (re-solved from the measured poses instead, the median gap is -0.47).
  r = test::run_dmpc("audit " + dir + "/compensated --every 5 --restarts 0");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* c : {"neural_mpc", "dropout_mpc"}) {
    const json a = json::parse(test::slurp(dir + "/compensated/" + c + "/audit.json"));
    EXPECT_GT(a["steps_audited"].get<int>(), 3) << c;
    EXPECT_LT(std::abs(a["median_rel_gap"].get<double>()), 1e-3) << c;
  }
}

// A run directory written before plant.time_constant, plant.delay and control.delay existed
// loads (audit reads it with their defaults, which are what it ran); any other key missing is
// still an error.
TEST(DelayCompensated, RunDirectoriesWrittenBeforeTheDelayKeysStillLoad) {
  const std::string dir = test::temp_dir("old_run");
  auto r = test::run_dmpc(
      "run --config configs/parking.json --set scenario.max_time=1 --set "
      "'controllers=[\"neural_mpc\"]' --out " +
      dir + "/run");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  json cfg = json::parse(test::slurp(dir + "/run/config.json"));
  cfg["plant"].erase("time_constant");
  cfg["plant"].erase("delay");
  cfg["control"].erase("delay");
  test::write_text(dir + "/run/config.json", cfg.dump(2));
  r = test::run_dmpc("audit " + dir + "/run --every 5 --restarts 0");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  cfg["mpc"].erase("horizon");
  test::write_text(dir + "/run/config.json", cfg.dump(2));
  r = test::run_dmpc("audit " + dir + "/run --every 5 --restarts 0");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("config.json: mpc.horizon: missing"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace dmpc
