// Issue 36 through the executable: several logs into one dataset, any model scored on any data,
// the commands' range recorded with the model, and the model's own settings kept.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "support/test_util.hpp"

namespace dmpc {
namespace {

using nlohmann::json;

const std::string kLog = "data/robot_logs/warthog_grass.csv";

// The shipped log cut in two at a row: two logs as a user with two sessions of their own has.
void cut_log(const std::string& dir) {
  std::ifstream in(test::source_dir() + "/" + kLog);
  std::string header, line;
  std::getline(in, header);
  std::ofstream a(dir + "/a.csv"), b(dir + "/b.csv");
  a << header << "\n";
  b << header << "\n";
  for (int i = 0; std::getline(in, line); ++i) (i < 2500 ? a : b) << line << "\n";
}

TEST(OwnRobot, SeveralLogsAreOneDatasetWithASessionEach) {
  const std::string dir = test::temp_dir("own_logs");
  cut_log(dir);
  auto r = test::run_dmpc("dataset --log " + dir + "/a.csv --log " + dir + "/b.csv --out " + dir + "/d.csv");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto one_a = test::run_dmpc("dataset --log " + dir + "/a.csv --out " + dir + "/a_d.csv");
  const auto one_b = test::run_dmpc("dataset --log " + dir + "/b.csv --out " + dir + "/b_d.csv");
  ASSERT_EQ(one_a.exit_code, 0) << one_a.output;
  const auto d = test::read_text_csv(dir + "/d.csv"), da = test::read_text_csv(dir + "/a_d.csv"),
             db = test::read_text_csv(dir + "/b_d.csv");
  // Each log's examples, in order, labelled with its session; the other columns as one log gives them.
  ASSERT_EQ(d.rows.size(), da.rows.size() + db.rows.size());
  for (std::size_t i = 0; i < d.rows.size(); ++i) {
    const bool first = i < da.rows.size();
    const auto& src = first ? da.rows[i] : db.rows[i - da.rows.size()];
    EXPECT_EQ(d.rows[i][d.col("session")], first ? "0" : "1") << i;
    for (std::size_t c = 0; c < src.size(); ++c) ASSERT_EQ(d.rows[i][c], src[c]) << i << " " << c;
  }
  EXPECT_NE(r.output.find("of " + dir + "/b.csv; "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("(session 1)"), std::string::npos) << r.output;
  // The session split then holds out the second log whole.
  test::write_text(dir + "/t.json", R"({"inputs": ["v", "omega"], "frame": "body", "split": "session",
      "hidden": [16], "activation": "relu", "dropout": {"p": 0.05, "sites": [1]}, "epochs": 5, "robot": "warthog"})");
  r = test::run_dmpc("train --data " + dir + "/d.csv --config " + dir + "/t.json --out " + dir + "/w.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json w = json::parse(test::slurp(dir + "/w.json"));
  EXPECT_EQ(w["training"]["n_test"], db.rows.size());
  EXPECT_EQ(w["training"]["robot"], "warthog");
  // The recorded command range is the training rows' (the first log's), exactly.
  double lo = INFINITY, hi = -INFINITY;
  for (const auto& row : da.rows) {
    const double v = std::stod(row[da.col("v")]);
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  EXPECT_EQ(w["training"]["ranges"]["v"][0].get<double>(), lo);
  EXPECT_EQ(w["training"]["ranges"]["v"][1].get<double>(), hi);
  // The training rows behind each bound (within 5 % of the range's width of it), and the range of
  // every example, the held-out log's too.
  int near_lo = 0, near_hi = 0;
  for (const auto& row : da.rows) {
    const double v = std::stod(row[da.col("v")]);
    near_lo += v <= lo + 0.05 * (hi - lo);
    near_hi += v >= hi - 0.05 * (hi - lo);
  }
  EXPECT_EQ(w["training"]["ranges"]["rows_near_bound"]["v"], json::array({near_lo, near_hi}));
  EXPECT_GT(near_lo + near_hi, 2);
  double all_lo = lo, all_hi = hi;
  for (const auto& row : db.rows) {
    all_lo = std::min(all_lo, std::stod(row[db.col("v")]));
    all_hi = std::max(all_hi, std::stod(row[db.col("v")]));
  }
  EXPECT_EQ(w["training"]["ranges"]["all_examples"]["v"], json::array({all_lo, all_hi}));
  EXPECT_EQ(w["training"]["ranges"]["all_examples"]["n"], d.rows.size());
}

TEST(OwnRobot, AnyModelIsScoredOnAnyDataOrASubset) {
  const std::string dir = test::temp_dir("own_eval");
  auto r = test::run_dmpc("dataset --log data/robot_logs/warthog_grass.csv --session-gap 150 --out " + dir + "/w.csv");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = test::run_dmpc("dataset --log data/robot_logs/husky_wetgrass.csv --out " + dir + "/h.csv");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // The Warthog's model on the Husky's log: every row scored; the baselines in-sample, and said so.
  r = test::run_dmpc("evaluate --weights data/warthog_mlp.json --data " + dir + "/h.csv --out " + dir + "/e1.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json e1 = json::parse(test::slurp(dir + "/e1.json"));
  EXPECT_EQ(e1["n_scored"], test::read_text_csv(dir + "/h.csv").rows.size());
  EXPECT_NE(e1["baselines_fitted_on"].get<std::string>().find("in-sample"), std::string::npos);
  EXPECT_NE(r.output.find("world frame"), std::string::npos) << r.output;
  // With a training set named, the baselines are fitted on it.
  r = test::run_dmpc("evaluate --weights data/warthog_mlp.json --data " + dir + "/h.csv --fit-data " + dir +
                     "/w.csv --out " + dir + "/e2.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json e2 = json::parse(test::slurp(dir + "/e2.json"));
  EXPECT_EQ(e2["network"]["mse"], e1["network"]["mse"]);  // the network's score does not depend on the fit
  EXPECT_NE(e2["unicycle_slip"]["slip_omega"], e1["unicycle_slip"]["slip_omega"]);
  EXPECT_EQ(e2["n_fit"], test::read_text_csv(dir + "/w.csv").rows.size());
  // Its own data: the default is the held-out session 6; naming session 6 scores the same rows
  // with the same fit, so the same figures; a row range scores those rows.
  r = test::run_dmpc("evaluate --weights data/warthog_mlp.json --data " + dir + "/w.csv --out " + dir + "/e3.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = test::run_dmpc("evaluate --weights data/warthog_mlp.json --data " + dir + "/w.csv --sessions 6 --out " + dir +
                     "/e4.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json e3 = json::parse(test::slurp(dir + "/e3.json")), e4 = json::parse(test::slurp(dir + "/e4.json"));
  EXPECT_EQ(e3["n_scored"], 1520);
  EXPECT_EQ(e4["n_scored"], 1520);
  EXPECT_EQ(e3["network"], e4["network"]);
  EXPECT_EQ(e3["unicycle_slip"], e4["unicycle_slip"]);
  r = test::run_dmpc("evaluate --weights data/warthog_mlp.json --data " + dir + "/w.csv --rows 100:300 --out " + dir +
                     "/e5.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(json::parse(test::slurp(dir + "/e5.json"))["n_scored"], 200);
}

// A velocity-state dataset: as many rows as the plain one, each with the previous step's body
// rates; evaluate then scores every model on the rows that know theirs, beside the first-order
// lag line, which on a Warthog session (both lines fitted on it) predicts the heading rate far
// better than the command-only unicycle: the lag the robot's log shows.
TEST(OwnRobot, PreviousRatesGiveTheLagLineBesideTheBaselinesOnTheSameRows) {
  const std::string dir = test::temp_dir("own_prev");
  const std::string log = "--log data/robot_logs/warthog_grass.csv --session-gap 150";
  auto r = test::run_dmpc("dataset " + log + " --previous-rates --out " + dir + "/wp.csv");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("previous rates known for"), std::string::npos) << r.output;
  r = test::run_dmpc("dataset " + log + " --out " + dir + "/w.csv");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto wp = test::read_text_csv(dir + "/wp.csv"), w = test::read_text_csv(dir + "/w.csv");
  ASSERT_EQ(wp.rows.size(), w.rows.size());
  std::size_t known = 0, session6 = 0;
  for (const auto& row : wp.rows) {
    known += row[wp.col("prev_known")] == "1";
    session6 += row[wp.col("session")] == "6";
  }
  r = test::run_dmpc("evaluate --weights data/warthog_mlp.json --data " + dir + "/wp.csv --sessions 6 --out " + dir +
                     "/e.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("lag line, pole"), std::string::npos) << r.output;
  const json e = json::parse(test::slurp(dir + "/e.json"));
  const std::size_t dropped = e["n_without_previous_rates"];
  EXPECT_GT(dropped, 0u);
  EXPECT_EQ(e["n_scored"].get<std::size_t>() + dropped, session6);
  EXPECT_LT(e["lag_line"]["n_fit"].get<std::size_t>(), known + 1);
  for (int c = 0; c < 2; ++c) {
    EXPECT_GT(e["lag_line"]["pole"][c].get<double>(), 0.0);
    EXPECT_LT(e["lag_line"]["pole"][c].get<double>(), 1.0);
    // Its time constant -T / ln(pole) at the rows' median step, inside its block-bootstrap interval.
    const json& tc = e["lag_line"]["time_constant"];
    EXPECT_NEAR(tc["estimate"][c].get<double>(),
                -tc["sample_period"].get<double>() / std::log(e["lag_line"]["pole"][c].get<double>()), 1e-12);
    EXPECT_LE(tc["lo"][c].get<double>(), tc["estimate"][c].get<double>());
    EXPECT_GE(tc["hi"][c].get<double>(), tc["estimate"][c].get<double>());
  }
  EXPECT_LT(e["lag_line"]["mse"][2].get<double>(), 0.7 * e["unicycle_slip"]["mse"][2].get<double>()) << e.dump();
  // The plain dataset has no lag line: a --fit-data without previous rates is named.
  r = test::run_dmpc("evaluate --weights data/warthog_mlp.json --data " + dir + "/wp.csv --fit-data " + dir + "/w.csv");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("w.csv: no example knows its previous rates"), std::string::npos) << r.output;
}

// A velocity-state model (inputs v_b, omega_b: the previous rates) trains on a dataset with
// previous rates, on the rows that know them, and is scored by evaluate on its own held-out
// session and by predict; run takes it over (x, y, theta, v_b, omega_b), with or without a declared
// delay, calibrate fits its residual, and train refuses a dataset without the previous rates.
TEST(OwnRobot, AVelocityStateModelTrainsPredictsIsScoredAndRuns) {
  const std::string dir = test::temp_dir("own_velocity");
  auto r = test::run_dmpc("dataset --log data/robot_logs/warthog_grass.csv --session-gap 150 --previous-rates --out " +
                          dir + "/wp.csv");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string train = "train --config configs/train_warthog_velocity.json --epochs 20 ";
  r = test::run_dmpc(train + "--data " + dir + "/wp.csv --out " + dir + "/v.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json w = json::parse(test::slurp(dir + "/v.json"));
  const auto wp = test::read_text_csv(dir + "/wp.csv");
  std::size_t known = 0, known6 = 0;
  for (const auto& row : wp.rows) {
    const bool k = row[wp.col("prev_known")] == "1";
    known += k;
    known6 += k && row[wp.col("session")] == "6";
  }
  EXPECT_EQ(w["training"]["examples"].get<std::size_t>(), known);
  EXPECT_EQ(w["training"]["n_test"].get<std::size_t>(), known6);
  r = test::run_dmpc("evaluate --weights " + dir + "/v.json --data " + dir + "/wp.csv --out " + dir + "/e.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json e = json::parse(test::slurp(dir + "/e.json"));
  EXPECT_EQ(e["n_scored"].get<std::size_t>(), known6);
  EXPECT_EQ(e["n_without_previous_rates"], 0);  // the model's own split has none
  EXPECT_EQ(e["lag_line"]["n_fit"].get<std::size_t>(), known - known6);
  // predict reads the velocity state from the dataset's columns and gives the same rates.
  r = test::run_dmpc("predict --weights " + dir + "/v.json --input " + dir + "/wp.csv --out " + dir + "/p.csv");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(test::read_text_csv(dir + "/p.csv").rows.size(), wp.rows.size());
  // The sample period is the training rows' median step; run takes the model over (x, y, theta,
  // v_b, omega_b) and reports the next velocity state's spread.
  std::vector<double> dts;
  for (const auto& row : wp.rows)
    if (row[wp.col("prev_known")] == "1" && row[wp.col("session")] != "6") dts.push_back(std::stod(row[wp.col("dt")]));
  std::nth_element(dts.begin(), dts.begin() + dts.size() / 2, dts.end());
  EXPECT_GT(w["training"]["sample_period"].get<double>(), 0.0);
  EXPECT_NEAR(w["training"]["sample_period"].get<double>(), dts[dts.size() / 2], 0.02);
  r = test::run_dmpc("run --config configs/warthog_point_goal.json --weights " + dir +
                     "/v.json --set scenario.max_time=2 "
                     "--set controllers='[\"neural_mpc\",\"dropout_mpc\",\"oracle_mpc\"]' --out " +
                     dir + "/run");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto unc = test::read_text_csv(dir + "/run/dropout_mpc/uncertainty.csv");
  ASSERT_FALSE(unc.rows.empty());
  EXPECT_GT(std::stod(unc.rows.back()[unc.col("epistemic_std_v_b")]), 0.0);
  EXPECT_EQ(unc.header.back(), "epistemic_std_omega_b");
  const json m = json::parse(test::slurp(dir + "/run/neural_mpc/metrics.json"));
  EXPECT_EQ(m["terminal_cost"]["P"].size(), 5u);
  // calibrate fits the residual on the held-out rows that know their previous rates.
  r = test::run_dmpc("calibrate --config configs/warthog_point_goal.json --weights " + dir + "/v.json --data " + dir +
                     "/wp.csv --out " + dir + "/vc.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find(std::to_string(known6) + " held-out rows"), std::string::npos) << r.output;
  const json vc = json::parse(test::slurp(dir + "/vc.json"));
  EXPECT_GT(vc["calibration"]["residual"]["a"][2].get<double>(), 0.0);
  // A declared delay: the controllers predict over it (the uncertainty rows start after it).
  r = test::run_dmpc("run --config configs/warthog_point_goal.json --weights " + dir +
                     "/v.json --set control.delay=0.1 "
                     "--set scenario.max_time=2 --set controllers='[\"dropout_mpc\"]' --out " +
                     dir + "/run_delay");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(test::read_text_csv(dir + "/run_delay/dropout_mpc/uncertainty.csv").rows.front()[unc.col("step")], "1");
  r = test::run_dmpc("dataset --log data/robot_logs/warthog_grass.csv --session-gap 150 --out " + dir + "/w.csv");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = test::run_dmpc(train + "--data " + dir + "/w.csv --out " + dir + "/x.json");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("w.csv: the inputs v_b, omega_b read the previous rates"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir + "/x.json"));
}

// A residual on the lag line (train "prior": "lag_line"): the weights file keeps the first-order
// lag line fitted on the training split as its prior, exactly the line evaluate fits on the same
// rows; the model (line plus network) is scored, predicted and run as one, with its members'
// spread from the network alone; a kinematic recipe is refused in one line.
TEST(OwnRobot, AResidualOnTheLagLineKeepsTheLineAsItsPriorAndIsScoredWithIt) {
  const std::string dir = test::temp_dir("own_residual");
  auto r = test::run_dmpc("dataset --log data/robot_logs/warthog_grass.csv --session-gap 150 --previous-rates --out " +
                          dir + "/wp.csv");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = test::run_dmpc("train --config configs/train_warthog_residual.json --data " + dir + "/wp.csv --out " + dir +
                     "/r.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = test::run_dmpc("evaluate --weights " + dir + "/r.json --data " + dir + "/wp.csv --out " + dir + "/e.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json w = json::parse(test::slurp(dir + "/r.json"));
  const json e = json::parse(test::slurp(dir + "/e.json"));
  ASSERT_TRUE(w.contains("prior")) << w.dump();
  EXPECT_EQ(w["prior"]["fit"]["n"], e["lag_line"]["n_fit"]);
  for (int c = 0; c < 2; ++c) {
    EXPECT_NEAR(w["prior"]["fit"]["pole"][c].get<double>(), e["lag_line"]["pole"][c].get<double>(), 1e-12) << c;
    EXPECT_NEAR(w["prior"]["fit"]["input"][c].get<double>(), e["lag_line"]["input"][c].get<double>(), 1e-12) << c;
  }
  EXPECT_EQ(w["prior"]["weight"][0][2], w["prior"]["fit"]["pole"][0]);   // forward rate <- v_b
  EXPECT_EQ(w["prior"]["weight"][2][1], w["prior"]["fit"]["input"][1]);  // heading rate <- omega
  // The residual starts from the line and does not lose to it on the held-out session (measured
  // 0.85x, 0.82x, 0.97x of the line's MSE).
  for (int j = 0; j < 3; ++j)
    EXPECT_LE(e["network"]["mse"][j].get<double>(), 1.02 * e["lag_line"]["mse"][j].get<double>()) << j;
  // predict: the line plus the network; the members' spread is the network's alone, so it stays
  // far below the rates themselves (the line carries no dropout).
  r = test::run_dmpc("predict --weights " + dir + "/r.json --input " + dir + "/wp.csv --samples 20 --out " + dir +
                     "/p.csv");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto p = test::read_text_csv(dir + "/p.csv");
  double rate = 0.0, sd = 0.0;
  for (const auto& row : p.rows) {
    rate += std::abs(std::stod(row[p.col("thetadot")]));
    sd += std::stod(row[p.col("std_thetadot")]);
  }
  EXPECT_GT(sd, 0.0);
  EXPECT_LT(sd, 0.2 * rate);
  r = test::run_dmpc("run --config configs/warthog_point_goal.json --weights " + dir +
                     "/r.json --set scenario.max_time=2 "
                     "--set controllers='[\"dropout_mpc\"]' --out " +
                     dir + "/run");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto unc = test::read_text_csv(dir + "/run/dropout_mpc/uncertainty.csv");
  ASSERT_FALSE(unc.rows.empty());
  EXPECT_GT(std::stod(unc.rows.back()[unc.col("epistemic_std_omega_b")]), 0.0);
  // The prior needs the velocity state's inputs.
  json bad = json::parse(test::slurp(test::source_dir() + "/configs/train_warthog.json"));
  bad["prior"] = "lag_line";
  test::write_text(dir + "/bad.json", bad.dump());
  r = test::run_dmpc("train --config " + dir + "/bad.json --data " + dir + "/wp.csv --out " + dir + "/x.json");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find(dir + "/bad.json: prior: \"lag_line\" needs the inputs v, omega, v_b, omega_b"),
            std::string::npos)
      << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir + "/x.json"));
}

// The model's settings stay the model's: a config that replaces its dropout p, or names another
// robot, is run but said so, with both values; a run reports the share of its inputs outside the
// model's command range, and model_range keeps them inside it.
TEST(OwnRobot, TheModelsSettingsAndRangeAreKeptOrReported) {
  const std::string dir = test::temp_dir("own_run");
  auto r = test::run_dmpc(
      "run --config configs/warthog_point_goal.json --weights data/warthog_mlp.json --set "
      "ensemble.dropout_p=0.2 --set plant.robot=husky --set scenario.max_time=3 --out " +
      dir + "/a");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("warning: ensemble.dropout_p = 0.2 replaces data/warthog_mlp.json's dropout.p = 0.05"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("warning: plant.robot = \"husky\", but data/warthog_mlp.json was trained on data of "
                          "\"warthog\""),
            std::string::npos)
      << r.output;
  const json m = json::parse(test::slurp(dir + "/a/dropout_mpc/metrics.json"));
  ASSERT_TRUE(m["model_range"].is_object()) << m["model_range"];
  const json w = json::parse(test::slurp(test::source_dir() + "/data/warthog_mlp.json"));
  EXPECT_EQ(m["model_range"]["v"], w["training"]["ranges"]["v"]);
  // The share by hand from inputs.csv.
  const auto in = test::read_text_csv(dir + "/a/dropout_mpc/inputs.csv");
  const double vlo = w["training"]["ranges"]["v"][0], vhi = w["training"]["ranges"]["v"][1];
  const double wlo = w["training"]["ranges"]["omega"][0], whi = w["training"]["ranges"]["omega"][1];
  int outside = 0;
  for (const auto& row : in.rows) {
    const double v = std::stod(row[in.col("v")]), om = std::stod(row[in.col("omega")]);
    outside += v < vlo || v > vhi || om < wlo || om > whi;
  }
  EXPECT_NEAR(m["model_range"]["share_outside"].get<double>(), static_cast<double>(outside) / in.rows.size(), 1e-12);
  // With the key, the NLP's box is the model's range: no input leaves it.
  r = test::run_dmpc(
      "run --config configs/warthog_point_goal.json --weights data/warthog_mlp.json --set "
      "mpc.input_bounds=model_range --set scenario.max_time=3 --out " +
      dir + "/b");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(r.output.find("outside the commands the network was trained on"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("warning: dropout_mpc: did not reach the goal"), std::string::npos) << r.output;  // 3 s
  const json mb = json::parse(test::slurp(dir + "/b/dropout_mpc/metrics.json"));
  EXPECT_EQ(mb["model_range"]["share_outside"].get<double>(), 0.0);
  const json cb = json::parse(test::slurp(dir + "/b/config.json"));
  EXPECT_EQ(cb["mpc"]["u_max"][0], w["training"]["ranges"]["v"][1]);
  // A model that records no range (a file written before train recorded it) cannot be bounded
  // by it: said in one line.
  json old = json::parse(test::slurp(test::source_dir() + "/data/jackal_mlp.json"));
  old["training"].erase("ranges");
  test::write_text(dir + "/old.json", old.dump());
  r = test::run_dmpc("run --config configs/point_goal.json --weights " + dir +
                     "/old.json --set "
                     "mpc.input_bounds=model_range --out " +
                     dir + "/c");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find(dir + "/old.json: mpc.input_bounds = \"model_range\" needs training.ranges"),
            std::string::npos)
      << r.output;
}

// docs/robot_logs.md's walk-through, line by line as written, in a directory that has the
// repository's configs and scripts, the executable at ./build/dropout_mpc (its Python package at
// ./build/python), and as my_log.csv one
// logging session of the shipped Warthog log (session 6, rows 2821-4452: a user's one log).
TEST(OwnRobot, TheDocumentedWalkThroughRunsAsWritten) {
  const std::string dir = test::temp_dir("own_walkthrough");
  namespace fs = std::filesystem;
  fs::create_directories(dir + "/build");
  fs::create_symlink(test::exe(), dir + "/build/dropout_mpc");
  // The plots run through the Python package the tests use (tests/CMakeLists.txt: DMPC_TEST_PYTHON).
  fs::create_symlink(DMPC_TEST_PYTHON, dir + "/build/python");
  fs::create_symlink(test::source_dir() + "/configs", dir + "/configs");
  fs::create_symlink(test::source_dir() + "/scripts", dir + "/scripts");
  {
    std::ifstream in(test::source_dir() + "/" + kLog);
    std::ofstream out(dir + "/my_log.csv");
    std::string line;
    for (int i = -1; std::getline(in, line); ++i)
      if (i < 0 || (i >= 2821 && i < 4453)) out << line << "\n";
  }
  // The commands: the shell block after the marker.
  const std::string doc = test::slurp(test::source_dir() + "/docs/robot_logs.md");
  const auto marker = doc.find("<!-- own-robot-commands -->");
  ASSERT_NE(marker, std::string::npos);
  const auto begin = doc.find("```sh\n", marker) + 6, end = doc.find("```", begin);
  std::istringstream block(doc.substr(begin, end - begin));
  std::string line;
  int commands = 0;
  while (std::getline(block, line)) {
    if (line.empty() || line[0] == '#') continue;
    const auto r = test::run_command("cd " + dir + " && " + line);
    ASSERT_EQ(r.exit_code, 0) << line << "\n" << r.output;
    // No warning but box_ddp's rate-limited stalls (issue 47, not fixed: up to 2.3 % of Dropout
    // MPC's solves at the point goal with the tanh recipe), checked against the runs below, and
    // evaluate's two on this session's time split: its last 20 % holds 8 distinct commands, 15 %
    // of its rows outside the training split's range.
    std::istringstream out(r.output);
    const bool evaluate = line.find(" evaluate ") != std::string::npos;
    int evaluate_warnings = 0;
    for (std::string w; std::getline(out, w);) {
      if (w.rfind("warning:", 0) != 0) continue;
      if (evaluate && (w.find("distinct commands (fewer than 10)") != std::string::npos ||
                       w.find("outside the model's training range") != std::string::npos)) {
        ++evaluate_warnings;
        continue;
      }
      EXPECT_NE(w.find("% of its solves did not converge"), std::string::npos) << line << "\n" << r.output;
    }
    if (evaluate) {
      EXPECT_EQ(evaluate_warnings, 2) << r.output;
    }
    ++commands;
  }
  EXPECT_EQ(commands, 10);  // mkdir, 5 pipeline steps, 2 runs, 2 plots
  // Both goals reached by both controllers, inside the model's range; the figures drawn.
  for (const char* run : {"parking", "point_goal"}) {
    const json s = json::parse(test::slurp(dir + "/my/" + run + "/summary.json"));
    for (const char* c : {"neural_mpc", "dropout_mpc"}) {
      EXPECT_TRUE(s["controllers"][c]["reached_goal"].get<bool>()) << run << " " << c;
      EXPECT_EQ(s["controllers"][c]["model_range"]["share_outside"].get<double>(), 0.0) << run << " " << c;
      EXPECT_GE(s["controllers"][c]["converged_share"].get<double>(), 0.97) << run << " " << c;
    }
    for (const char* f : {"paths.png", "inputs.png", "uncertainty.png", "states.png"})
      EXPECT_TRUE(fs::exists(dir + "/my/" + run + "/" + f)) << run << " " << f;
  }
  const json w = json::parse(test::slurp(dir + "/my/mlp.json"));
  EXPECT_TRUE(w.contains("calibration"));
  EXPECT_EQ(w["training"]["robot"], "my_robot");
}

}  // namespace
}  // namespace dmpc
