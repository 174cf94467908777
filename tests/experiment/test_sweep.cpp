#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <set>
#include <nlohmann/json.hpp>
#include <thread>

#include "dropout_mpc/experiment/config.hpp"
#include "dropout_mpc/experiment/sweep.hpp"
#include "dropout_mpc/util/error.hpp"
#include "support/test_util.hpp"

namespace dmpc {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string in_source(const std::string& cmd) { return "cd " + test::source_dir() + " && " + cmd; }

TEST(Sweep, ExpandsTheCartesianProductWithStableNames) {
  SweepSpec s;
  s.scenarios = {test::source_dir() + "/configs/parking.json", test::source_dir() + "/configs/point_goal.json"};
  s.grid = {parse_grid_arg("ensemble.M=1,2"), parse_grid_arg("ensemble.lambda=0.5,1")};
  s.seeds = parse_seeds("0,3", "--seeds");
  s.sets = {"scenario.max_time=1"};
  s.out = "/tmp/sw";
  const auto jobs = expand_jobs(s);
  ASSERT_EQ(jobs.size(), 2u * 2u * 2u * 2u);
  EXPECT_EQ(jobs[0].scenario, "parking");
  EXPECT_EQ(jobs[0].name, "ensemble.M=1_ensemble.lambda=0.5_seed=0");
  EXPECT_EQ(jobs[0].dir, "/tmp/sw/parking/ensemble.M=1_ensemble.lambda=0.5_seed=0");
  EXPECT_EQ(jobs[1].name, "ensemble.M=1_ensemble.lambda=0.5_seed=3");
  EXPECT_EQ(jobs[2].name, "ensemble.M=2_ensemble.lambda=0.5_seed=0");  // the first key varies fastest
  EXPECT_EQ(jobs[4].name, "ensemble.M=1_ensemble.lambda=1_seed=0");
  EXPECT_EQ(jobs[8].scenario, "point_goal");
  EXPECT_EQ(jobs[3].overrides, (std::vector<std::string>{"ensemble.threads=1", "scenario.max_time=1", "ensemble.M=2",
                                                         "ensemble.lambda=0.5", "plant.seed=3", "ensemble.seed=3"}));
  // The same spec gives the same names: resumable.
  const auto again = expand_jobs(s);
  for (std::size_t i = 0; i < jobs.size(); ++i) EXPECT_EQ(jobs[i].dir, again[i].dir);
  // Every job is validated before anything runs.
  SweepSpec bad = s;
  bad.grid = {parse_grid_arg("ensemble.lamda=0.5")};
  try {
    expand_jobs(bad);
    FAIL();
  } catch (const InputError& e) {
    // The flag that gave the key, and the key it was meant to be.
    EXPECT_EQ(std::string(e.what()), "--grid: ensemble.lamda: unknown key (did you mean 'ensemble.lambda'?)");
  }
  // Arrays are values: the commas inside their brackets do not split.
  const auto axis = parse_grid_arg("mpc.R_delta=[0.5,0.5],[1,2],[0,0]");
  ASSERT_EQ(axis.second.size(), 3u);
  EXPECT_EQ(axis.second[1], json::parse("[1,2]"));
  EXPECT_EQ(parse_grid_arg("controllers=[\"neural_mpc\"],[\"neural_mpc\",\"dropout_mpc\"]").second.size(), 2u);
  bad.grid = {parse_grid_arg("ensemble.M=-2")};
  EXPECT_THROW(expand_jobs(bad), InputError);
}

TEST(Sweep, TheShippedGoalSetHasThePaperScenariosARingAndTheWholeCircle) {
  const SweepSpec s = load_sweep_spec(test::source_dir() + "/configs/goal_set.json");
  ASSERT_EQ(s.scenarios.size(), 16u);
  SweepSpec one = s;
  for (auto& c : one.scenarios) c = test::source_dir() + "/" + c;
  one.seeds = {0};
  one.out = "/tmp/gs";
  const auto jobs = expand_jobs(one);
  ASSERT_EQ(jobs.size(), 16u);
  EXPECT_EQ(jobs[0].scenario, "parking");
  EXPECT_EQ(jobs[1].scenario, "point_goal");
  int behind = 0, far = 0, ring = 0, goal_at_pi = 0, start_near_pi = 0, start_away = 0;
  std::set<double> headings;
  for (std::size_t i = 2; i < jobs.size(); ++i) {
    const ExperimentConfig c = load_experiment_config(one.scenarios[i], jobs[i].overrides);
    EXPECT_EQ(c.scenario, jobs[i].scenario);
    const double r = c.goal.head<2>().norm();
    EXPECT_GE(r, 1.0 - 1e-5);  // goals are rounded to 1e-6
    EXPECT_LE(r, 2.0 + 1e-5);
    ring += c.scenario.rfind("ring_", 0) == 0;
    behind += c.goal[0] < -0.5;
    far += r > 1.9;
    headings.insert(c.goal[2]);
    goal_at_pi += std::abs(c.goal[2]) > M_PI - 1e-5;
    start_near_pi += std::abs(c.start[2]) > M_PI - 0.3;
    // Facing away: the goal lies more than 90 degrees off the start's heading.
    const Eigen::Vector2d to_goal = (c.goal - c.start).head<2>();
    start_away += to_goal.dot(Eigen::Vector2d(std::cos(c.start[2]), std::sin(c.start[2]))) < 0.0;
  }
  EXPECT_EQ(ring, 8);
  EXPECT_GE(behind, 3);  // it must reverse
  EXPECT_GE(far, 3);
  EXPECT_GE(headings.size(), 4u);
  // The whole circle (issue 22): final headings of +-pi, starts near the wrap, starts facing away.
  EXPECT_GE(goal_at_pi, 3);
  EXPECT_GE(start_near_pi, 2);
  EXPECT_GE(start_away, 3);
  // A scenario entry with its own overrides; bad entries name the file and the entry.
  const std::string dir = test::temp_dir("goalset");
  test::write_text(dir + "/bad.json", R"({"scenarios": [{"config": "configs/parking.json", "sett": {}}]})");
  try {
    load_sweep_spec(dir + "/bad.json");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.json: scenarios[0].sett: unknown key"), std::string::npos) << e.what();
  }
  test::write_text(dir + "/bad2.json", R"({"scenarios": [3]})");
  EXPECT_THROW(load_sweep_spec(dir + "/bad2.json"), InputError);
}

TEST(Sweep, SeedsAndGridArguments) {
  EXPECT_EQ(parse_seeds("0-3", "x"), (std::vector<long long>{0, 1, 2, 3}));
  EXPECT_EQ(parse_seeds("5,1-2,9", "x"), (std::vector<long long>{5, 1, 2, 9}));
  EXPECT_THROW(parse_seeds("3-1", "x"), InputError);
  EXPECT_THROW(parse_seeds("a", "x"), InputError);
  EXPECT_THROW(parse_seeds("1,1", "x"), InputError);
  const auto g = parse_grid_arg("mpc.integrator=euler,rk4");
  EXPECT_EQ(g.second, (std::vector<json>{"euler", "rk4"}));
  EXPECT_THROW(parse_grid_arg("ensemble.M"), InputError);
}

std::vector<std::string> done_jobs(const std::string& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.path().filename() == "summary.json" && e.path().parent_path().parent_path() != fs::path(dir))
      out.push_back(e.path().parent_path().string());
  std::sort(out.begin(), out.end());
  return out;
}

const std::string kSmall =
    " --base configs/parking.json --grid ensemble.M=1,2 --grid ensemble.lambda=0.6,0.8,1.0 --seeds 0-1 "
    "--set scenario.max_time=1.2 --jobs 2 --out ";

TEST(Sweep, ResumeAfterAKilledSweepLosesOnlyTheJobsInFlight) {
  const std::string dir = test::temp_dir("resume") + "/sweep";
  // Start the sweep in its own process group, kill the whole group mid-way with SIGKILL.
  const std::string start =
      in_source("setsid " + test::exe() + " sweep" + kSmall + dir + " > /dev/null 2>&1 & echo $!");
  const auto r = test::run_command(start);
  const int pid = std::stoi(r.output);
  std::size_t before = 0;
  for (int i = 0; i < 600 && before < 3; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (fs::exists(dir)) before = done_jobs(dir).size();
  }
  test::run_command("kill -KILL -" + std::to_string(pid));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const auto done_before = done_jobs(dir);
  ASSERT_GE(done_before.size(), 3u);
  ASSERT_LT(done_before.size(), 12u) << "the sweep finished before it was killed; the test needs slower jobs";
  std::map<std::string, fs::file_time_type> stamps;
  for (const auto& d : done_before) stamps[d] = fs::last_write_time(d + "/summary.json");
  // Rerun: the done jobs are skipped, the rest (including the killed partial ones) are redone.
  const auto rerun = test::run_command(in_source(test::exe() + " sweep" + kSmall + dir));
  ASSERT_EQ(rerun.exit_code, 0) << rerun.output;
  const std::string expect = "sweep: " + std::to_string(12 - done_before.size()) + " jobs run, " +
                             std::to_string(done_before.size()) + " skipped, 0 failed";
  EXPECT_NE(rerun.output.find(expect), std::string::npos) << rerun.output;
  EXPECT_EQ(done_jobs(dir).size(), 12u);
  for (const auto& [d, t] : stamps) EXPECT_EQ(fs::last_write_time(d + "/summary.json"), t) << d << " was redone";
  // Every job directory is complete.
  for (const auto& e : fs::directory_iterator(dir + "/parking"))
    EXPECT_TRUE(fs::exists(e.path() / "summary.json")) << e.path();
}

TEST(Sweep, SigtermStopsTheSweepAndRemovesThePartialJobs) {
  const std::string dir = test::temp_dir("term") + "/sweep";
  const auto r =
      test::run_command(in_source(test::exe() + " sweep" + kSmall + dir + " > " + dir + ".out 2>&1 & echo $!"));
  const int pid = std::stoi(r.output);
  for (int i = 0; i < 600; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (fs::exists(dir) && done_jobs(dir).size() >= 1) break;
  }
  test::run_command("kill -TERM " + std::to_string(pid));
  const auto w = test::run_command("while kill -0 " + std::to_string(pid) + " 2>/dev/null; do sleep 0.05; done; cat " +
                                   dir + ".out");
  EXPECT_NE(w.output.find("interrupted (signal 15): partial results removed"), std::string::npos) << w.output;
  for (const auto& e : fs::directory_iterator(dir + "/parking"))
    EXPECT_TRUE(fs::exists(e.path() / "summary.json")) << e.path();
}

TEST(Sweep, SummaryCsvHoldsOneRowPerJobWithItsParametersAndMetrics) {
  const std::string dir = test::temp_dir("csv") + "/sweep";
  const auto r = test::run_command(in_source(test::exe() +
                                             " sweep --base configs/parking.json --base configs/point_goal.json "
                                             "--grid ensemble.M=2 --grid ensemble.lambda=0.7,1 --seeds 4 "
                                             "--set scenario.max_time=0.6 --out " +
                                             dir));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto t = test::read_text_csv(dir + "/summary.csv");
  ASSERT_EQ(t.rows.size(), 4u);
  const std::vector<std::string> head = {"scenario",
                                         "job",
                                         "seed",
                                         "ensemble.M",
                                         "ensemble.lambda",
                                         "warnings",
                                         "neural_mpc_reached",
                                         "neural_mpc_time_to_goal",
                                         "neural_mpc_collided",
                                         "neural_mpc_contact_time",
                                         "neural_mpc_min_clearance",
                                         "neural_mpc_final_position_error"};
  EXPECT_EQ(std::vector<std::string>(t.header.begin(), t.header.begin() + head.size()), head);
  EXPECT_EQ(t.header.size(), 6u + 2u * 24u);
  EXPECT_EQ(t.rows[0][0], "parking");
  EXPECT_EQ(t.rows[0][1], "ensemble.M=2_ensemble.lambda=0.7_seed=4");
  EXPECT_EQ(t.rows[0][2], "4");
  EXPECT_EQ(t.rows[0][3], "2");
  EXPECT_EQ(t.rows[0][4], "0.7");
  EXPECT_EQ(t.rows[1][4], "1");
  EXPECT_EQ(t.rows[2][0], "point_goal");
  // The metrics are those of the job's summary.json.
  const json s = json::parse(test::slurp(dir + "/point_goal/ensemble.M=2_ensemble.lambda=1_seed=4/summary.json"));
  const std::size_t c = t.col("dropout_mpc_path_length");
  EXPECT_EQ(std::stod(t.rows[3][c]), s["controllers"]["dropout_mpc"]["path_length"].get<double>());
  EXPECT_EQ(t.rows[3][t.col("dropout_mpc_reached")], "0");  // 0.6 s is too short to arrive
  EXPECT_EQ(t.rows[3][t.col("dropout_mpc_time_to_goal")], "nan");
  // Its warnings: neither controller reached the goal in 0.6 s (issue 47), in summary.csv and status.json.
  EXPECT_EQ(t.rows[3][t.col("warnings")], std::to_string(s["warnings"].size()));
  EXPECT_EQ(s["warnings"].size(), 2u) << s["warnings"];
  EXPECT_EQ(t.rows[3][t.col("dropout_mpc_converged_share")], "1");
  const json st = json::parse(test::slurp(dir + "/status.json"));
  EXPECT_EQ(st["done_with_warnings"], 4);
  EXPECT_EQ(st["jobs"][3]["warnings"], 2);
  EXPECT_EQ(st["jobs"][3]["converged_share"]["dropout_mpc"], 1.0);
  // summarize regenerates the same file.
  const std::string first = test::slurp(dir + "/summary.csv");
  ASSERT_EQ(test::run_command(test::exe() + " summarize " + dir).exit_code, 0);
  EXPECT_EQ(test::slurp(dir + "/summary.csv"), first);
}

TEST(Sweep, SummaryHasTheOracleColumnsOnlyWhenAJobRanIt) {
  const std::string dir = test::temp_dir("csv_oracle") + "/sweep";
  const auto r = test::run_command(in_source(test::exe() +
                                             " sweep --base configs/parking.json --seeds 1 "
                                             "--set 'controllers=[\"neural_mpc\",\"dropout_mpc\",\"oracle_mpc\"]' "
                                             "--set ensemble.M=2 --set scenario.max_time=0.5 --out " +
                                             dir));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto t = test::read_text_csv(dir + "/summary.csv");
  EXPECT_EQ(t.header.size(), 4u + 3u * 24u);
  const json s = json::parse(test::slurp(dir + "/parking/seed=1/summary.json"));
  EXPECT_EQ(std::stod(t.rows[0][t.col("oracle_mpc_path_length")]),
            s["controllers"]["oracle_mpc"]["path_length"].get<double>());
  EXPECT_EQ(std::stod(t.rows[0][t.col("dropout_mpc_path_length")]),
            s["controllers"]["dropout_mpc"]["path_length"].get<double>());
  // audit replays the network's controllers only.
  const auto a = test::run_command(in_source(test::exe() + " audit " + dir + "/parking/seed=1 --restarts 0"));
  ASSERT_EQ(a.exit_code, 0) << a.output;
  EXPECT_TRUE(std::filesystem::exists(dir + "/parking/seed=1/dropout_mpc/audit.json"));
  EXPECT_FALSE(std::filesystem::exists(dir + "/parking/seed=1/oracle_mpc/audit.json"));
}

TEST(Sweep, GridArgumentsAddAxesToASweepConfigFile) {
  const std::string dir = test::temp_dir("gridconfig");
  auto r = test::run_command(in_source(test::exe() +
                                       " sweep --config configs/goal_set.json --grid ensemble.lambda=0.5,0.7 "
                                       "--seeds 0 --out " +
                                       dir + "/s --emit-jobs " + dir + "/jobs.txt"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string jobs = test::slurp(dir + "/jobs.txt");
  EXPECT_EQ(std::count(jobs.begin(), jobs.end(), '\n'), 32);  // 16 goals x 2 lambdas
  EXPECT_NE(jobs.find("/ring_315/ensemble.lambda=0.5_seed=0' --force"), std::string::npos) << jobs;
  test::write_text(dir + "/m.json", R"({"scenarios": ["configs/parking.json"], "grid": {"ensemble.M": [1, 2]}})");
  r = test::run_command(in_source(test::exe() + " sweep --config " + dir + "/m.json --grid ensemble.M=5 --out " + dir +
                                  "/t --emit-jobs " + dir + "/jobs2.txt"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--grid ensemble.M: already a grid axis of " + dir + "/m.json"), std::string::npos)
      << r.output;
  r = test::run_command(in_source(test::exe() +
                                  " sweep --base configs/parking.json --grid ensemble.M=1 --grid ensemble.M=2 "
                                  "--out " +
                                  dir + "/u --emit-jobs " + dir + "/jobs3.txt"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--grid ensemble.M: given twice"), std::string::npos) << r.output;
}

TEST(Sweep, EmittedJobListRunsThroughGnuParallel) {
  const std::string dir = test::temp_dir("parallel");
  const std::string sweep = dir + "/sweep";
  auto r = test::run_command(in_source(test::exe() +
                                       " sweep --base configs/parking.json --grid ensemble.M=1,2 --seeds 0-1 "
                                       "--set scenario.max_time=0.5 --out " +
                                       sweep + " --emit-jobs " + dir + "/jobs.txt"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string jobs = test::slurp(dir + "/jobs.txt");
  EXPECT_EQ(std::count(jobs.begin(), jobs.end(), '\n'), 4);
  EXPECT_NE(jobs.find(" run --config 'configs/parking.json' --out '" + sweep + "/parking/ensemble.M=1_seed=0' --force"),
            std::string::npos)
      << jobs;
  EXPECT_FALSE(fs::exists(sweep + "/parking"));  // nothing ran
  // Run the list from elsewhere: each line is self-contained.
  r = test::run_command("cd / && parallel --will-cite --jobs 2 < " + dir + "/jobs.txt");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = test::run_command(test::exe() + " summarize " + sweep);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(test::read_text_csv(sweep + "/summary.csv").rows.size(), 4u);
  // Emitting again lists only what is not done.
  r = test::run_command(in_source(test::exe() +
                                  " sweep --base configs/parking.json --grid ensemble.M=1,2 --seeds 0-1 "
                                  "--set scenario.max_time=0.5 --out " +
                                  sweep + " --emit-jobs " + dir + "/jobs2.txt"));
  EXPECT_NE(r.output.find("wrote 0 job commands (4 already done)"), std::string::npos) << r.output;
}

TEST(Sweep, StatusCountsEveryJobWithItsStateAndReason) {
  // A local sweep in which one job's run refuses its weights file (the sweep checks configs, not
  // the files they name): status.json counts it as failed, with the run's error from its log.
  const std::string dir = test::temp_dir("status");
  test::write_text(dir + "/bad.json", "{\"layers\": [\n");
  const std::string sweep = dir + "/sweep";
  auto r = test::run_command(
      in_source(test::exe() + " sweep --base configs/parking.json --grid model.weights=data/jackal_mlp.json," + dir +
                "/bad.json --seeds 0 --set scenario.max_time=0.3 --jobs 1 --out " + sweep));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("sweep: 2 jobs: 1 done, 1 failed, 0 incomplete, 0 not run"), std::string::npos) << r.output;
  json st = json::parse(test::slurp(sweep + "/status.json"));
  ASSERT_EQ(st["jobs"].size(), 2u);
  EXPECT_EQ(st["jobs"][0]["state"], "done");
  EXPECT_EQ(st["jobs"][1]["state"], "failed");
  const std::string reason = st["jobs"][1]["reason"];
  EXPECT_EQ(reason.rfind("2: error: " + dir + "/bad.json:", 0), 0u) << reason;
  const std::string log = st["jobs"][1]["log"];
  EXPECT_EQ(
      log, sweep + "/logs/parking__model.weights=" + [&] {
        std::string n = dir + "/bad.json";
        std::replace(n.begin(), n.end(), '/', '-');
        return n;
      }() + "_seed=0.log");
  const std::string text = test::slurp(log);
  EXPECT_EQ(text.substr(text.size() - 8), "exit: 2\n") << text;
  EXPECT_EQ(test::slurp(st["jobs"][0]["log"].get<std::string>()).find("exit: 0\n"),
            test::slurp(st["jobs"][0]["log"].get<std::string>()).size() - 8);
  // A log with no exit line (a job killed with its Slurm task) is "incomplete"; no log is "not run".
  test::write_text(log, "run: step 3\n");
  r = test::run_command(test::exe() + " summarize " + sweep);
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("summarize: 2 jobs: 1 done, 0 failed, 1 incomplete, 0 not run"), std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("is not complete"), std::string::npos) << r.output;
  std::filesystem::remove(log);
  r = test::run_command(test::exe() + " summarize " + sweep);
  EXPECT_NE(r.output.find("1 done, 0 failed, 0 incomplete, 1 not run"), std::string::npos) << r.output;
  // The summary itself holds the finished job only.
  EXPECT_EQ(test::read_text_csv(sweep + "/summary.csv").rows.size(), 1u);
}

TEST(Sweep, EmittedJobsWriteTheirLogWithTheExitStatus) {
  const std::string dir = test::temp_dir("emitlog");
  const std::string sweep = dir + "/sweep";
  auto r = test::run_command(in_source(test::exe() +
                                       " sweep --base configs/parking.json --seeds 0 --set scenario.max_time=0.3 "
                                       "--out " +
                                       sweep + " --emit-jobs " + dir + "/jobs.txt"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = test::run_command("cd / && bash " + dir + "/jobs.txt");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string text = test::slurp(sweep + "/logs/parking__seed=0.log");
  EXPECT_EQ(text.substr(text.size() - 8), "exit: 0\n") << text;
  r = test::run_command(test::exe() + " summarize " + sweep);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("summarize: 1 jobs: 1 done, 0 failed, 0 incomplete, 0 not run"), std::string::npos)
      << r.output;
}

}  // namespace
}  // namespace dmpc
