// Issue 13 through the executable: the shipped Warthog log, model and plant.
#include <gtest/gtest.h>

#include <algorithm>
#include <nlohmann/json.hpp>

#include "dropout_mpc/model/mlp_io.hpp"
#include "dropout_mpc/mpc/dynamics.hpp"
#include "support/test_util.hpp"

namespace dmpc {
namespace {

using nlohmann::json;

const std::string kLog = "data/robot_logs/warthog_grass.csv";

// data/README.md's commands reproduce data/warthog_mlp.json and the plant of configs/warthog_*.json,
// and the shipped model meets issue 13's target: held-out MSE at most the unicycle baseline's.
TEST(RealRobot, ShippedWarthogModelAndPlantAreReproducedAndTheModelBeatsTheUnicycleOnHeldOutData) {
  const std::string dir = test::temp_dir("warthog");
  auto r = test::run_dmpc("dataset --log " + kLog + " --out " + dir + "/dataset.csv");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("wrote 4254 examples from 4453 rows"), std::string::npos) << r.output;
  r = test::run_dmpc("train --data " + dir + "/dataset.csv --config configs/train_warthog.json --out " + dir + "/w.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const Mlp trained = load_mlp(dir + "/w.json"), shipped = load_mlp(test::source_dir() + "/data/warthog_mlp.json");
  EXPECT_EQ(shipped.input_names, (std::vector<std::string>{"v", "omega"}));  // body frame, no pose input
  EXPECT_EQ(shipped.output_names, body_output_names());
  EXPECT_EQ(trained.training["data_sha256"], shipped.training["data_sha256"]);
  NetworkDynamics a(trained), b(shipped);
  for (double th : {-2.0, 0.3, 3.0})
    for (double v : {-1.0, 0.5})
      EXPECT_LT((a.f(Vec3(0, 0, th), Vec2(v, 0.7)) - b.f(Vec3(0, 0, th), Vec2(v, 0.7))).norm(), 1e-9);

  r = test::run_dmpc("evaluate --weights data/warthog_mlp.json --data " + dir + "/dataset.csv --out " + dir + "/ev.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json ev = json::parse(test::slurp(dir + "/ev.json"));
  EXPECT_EQ(ev["split"], "time");
  EXPECT_EQ(ev["n_test"], 851);
  for (int j = 0; j < 3; ++j) {
    EXPECT_LE(ev["network"]["test_mse"][j].get<double>(), ev["unicycle_slip"]["test_mse"][j].get<double>()) << j;
    EXPECT_LT(ev["unicycle_slip"]["test_mse"][j].get<double>(), 0.6 * ev["zero"]["test_mse"][j].get<double>()) << j;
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
}

TEST(RealRobot, BothControllersParkTheFittedWarthog) {
  const std::string dir = test::temp_dir("warthog_run");
  auto r = test::run_dmpc("run --config configs/warthog_parking.json --seed 0 --out " + dir + "/run");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // run --plant takes fit-plant's fragment as it is: the same plant, the same run.
  json frag = {{"plant", json::parse(test::slurp(test::source_dir() + "/configs/warthog_parking.json"))["plant"]}};
  test::write_text(dir + "/plant.json", frag.dump());
  r = test::run_dmpc("run --config configs/warthog_parking.json --plant " + dir + "/plant.json --seed 0 --out " + dir + "/run2");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(test::slurp(dir + "/run/dropout_mpc/trajectory.csv"), test::slurp(dir + "/run2/dropout_mpc/trajectory.csv"));
  // Without ensemble.dropout_p the members are drawn with the weights file's p (0.05 here).
  r = test::run_dmpc("run --config configs/warthog_parking.json --set ensemble.dropout_p=null --seed 0 --out " + dir + "/run4");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(json::parse(test::slurp(dir + "/run4/config.json"))["ensemble"]["dropout_p"], 0.05);
  EXPECT_EQ(test::slurp(dir + "/run/dropout_mpc/members.csv"), test::slurp(dir + "/run4/dropout_mpc/members.csv"));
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
  const std::vector<Case> cases = {
      {"fit-plant --log " + kLog + " --plant-dt 0 --out " + dir + "/p.json", "--plant-dt: expected a positive step"},
      {"fit-plant --log " + kLog + " --settle -1 --out " + dir + "/p.json", "--settle: expected a time >= 0"},
      {"evaluate --weights data/warthog_mlp.json --data " + dir + "/d.csv", "not the data data/warthog_mlp.json was trained on"},
      {"train --data " + dir + "/d.csv --config " + dir + "/t.json --out " + dir + "/w.json",
       "inputs: 'speed' is not one of the controller's features [x,y,theta,v,omega,sin_theta,cos_theta]"},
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
