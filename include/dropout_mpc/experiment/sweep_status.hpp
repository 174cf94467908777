#pragma once
/// @file sweep_status.hpp
/// Which jobs of a sweep are done, failed, incomplete or not run, whoever ran them (the local
/// scheduler, GNU parallel, a Slurm array task). Each job writes its `run` output to its log,
/// SWEEP_DIR/logs/<scenario>__<name>.log, and whoever ran it ends the log with "exit: N" (or
/// "exit: signal N"). A job is
///   done        when its run directory is complete (run_dir::is_complete: summary.json, written
///               last, and every file it names);
///   failed      when its log ends with a non-zero exit line: the reason is the log's last line before it;
///   incomplete  when its summary.json stands without the files it names, or its log has no exit
///               line: it is running, or it was killed with its task (cancelled, or over its time
///               limit); a rerun redoes it;
///   not run     when it has no log.
#include <string>
#include <vector>

namespace dmpc {

/// SWEEP_DIR/logs/<scenario>__<name>.log
std::string job_log_path(const std::string& sweep_dir, const std::string& scenario, const std::string& name);

/// The line that ends a job's log, from a waitpid() status.
std::string exit_line(int wait_status);

struct JobStatus {
  std::string scenario, job, state, log, reason;
};

struct SweepStatus {
  std::vector<JobStatus> jobs;  ///< in sweep.json's order
  std::size_t done = 0, failed = 0, incomplete = 0, not_run = 0;
  std::size_t with_warnings = 0;  ///< done jobs whose summary.json has warnings (status.json: each job's count)
  bool complete() const { return done == jobs.size(); }
  /// "12 jobs: 10 done, 1 failed, 1 incomplete, 0 not run"
  std::string counts() const;
};

/// Reads SWEEP_DIR/sweep.json's job list, each job's summary.json and log, and writes
/// SWEEP_DIR/status.json (the counts and every job's state, log and reason; a done job's
/// warnings count and each controller's converged share, from its summary.json).
SweepStatus write_sweep_status(const std::string& sweep_dir);

}  // namespace dmpc
