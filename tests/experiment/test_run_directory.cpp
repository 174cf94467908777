#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <set>
#include <nlohmann/json.hpp>

#include "dropout_mpc/experiment/run_directory.hpp"
#include "dropout_mpc/experiment/run_series.hpp"
#include "dropout_mpc/util/csv.hpp"
#include "dropout_mpc/util/error.hpp"
#include "support/test_util.hpp"

namespace dmpc {
namespace {

namespace fs = std::filesystem;

using test::error_of;

/// A short real run with two controllers, made once.
const std::string& finished_run() {
  static const std::string dir = [] {
    const std::string d = test::temp_dir("rundir") + "/run";
    const auto r = test::run_dmpc("run --config configs/point_goal.json --set scenario.max_time=0.3 --out " + d);
    EXPECT_EQ(r.exit_code, 0) << r.output;
    return d;
  }();
  return dir;
}

TEST(RunDirectory, WhatRunWritesIsCompleteAndEveryMissingPieceIsNamed) {
  const std::string& run = finished_run();
  EXPECT_TRUE(run_dir::is_complete(run)) << run_dir::check_complete(run).reason;
  // The writer's files are the module's names, with the module's columns.
  for (const char* c : {"neural_mpc", "dropout_mpc"}) {
    for (const std::string& f : run_dir::controller_files())
      EXPECT_TRUE(fs::exists(run + "/" + c + "/" + f)) << c << "/" << f;
    EXPECT_EQ(test::read_text_csv(run_dir::controller_file(run, c, run_dir::kTrajectory)).header,
              run_dir::trajectory_columns());
    EXPECT_EQ(test::read_text_csv(run_dir::controller_file(run, c, run_dir::kSolves)).header,
              run_dir::solves_columns());
    EXPECT_EQ(test::read_text_csv(run_dir::controller_file(run, c, run_dir::kMembers)).header,
              run_dir::members_columns());
    EXPECT_EQ(test::read_text_csv(run_dir::controller_file(run, c, run_dir::kInputs)).header,
              run_dir::inputs_columns());
  }
  // Each piece removed in turn from a copy: not complete, and the reason names it.
  struct Case {
    std::string remove, reason;
  };
  for (const Case& k :
       std::vector<Case>{{"summary.json", "no summary.json"},
                         {"config.json", "summary.json stands without config.json"},
                         {"dropout_mpc/metrics.json", "summary.json stands without dropout_mpc/metrics.json"},
                         {"neural_mpc/solves.csv", "summary.json stands without neural_mpc/solves.csv"},
                         {"neural_mpc", "summary.json stands without neural_mpc/trajectory.csv"}}) {
    const std::string copy = test::temp_dir("rundir_copy") + "/run";
    fs::copy(run, copy, fs::copy_options::recursive);
    fs::remove_all(copy + "/" + k.remove);
    const run_dir::Completeness c = run_dir::check_complete(copy);
    EXPECT_FALSE(c.complete) << k.remove;
    EXPECT_EQ(c.reason, k.reason);
    EXPECT_EQ(error_of([&] { run_dir::require_complete(copy); }),
              copy + ": not a complete run directory (" + k.reason + ")");
  }
  EXPECT_EQ(error_of([] { run_dir::require_complete("/nonexistent/run"); }), "/nonexistent/run: does not exist");
  const std::string bad = test::temp_dir("rundir_bad");
  test::write_text(bad + "/summary.json", "{\"controllers\": ");
  EXPECT_EQ(run_dir::check_complete(bad).reason.rfind("summary.json does not parse: ", 0), 0u)
      << run_dir::check_complete(bad).reason;
}

/// A copy of finished_run() with summary.json's format_version set to `v` (removed when null).
std::string with_version(const nlohmann::json& v) {
  const std::string copy = test::temp_dir("rundir_version") + "/run";
  fs::copy(finished_run(), copy, fs::copy_options::recursive);
  nlohmann::json s = nlohmann::json::parse(test::slurp(copy + "/summary.json"));
  if (v.is_null())
    s.erase("format_version");
  else
    s["format_version"] = v;
  test::write_text(copy + "/summary.json", s.dump(2));
  return copy;
}

// run writes the build's format version; a run is judged by the version it was written with: one
// written before versions were recorded (no field) is complete with the files of then, a version
// this build cannot know or a field that is no version is refused by name, and a file required
// since version 0 is required of every version.
TEST(RunDirectory, CompletenessIsJudgedByTheFormatVersionTheRunWasWrittenWith) {
  const auto s = nlohmann::json::parse(test::slurp(finished_run() + "/summary.json"));
  EXPECT_EQ(s.at("format_version"), run_dir::kFormatVersion);
  EXPECT_TRUE(run_dir::is_complete(with_version(nullptr)));
  EXPECT_EQ(run_dir::controller_files(0), run_dir::controller_files(run_dir::kFormatVersion));
  EXPECT_EQ(run_dir::check_complete(with_version(run_dir::kFormatVersion + 1)).reason,
            "summary.json's format_version " + std::to_string(run_dir::kFormatVersion + 1) +
                " is newer than this build reads (" + std::to_string(run_dir::kFormatVersion) +
                "): read it with the dropout_mpc that wrote it");
  EXPECT_EQ(run_dir::check_complete(with_version("1")).reason,
            "summary.json's format_version \"1\" is not a version (an integer from 1)");
  EXPECT_FALSE(run_dir::is_complete(with_version(0)));
  const std::string old = with_version(nullptr);
  fs::remove(old + "/neural_mpc/members.csv");
  EXPECT_EQ(run_dir::check_complete(old).reason, "summary.json stands without neural_mpc/members.csv");
}

// The table is the one source: every name the module exports is in it once, its CSVs carry the
// columns the writer wrote, and what it requires is what controller_files gives.
TEST(RunDirectory, TheTableOfRunFilesNamesEveryFileOnceWithTheWritersColumns) {
  std::set<std::string> names, keys;
  std::vector<std::string> required;
  for (const run_dir::RunFile& f : run_dir::run_files()) {
    EXPECT_TRUE(names.insert(f.name).second) << f.name;
    EXPECT_TRUE(keys.insert(f.key).second) << f.key;
    if (f.scope == run_dir::Scope::Controller && f.required_since >= 0) required.emplace_back(f.name);
    const std::string path = f.scope == run_dir::Scope::Run
                                 ? run_dir::file(finished_run(), f.name)
                                 : run_dir::controller_file(finished_run(), "neural_mpc", f.name);
    if (f.required_since >= 0) {
      EXPECT_TRUE(fs::exists(path)) << path;
    }
    if (f.columns && fs::exists(path)) {
      const std::vector<std::string> header = test::read_text_csv(path).header;
      ASSERT_GE(header.size(), f.columns().size()) << path;
      EXPECT_EQ(std::vector<std::string>(header.begin(), header.begin() + static_cast<long>(f.columns().size())),
                f.columns())
          << path;
    }
  }
  for (const char* n : {run_dir::kConfig, run_dir::kSummary, run_dir::kTrajectory, run_dir::kInputs, run_dir::kMembers,
                        run_dir::kUncertainty, run_dir::kCalibration, run_dir::kSolves, run_dir::kHorizons,
                        run_dir::kMetrics, run_dir::kAuditCsv, run_dir::kAudit})
    EXPECT_EQ(names.count(n), 1u) << n;
  EXPECT_EQ(required, run_dir::controller_files());
}

// The typed readers give each file's columns by name: read again here by column name, every field
// of every series agrees with the reader's member (the reader's positions are the writer's).
TEST(RunDirectory, TheTypedSeriesReadersGiveEachColumnWhereTheWriterPutIt) {
  const std::string dir = finished_run() + "/dropout_mpc";
  const CsvTable traj = read_csv(dir + "/trajectory.csv", true), inp = read_csv(dir + "/inputs.csv", true),
                 cal = read_csv(dir + "/calibration.csv", true), unc = read_csv(dir + "/uncertainty.csv", true);
  const run_dir::Trajectory T = run_dir::read_trajectory(dir + "/trajectory.csv");
  const run_dir::Inputs I = run_dir::read_inputs(dir + "/inputs.csv");
  const run_dir::CalibrationSeries C = run_dir::read_calibration_series(dir + "/calibration.csv");
  const run_dir::UncertaintySeries U = run_dir::read_uncertainty(dir + "/uncertainty.csv");
  ASSERT_GT(I.size(), 1u);
  ASSERT_EQ(T.size(), traj.rows.size());
  ASSERT_EQ(U.size(), unc.rows.size());
  auto same = [](double a, double b) { return a == b || (std::isnan(a) && std::isnan(b)); };
  const char* xyz[3] = {"x", "y", "theta"};
  for (std::size_t i = 0; i < T.size(); ++i) {
    EXPECT_EQ(T.step[i], static_cast<long long>(traj.rows[i][traj.column("step")]));
    for (int j = 0; j < 3; ++j) EXPECT_EQ(T.x[i][j], traj.rows[i][traj.column(xyz[j])]);
  }
  for (std::size_t i = 0; i < I.size(); ++i) {
    EXPECT_EQ(I.t[i], inp.rows[i][inp.column("t")]);
    EXPECT_EQ(I.u[i][1], inp.rows[i][inp.column("omega")]);
    EXPECT_EQ(I.u_nn[i][0], inp.rows[i][inp.column("v_nn")]);
    EXPECT_TRUE(same(I.u_ens[i][1], inp.rows[i][inp.column("omega_ens")]));
  }
  for (std::size_t i = 0; i < C.size(); ++i)
    for (int j = 0; j < 3; ++j) {
      EXPECT_TRUE(same(C.err[i][j], cal.rows[i][cal.column(std::string("err_") + xyz[j])]));
      EXPECT_TRUE(same(C.z[i][j], cal.rows[i][cal.column(std::string("z_") + xyz[j])]));
    }
  for (std::size_t i = 0; i < U.size(); ++i)
    for (int j = 0; j < 3; ++j) {
      EXPECT_EQ(U.mean[i][j], unc.rows[i][unc.column(std::string("mean_") + xyz[j])]);
      EXPECT_EQ(U.std[i][j], unc.rows[i][unc.column(std::string("std_") + xyz[j])]);
      EXPECT_EQ(U.epistemic_std[i][j], unc.rows[i][unc.column(std::string("epistemic_std_") + xyz[j])]);
    }
  const auto costs = run_dir::read_solve_costs(dir + "/solves.csv");
  EXPECT_EQ(costs.count({0, "nn"}), 1u);
  // A file whose columns are not the declared ones is refused, naming the column.
  const std::string bad = test::temp_dir("series_bad");
  test::write_text(bad + "/trajectory.csv", "step,t,y,x,theta\n0,0,0,0,0\n");
  EXPECT_EQ(error_of([&] { run_dir::read_trajectory(bad + "/trajectory.csv"); }),
            bad + "/trajectory.csv:1: expected column 3 to be x, found y");
}

TEST(RunDirectory, AuditAndCalibrateRefuseAnIncompleteRunNamingWhatIsMissing) {
  const std::string copy = test::temp_dir("rundir_refuse") + "/run";
  fs::copy(finished_run(), copy, fs::copy_options::recursive);
  fs::remove(copy + "/dropout_mpc/uncertainty.csv");
  const std::string why =
      copy + ": not a complete run directory (summary.json stands without dropout_mpc/uncertainty.csv)";
  auto r = test::run_dmpc("audit " + copy);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.output, "error: " + why + "\n");
  r = test::run_dmpc("calibrate --config configs/point_goal.json --runs " + copy + " --out " + copy + "/w.json");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.output, "error: " + why + "\n");
  EXPECT_FALSE(fs::exists(copy + "/w.json"));
  r = test::run_dmpc("calibrate --config configs/point_goal.json --runs " + copy + "/missing --out " + copy +
                     "/w.json");
  EXPECT_EQ(r.output, "error: " + copy + "/missing: does not exist\n");
}

TEST(RunDirectory, NamesThatBecomePathComponentsAreChecked) {
  for (const char* ok :
       {"parking", "ring_3", "ensemble.M=10_seed=0", "a..b", "..x", "model.weights=..-..-w.json_seed=0"})
    EXPECT_NO_THROW(run_dir::check_path_component(ok, "k")) << ok;
  struct Case {
    std::string value, why;
  };
  for (const Case& c : std::vector<Case>{{"", "empty"},
                                         {".", "it is ."},
                                         {"..", "it is .."},
                                         {"../../escaped", "it holds a slash"},
                                         {"a/b", "it holds a slash"},
                                         {"a\\b", "it holds a slash"},
                                         {"a\nb", "it holds a control character"},
                                         {std::string("a\x1b[2Jb"), "it holds a control character"},
                                         {"tab\there", "it holds a control character"}})
    EXPECT_EQ(error_of([&] { run_dir::check_path_component(c.value, "scenario.name"); }),
              "scenario.name: \"" + c.value + "\" cannot name a directory (" + c.why + ")");
  // Inside the root, also through a symlink that points out of it.
  const std::string root = test::temp_dir("rundir_inside");
  const std::string outside = test::temp_dir("rundir_outside");
  fs::create_directory_symlink(outside, root + "/link");
  EXPECT_NO_THROW(run_dir::check_inside(root, root + "/a/b", "job"));
  EXPECT_EQ(error_of([&] { run_dir::check_inside(root, root + "/../x", "job"); }),
            "job: " + root + "/../x resolves outside " + root);
  EXPECT_EQ(error_of([&] { run_dir::check_inside(root, root + "/link/job", "job"); }),
            "job: " + root + "/link/job resolves outside " + root);
  EXPECT_THROW(run_dir::check_inside(root, root, "job"), InputError);  // the root itself is no job directory
}

}  // namespace
}  // namespace dmpc
