// Obstacle runs end to end (issue 25): every shipped obstacle scenario with the oracle, the
// plant's contact as a failure, the cautious and scenario controllers' records, the sweep's columns.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "support/test_util.hpp"

namespace dmpc {
namespace {

using nlohmann::json;

double clearance_of(const json& cfg, double x, double y) {
  double c = INFINITY;
  const double r = cfg["plant"]["radius"].get<double>();
  for (const auto& o : cfg["scenario"]["obstacles"])
    c = std::min(c, std::hypot(x - o["center"][0].get<double>(), y - o["center"][1].get<double>()) -
                        o["radius"].get<double>() - r);
  return c;
}

class ObstacleScenario : public ::testing::TestWithParam<const char*> {};

// The oracle reaches every shipped obstacle scenario without contact, and the reported minimum
// clearance is the trajectory's.
TEST_P(ObstacleScenario, OracleReachesTheGoalWithoutContact) {
  const std::string name = GetParam();
  const std::string dir = test::temp_dir("obst_" + name) + "/run";
  const auto r = test::run_dmpc("run --config configs/obstacles/" + name +
                                ".json --set 'controllers=[\"oracle_mpc\"]' --seed 3 --out " + dir);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json m = json::parse(test::slurp(dir + "/oracle_mpc/metrics.json"));
  const json cfg = json::parse(test::slurp(dir + "/config.json"));
  EXPECT_TRUE(m["reached_goal"].get<bool>());
  EXPECT_FALSE(m["collided"].get<bool>());
  EXPECT_TRUE(m["contact_time"].is_null());
  const auto traj = test::read_text_csv(dir + "/oracle_mpc/trajectory.csv");
  double lowest = INFINITY;
  for (const auto& row : traj.rows) lowest = std::min(lowest, clearance_of(cfg, std::stod(row[2]), std::stod(row[3])));
  // The trajectory holds the states at control steps; the plant's clearance is over every plant step.
  EXPECT_LE(m["min_clearance"].get<double>(), lowest + 1e-12);
  EXPECT_GE(m["min_clearance"].get<double>(), 0.0);
  // The predicted footprints may enter the safety margin (the plant's noise can put the robot
  // inside it, and then knot 1 cannot be clear of it), never the obstacle itself.
  const auto solves = test::read_text_csv(dir + "/oracle_mpc/solves.csv");
  const std::size_t c = solves.col("obstacle_violation");
  const double margin = cfg["mpc"]["obstacle_margin"].get<double>();
  for (const auto& row : solves.rows) EXPECT_LT(std::stod(row[c]), margin);
}

INSTANTIATE_TEST_SUITE_P(Shipped, ObstacleScenario,
                         ::testing::Values("parking_between_cars", "corridor_pillar", "narrow_gap", "close_pass",
                                           "blocked_path", "parking_reverse_in"));

// A plant pushed by large noise hits the obstacle: the run stops there, as a failure, and says when.
TEST(ObstacleRun, ContactEndsTheRunAsAFailureAtTheContactState) {
  const std::string dir = test::temp_dir("obst_contact") + "/run";
  const auto r = test::run_dmpc(
      "run --config configs/obstacles/close_pass.json --set 'controllers=[\"neural_mpc\"]' "
      "--set 'plant.noise_std=[1.5,1.5,0.5]' --set ensemble.M=2 --out " +
      dir);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json m = json::parse(test::slurp(dir + "/neural_mpc/metrics.json"));
  const json cfg = json::parse(test::slurp(dir + "/config.json"));
  ASSERT_TRUE(m["collided"].get<bool>());
  EXPECT_FALSE(m["reached_goal"].get<bool>());
  const auto traj = test::read_text_csv(dir + "/neural_mpc/trajectory.csv");
  const auto& last = traj.rows.back();
  EXPECT_DOUBLE_EQ(std::stod(last[1]), m["contact_time"].get<double>());
  const double c_last = clearance_of(cfg, std::stod(last[2]), std::stod(last[3]));
  EXPECT_LT(c_last, 0.0);
  EXPECT_NEAR(m["min_clearance"].get<double>(), c_last, 1e-12);
  // Every earlier state was clear.
  for (std::size_t i = 0; i + 1 < traj.rows.size(); ++i)
    EXPECT_GE(clearance_of(cfg, std::stod(traj.rows[i][2]), std::stod(traj.rows[i][3])), 0.0) << i;
  const json s = json::parse(test::slurp(dir + "/summary.json"));
  EXPECT_EQ(s["controllers"]["neural_mpc"]["collided"], true);
}

// The cautious controller records its margins, scenario MPC its one solve per step; both are
// byte-identical on one and two threads; the sweep's summary.csv carries the obstacle metrics.
TEST(ObstacleRun, CautiousAndScenarioControllersRecordTheirSolvesAndAreThreadIndependent) {
  const std::string base = test::temp_dir("obst_ctrl");
  const std::string common =
      "--config configs/obstacles/close_pass.json "
      "--set 'controllers=[\"cautious_dropout_mpc\",\"scenario_mpc\"]' --set ensemble.M=4 "
      "--set scenario.max_time=1.5 ";
  for (const char* t : {"1", "2"}) {
    const auto r = test::run_dmpc("run " + common + "--set ensemble.threads=" + t + " --out " + base + "/t" + t);
    ASSERT_EQ(r.exit_code, 0) << r.output;
  }
  for (const char* f : {"cautious_dropout_mpc/inputs.csv", "cautious_dropout_mpc/solves.csv", "scenario_mpc/inputs.csv",
                        "scenario_mpc/uncertainty.csv"})
    EXPECT_EQ(test::slurp(base + "/t1/" + f), test::slurp(base + "/t2/" + f)) << f;
  const json mc = json::parse(test::slurp(base + "/t1/cautious_dropout_mpc/metrics.json"));
  ASSERT_TRUE(mc.contains("cautious_margins"));
  EXPECT_GT(mc["cautious_margins"]["max"].get<double>(), 0.0);
  const auto sv = test::read_text_csv(base + "/t1/scenario_mpc/solves.csv");
  ASSERT_FALSE(sv.rows.empty());
  for (const auto& row : sv.rows) EXPECT_EQ(row[sv.col("member")], "scenario");
  const auto mem = test::read_text_csv(base + "/t1/scenario_mpc/members.csv");
  EXPECT_TRUE(mem.rows.empty());  // no vote

  const std::string sw = base + "/sweep";
  const auto r = test::run_dmpc(
      "sweep --base configs/obstacles/close_pass.json --seeds 0 "
      "--set 'controllers=[\"neural_mpc\",\"cautious_dropout_mpc\"]' --set ensemble.M=2 "
      "--set scenario.max_time=0.5 --out " +
      sw);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto t = test::read_text_csv(sw + "/summary.csv");
  ASSERT_EQ(t.rows.size(), 1u);
  for (const char* col : {"neural_mpc_collided", "neural_mpc_min_clearance", "cautious_dropout_mpc_contact_time",
                          "cautious_dropout_mpc_max_obstacle_violation"})
    EXPECT_NO_THROW(t.col(col)) << col;
  EXPECT_EQ(t.rows[0][t.col("neural_mpc_collided")], "0");
}

// A weak model's spread makes the tightened corridor infeasible. The cautious solves back off their
// margins (halved, then none) instead of trading the footprint for them: with the paper recipe's
// model, the penalty solution of the infeasible problem drove the robot into the pillar in 19 of
// 20 seeds of the study; with the backoff it passes.
TEST(ObstacleRun, CautiousBacksOffMarginsThatCloseTheCorridorAndPassesThePillar) {
  const std::string dir = test::temp_dir("obst_backoff") + "/run";
  const auto r = test::run_dmpc(
      "run --config configs/obstacles/corridor_pillar.json --weights data/zoo/paper.json "
      "--set ensemble.dropout_p=null --set 'controllers=[\"cautious_dropout_mpc\"]' "
      "--set scenario.max_time=6 --seed 0 --out " +
      dir);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json m = json::parse(test::slurp(dir + "/cautious_dropout_mpc/metrics.json"));
  EXPECT_FALSE(m["collided"].get<bool>());
  EXPECT_TRUE(m["reached_goal"].get<bool>());
  EXPECT_GT(m["cautious_margins"]["solves_backed_off"].get<long long>(), 0);
  const auto sv = test::read_text_csv(dir + "/cautious_dropout_mpc/solves.csv");
  long long full = 0, half = 0, none = 0;
  for (const auto& row : sv.rows) {
    const double s = std::stod(row[sv.col("margin_scale")]);
    full += s == 1.0;
    half += s == 0.5;
    none += s == 0.0;
    // A solve kept at full margins or halved ended feasible under them.
    if (s > 0.0) {
      EXPECT_LE(std::stod(row[sv.col("obstacle_violation")]), 1e-3);
    }
  }
  EXPECT_EQ(full + half + none, static_cast<long long>(sv.rows.size()));
  EXPECT_EQ(half + none, m["cautious_margins"]["solves_backed_off"].get<long long>());
}

}  // namespace
}  // namespace dmpc
