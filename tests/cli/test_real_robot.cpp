// Issue 13 through the executable: the shipped Warthog log, model and plant.
#include <gtest/gtest.h>

#include <filesystem>

#include <algorithm>
#include <nlohmann/json.hpp>
#include <set>

#include "dropout_mpc/model/mlp_io.hpp"
#include "dropout_mpc/mpc/dynamics.hpp"
#include "support/test_util.hpp"

namespace dmpc {
namespace {

using nlohmann::json;

const std::string kLog = "data/robot_logs/warthog_grass.csv";

// data/README.md's commands reproduce data/warthog_mlp.json and the plant of configs/warthog_*.json.
// Held out whole (the last logging session, issue 22), the model predicts the heading rate better
// than the unicycle baseline and the position rates within 5 % of it (measured 2.6 % and 2.7 %
// worse: issue 22's target, at most the unicycle's on every output, is not met there;
// results/real_robot/warthog_sessions/report.md), and far better than zero. Since issue 47 its
// units are softplus (relu stalled box_ddp on its kinks): the heading rate at 0.94x the
// unicycle's, where the relu recipe had 0.86x.
TEST(RealRobot, ShippedWarthogModelAndPlantAreReproducedAndTheModelBeatsTheUnicycleOnTheHeldOutHeadingRate) {
  const std::string dir = test::temp_dir("warthog");
  auto r = test::run_dmpc("dataset --log " + kLog + " --session-gap 150 --out " + dir + "/dataset.csv");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("4254 examples from 4453 rows"), std::string::npos) << r.output;
  {
    // The log's 7 sessions (data/robot_logs/README.md), labelled in log order.
    const auto d = test::read_text_csv(dir + "/dataset.csv");
    std::set<std::string> sessions;
    for (const auto& row : d.rows) sessions.insert(row[d.col("session")]);
    EXPECT_EQ(sessions, (std::set<std::string>{"0", "1", "2", "3", "4", "5", "6"}));
  }
  r = test::run_dmpc("train --data " + dir + "/dataset.csv --config configs/train_warthog.json --out " + dir +
                     "/w.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const Mlp trained = load_mlp(dir + "/w.json"), shipped = load_mlp(test::source_dir() + "/data/warthog_mlp.json");
  EXPECT_EQ(shipped.input_names, (std::vector<std::string>{"v", "omega"}));  // body frame, no pose input
  EXPECT_EQ(shipped.output_names, body_output_names());
  EXPECT_EQ(trained.training["data_sha256"], shipped.training["data_sha256"]);
  NetworkDynamics a(trained), b(shipped);
  for (double th : {-2.0, 0.3, 3.0})
    for (double v : {-1.0, 0.5})
      EXPECT_LT((a.f(Vec3(0, 0, th), Vec2(v, 0.7)) - b.f(Vec3(0, 0, th), Vec2(v, 0.7))).norm(), 1e-9);

  r = test::run_dmpc("evaluate --weights data/warthog_mlp.json --data " + dir + "/dataset.csv --out " + dir +
                     "/ev.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json ev = json::parse(test::slurp(dir + "/ev.json"));
  EXPECT_EQ(ev["scored"].get<std::string>().rfind("the session test split of ", 0), 0u) << ev["scored"];
  EXPECT_EQ(ev["n_scored"], 1520);  // session 6, whole
  for (int j = 0; j < 3; ++j) {
    const double bound = j == 2 ? 0.97 : 1.05;  // measured 0.94 on the heading rate; 1.03, 1.03 on the position rates
    EXPECT_LE(ev["network"]["mse"][j].get<double>(), bound * ev["unicycle_slip"]["mse"][j].get<double>()) << j;
    EXPECT_LT(ev["network"]["mse"][j].get<double>(), 0.6 * ev["zero"]["mse"][j].get<double>()) << j;
    EXPECT_LT(ev["unicycle_slip"]["mse"][j].get<double>(), 0.6 * ev["zero"]["mse"][j].get<double>()) << j;
  }

  r = test::run_dmpc("fit-plant --log " + kLog + " --out " + dir + "/plant.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json fitted = json::parse(test::slurp(dir + "/plant.json"))["plant"];
  for (const char* sc : {"warthog_parking", "warthog_point_goal"}) {
    const json cfg = json::parse(test::slurp(test::source_dir() + "/configs/" + sc + ".json"))["plant"];
    for (const char* k : {"slip_v", "slip_omega"})
      EXPECT_NEAR(cfg[k].get<double>(), fitted[k].get<double>(), 1e-12) << sc << " " << k;
    for (int j = 0; j < 3; ++j)
      EXPECT_NEAR(cfg["noise_std"][j].get<double>(), fitted["noise_std"][j].get<double>(), 1e-12) << sc;
  }
  // The log's README: the Warthog turns at about a third of the commanded rate.
  EXPECT_NEAR(fitted["slip_omega"].get<double>(), 0.31, 0.02);
  EXPECT_FALSE(fitted.contains("time_constant"));  // the slip plant: the lag is not identified on this log
  EXPECT_NE(r.output.find("the slip plant, because the bias is not identified"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("; the lag is not identified"), std::string::npos) << r.output;
  // --lag is refused, and writes nothing: its intervals are wider than its estimates (the lag is
  // fitted on the rows with 7 regular steps, 518 of 4,254, with about 10 command changes).
  r = test::run_dmpc("fit-plant --log " + kLog + " --lag --out " + dir + "/lagged.json");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("the lag is not identified: time constant (v)"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir + "/lagged.json"));
  // --lag --force writes it and says so: the lag's gains as the slip, whole plant steps of delay,
  // the same noise; run takes it as it is, a plant with actuator dynamics.
  r = test::run_dmpc("fit-plant --log " + kLog + " --lag --force --out " + dir + "/lagged.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("NOT IDENTIFIED"), std::string::npos) << r.output;
  const json lagged = json::parse(test::slurp(dir + "/lagged.json"))["plant"];
  for (const char* k : {"noise_std", "dt"}) EXPECT_EQ(lagged[k], fitted[k]) << k;
  EXPECT_GT(lagged["time_constant"][1].get<double>(), 0.0);
  const double d = lagged["delay"].get<double>() / 0.01;
  EXPECT_NEAR(d, std::round(d), 1e-9);
  r = test::run_dmpc("run --config configs/warthog_point_goal.json --plant " + dir +
                     "/lagged.json --set scenario.max_time=0.5 --out " + dir + "/lagged_run");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(json::parse(test::slurp(dir + "/lagged_run/config.json"))["plant"]["delay"], lagged["delay"]);
}

// data/README.md's commands reproduce data/warthog_velocity_mlp.json. On the held-out last session
// (whole), it predicts the heading rate at under 0.7x the unicycle with slip's MSE, the position
// rates at under 0.95x, and every output within 1.05x of the first-order lag line's, fitted on the
// same training sessions (measured, results/real_robot/warthog/tables.md, xdot, ydot, thetadot:
// 0.64x, 0.64x, 0.46x of the unicycle's; 0.98x, 0.99x, 1.03x of the lag line's; the relu recipe
// before issue 47 had 0.82x, 0.85x, 0.99x of the lag line's on this session). This is one training
// seed on one held-out session; over every session and five seeds the network is not shown to
// beat the lag line (results/real_robot/velocity_state/report.md).
TEST(RealRobot, ShippedWarthogVelocityModelIsReproducedAndBeatsTheUnicycleOnTheHeldOutSession) {
  const std::string dir = test::temp_dir("warthog_velocity");
  auto r = test::run_dmpc("dataset --log " + kLog + " --session-gap 150 --previous-rates --out " + dir +
                          "/dataset_velocity.csv");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = test::run_dmpc("train --data " + dir +
                     "/dataset_velocity.csv --config configs/train_warthog_velocity.json --out " + dir + "/v.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string shipped_path = test::source_dir() + "/data/warthog_velocity_mlp.json";
  const Mlp trained = load_mlp(dir + "/v.json"), shipped = load_mlp(shipped_path);
  EXPECT_EQ(shipped.input_names, (std::vector<std::string>{"v", "omega", "v_b", "omega_b"}));
  EXPECT_EQ(trained.training["data_sha256"], shipped.training["data_sha256"]);
  VelocityNetworkDynamics a(trained), b(shipped);
  for (double th : {-2.0, 0.3})
    for (double vb : {-0.4, 0.8}) {
      const Vec5 x = (Vec5() << 0.0, 0.0, th, vb, 0.2).finished();
      EXPECT_LT((a.f(x, Vec2(0.5, 0.7)) - b.f(x, Vec2(0.5, 0.7))).norm(), 1e-9);
    }
  r = test::run_dmpc("evaluate --weights data/warthog_velocity_mlp.json --data " + dir +
                     "/dataset_velocity.csv --out " + dir + "/ev.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json ev = json::parse(test::slurp(dir + "/ev.json"));
  EXPECT_EQ(ev["scored"].get<std::string>().rfind("the session test split of ", 0), 0u) << ev["scored"];
  EXPECT_EQ(ev["n_scored"], 1463);  // session 6, every row that knows its previous rates
  for (int j = 0; j < 3; ++j) {
    const double net = ev["network"]["mse"][j].get<double>();
    EXPECT_LE(net, (j == 2 ? 0.7 : 0.95) * ev["unicycle_slip"]["mse"][j].get<double>()) << j;
    EXPECT_LE(net, 1.05 * ev["lag_line"]["mse"][j].get<double>()) << j;
  }
}

// The Husky's log (10 Hz) shows a heading lag but no forward lag at its step (the forward
// channel's pole comes out below 0: time constant 0, interval [0, 0]); its delay (5-95 % over
// 0-0.5 s) and its heading time constant (0.19-0.73 s) are not identified, so --lag refuses and
// names them; --lag --force writes it and the plant runs.
TEST(RealRobot, TheHuskysLagFitHasNoForwardLagAndAHeadingLag) {
  const std::string dir = test::temp_dir("husky_lag");
  auto r = test::run_dmpc("fit-plant --log data/robot_logs/husky_wetgrass.csv --lag --out " + dir + "/plant.json");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("the lag is not identified: "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("; delay 0.302 s [0, 0.503] (not identified)"), std::string::npos) << r.output;
  r = test::run_dmpc("fit-plant --log data/robot_logs/husky_wetgrass.csv --lag --force --out " + dir + "/plant.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json p = json::parse(test::slurp(dir + "/plant.json"))["plant"];
  EXPECT_EQ(p["time_constant"][0].get<double>(), 0.0);
  EXPECT_NEAR(p["time_constant"][1].get<double>(), 0.47, 0.05);
  r = test::run_dmpc("run --config configs/warthog_point_goal.json --plant " + dir +
                     "/plant.json --set scenario.max_time=0.5 --out " + dir + "/run");
  ASSERT_EQ(r.exit_code, 0) << r.output;
}

TEST(RealRobot, BothControllersParkTheFittedWarthog) {
  const std::string dir = test::temp_dir("warthog_run");
  auto r = test::run_dmpc("run --config configs/warthog_parking.json --seed 0 --out " + dir + "/run");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // The equalities below compare files, so they run the first 3 s only (a full run is 12 s of
  // closed loop, and this test is the suite's slowest under the sanitizers).
  const std::string short_run = "run --config configs/warthog_parking.json --seed 0 --set scenario.max_time=3 ";
  r = test::run_dmpc(short_run + "--out " + dir + "/short");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // run --plant takes fit-plant's fragment as it is: the same plant, the same run.
  json frag = {{"plant", json::parse(test::slurp(test::source_dir() + "/configs/warthog_parking.json"))["plant"]}};
  test::write_text(dir + "/plant.json", frag.dump());
  r = test::run_dmpc(short_run + "--plant " + dir + "/plant.json --out " + dir + "/run2");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(test::slurp(dir + "/short/dropout_mpc/trajectory.csv"),
            test::slurp(dir + "/run2/dropout_mpc/trajectory.csv"));
  // Without ensemble.dropout_p the members are drawn with the weights file's p (0.05 here).
  r = test::run_dmpc(short_run + "--set ensemble.dropout_p=null --out " + dir + "/run4");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(json::parse(test::slurp(dir + "/run4/config.json"))["ensemble"]["dropout_p"], 0.05);
  EXPECT_EQ(test::slurp(dir + "/short/dropout_mpc/members.csv"), test::slurp(dir + "/run4/dropout_mpc/members.csv"));
  test::write_text(dir + "/bad.json", R"({"plant": {"slip": 1}})");
  r = test::run_dmpc("run --config configs/warthog_parking.json --plant " + dir + "/bad.json --out " + dir + "/run3");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find(dir + "/bad.json: plant.slip: unknown key"), std::string::npos) << r.output;
  const json s = json::parse(test::slurp(dir + "/run/summary.json"));
  for (const char* c : {"neural_mpc", "dropout_mpc"}) {
    EXPECT_TRUE(s["controllers"][c]["reached_goal"].get<bool>()) << c;
    EXPECT_LE(s["controllers"][c]["final_error"]["norm"].get<double>(), 0.05) << c;
  }
}

TEST(RealRobot, BadInputsOfTheLogCommands) {
  const std::string dir = test::temp_dir("warthog_bad");
  struct Case {
    std::string args, expected;
  };
  test::write_text(dir + "/t.json", R"({"inputs": ["theta", "speed"]})");
  test::write_text(dir + "/d.csv", "x,y,theta,v,omega,xdot,ydot,thetadot\n0,0,0,1,0,1,0,0\n1,0,0,1,0,1,0,0\n");
  test::write_text(dir + "/s.json", R"({"inputs": ["v", "omega"], "frame": "body", "split": "session"})");
  test::write_text(dir + "/s1.json", R"({"split": "session", "test_sessions": [3]})");
  test::write_text(dir + "/ts.json", R"({"test_sessions": [0]})");
  test::write_text(dir + "/rot.json", R"({"inputs": ["v", "omega"], "rotations": 2})");
  test::write_text(dir + "/ds.csv",
                   "x,y,theta,v,omega,xdot,ydot,thetadot,session\n0,0,0,1,0,1,0,0,0\n1,0,0,1,0,1,0,0,0.5\n");
  test::write_text(dir + "/d1.csv",
                   "x,y,theta,v,omega,xdot,ydot,thetadot,session\n0,0,0,1,0,1,0,0,0\n1,0,0,1,0,1,0,0,1\n");
  const std::vector<Case> cases = {
      {"fit-plant --log " + kLog + " --plant-dt 0 --out " + dir + "/p.json", "--plant-dt: expected a positive step"},
      {"fit-plant --log " + kLog + " --settle -1 --out " + dir + "/p.json", "--settle: expected a time >= 0"},
      {"fit-plant --log " + kLog + " --lag-horizon 0 --out " + dir + "/p.json",
       "--lag-horizon: expected a positive time"},
      {"evaluate --weights data/warthog_mlp.json --data " + dir + "/d.csv --rows 0:3",
       "--rows 0:3: expected 0 <= FIRST < LAST <= 2 (the rows of " + dir + "/d.csv)"},
      {"evaluate --weights data/warthog_mlp.json --data " + dir + "/d.csv --rows 1-2",
       "--rows 1-2: expected FIRST:LAST"},
      {"evaluate --weights data/warthog_mlp.json --data " + dir + "/d.csv --sessions 0",
       "--sessions: " + dir + "/d.csv has no session column"},
      {"train --data " + dir + "/d.csv --config " + dir + "/t.json --out " + dir + "/w.json",
       "inputs: 'speed' is not one of the controller's features [x,y,theta,v,omega,sin_theta,cos_theta,v_b,omega_b]"},
      {"train --data " + dir + "/d.csv --config " + dir + "/s.json --out " + dir + "/w.json",
       "split \"session\" needs a session per row (`dataset --session-gap`, or several --log); a log of one session: "
       "\"split\": \"time\" holds out its last test_fraction"},
      {"train --data " + dir + "/d1.csv --config " + dir + "/s1.json --out " + dir + "/w.json",
       "the session split leaves no test rows (test_sessions)"},
      {"train --data " + dir + "/d1.csv --config " + dir + "/ts.json --out " + dir + "/w.json",
       "test_sessions: only with split: \"session\""},
      {"train --data " + dir + "/d.csv --config " + dir + "/rot.json --out " + dir + "/w.json",
       "rot.json: rotations: a world-frame model needs a heading input (theta, sin_theta, cos_theta)"},
      {"train --data " + dir + "/ds.csv --config " + dir + "/s.json --out " + dir + "/w.json",
       "ds.csv:3: column 'session': expected an integer >= 0"},
      {"dataset --log " + kLog + " --window 3 --out " + dir + "/x.csv", "--window: expected an even number"},
      {"dataset --log " + kLog + " --gap-factor 0.5 --out " + dir + "/x.csv", "--gap-factor: expected a number > 1"},
  };
  for (const auto& c : cases) {
    const auto r = test::run_dmpc(c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args << ": " << r.output;
    EXPECT_NE(r.output.find(c.expected), std::string::npos) << c.args << ": " << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
  }
  for (const char* f : {"p.json", "w.json", "x.csv"}) EXPECT_FALSE(std::filesystem::exists(dir + "/" + f)) << f;
}

}  // namespace
}  // namespace dmpc
