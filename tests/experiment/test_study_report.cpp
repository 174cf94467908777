#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>

#include "support/test_util.hpp"

namespace dmpc {
namespace {

std::string in_source(const std::string& cmd) { return "cd " + test::source_dir() + " && " + cmd; }

double wilson_lo(double k, double n) {
  const double z = 1.959964, p = k / n, d = 1 + z * z / n;
  return std::max(0.0, (p + z * z / (2 * n)) / d - z * std::sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d);
}

// scripts/tool.py study_overfit on a small study of the same shape as scripts/study_overfit.sh's: two
// models (one that parks, one that cannot: the shipped network with its along-track rate pinned
// to 0, so it predicts that no command moves the robot), the parking goal, seeds 0-2.
TEST(StudyReport, SummaryRowsAreTheSweepsCountsAndMeans) {
  const std::string dir = test::temp_dir("study");
  const std::string runs = dir + "/runs";
  const std::string common =
      " --base configs/parking.json --seeds 0-2 --jobs 2 --set scenario.max_time=6"
      " --set ensemble.dropout_p=null";
  // No along-track rate: the last layer's first row and bias give -mean/std, so xdot_body = 0.
  nlohmann::json w = nlohmann::json::parse(test::slurp(test::source_dir() + "/data/jackal_mlp.json"));
  w.erase("calibration");
  for (auto& x : w["layers"][1]["weight"][0]) x = 0.0;
  w["layers"][1]["bias"][0] =
      -w["output_scaling"]["mean"][0].get<double>() / w["output_scaling"]["std"][0].get<double>();
  std::filesystem::create_directories(dir);
  test::write_text(dir + "/no_speed.json", w.dump(1) + "\n");
  const std::string models =
      " --grid model.weights=data/jackal_mlp.json," + dir + "/no_speed.json,data/zoo/raw_theta.json";
  const std::string ddp = " --set mpc.solver.method=box_ddp";
  const std::map<std::string, std::string> sweeps = {
      {"lambda_0.7", models + ddp + " --set 'controllers=[\"neural_mpc\",\"dropout_mpc\"]'"},
      {"lambda_0.5", models + ddp + " --set 'controllers=[\"dropout_mpc\"]' --set ensemble.lambda=0.5"},
      {"oracle", ddp + " --set 'controllers=[\"oracle_mpc\"]'"},
      {"slsqp_budget", models + " --set mpc.solver.method=slsqp --set 'controllers=[\"neural_mpc\",\"dropout_mpc\"]'"},
      {"own_warm", " --grid model.weights=data/jackal_mlp.json" + ddp +
                       " --set ensemble.warm_start=own --set 'controllers=[\"neural_mpc\",\"dropout_mpc\"]'"},
      {"slsqp_converged",
       " --set mpc.solver.method=slsqp --set mpc.solver.slsqp.blocking.length=1"
       " --set mpc.solver.slsqp.maxeval=1000 --set 'controllers=[\"neural_mpc\"]'"},
  };
  for (const auto& [name, args] : sweeps) {
    const auto r = test::run_command(
        in_source(test::exe() + " sweep" + common + args + " --out " + runs + "/" + name + " > /dev/null"));
    ASSERT_EQ(r.exit_code, 0) << name << ": " << r.output;
  }
  const auto r = test::run_command(
      in_source("/usr/bin/python3 scripts/tool.py study_overfit " + runs + " " + dir + " > /dev/null"));
  ASSERT_EQ(r.exit_code, 0) << r.output;

  const test::TextCsv s = test::read_text_csv(dir + "/summary.csv");
  EXPECT_EQ(s.header, (std::vector<std::string>{"model", "scenario", "controller", "lambda", "runs", "reached",
                                                "time_to_goal_mean", "final_error_mean", "solver", "reached_rate_lo",
                                                "reached_rate_hi", "path_length_mean", "control_effort_mean",
                                                "solver_failures", "unconverged_solve_share", "split_vote_share"}));
  // 3 models x (neural, dropout 0.7, dropout 0.5) + the oracle + 3 models x 2 with SLSQP + the
  // shipped model x 2 with the own warm start + the shipped model's neural MPC with converged SLSQP.
  ASSERT_EQ(s.rows.size(), 19u);
  // Every box_ddp row against the sweep's own summary.csv.
  const test::TextCsv a = test::read_text_csv(runs + "/lambda_0.7/summary.csv");
  const test::TextCsv b = test::read_text_csv(runs + "/lambda_0.5/summary.csv");
  const test::TextCsv f = test::read_text_csv(runs + "/own_warm/summary.csv");
  int checked = 0, reached_total = 0;
  for (const auto& row : s.rows) {
    const std::string solver = row[s.col("solver")];
    if ((solver != "box_ddp" && solver != "box_ddp_own_warm") || row[s.col("controller")] == "oracle_mpc") continue;
    const std::string model = row[s.col("model")], ctrl = row[s.col("controller")], lam = row[s.col("lambda")];
    const std::string weights = model == "shipped"     ? "data/jackal_mlp.json"
                                : model == "raw_theta" ? "data/zoo/raw_theta.json"
                                                       : dir + "/" + model + ".json";
    const test::TextCsv& src = solver == "box_ddp_own_warm" ? f : lam == "0.5" ? b : a;
    int n = 0, k = 0;
    double ttg = 0.0;
    for (const auto& j : src.rows) {
      if (j[src.col("model.weights")] != weights) continue;
      ++n;
      if (j[src.col(ctrl + "_reached")] == "1") {
        ++k;
        ttg += std::stod(j[src.col(ctrl + "_time_to_goal")]);
      }
    }
    EXPECT_EQ(row[s.col("runs")], std::to_string(n)) << model << " " << ctrl << " " << lam;
    EXPECT_EQ(row[s.col("reached")], std::to_string(k)) << model << " " << ctrl << " " << lam;
    if (k > 0)
      EXPECT_NEAR(std::stod(row[s.col("time_to_goal_mean")]), ttg / k, 1e-4);
    else
      EXPECT_EQ(row[s.col("time_to_goal_mean")], "");
    EXPECT_NEAR(std::stod(row[s.col("reached_rate_lo")]), wilson_lo(k, n), 1e-4);
    EXPECT_EQ(row[s.col("split_vote_share")].empty(), ctrl != "dropout_mpc");
    if (solver == "box_ddp") reached_total += k;
    ++checked;
  }
  EXPECT_EQ(checked, 11);
  EXPECT_GT(reached_total, 0);   // the shipped model parks
  EXPECT_LT(reached_total, 27);  // the no-speed model cannot
  const std::string report = test::slurp(dir + "/report.md");
  EXPECT_NE(report.find("Oracle MPC (no learning): 3/3 = 1.00"), std::string::npos) << report;
  EXPECT_NE(report.find("| no_speed | 0/3 = 0.00 [0.00, 0.56]"), std::string::npos) << report;
  // The warm-start section: the shipped model with both warm starts, the feedback row with the
  // paired feedback - own changes.
  EXPECT_NE(report.find("| shipped | own | "), std::string::npos) << report;
  const auto fb_row = report.find("| shipped | feedback | ");
  ASSERT_NE(fb_row, std::string::npos) << report;
  const std::string line = report.substr(fb_row, report.find('\n', fb_row) - fb_row);
  EXPECT_EQ(std::count(line.begin(), line.end(), '|'), 10) << line;
  // The wrap section: parking starts and ends at heading 0, so its goal is "elsewhere".
  EXPECT_NE(report.find("## What the wrap cost"), std::string::npos) << report;
  EXPECT_NE(report.find("| neural | elsewhere | 1 | "), std::string::npos) << report;
  EXPECT_EQ(report.find("| neural | near the wrap |"), std::string::npos) << report;
  // Which solver, which minimum: the parking goal's row, its counts those of the two sweeps.
  const test::TextCsv c = test::read_text_csv(runs + "/slsqp_converged/summary.csv");
  int kc = 0, kd = 0;
  for (const auto& j : c.rows) kc += j[c.col("neural_mpc_reached")] == "1";
  for (const auto& j : a.rows)
    if (j[a.col("model.weights")] == "data/jackal_mlp.json") kd += j[a.col("neural_mpc_reached")] == "1";
  const std::string want = "| parking | " + std::to_string(kc) + "/3 | " + std::to_string(kd) + "/3 | ";
  EXPECT_NE(report.find(want), std::string::npos) << want << "\n" << report;
  for (const char* f : {"success.png", "paired.png", "per_goal.png"})
    EXPECT_TRUE(std::filesystem::file_size(dir + "/" + f) > 1000) << f;
}

}  // namespace
}  // namespace dmpc
