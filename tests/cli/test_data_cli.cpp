#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "dropout_mpc/model/mlp_io.hpp"
#include "dropout_mpc/util/csv.hpp"
#include "support/test_util.hpp"

namespace dmpc {
namespace {

TEST(DataCli, GenerateDatasetTrainPipelineIsDeterministic) {
  const std::string dir = test::temp_dir("pipe");
  test::write_text(dir + "/gen.json", R"({"seed": 3, "examples": {"random_walk": 1500, "teleop": 1500}})");
  auto r = test::run_command(test::exe() + " generate-data --config " + dir + "/gen.json --out " + dir + "/d.csv");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const CsvTable t = read_csv(dir + "/d.csv");
  EXPECT_EQ(t.header, (std::vector<std::string>{"x", "y", "theta", "v", "omega", "xdot", "ydot", "thetadot"}));
  EXPECT_EQ(t.rows.size(), 3000u);
  const std::string train = test::exe() + " train --data " + dir + "/d.csv --epochs 5 --seed 7 --out ";
  r = test::run_command(train + dir + "/w1.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("train: epoch 5/5"), std::string::npos) << r.output;
  r = test::run_command(train + dir + "/w2.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(test::slurp(dir + "/w1.json"), test::slurp(dir + "/w2.json"));
  const Mlp m = load_mlp(dir + "/w1.json");
  EXPECT_EQ(m.training["n_train"].get<int>(), 2400);
  EXPECT_EQ(m.training["config"]["seed"].get<int>(), 7);
  EXPECT_EQ(m.training["test_mse"].size(), 3u);
  // Another seed gives other weights.
  r = test::run_command(test::exe() + " train --data " + dir + "/d.csv --epochs 5 --seed 8 --out " + dir + "/w3.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(test::slurp(dir + "/w1.json"), test::slurp(dir + "/w3.json"));
}

TEST(DataCli, DatasetFromALogSplitsAtGaps) {
  const std::string dir = test::temp_dir("log");
  std::string log = "t,x,y,theta,v,omega\n";
  for (int i = 0; i < 10; ++i) log += std::to_string(i * 0.02) + "," + std::to_string(i * 0.01) + ",0,0,0.5,0\n";
  for (int i = 0; i < 10; ++i)
    log += std::to_string(5 + i * 0.02) + "," + std::to_string(1 + i * 0.01) + ",0,0,0.5,0\n";
  test::write_text(dir + "/log.csv", log);
  auto r =
      test::run_command(test::exe() + " dataset --log " + dir + "/log.csv --out " + dir + "/d.csv --min-examples 10");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // The gap threshold follows the log: 2.5 x its median step of 0.02 s.
  EXPECT_NE(r.output.find("18 examples from 20 rows"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("2 segments: 1 gap splits (step > 0.05 s = 2.5 x median step 0.02 s)"), std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("2 segment ends, 0 outlier poses dropped"), std::string::npos) << r.output;
  const CsvTable t = read_csv(dir + "/d.csv");
  for (const auto& row : t.rows) EXPECT_NEAR(row[5], 0.5, 1e-9);
  // Fewer usable rows than a model needs: one line, exit 2, nothing written.
  r = test::run_command(test::exe() + " dataset --log " + dir + "/log.csv --out " + dir + "/d2.csv");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find(dir + "/log.csv: 18 usable examples of 20 rows; a model needs at least 50"),
            std::string::npos)
      << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir + "/d2.csv"));
}

TEST(DataCli, TrainOnASeededSubsetRecordsItAndItsLearningCurve) {
  const std::string dir = test::temp_dir("subsample");
  std::string d = "x,y,theta,v,omega,xdot,ydot,thetadot\n";
  for (int i = 0; i < 200; ++i)
    d += "0,0," + std::to_string(0.01 * i) + ",1,0," + std::to_string(std::cos(0.01 * i)) + "," +
         std::to_string(std::sin(0.01 * i)) + ",0\n";
  test::write_text(dir + "/d.csv", d);
  test::write_text(dir + "/t.json", R"({"subsample": 0.25, "epochs": 20})");
  const auto r = test::run_command(test::exe() + " train --data " + dir + "/d.csv --config " + dir + "/t.json --out " +
                                   dir + "/w.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto w = nlohmann::json::parse(test::slurp(dir + "/w.json"))["training"];
  EXPECT_EQ(w["rows_in_file"], 200);
  EXPECT_EQ(w["examples"], 50);
  EXPECT_EQ(w["n_test"], 10);
  EXPECT_EQ(w["history"]["epoch"].size(), 20u);  // every epoch when there are fewer than 50
  EXPECT_EQ(w["history"]["epoch"].back(), 20);
}

TEST(DataCli, BadLogsNameTheLine) {
  const std::string dir = test::temp_dir("badlog");
  const std::string head = "t,x,y,theta,v,omega\n";
  struct Case {
    std::string body, expected;
  };
  const std::vector<Case> cases = {
      {"0,0,0,0,1,0\n0.1,0,0,0,1,0\n0.1,0,0,0,1,0\n", "log.csv:4: column 't': time 0.1 does not increase"},
      {"0,0,0,0,1,0\n0.1,nan,0,0,1,0\n", "log.csv:3: column 'x'"},
      {"0,0,0,0,1,0\n0.1,inf,0,0,1,0\n", "log.csv:3: column 'x'"},
      {"0,0,0,0,1\n", "log.csv:2: expected 6 fields"},
  };
  for (const auto& c : cases) {
    test::write_text(dir + "/log.csv", head + c.body);
    const auto r = test::run_command(test::exe() + " dataset --log " + dir + "/log.csv --out " + dir + "/d.csv");
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find(c.expected), std::string::npos) << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
  }
  test::write_text(dir + "/log.csv", "t,x,y,theta,v\n0,0,0,0,1\n");
  const auto r = test::run_command(test::exe() + " dataset --log " + dir + "/log.csv --out " + dir + "/d.csv");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("log.csv: missing column 'omega'"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir + "/d.csv"));
}

TEST(DataCli, BadInputsExitWith2AndNameTheProblem) {
  const std::string dir = test::temp_dir("bad");
  test::write_text(dir + "/gen.json", R"({"seed": 3, "exampels": {}})");
  auto r = test::run_command(test::exe() + " generate-data --config " + dir + "/gen.json --out " + dir + "/d.csv");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find(dir + "/gen.json: exampels: unknown key"), std::string::npos) << r.output;
  test::write_text(dir + "/t.json", R"({"learning_rate": -1})");
  test::write_text(dir + "/d.csv", "x,y,theta,v,omega,xdot,ydot,thetadot\n0,0,0,0,0,0,0,0\n1,1,1,1,1,1,1,1\n");
  r = test::run_command(test::exe() + " train --data " + dir + "/d.csv --config " + dir + "/t.json --out " + dir +
                        "/w.json");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("learning_rate: expected a number > 0"), std::string::npos) << r.output;
  test::write_text(dir + "/e.csv", "x,y,theta,v,omega,xdot,ydot\n0,0,0,0,0,0,0\n");
  r = test::run_command(test::exe() + " train --data " + dir + "/e.csv --out " + dir + "/w.json");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find(dir + "/e.csv: missing column 'thetadot'"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir + "/w.json"));
}

// Command-line values go into JSON files (configs, metadata, summaries), which must be UTF-8. An
// invalid byte in any option's value is a one-line error naming the option, exit 2, nothing
// written (train --data once ended in nlohmann's type_error text and exit 1, evaluate --weights
// too; run --weights blamed --set).
TEST(Cli, InvalidUtf8InAnyOptionIsAOneLineErrorNamingIt) {
  const std::string dir = test::temp_dir("utf8");
  const std::string bad = dir + "/$(printf 'x\\377')";  // a path with the byte 0xFF
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"train --data \"" + bad + ".csv\" --out " + dir + "/w.json", "--data: not valid UTF-8"},
      {"train --data data/jackal_sim.csv --epochs 1 --out \"" + bad + ".json\"", "--out: not valid UTF-8"},
      {"run --config configs/parking.json --weights \"" + bad + ".json\" --out " + dir + "/run",
       "--weights: not valid UTF-8"},
      {"run --config configs/parking.json --out \"" + bad + "\"", "--out: not valid UTF-8"},
      {"sweep --base configs/parking.json --out \"" + bad + "\"", "--out: not valid UTF-8"},
      {"audit \"" + bad + "\"", "dir: not valid UTF-8"},
      {"evaluate --weights \"" + bad + ".json\" --data data/jackal_sim.csv", "--weights: not valid UTF-8"},
      {"predict --weights data/jackal_mlp.json --input data/jackal_sim.csv --out \"" + bad + ".csv\"",
       "--out: not valid UTF-8"},
  };
  for (const auto& [args, message] : cases) {
    const auto r = test::run_dmpc(args);
    EXPECT_EQ(r.exit_code, 2) << args << "\n" << r.output;
    EXPECT_NE(r.output.find(message), std::string::npos) << args << "\n" << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << args << "\n" << r.output;
  }
  EXPECT_TRUE(std::filesystem::is_empty(dir));  // nothing written
}

}  // namespace
}  // namespace dmpc
