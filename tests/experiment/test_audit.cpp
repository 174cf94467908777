#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>

#include "dropout_mpc/experiment/audit.hpp"
#include "support/test_util.hpp"

namespace dmpc {
namespace {

using nlohmann::json;

TEST(Spearman, RanksWithTiesAndDegenerateInputs) {
  EXPECT_DOUBLE_EQ(spearman({1, 2, 3, 4}, {10, 20, 30, 40}), 1.0);
  EXPECT_DOUBLE_EQ(spearman({1, 2, 3, 4}, {4, 3, 2, 1}), -1.0);
  EXPECT_DOUBLE_EQ(spearman({1, 2, 3}, {1, 3, 2}), 0.5);
  // Ties take average ranks: x ranks (0, 1.5, 1.5, 3), y ranks (0, 1, 2, 3): r = 4.5 / sqrt(4.5 * 5).
  EXPECT_NEAR(spearman({1, 2, 2, 5}, {1, 2, 3, 4}), 4.5 / std::sqrt(4.5 * 5.0), 1e-15);
  EXPECT_TRUE(std::isnan(spearman({1}, {2})));
  EXPECT_TRUE(std::isnan(spearman({1, 1, 1}, {1, 2, 3})));
}

// A short parking run (1 s, M = 3) with box_ddp, in a directory of the calling test's own (CTest
// runs the tests in parallel processes).
std::string short_run(const std::string& warm_start = "own") {
  const std::string dir = test::temp_dir("audit_" + warm_start);
  std::filesystem::copy_file(test::source_dir() + "/data/jackal_mlp.json", dir + "/w.json");
  const auto r = test::run_dmpc("run --config configs/parking.json --weights " + dir + "/w.json --out " + dir +
                                "/run --set scenario.max_time=1.0 --set ensemble.M=3 --set mpc.solver.method=box_ddp "
                                "--set ensemble.warm_start=" +
                                warm_start);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  return dir;
}

TEST(Audit, WritesOneRowPerSolveWithTheStatedGapsAndAJsonSummary) {
  const std::string run = short_run() + "/run";
  const auto r = test::run_dmpc("audit " + run + " --every 2 --restarts 2");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("median_rel_gap"), std::string::npos) << r.output;
  for (const std::string ctrl : {"neural_mpc", "dropout_mpc"}) {
    const auto t = test::read_text_csv(run + "/" + ctrl + "/audit.csv");
    EXPECT_EQ(t.header, (std::vector<std::string>{"step", "member", "cost", "local_cost", "multistart_cost", "rel_gap",
                                                  "rel_gap_multistart", "du0", "obstacle_violation",
                                                  "local_obstacle_violation", "polish_cost", "rel_gap_polish"}));
    const json a = json::parse(test::slurp(run + "/" + ctrl + "/audit.json"));
    const int solves = ctrl == "dropout_mpc" ? 4 : 1;
    EXPECT_EQ(a["steps_audited"].get<long long>(), 5);  // steps 0, 2, 4, 6, 8 of 10
    EXPECT_EQ(t.rows.size(), static_cast<std::size_t>(5 * solves));
    for (const auto& row : t.rows) {
      EXPECT_EQ(std::stoll(row[0]) % 2, 0);
      const double c = std::stod(row[2]), l = std::stod(row[3]), m = std::stod(row[4]);
      EXPECT_LE(m, l);  // the multistart reference includes the local one
      EXPECT_DOUBLE_EQ(std::stod(row[5]), (c - l) / l);
      EXPECT_DOUBLE_EQ(std::stod(row[6]), (c - m) / m);
      EXPECT_GE(std::stod(row[7]), 0.0);
    }
    for (const char* k : {"median_rel_gap", "p95_rel_gap", "max_rel_gap", "median_rel_gap_multistart",
                          "p95_rel_gap_multistart", "max_rel_gap_multistart", "median_spearman", "median_weight_l1"})
      EXPECT_TRUE(a.contains(k)) << k;
    if (ctrl == "dropout_mpc") {
      EXPECT_TRUE(a["median_spearman"].is_number());
      EXPECT_TRUE(a["median_weight_l1"].is_number());
    }
  }
  // The full network's box_ddp solves are converged: where SLSQP's tight re-solve from the same
  // start lands in the same minimum, the gap is at rounding level. (Where it lands in another,
  // lower one the gap is that basin's; which happens at 2-3 of these 5 steps, and changes with
  // any change of rounding in either solver: it is not a test of convergence.)
  const auto nn = test::read_text_csv(run + "/neural_mpc/audit.csv");
  double min_gap = INFINITY;
  for (const auto& row : nn.rows) min_gap = std::min(min_gap, std::stod(row[5]));
  EXPECT_LT(std::abs(min_gap), 1e-9);
}

// The polish gap is the test of convergence the local gap is not (issue 47): tight solvers
// started from the run's own solution lower a converged solve's cost by nothing, and an
// unconverged one's (two box_ddp iterations) by more than 1e-6 at some solve.
TEST(Audit, ThePolishGapIsZeroForConvergedSolvesAndCatchesUnconvergedOnes) {
  const std::string dir = short_run();
  auto r = test::run_dmpc("audit " + dir + "/run --every 2 --restarts 0");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const std::string ctrl : {"neural_mpc", "dropout_mpc"}) {
    const auto t = test::read_text_csv(dir + "/run/" + ctrl + "/audit.csv");
    for (const auto& row : t.rows) {
      const double c = std::stod(row[t.col("cost")]), p = std::stod(row[t.col("polish_cost")]);
      EXPECT_DOUBLE_EQ(std::stod(row[t.col("rel_gap_polish")]), (c - p) / p);
      EXPECT_LT(std::stod(row[t.col("rel_gap_polish")]), 1e-8) << ctrl << " step " << row[0] << " member " << row[1];
    }
    const json a = json::parse(test::slurp(dir + "/run/" + ctrl + "/audit.json"));
    EXPECT_LT(a["p95_rel_gap_polish"].get<double>(), 1e-8) << ctrl;
  }
  r = test::run_dmpc("run --config configs/parking.json --weights " + dir + "/w.json --out " + dir +
                     "/cut --set scenario.max_time=1.0 --set ensemble.M=3 --set mpc.solver.box_ddp.max_iter=2");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = test::run_dmpc("audit " + dir + "/cut --every 2 --restarts 0");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json a = json::parse(test::slurp(dir + "/cut/dropout_mpc/audit.json"));
  EXPECT_GT(a["max_rel_gap_polish"].get<double>(), 1e-6);
}

// The local reference re-solves from the start the run's solve used, whatever the warm start:
// box_ddp from that start reproduces the run's cost, so no gap is negative. (Audits once took the
// member's own previous solution as the start, also for warm starts that replace it: with
// full_network, 16 of 66 parking gaps came out negative, down to -9 %.)
TEST(Audit, ReSolvesFromTheStartTheRunUsedForEveryWarmStart) {
  for (const std::string warm : {"own", "full_network", "feedback"}) {
    const std::string run = short_run(warm) + "/run";
    const auto r = test::run_dmpc("audit " + run + " --every 1 --restarts 0");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const auto t = test::read_text_csv(run + "/dropout_mpc/audit.csv");
    EXPECT_EQ(t.rows.size(), 40u) << warm;  // 10 steps x (full network + 3 members)
    for (const auto& row : t.rows)
      EXPECT_GE(std::stod(row[5]), 0.0) << warm << ": step " << row[0] << ", member " << row[1];
  }
}

// Discordant voter pairs (the run's costs order two members one way, the local references the
// other), split by whether both members' runs stopped in their reference's basin. Budgeted SLSQP
// (15 evaluations) leaves the members far from converged, so its votes have discordant pairs;
// their count is recomputed here from audit.csv.
TEST(Audit, SplitsTheDiscordantPairsIntoSameAndAnotherBasin) {
  const std::string dir = test::temp_dir("audit_basin");
  const auto r = test::run_dmpc("run --config configs/parking.json --out " + dir +
                                "/run --set scenario.max_time=1.0 --set ensemble.M=6 --set mpc.solver.method=slsqp");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto a = test::run_dmpc("audit " + dir + "/run --every 1 --restarts 0");
  ASSERT_EQ(a.exit_code, 0) << a.output;
  const json j = json::parse(test::slurp(dir + "/run/dropout_mpc/audit.json"));
  const auto t = test::read_text_csv(dir + "/run/dropout_mpc/audit.csv");
  std::map<std::string, std::vector<std::pair<double, double>>> by_step;  // step -> (cost, local) of members
  for (const auto& row : t.rows)
    if (row[1] != "nn") by_step[row[0]].emplace_back(std::stod(row[2]), std::stod(row[3]));
  long long pairs = 0, disc = 0;
  for (const auto& [step, m] : by_step)
    for (std::size_t i = 0; i < m.size(); ++i)
      for (std::size_t k = i + 1; k < m.size(); ++k) {
        ++pairs;
        disc += (m[i].first - m[k].first) * (m[i].second - m[k].second) < 0;
      }
  EXPECT_EQ(j["voter_pairs"].get<long long>(), pairs);  // every member voted: 10 steps x 15 pairs
  EXPECT_EQ(pairs, 150);
  EXPECT_EQ(j["discordant_pairs"].get<long long>(), disc);
  EXPECT_GT(disc, 0);
  EXPECT_EQ(j["discordant_same_basin"].get<long long>() + j["discordant_another_basin"].get<long long>(), disc);
  // The neural MPC controller has no vote.
  const json n = json::parse(test::slurp(dir + "/run/neural_mpc/audit.json"));
  EXPECT_TRUE(n["discordant_pairs"].is_null());
}

TEST(Audit, RefusesARunItCannotAudit) {
  const std::string base = short_run();
  const std::string src = base + "/run";
  auto copy = [&](const std::string& tag) {
    const std::string d = base + "/" + tag;
    std::filesystem::remove_all(d);
    std::filesystem::copy(src, d, std::filesystem::copy_options::recursive);
    return d;
  };
  auto refused = [&](const std::string& d, const std::string& expected) {
    const auto r = test::run_dmpc("audit " + d);
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find(expected), std::string::npos) << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
  };
  const std::string missing = copy("missing");
  std::filesystem::remove(missing + "/dropout_mpc/solves.csv");
  refused(missing, missing + ": not a complete run directory (summary.json stands without dropout_mpc/solves.csv)");
  const std::string tampered = copy("tampered");
  std::string solves = test::slurp(tampered + "/neural_mpc/solves.csv");
  const auto line2 = solves.find('\n') + 1;
  const auto cost_field = [&] {  // the 6th field of the first data row
    std::size_t p = line2;
    for (int i = 0; i < 5; ++i) p = solves.find(',', p) + 1;
    return p;
  }();
  solves = solves.substr(0, cost_field) + "1" + solves.substr(cost_field);
  test::write_text(tampered + "/neural_mpc/solves.csv", solves);
  refused(tampered, "the replay gives cost");
  refused(base + "/nowhere", "error: " + base + "/nowhere: does not exist\n");
  // Last, as they change the weights file that the other cases use. Metadata only (the file's
  // bytes, not its network): still auditable.
  test::write_text(base + "/w.json", test::slurp(base + "/w.json") + " ");
  EXPECT_EQ(test::run_dmpc("audit " + copy("respaced") + " --every 4 --restarts 0").exit_code, 0);
  // Another network: refused.
  json w = json::parse(test::slurp(base + "/w.json"));
  w.erase("calibration");
  w["layers"][1]["bias"][0] = w["layers"][1]["bias"][0].get<double>() + 1e-6;
  test::write_text(base + "/w.json", w.dump());
  refused(copy("changed"), "the network changed since the run");
}

// With obstacles, audit.csv has each solve's worst obstacle violation (the run's, as solves.csv
// recorded it, and its local reference's), the cautious controller is audited under its margins,
// and scenario_mpc (one NLP over all members) is left out as oracle_mpc is.
TEST(Audit, ObstacleRunsReportEachSolvesWorstViolation) {
  const std::string dir = test::temp_dir("audit_obst");
  const auto r = test::run_dmpc(
      "run --config configs/obstacles/close_pass.json --set ensemble.M=3 "
      "--set 'controllers=[\"cautious_dropout_mpc\",\"scenario_mpc\"]' "
      "--set scenario.max_time=1.0 --out " +
      dir + "/run");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto a = test::run_dmpc("audit " + dir + "/run --every 3 --restarts 1");
  ASSERT_EQ(a.exit_code, 0) << a.output;
  EXPECT_FALSE(std::filesystem::exists(dir + "/run/scenario_mpc/audit.json"));
  const auto t = test::read_text_csv(dir + "/run/cautious_dropout_mpc/audit.csv");
  const auto solves = test::read_text_csv(dir + "/run/cautious_dropout_mpc/solves.csv");
  ASSERT_FALSE(t.rows.empty());
  double worst = 0.0;
  for (const auto& row : t.rows) {
    // The run's violation is the one solves.csv recorded for that step and member.
    bool found = false;
    for (const auto& s : solves.rows)
      if (s[solves.col("step")] == row[t.col("step")] && s[solves.col("member")] == row[t.col("member")]) {
        EXPECT_EQ(std::stod(s[solves.col("obstacle_violation")]), std::stod(row[t.col("obstacle_violation")]));
        found = true;
      }
    EXPECT_TRUE(found);
    worst = std::max(worst, std::stod(row[t.col("obstacle_violation")]));
    EXPECT_GE(std::stod(row[t.col("local_obstacle_violation")]), 0.0);
  }
  const json aj = json::parse(test::slurp(dir + "/run/cautious_dropout_mpc/audit.json"));
  EXPECT_EQ(aj["max_obstacle_violation"].get<double>(), worst);
}

}  // namespace
}  // namespace dmpc
