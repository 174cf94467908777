#pragma once
/// @file sweep.hpp
/// (Implemented in three parts: src/experiment/sweep_spec.cpp, sweep_run.cpp, sweep_summary.cpp.)
/// Parameter sweeps: the cartesian product of dotted config keys x seeds x scenarios, each job an
/// ordinary run directory SWEEP_DIR/<scenario>/<name>, run locally on worker processes
/// (resumable: a job is done when its summary.json, written last, exists), or emitted as a list of
/// self-contained `dropout_mpc run` commands for GNU parallel or a Slurm array.
#include <functional>
#include <nlohmann/json.hpp>
#include <map>
#include <string>
#include <vector>

#include "dropout_mpc/util/config_keys.hpp"

namespace dmpc {

struct SweepSpec {
  std::vector<std::string> scenarios;  ///< base config files, one per scenario
  /// Per scenario: its own "key=value" overrides (empty for a plain config file); a goal set is
  /// one base config with a scenario.name and scenario.goal per entry.
  std::vector<std::vector<std::string>> scenario_sets;
  std::vector<std::pair<std::string, std::vector<nlohmann::json>>> grid;  ///< dotted key -> values
  std::string grid_origin = "--grid";  ///< where the grid came from, for its errors (a sweep file: "<file>: grid")
  std::vector<long long> seeds = {0};
  std::vector<std::string> sets;  ///< fixed "key=value" overrides for every job
  std::string out = "results/sweep";
  int jobs = 0;  ///< worker processes, 0 = all cores
};

/// Reads a sweep config: {"scenarios": [...], "grid": {"key": [values]}, "seeds": [..] | "0-9",
/// "set": [...], "out": "...", "jobs": N}. A scenario is a config file path, or
/// {"config": path, "set": {"dotted.key": value, ...}} (e.g. one goal of a goal set; give it its
/// own scenario.name). Errors name the file and key.
SweepSpec load_sweep_spec(const std::string& path);
/// The sweep file's keys (load_sweep_spec refuses any other), for `config --list` and docs/config.md.
const ConfigSchema& sweep_file_keys();
/// The same keys, each bound to the SweepSpec member it fills.
const BoundSchema<SweepSpec>& sweep_bound_keys();

/// The sweep's command-line arguments, as given.
struct SweepArgs {
  std::string config, out;               ///< --config FILE (or --base), --out DIR
  std::vector<std::string> bases;        ///< --base CONFIG, repeatable
  std::vector<std::string> grids, sets;  ///< --grid key=v1,v2 and --set key=value, repeatable
  std::string seeds;                     ///< --seeds 0-19
  int jobs = -1;                         ///< --jobs N (-1: not given)
};

/// The spec of a sweep's arguments: a --config file with the --grid axes added to its grid (an
/// axis given twice, or already in the file, is refused), or the --base configs with the axes;
/// then --seeds, --set (after the file's set), --out and --jobs override the file's.
SweepSpec resolve_sweep_spec(const SweepArgs& a);

/// "ensemble.M=1,5,10" -> (key, [1, 5, 10]); values are JSON, bare words strings.
std::pair<std::string, std::vector<nlohmann::json>> parse_grid_arg(const std::string& arg);
/// "0-19" or "0,3,7" (or a mix "0-3,9") -> seeds.
std::vector<long long> parse_seeds(const std::string& text, const std::string& origin);

struct SweepJob {
  std::string scenario;  ///< scenario.name of the base config
  std::string config;    ///< base config path
  std::string name;      ///< stable name from the parameters, e.g. "ensemble.M=10_ensemble.lambda=0.7_seed=3"
  std::string dir;       ///< SWEEP_DIR/<scenario>/<name>
  long long seed = 0;
  std::vector<std::pair<std::string, nlohmann::json>> params;
  std::vector<std::string> overrides;  ///< --set arguments of this job (spec.sets, then params)
};

/// Expands the grid, validating every job's config (a bad key or value fails before anything runs).
std::vector<SweepJob> expand_jobs(const SweepSpec& spec);

/// The stable job name of a parameter set.
std::string job_name(const std::vector<std::pair<std::string, nlohmann::json>>& params, long long seed);

/// True when the job's run directory is complete.
bool job_done(const SweepJob& job);

/// One `run` command line for the job, self-contained: absolute executable and working directory.
std::string job_command(const SweepJob& job, const std::string& exe, const std::string& cwd);

struct SweepProgress {
  std::size_t total = 0, skipped = 0, done = 0, failed = 0, running = 0;
  double elapsed_s = 0.0;
};

struct SweepResult {
  SweepProgress progress;
  std::vector<std::string> failed_jobs;
};

/// Runs the jobs that are not done on `workers` child processes of `exe` (each `run` with
/// ensemble.threads = 1 unless the spec sets it). Writes SWEEP_DIR/sweep.json first and
/// SWEEP_DIR/summary.csv at the end. Child output goes to SWEEP_DIR/logs/. On SIGINT/SIGTERM the
/// running children are stopped and their partial directories removed, then Interrupted is thrown.
SweepResult run_sweep(const SweepSpec& spec, const std::vector<SweepJob>& jobs, const std::string& exe, int workers,
                      const std::function<void(const SweepProgress&)>& progress);

/// Writes sweep.json into the sweep directory and the commands of the jobs not yet done to
/// `path`; returns how many were written.
std::size_t emit_jobs(const SweepSpec& spec, const std::vector<SweepJob>& jobs, const std::string& exe,
                      const std::string& path);

/// Shared by the sweep's parts (sweep_spec.cpp, sweep_run.cpp, sweep_summary.cpp):
/// a --set value's text (JSON, a string as its bare text), and SWEEP_DIR/sweep.json (the spec and
/// the job list, in order).
std::string value_text(const nlohmann::json& v);
void write_sweep_json(const SweepSpec& spec, const std::vector<SweepJob>& jobs);

/// One finished job of a sweep: its names, seed, grid values (as text) and every controller's
/// summary.csv metrics (metric_fields() with in_csv, then mean_std_x/y/theta).
struct SweepRow {
  std::string scenario, job;
  long long order = 0;  ///< its place in sweep.json's job list (jobs it does not name come last)
  long long seed = 0;
  std::vector<std::string> params;
  std::vector<std::string> ran;         ///< the controllers it ran
  long long warnings = 0;               ///< the entries of its summary.json's warnings
  std::map<std::string, double> value;  ///< "<controller>_<metric>" -> value (NaN: not run)
};
struct SweepTable {
  std::vector<std::string> keys;         ///< the grid keys (sweep.json), in order
  std::vector<std::string> controllers;  ///< those some job ran, in the registry's order
  std::vector<std::string> metrics;      ///< the metric names of each controller, in order
  std::vector<SweepRow> rows;            ///< in job order
};
/// Every complete job under `dir` (read through run_dir's rule; unfinished jobs are left out).
/// Reads only: no lock, nothing written. Throws InputError when `dir` is not a directory.
SweepTable gather_sweep(const std::string& dir);

/// Writes gather_sweep(dir) as dir/summary.csv (scenario, job, seed, the grid keys, then
/// <controller>_<metric>); returns a Markdown table of the means over seeds per scenario and
/// parameter set.
std::string summarize_sweep(const std::string& dir);

}  // namespace dmpc
