// summary.json's warnings (issue 47), each with a run that should raise it and one that should
// not: a controller that misses the goal, the oracle's miss named as the plant's, more than 1 % of
// a controller's solves unconverged (not for a budgeted solver), and model_range bounds cut below
// half the robot's limits. Also the converged share, the solver and the applied bounds reported.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "support/test_util.hpp"

namespace dmpc {
namespace {

using nlohmann::json;

struct Ran {
  test::CommandResult r;
  json summary;
};

Ran run(const std::string& dir, const std::string& args) {
  Ran x{test::run_dmpc("run --out " + dir + " " + args), {}};
  EXPECT_EQ(x.r.exit_code, 0) << x.r.output;
  x.summary = json::parse(test::slurp(dir + "/summary.json"));
  return x;
}

/// The warnings that contain `part`.
int count(const json& summary, const std::string& part) {
  int n = 0;
  for (const auto& w : summary["warnings"]) n += w.get<std::string>().find(part) != std::string::npos;
  return n;
}

TEST(RunWarnings, AShippedRunThatReachesTheGoalWarnsNothingAndReportsItsSolves) {
  const std::string dir = test::temp_dir("warn_none");
  const Ran x = run(dir + "/run", "--config configs/parking.json --set "
                                  "'controllers=[\"neural_mpc\",\"dropout_mpc\",\"oracle_mpc\"]'");
  EXPECT_EQ(x.summary["warnings"], json::array()) << x.summary["warnings"];
  EXPECT_EQ(x.r.output.find("warning:"), std::string::npos) << x.r.output;
  EXPECT_NE(x.r.output.find("converged solves (share)  1.000           1.000           1.000"), std::string::npos)
      << x.r.output;
  EXPECT_NE(x.r.output.find("input bounds: v [-1.0,1.0], omega [-1.5,1.5] (mpc.input_bounds = \"config\")"),
            std::string::npos) << x.r.output;
  const json m = json::parse(test::slurp(dir + "/run/dropout_mpc/metrics.json"));
  EXPECT_EQ(m["solves"]["converged"], m["solves"]["by_status"]["ok"]);
  EXPECT_EQ(m["solves"]["converged_share"].get<double>(),
            m["solves"]["converged"].get<double>() / m["solves"]["total"].get<double>());
  EXPECT_EQ(m["solves"]["solver"], "box_ddp");
  EXPECT_EQ(m["solves"]["budgeted"], false);
  EXPECT_EQ(m["input_bounds"], json::parse(R"({"v": [-1.0, 1.0], "omega": [-1.5, 1.5], "source": "config"})"));
}

TEST(RunWarnings, AMissIsNamedAndTheOraclesMissIsThePlants) {
  const std::string dir = test::temp_dir("warn_miss");
  const Ran x = run(dir + "/run", "--config configs/parking.json --set scenario.max_time=1 --set "
                                  "'controllers=[\"neural_mpc\",\"oracle_mpc\"]'");
  EXPECT_EQ(count(x.summary, "neural_mpc: did not reach the goal (final position error "), 1) << x.summary["warnings"];
  EXPECT_EQ(count(x.summary, "oracle_mpc, which knows the plant, did not reach the goal"), 1) << x.summary["warnings"];
  EXPECT_EQ(x.summary["warnings"].size(), 2u) << x.summary["warnings"];
  EXPECT_NE(x.r.output.find("warning: oracle_mpc, which knows the plant"), std::string::npos) << x.r.output;
}

TEST(RunWarnings, UnconvergedSolvesAreNamedUnlessTheSolverIsBudgeted) {
  const std::string dir = test::temp_dir("warn_conv");
  // Two box_ddp iterations per solve: most solves end at max_iter (maxeval), not converged.
  Ran x = run(dir + "/cut", "--config configs/point_goal.json --set mpc.solver.box_ddp.max_iter=2 --set "
                            "scenario.max_time=2");
  EXPECT_EQ(count(x.summary, "neural_mpc: "), 2) << x.summary["warnings"];  // the miss, the solves
  EXPECT_EQ(count(x.summary, "% of its solves did not converge"), 2) << x.summary["warnings"];
  EXPECT_LT(x.summary["controllers"]["dropout_mpc"]["converged_share"].get<double>(), 0.99);
  // SLSQP at its budget of 15 evaluations ends many solves at the budget by design: reported as
  // budgeted, not warned.
  x = run(dir + "/slsqp", "--config configs/point_goal.json --set mpc.solver.method=slsqp");
  EXPECT_EQ(x.summary["warnings"], json::array()) << x.summary["warnings"];
  EXPECT_LT(x.summary["controllers"]["dropout_mpc"]["converged_share"].get<double>(), 0.99);
  EXPECT_EQ(x.summary["controllers"]["dropout_mpc"]["solver"],
            json::parse(R"({"method": "slsqp", "budget_evaluations": 15})"));
  EXPECT_NE(x.r.output.find("solver (eval budget)      slsqp (15)      slsqp (15)"), std::string::npos) << x.r.output;
}

TEST(RunWarnings, ModelRangeBoundsBelowHalfTheRobotsLimitsAreNamed) {
  const std::string dir = test::temp_dir("warn_range");
  json w = json::parse(test::slurp(test::source_dir() + "/data/jackal_mlp.json"));
  const std::string common = " --config configs/parking.json --set mpc.input_bounds=model_range --set scenario.max_time=0.5"
                             " --set 'controllers=[\"neural_mpc\"]'";
  // Left turns up to 0.259 rad/s only (as in issue 50's log): below half of omega's 1.5 rad/s.
  w["training"]["ranges"]["omega"] = {-1.0, 0.259};
  test::write_text(dir + "/narrow.json", w.dump());
  Ran x = run(dir + "/narrow", "--weights " + dir + "/narrow.json" + common);
  EXPECT_EQ(count(x.summary, "mpc.input_bounds = \"model_range\" bounds omega to [-1, 0.259], below half of the "
                             "robot's limits [-1.5, 1.5]"), 1) << x.summary["warnings"];
  EXPECT_EQ(count(x.summary, "bounds v to"), 0) << x.summary["warnings"];
  EXPECT_EQ(x.summary["input_bounds"]["omega"], json::parse("[-1.0, 0.259]"));
  // Cut, but to more than half: no such warning.
  w["training"]["ranges"]["omega"] = {-0.9, 0.9};
  test::write_text(dir + "/wide.json", w.dump());
  x = run(dir + "/wide", "--weights " + dir + "/wide.json" + common);
  EXPECT_EQ(count(x.summary, "model_range\" bounds"), 0) << x.summary["warnings"];
  EXPECT_EQ(x.summary["input_bounds"]["omega"], json::parse("[-0.9, 0.9]"));
}

}  // namespace
}  // namespace dmpc
