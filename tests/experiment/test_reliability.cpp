// Reliability through the executable: bad input (exit 2, nothing written), runtime failures
// (exit 1), interruption, faults survived inside a run, reproducibility.
#include <gtest/gtest.h>
#include <sys/mount.h>

#include <chrono>
#include <nlohmann/json.hpp>
#include <thread>

#include "support/test_util.hpp"

namespace dmpc {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string shipped_weights_with(const std::function<void(json&)>& mutate, const std::string& path) {
  json w = json::parse(test::slurp(test::source_dir() + "/data/jackal_mlp.json"));
  w.erase("calibration");  // fitted for the shipped network, refused for a changed one
  mutate(w);
  test::write_text(path, w.dump());
  return path;
}

struct BadInput {
  std::string name;
  std::string args;      // DIR is the test's directory
  std::string expected;  // substring of the one-line error
};
void PrintTo(const BadInput& b, std::ostream* os) { *os << b.name; }

class BadInputs : public ::testing::TestWithParam<BadInput> {};

TEST_P(BadInputs, ExitWith2AOneLineErrorAndWriteNothing) {
  const std::string dir = test::temp_dir("bad");
  test::write_text(dir + "/bad_json.json", "{\"ensemble\": {\"M\": 10,,}}");
  test::write_text(dir + "/inf_start.json", R"({"scenario": {"start": [0, 1e999, 0]}})");
  test::write_text(dir + "/sweep.json", R"({"scenarios": ["configs/parking.json"], "gird": {}})");
  test::write_text(dir + "/train.json", R"({"epochs": "many"})");
  test::write_text(dir + "/log.csv", "t,x,y,theta,v,omega\n0,0,0,0,1,0\n0.02,0,0,0,1\n");
  test::write_text(dir + "/data.csv", "x,y,theta,v,omega,xdot,ydot,thetadot\n0,0,0,0,0,0,0,0\n1,1,1,1,1,1,1,x\n");
  shipped_weights_with([](json& w) { w["layers"][0]["weight"][4].erase(0); }, dir + "/shape.json");
  shipped_weights_with([](json& w) { w["outputs"] = {"a", "b", "c"}; }, dir + "/names.json");
  std::string args = GetParam().args, expected = GetParam().expected;
  for (std::size_t p; (p = args.find("DIR")) != std::string::npos;) args.replace(p, 3, dir);
  for (std::size_t p; (p = expected.find("DIR")) != std::string::npos;) expected.replace(p, 3, dir);
  const auto before = std::distance(fs::directory_iterator(dir), fs::directory_iterator());
  const auto r = test::run_dmpc(args);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find(expected), std::string::npos) << r.output;
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), before) << "something was written";
}

INSTANTIATE_TEST_SUITE_P(
    Table, BadInputs,
    ::testing::Values(
        BadInput{"RunMalformedJson", "run --config DIR/bad_json.json --out DIR/o", "DIR/bad_json.json:1:"},
        BadInput{"RunPlantIsACsv",
                 "run --config configs/parking.json --plant data/robot_logs/husky_wetgrass.csv --out DIR/o",
                 "data/robot_logs/husky_wetgrass.csv: not a JSON file (it starts with 't,x,y,theta,v,omega'; a JSON "
                 "object starts with '{')"},
        BadInput{"RunTypoNamesTheKey", "run --config configs/parking.json --set ensemble.lamda=0.5 --out DIR/o",
                 "--set: ensemble.lamda: unknown key (did you mean 'ensemble.lambda'?)"},
        BadInput{"SweepGridTypoNamesTheFlag", "sweep --base configs/parking.json --grid ensemble.MM=1,2 --out DIR/s",
                 "--grid: ensemble.MM: unknown key (did you mean 'ensemble.M'?)"},
        BadInput{"CalibrateRunsGlobMatchedNothing",
                 "calibrate --config configs/calibration.json --runs 'DIR/nothing/*/' --out DIR/w.json",
                 "DIR/nothing/*/: does not exist (a glob pattern that matched nothing?)"},
        BadInput{"RunNonFiniteStart", "run --config DIR/inf_start.json --out DIR/o",
                 "DIR/inf_start.json: malformed JSON: number overflow parsing '1e999'"},
        BadInput{"RunNegativeXi", "run --config configs/parking.json --set ensemble.xi=-0.1 --out DIR/o",
                 "ensemble.xi: expected a number >= 0"},
        BadInput{"RunStartWrongLength", "run --config configs/parking.json --set 'scenario.start=[0,0]' --out DIR/o",
                 "scenario.start: expected 3 numbers, got 2"},
        BadInput{"RunWeightsBadShape", "run --config configs/parking.json --weights DIR/shape.json --out DIR/o",
                 "DIR/shape.json: layers[0].weight: expected 30 rows of 2, got row 4 with 1 numbers"},
        BadInput{"RunWeightsWrongOutputs", "run --config configs/parking.json --weights DIR/names.json --out DIR/o",
                 "DIR/names.json: outputs: the controller needs [xdot,ydot,thetadot] (world frame) or "
                 "[xdot_body,ydot_body,thetadot] (body frame), got [a,b,c]"},
        BadInput{"RunWeightsMissing", "run --config configs/parking.json --weights DIR/nope.json --out DIR/o",
                 "DIR/nope.json: cannot read file"},
        BadInput{"RunUnknownOption", "run --config configs/parking.json --lamda 3",
                 "not expected: 3 --lamda (see --help)"},
        BadInput{"RunMissingConfigOption", "run --seed 3", "--config is required"},
        BadInput{"PredictMissingInput", "predict --weights data/jackal_mlp.json --input DIR/none.csv --out DIR/o.csv",
                 "DIR/none.csv: cannot read file"},
        BadInput{"DatasetBadRow", "dataset --log DIR/log.csv --out DIR/o.csv",
                 "DIR/log.csv:3: expected 6 fields, got 5"},
        BadInput{"TrainBadCsv", "train --data DIR/data.csv --out DIR/o.json",
                 "DIR/data.csv:3: column 'thetadot': 'x' is not a number"},
        BadInput{"TrainBadConfigType", "train --data DIR/data.csv --config DIR/train.json --out DIR/o.json",
                 "DIR/train.json: epochs: expected an integer, got string \"many\""},
        BadInput{"SweepUnknownKey", "sweep --config DIR/sweep.json --out DIR/s", "DIR/sweep.json: gird: unknown key"},
        BadInput{"SweepBadGridValue", "sweep --base configs/parking.json --grid ensemble.kappa=0,1 --out DIR/s",
                 "ensemble.kappa: expected a number > 0, got 0"},
        BadInput{"SweepBadSeeds", "sweep --base configs/parking.json --seeds 5-1 --out DIR/s",
                 "--seeds: expected seeds like 0-19"},
        BadInput{"SummarizeNoDir", "summarize DIR/nothing", "DIR/nothing: does not exist"}),
    [](const ::testing::TestParamInfo<BadInput>& i) { return i.param.name; });

TEST(RuntimeFailure, UnwritableOutputExitsWith1) {
  const auto r = test::run_dmpc("run --config configs/parking.json --set scenario.max_time=0.3 --out /dev/null/run");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("/dev/null/run: cannot create directory"), std::string::npos) << r.output;
}

TEST(RuntimeFailure, FullDiskExitsWith1AndLeavesNoPartialRun) {
  const std::string dir = test::temp_dir("full");
  if (::mount("tmpfs", dir.c_str(), "tmpfs", 0, "size=64k") != 0)
    GTEST_SKIP() << "cannot mount a small tmpfs here (needs root): " << std::strerror(errno);
  test::write_text(dir + "/fill", std::string(40 * 1024, 'x'));
  const auto r = test::run_dmpc(
      "run --config configs/parking.json --set scenario.max_time=1 --set ensemble.M=2 --out " + dir + "/run");
  const bool exists = fs::exists(dir + "/run");
  ::umount(dir.c_str());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("No space left on device"), std::string::npos) << r.output;
  EXPECT_FALSE(exists) << "a partial run directory was left behind";
}

TEST(Interruption, SigtermStopsARunAndRemovesItsDirectory) {
  const std::string dir = test::temp_dir("sigterm");
  const auto r = test::run_command("cd " + test::source_dir() + " && " + test::exe() +
                                   " run --config configs/parking.json --set ensemble.M=40 --set ensemble.threads=1 "
                                   "--set scenario.tolerance=0.0001 --out " +
                                   dir + "/run > " + dir + "/out.txt 2>&1 & echo $!");
  const int pid = std::stoi(r.output);
  for (int i = 0; i < 500 && !fs::exists(dir + "/run/config.json"); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ASSERT_TRUE(fs::exists(dir + "/run/config.json")) << "the run did not start";
  test::run_command("kill -TERM " + std::to_string(pid));
  test::run_command("while kill -0 " + std::to_string(pid) + " 2>/dev/null; do sleep 0.05; done");
  EXPECT_NE(test::slurp(dir + "/out.txt").find("interrupted (signal 15): partial results removed"), std::string::npos)
      << test::slurp(dir + "/out.txt");
  EXPECT_FALSE(fs::exists(dir + "/run"));
}

TEST(Interruption, SigintStopsTrainingAndWritesNoWeights) {
  const std::string dir = test::temp_dir("sigint");
  test::write_text(dir + "/gen.json", R"({"examples": {"random_walk": 3000, "teleop": 3000}})");
  ASSERT_EQ(
      test::run_command(test::exe() + " generate-data --config " + dir + "/gen.json --out " + dir + "/d.csv").exit_code,
      0);
  const auto r = test::run_command(test::exe() + " train --data " + dir + "/d.csv --epochs 100000 --out " + dir +
                                   "/w.json > " + dir + "/out.txt 2>&1 & echo $!");
  const int pid = std::stoi(r.output);
  std::this_thread::sleep_for(std::chrono::milliseconds(700));
  test::run_command("kill -INT " + std::to_string(pid));
  test::run_command("while kill -0 " + std::to_string(pid) + " 2>/dev/null; do sleep 0.05; done");
  EXPECT_NE(test::slurp(dir + "/out.txt").find("interrupted (signal 2)"), std::string::npos)
      << test::slurp(dir + "/out.txt");
  EXPECT_FALSE(fs::exists(dir + "/w.json"));
}

TEST(Faults, OverflowingNetworkIsSurvivedWithFiniteInputsAndRecordedStatuses) {
  const std::string dir = test::temp_dir("overflow");
  shipped_weights_with(
      [](json& w) {
        for (auto& row : w["layers"][1]["weight"])
          for (auto& v : row) v = v.get<double>() * 1e306;
      },
      dir + "/overflow.json");
  const auto r = test::run_dmpc("run --config configs/parking.json --weights " + dir +
                                "/overflow.json --set scenario.max_time=1 "
                                "--set ensemble.M=3 --out " +
                                dir + "/run");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto members = test::read_text_csv(dir + "/run/dropout_mpc/members.csv");
  ASSERT_EQ(members.rows.size(), 30u);
  for (const auto& row : members.rows) {
    EXPECT_EQ(row[7], "nonfinite");
    EXPECT_EQ(row[4], "0");  // no vote
  }
  for (const auto& row : test::read_text_csv(dir + "/run/dropout_mpc/inputs.csv").rows)
    for (int c = 2; c < 8; ++c) EXPECT_TRUE(std::isfinite(std::stod(row[c]))) << row[c];
  const json m = json::parse(test::slurp(dir + "/run/dropout_mpc/metrics.json"));
  EXPECT_EQ(m["solves"]["by_status"]["nonfinite"], 40);  // (1 + 3) x 10 steps
  EXPECT_EQ(m["solves"]["failures"], 40);
  EXPECT_EQ(m["solves"]["steps_without_voters"], 10);
  EXPECT_EQ(m["steps"], 10);
}

TEST(Faults, ZeroTimeLimitIsSurvived) {
  const std::string dir = test::temp_dir("maxtime");
  const auto r = test::run_dmpc(
      "run --config configs/parking.json --set mpc.solver.method=slsqp "
      "--set mpc.solver.slsqp.maxtime=1e-9 --set scenario.max_time=1 "
      "--set ensemble.M=3 --out " +
      dir + "/run");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json m = json::parse(test::slurp(dir + "/run/dropout_mpc/metrics.json"));
  EXPECT_EQ(m["solves"]["by_status"]["maxtime"], 40);
  for (const auto& row : test::read_text_csv(dir + "/run/dropout_mpc/members.csv").rows) EXPECT_EQ(row[7], "maxtime");
  for (const auto& row : test::read_text_csv(dir + "/run/dropout_mpc/inputs.csv").rows)
    for (int c = 2; c < 8; ++c) EXPECT_TRUE(std::isfinite(std::stod(row[c])));
}

// Drops what legitimately differs between two runs of the same config and seed: timing and the
// thread count itself.
json without_timing(json j) {
  if (j.contains("ensemble")) j["ensemble"].erase("threads");
  // summary.json's controllers is an object of entries; config.json's is the list of names.
  const bool entries = j.contains("controllers") && j["controllers"].is_object();
  for (auto* c : {&j, entries ? &j["controllers"]["neural_mpc"] : nullptr,
                  entries ? &j["controllers"]["dropout_mpc"] : nullptr}) {
    if (!c) continue;
    c->erase("step_time_ms");
    c->erase("real_time_factor");
    c->erase("threads");
  }
  return j;
}

TEST(Reproducibility, RunDirectoriesAreIdenticalAcrossRerunsAndThreadCountsButForTiming) {
  const std::string dir = test::temp_dir("repro");
  // The same output directory each time (it is part of config.json), moved aside after each run.
  const std::string base =
      "run --config configs/point_goal.json --seed 11 --set scenario.max_time=2 --out " + dir + "/run";
  for (const auto& [name, threads] : std::vector<std::pair<std::string, int>>{{"a", 1}, {"b", 2}, {"c", 2}}) {
    ASSERT_EQ(test::run_dmpc(base + " --set ensemble.threads=" + std::to_string(threads)).exit_code, 0);
    fs::rename(dir + "/run", dir + "/" + name);
  }
  std::vector<std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir + "/a"))
    if (e.is_regular_file()) files.push_back(fs::relative(e.path(), dir + "/a").string());
  ASSERT_EQ(files.size(), 2u + 2u * 7u);  // config, summary; per controller 6 CSVs + metrics
  for (const auto& f : files) {
    for (const char* other : {"/b/", "/c/"}) {
      const std::string a = test::slurp(dir + "/a/" + f), b = test::slurp(dir + other + f);
      if (f.size() > 5 && f.substr(f.size() - 5) == ".json")
        EXPECT_EQ(without_timing(json::parse(a)), without_timing(json::parse(b))) << f;
      else
        EXPECT_EQ(a, b) << f;
    }
  }
}

}  // namespace
}  // namespace dmpc
