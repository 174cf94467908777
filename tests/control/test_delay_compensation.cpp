// control.delay: the controller predicts the measured state forward over the declared delay with
// the commands already sent and its own model, and solves from there; the closed loop scores each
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

/// Records the states it is asked to solve from and answers with a fixed sequence of commands.
class Recorder final : public Controller {
 public:
  std::vector<Vec3> seen;
  int resets = 0;
  StepOutcome step(long long step, const Vec3& x, bool) override {
    seen.push_back(x);
    StepOutcome o;
    o.u = Vec2(0.5 + 0.1 * static_cast<double>(step), 0.3 - 0.2 * static_cast<double>(step));
    return o;
  }
  void reset() override { ++resets; }
  int threads() const override { return 1; }
};

TEST(DelayCompensated, SolvesFromTheStatePredictedUnderTheCommandsAlreadySent) {
  auto rec = std::make_unique<Recorder>();
  Recorder* r = rec.get();
  const double T = 0.1;
  DelayCompensated c(std::move(rec), std::make_unique<UnicycleDynamics>(0.9, 0.8), Integrator::RK4, T, 2);
  UnicycleDynamics model(0.9, 0.8);
  const Vec3 x0(0.2, -0.1, 0.4), x1(0.3, 0.0, 0.5), x2(0.35, 0.1, 0.45);
  std::vector<Vec2> sent;
  for (const Vec3& x : {x0, x1, x2}) sent.push_back(c.step(static_cast<long long>(sent.size()), x, false).u);
  ASSERT_EQ(r->seen.size(), 3u);
  // Step 0: at rest before the first command, so two periods of zero command: no motion.
  EXPECT_EQ(r->seen[0], x0);
  // Step 1: the commands in flight are (0, u_0), oldest first.
  Vec3 want = model.step(Integrator::RK4, T, x1, Vec2::Zero(), nullptr, nullptr);
  want = model.step(Integrator::RK4, T, want, sent[0], nullptr, nullptr);
  EXPECT_EQ(r->seen[1], want);
  // Step 2: (u_0, u_1).
  want = model.step(Integrator::RK4, T, model.step(Integrator::RK4, T, x2, sent[0], nullptr, nullptr), sent[1], nullptr,
                    nullptr);
  EXPECT_EQ(r->seen[2], want);
  EXPECT_EQ(c.solved_from(), want);
  // The negative control: the other order of the commands is a different state.
  const Vec3 swapped = model.step(Integrator::RK4, T, model.step(Integrator::RK4, T, x2, sent[1], nullptr, nullptr),
                                  sent[0], nullptr, nullptr);
  EXPECT_GT((swapped - want).norm(), 1e-6);
  // reset: the inner controller's too, and the commands in flight are zero again.
  c.reset();
  EXPECT_EQ(r->resets, 2);  // once at construction, once now
  c.step(0, x2, false);
  EXPECT_EQ(r->seen.back(), x2);
}

TEST(DelayCompensated, ReachesTheGoalOnADelayedPlantWhereTheUncompensatedControllersFail) {
  const std::string dir = test::temp_dir("delay");
  const std::string run = "run --config configs/point_goal.json --set plant.delay=0.3 --set "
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
  // A delay that is not whole control periods is refused, naming the key; audit refuses the run.
  r = test::run_dmpc(run + "--set control.delay=0.15 --out " + dir + "/bad");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("control.delay: expected a whole number of control periods (0.1 s each), got 0.15 s"),
            std::string::npos)
      << r.output;
  r = test::run_dmpc("audit " + dir + "/compensated");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("control.delay: the run solved from states predicted over the delay"), std::string::npos)
      << r.output;
}

// A run directory written before plant.time_constant, plant.delay and control.delay existed
// loads (audit reads it with their defaults, which are what it ran); any other key missing is
// still an error.
TEST(DelayCompensated, RunDirectoriesWrittenBeforeTheDelayKeysStillLoad) {
  const std::string dir = test::temp_dir("old_run");
  auto r = test::run_dmpc("run --config configs/parking.json --set scenario.max_time=1 --set "
                          "'controllers=[\"neural_mpc\"]' --out " + dir + "/run");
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
