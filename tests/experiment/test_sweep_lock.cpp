// One writer per sweep directory (sweep_lock.hpp), and a sweep that no sequence of concurrent,
// killed or repeated commands leaves in need of a hand repair. Real processes throughout.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <thread>

#include "dropout_mpc/experiment/run_directory.hpp"
#include "support/test_util.hpp"

namespace dmpc {
namespace {

namespace fs = std::filesystem;

std::string in_source(const std::string& cmd) { return "cd " + test::source_dir() + " && " + cmd; }

// Converged SLSQP members: each job takes about a second, so a second command lands mid-sweep.
const std::string kSlow =
    " --base configs/parking.json --grid ensemble.M=6,8 --seeds 0-1 --set mpc.solver.method=slsqp "
    "--set mpc.solver.slsqp.maxeval=1000 --set mpc.solver.slsqp.blocking.length=1 --jobs 1 --out ";

/// Starts a sweep in its own process group; returns its pid once it holds the lock and has written
/// sweep.json (which it writes after taking the lock).
int start_holder(const std::string& dir) {
  const auto r = test::run_command(
      in_source("setsid " + test::exe() + " sweep" + kSlow + dir + " > " + dir + ".out 2>&1 & echo $!"));
  const int pid = std::stoi(r.output);
  for (int i = 0; i < 1500; ++i) {
    if (fs::exists(dir + "/sweep.json") && fs::exists(dir + "/.lock") && !test::slurp(dir + "/.lock").empty()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return pid;
}

void wait_for_exit(int pid) {
  test::run_command("while kill -0 " + std::to_string(pid) + " 2>/dev/null; do sleep 0.05; done");
}

std::size_t complete_jobs(const std::string& dir) {
  std::size_t n = 0;
  if (!fs::exists(dir + "/parking")) return 0;
  for (const auto& e : fs::directory_iterator(dir + "/parking")) n += run_dir::is_complete(e.path().string());
  return n;
}

TEST(SweepLock, ASecondSweepOrSummarizeRefusesNamingTheHolderAndChangesNothing) {
  const std::string dir = test::temp_dir("two") + "/sweep";
  const int pid = start_holder(dir);
  const std::string holder = test::slurp(dir + "/.lock");
  EXPECT_EQ(holder.rfind("sweep, pid " + std::to_string(pid) + " on host ", 0), 0u) << holder;
  const std::string sweep_json = test::slurp(dir + "/sweep.json");
  const auto stamp = fs::last_write_time(dir + "/sweep.json");
  const std::string refusal = "error: " + dir + ": another writer holds it: " + holder.substr(0, holder.size() - 1) +
                              " (or the jobs it started); wait for it to end\n";
  auto r = test::run_command(in_source(test::exe() + " sweep" + kSlow + dir));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.output, refusal);
  r = test::run_command(in_source(test::exe() + " sweep" + kSlow + dir + " --emit-jobs " + dir + ".jobs"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.output, refusal);
  EXPECT_FALSE(fs::exists(dir + ".jobs"));
  r = test::run_command(test::exe() + " summarize " + dir);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.output, refusal);
  EXPECT_EQ(fs::last_write_time(dir + "/sweep.json"), stamp);
  EXPECT_EQ(test::slurp(dir + "/sweep.json"), sweep_json);
  // The holder finishes undisturbed, and releases the lock: its record is cleared.
  wait_for_exit(pid);
  const std::string out = test::slurp(dir + ".out");
  EXPECT_NE(out.find("sweep: 4 jobs run, 0 skipped, 0 failed"), std::string::npos) << out;
  EXPECT_EQ(complete_jobs(dir), 4u);
  EXPECT_EQ(test::slurp(dir + "/.lock"), "");
  r = test::run_command(test::exe() + " summarize " + dir);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(r.output.find("took over"), std::string::npos) << r.output;
}

TEST(SweepLock, AKilledHoldersLockIsTakenOverWithAMessageAndTheSweepCompletes) {
  const std::string dir = test::temp_dir("killed") + "/sweep";
  const int pid = start_holder(dir);
  for (int i = 0; i < 1500 && complete_jobs(dir) < 1; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  test::run_command("kill -KILL -" + std::to_string(pid));  // the sweep and the job it was running
  wait_for_exit(pid);
  const std::string holder = test::slurp(dir + "/.lock");
  ASSERT_EQ(holder.rfind("sweep, pid " + std::to_string(pid), 0), 0u) << "SIGKILL leaves the record: " << holder;
  const std::size_t before = complete_jobs(dir);
  ASSERT_LT(before, 4u) << "the sweep finished before it was killed; the test needs slower jobs";
  const auto r = test::run_command(in_source(test::exe() + " sweep" + kSlow + dir));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("sweep: took over the lock of " + dir + " from " + holder.substr(0, holder.size() - 1) +
                          ", which is gone\n"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("sweep: " + std::to_string(4 - before) + " jobs run, " + std::to_string(before) +
                          " skipped, 0 failed"),
            std::string::npos)
      << r.output;
  EXPECT_EQ(complete_jobs(dir), 4u);
  EXPECT_EQ(test::slurp(dir + "/.lock"), "");
}

TEST(SweepLock, SigtermReleasesTheLockCleanly) {
  const std::string dir = test::temp_dir("term") + "/sweep";
  const int pid = start_holder(dir);
  test::run_command("kill -TERM " + std::to_string(pid));
  wait_for_exit(pid);
  EXPECT_NE(test::slurp(dir + ".out").find("interrupted (signal 15)"), std::string::npos) << test::slurp(dir + ".out");
  EXPECT_EQ(test::slurp(dir + "/.lock"), "");
  const auto r = test::run_command(test::exe() + " summarize " + dir);
  EXPECT_EQ(r.output.find("took over"), std::string::npos) << r.output;
}

TEST(SweepLock, AParentThatHoldsTheLockPassesItToItsChildren) {
  // What slurm_sweep.sh does: flock(1) on SWEEP_DIR/.lock, then dropout_mpc with the descriptor named.
  const std::string dir = test::temp_dir("inherit") + "/sweep";
  fs::create_directories(dir);
  const std::string sweep =
      test::exe() + " sweep --base configs/point_goal.json --seeds 0 --set scenario.max_time=0.3 --out " + dir;
  const auto r = test::run_command(in_source("exec 9<>" + dir + "/.lock && flock -n 9 && echo 'script, pid 1' > " +
                                             dir + "/.lock && DROPOUT_MPC_SWEEP_LOCK_FD=9 " + sweep +
                                             " > /dev/null && " + sweep + " 2>&1" + "; echo rc=$?"));
  // The child with the descriptor ran; the one without it was refused by its own parent's lock.
  EXPECT_NE(r.output.find("error: " + dir + ": another writer holds it: script, pid 1"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("rc=2"), std::string::npos) << r.output;
  EXPECT_EQ(complete_jobs(dir), 0u);  // point_goal, not parking
  EXPECT_TRUE(run_dir::is_complete(dir + "/point_goal/seed=0"));
}

TEST(SweepLock, ASummaryJsonWithoutItsFilesIsIncompleteAndTheSweepRerunsIt) {
  // What two sweeps racing on one directory used to leave: a job directory holding only summary.json.
  const std::string dir = test::temp_dir("orphan") + "/sweep";
  const std::string sweep = test::exe() +
                            " sweep --base configs/point_goal.json --grid ensemble.M=1,3 --seeds 0 "
                            "--set scenario.max_time=0.3 --jobs 1 --out " +
                            dir;
  auto r = test::run_command(in_source(sweep));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string job = dir + "/point_goal/ensemble.M=3_seed=0";
  const std::string summary = test::slurp(job + "/summary.json");
  fs::remove_all(job);
  fs::create_directories(job);
  test::write_text(job + "/summary.json", summary);
  r = test::run_command(test::exe() + " summarize " + dir);
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("summarize: 2 jobs: 1 done, 0 failed, 1 incomplete, 0 not run"), std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("incomplete: point_goal/ensemble.M=3_seed=0: summary.json stands without config.json"),
            std::string::npos)
      << r.output;
  EXPECT_EQ(test::read_text_csv(dir + "/summary.csv").rows.size(), 1u);  // left out, not misread
  r = test::run_command(in_source(sweep));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("sweep: 1 jobs run, 1 skipped, 0 failed"), std::string::npos) << r.output;
  EXPECT_TRUE(run_dir::is_complete(job));
}

TEST(SweepLock, ANameThatWouldLeaveTheSweepDirectoryIsRefusedBeforeAnythingIsWritten) {
  const std::string dir = test::temp_dir("escape");
  for (const std::string& args :
       {std::string("--grid 'scenario.name=../../escaped'"), std::string("--set 'scenario.name=..'"),
        std::string("--set \"scenario.name=$(printf 'a\\tb')\""), std::string("--grid 'scenario.name=ok,a/b'")}) {
    const auto r = test::run_command(in_source(test::exe() + " sweep --base configs/point_goal.json " + args +
                                               " --seeds 0 --set scenario.max_time=0.3 --out " + dir + "/d/s"));
    EXPECT_EQ(r.exit_code, 2) << args << ": " << r.output;
    EXPECT_EQ(r.output.rfind("error: configs/point_goal.json: scenario.name: \"", 0), 0u) << r.output;
    EXPECT_NE(r.output.find("cannot name a directory"), std::string::npos) << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
  }
  EXPECT_FALSE(fs::exists(dir + "/d"));
  EXPECT_FALSE(fs::exists(dir + "/escaped"));
  EXPECT_FALSE(fs::exists(fs::path(dir).parent_path() / "escaped"));
}

}  // namespace
}  // namespace dmpc
