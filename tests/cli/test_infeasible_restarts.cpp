// box_ddp's restarts after an infeasible augmented Lagrangian (restart_at_corners, issue 47): on
// blocked_path, neural MPC's solves that used to stall at the penalty cap (8 of 35 `roundoff`
// at seed 0) end converged and feasible from a corner of the input box, or say `infeasible`;
// none stalls, each status agrees with its own obstacle_violation column, and the summary
// counts the infeasible ones.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "support/test_util.hpp"

namespace dmpc {
namespace {

TEST(InfeasibleRestarts, BlockedPathSolvesEndFeasibleOrSayInfeasible) {
  const std::string dir = test::temp_dir("infeasible_restarts");
  const auto r = test::run_dmpc(
      "run --config configs/obstacles/blocked_path.json --seed 0 --set "
      "'controllers=[\"neural_mpc\"]' --out " +
      dir + "/run");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto s = test::read_text_csv(dir + "/run/neural_mpc/solves.csv");
  int ok = 0, infeasible = 0;
  for (const auto& row : s.rows) {
    const std::string& st = row[s.col("status")];
    const double v = std::stod(row[s.col("obstacle_violation")]);
    if (st == "ok") {
      ++ok;
      EXPECT_LE(v, 1e-3) << row[s.col("step")];
    } else {
      EXPECT_EQ(st, "infeasible") << row[s.col("step")];
      EXPECT_GT(v, 1e-3) << row[s.col("step")];
      ++infeasible;
    }
  }
  // Measured: 52 ok and 1 infeasible (53 steps; the feasible plans go round the margin).
  EXPECT_GE(ok, static_cast<int>(0.9 * static_cast<double>(s.rows.size())));
  const auto summary = nlohmann::json::parse(test::slurp(dir + "/run/summary.json"));
  EXPECT_EQ(summary["controllers"]["neural_mpc"]["infeasible_solves"].get<int>(), infeasible);
  // Below 99 % converged, the warning says how many of the rest are infeasible.
  ASSERT_GT(infeasible, 0);
  bool named = false;
  for (const auto& w : summary["warnings"])
    named = named || w.get<std::string>().find(std::to_string(infeasible) + " of them infeasible") != std::string::npos;
  EXPECT_TRUE(named) << summary["warnings"].dump();
}

}  // namespace
}  // namespace dmpc
