// summary.json's warnings (issue 47), each with a run that should raise it and one that should
// not: a controller that misses the goal, the oracle's miss named as the plant's, more than 1 % of
// a controller's solves unconverged (not for a budgeted solver), and model_range bounds cut below
// half the robot's limits. Also the converged share, the solver and the applied bounds reported.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "dropout_mpc/experiment/run.hpp"
#include "dropout_mpc/model/kinematics_map.hpp"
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

// run, audit, calibrate and the Python Controller set up through setup_run (issue 48): what it
// gives for the shipped Warthog config, the model's bounds and its notes, is what run reports.
TEST(RunSetup, WhatSetupRunGivesIsWhatRunReports) {
  const std::string weights = "model.weights=\"" + test::source_dir() + "/data/warthog_velocity_mlp.json\"";
  const RunSetup s = setup_run(load_experiment_config(test::source_dir() + "/configs/warthog_parking.json", {weights}));
  ASSERT_FALSE(s.notes.empty());
  EXPECT_EQ(s.cfg.input_bounds, ExperimentConfig::InputBounds::ModelRange);
  EXPECT_TRUE(KinematicsMap::velocity_state(s.mlp, s.cfg.weights));
  const Ran x =
      run(test::temp_dir("setup") + "/run", "--config configs/warthog_parking.json --set '" + weights +
                                                "' --set scenario.max_time=0.3 --set 'controllers=[\"neural_mpc\"]'");
  EXPECT_EQ(x.summary["input_bounds"]["v"], json({s.cfg.mpc.u_min[0], s.cfg.mpc.u_max[0]}));
  EXPECT_EQ(x.summary["input_bounds"]["omega"], json({s.cfg.mpc.u_min[1], s.cfg.mpc.u_max[1]}));
  for (const std::string& note : s.notes) EXPECT_EQ(count(x.summary, note), 1) << note;
}

TEST(RunWarnings, AShippedRunThatReachesTheGoalWarnsNothingAndReportsItsSolves) {
  const std::string dir = test::temp_dir("warn_none");
  const Ran x = run(dir + "/run",
                    "--config configs/parking.json --set "
                    "'controllers=[\"neural_mpc\",\"dropout_mpc\",\"oracle_mpc\"]'");
  EXPECT_EQ(x.summary["warnings"], json::array()) << x.summary["warnings"];
  EXPECT_EQ(x.r.output.find("warning:"), std::string::npos) << x.r.output;
  EXPECT_NE(x.r.output.find("converged solves (share)  1.000           1.000           1.000"), std::string::npos)
      << x.r.output;
  EXPECT_NE(x.r.output.find("input bounds: v [-1.0,1.0], omega [-1.5,1.5] (mpc.input_bounds = \"config\")"),
            std::string::npos)
      << x.r.output;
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
  const Ran x = run(dir + "/run",
                    "--config configs/parking.json --set scenario.max_time=1 --set "
                    "'controllers=[\"neural_mpc\",\"oracle_mpc\"]'");
  EXPECT_EQ(count(x.summary, "neural_mpc: did not reach the goal (final position error "), 1) << x.summary["warnings"];
  EXPECT_EQ(count(x.summary, "oracle_mpc, which knows the plant, did not reach the goal"), 1) << x.summary["warnings"];
  EXPECT_EQ(x.summary["warnings"].size(), 2u) << x.summary["warnings"];
  EXPECT_NE(x.r.output.find("warning: oracle_mpc, which knows the plant"), std::string::npos) << x.r.output;
}

TEST(RunWarnings, UnconvergedSolvesAreNamedUnlessTheSolverIsBudgeted) {
  const std::string dir = test::temp_dir("warn_conv");
  // Two box_ddp iterations per solve: most solves end at max_iter (maxeval), not converged.
  Ran x = run(dir + "/cut",
              "--config configs/point_goal.json --set mpc.solver.box_ddp.max_iter=2 --set "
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
  const std::string common =
      " --config configs/parking.json --set mpc.input_bounds=model_range --set scenario.max_time=0.5"
      " --set 'controllers=[\"neural_mpc\"]'";
  // Left turns up to 0.259 rad/s only (as in issue 50's log): below half of omega's 1.5 rad/s.
  w["training"]["ranges"]["omega"] = {-1.0, 0.259};
  test::write_text(dir + "/narrow.json", w.dump());
  Ran x = run(dir + "/narrow", "--weights " + dir + "/narrow.json" + common);
  EXPECT_EQ(count(x.summary,
                  "mpc.input_bounds = \"model_range\" bounds omega to [-1, 0.259], below half of the "
                  "robot's limits [-1.5, 1.5]"),
            1)
      << x.summary["warnings"];
  EXPECT_EQ(count(x.summary, "bounds v to"), 0) << x.summary["warnings"];
  EXPECT_EQ(x.summary["input_bounds"]["omega"], json::parse("[-1.0, 0.259]"));
  // Cut, but to more than half: no such warning.
  w["training"]["ranges"]["omega"] = {-0.9, 0.9};
  test::write_text(dir + "/wide.json", w.dump());
  x = run(dir + "/wide", "--weights " + dir + "/wide.json" + common);
  EXPECT_EQ(count(x.summary, "model_range\" bounds"), 0) << x.summary["warnings"];
  EXPECT_EQ(x.summary["input_bounds"]["omega"], json::parse("[-0.9, 0.9]"));
}

// Issue 50: a bound the model's range sets with few training rows near it, or with data beyond it
// that the network was not trained on (the test split's), is named; the rows behind each bound
// are in summary.json and printed. Bounds the robot's own limits set are not the model's.
TEST(RunWarnings, ModelRangeBoundsWithFewRowsOrHeldOutDataBeyondThemAreNamed) {
  const std::string dir = test::temp_dir("warn_support");
  json w = json::parse(test::slurp(test::source_dir() + "/data/jackal_mlp.json"));
  const std::string common =
      " --config configs/parking.json --set mpc.input_bounds=model_range --set scenario.max_time=0.5"
      " --set 'controllers=[\"neural_mpc\"]'";
  json& g = w["training"]["ranges"];
  g["v"] = {-1.0, 1.0};
  g["omega"] = {-0.9, 0.9};
  g["rows_near_bound"] = {{"v", {50, 3}}, {"omega", {40, 60}}};
  g["all_examples"] = {{"v", {-1.0, 1.0}}, {"omega", {-1.3, 0.9}}};
  test::write_text(dir + "/thin.json", w.dump());
  Ran x = run(dir + "/thin", "--weights " + dir + "/thin.json" + common);
  // v's bounds are the robot's (u_min/u_max = [-1, 1]): not the model's, nothing said of them.
  EXPECT_EQ(count(x.summary, "fewer than 10 of "), 0) << x.summary["warnings"];
  EXPECT_EQ(count(x.summary, "bounds omega >= -0.9 (the data reaches -1.3) in rows " + dir +
                                 "/thin.json was not trained on (its test split)"),
            1)
      << x.summary["warnings"];
  EXPECT_EQ(x.summary["input_bounds"]["model_range"]["rows_near_bound"]["omega"], json::parse("[40, 60]"));
  EXPECT_NE(x.r.output.find("with training rows near each bound v 50, 3; omega 40, 60)"), std::string::npos)
      << x.r.output;
  g["v"] = {-0.8, 0.7};
  test::write_text(dir + "/thin_v.json", w.dump());
  x = run(dir + "/thin_v", "--weights " + dir + "/thin_v.json" + common);
  EXPECT_EQ(count(x.summary, "fewer than 10 of " + dir +
                                 "/thin_v.json's training rows lie within 5 % of the range's "
                                 "width of v <= 0.7 (3 rows): the network has barely seen commands there"),
            1)
      << x.summary["warnings"];
  // The negative control: enough rows near every bound and no data beyond: nothing said.
  g["rows_near_bound"]["v"] = {50, 10};
  g["all_examples"] = {{"v", {-0.8, 0.7}}, {"omega", {-0.9, 0.9}}};
  test::write_text(dir + "/fine.json", w.dump());
  x = run(dir + "/fine", "--weights " + dir + "/fine.json" + common);
  EXPECT_EQ(count(x.summary, "model_range\""), 0) << x.summary["warnings"];
  // A malformed count names its key.
  g["rows_near_bound"]["omega"] = {-1, 4};
  test::write_text(dir + "/bad.json", w.dump());
  const auto r = test::run_dmpc("run --weights " + dir + "/bad.json" + common + " --out " + dir + "/bad");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(
      r.output.find(dir + "/bad.json: training.ranges.rows_near_bound.omega: expected [rows near min, rows near max]"),
      std::string::npos)
      << r.output;
}

}  // namespace
}  // namespace dmpc
