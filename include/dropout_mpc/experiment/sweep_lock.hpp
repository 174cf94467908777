#pragma once
/// @file sweep_lock.hpp
/// One writer per sweep directory. `sweep` (local or --emit-jobs), `summarize` and
/// scripts/slurm_sweep.sh take an exclusive flock(2) on SWEEP_DIR/.lock, whose text names the
/// holder ("sweep, pid 123 on host h since 2026-12-20T10:00:00Z"). The kernel releases the lock
/// when the holder exits in any way, SIGKILL included, so a holder that is gone never blocks:
/// its record, left in the file, is reported as taken over.
///
/// A Slurm array outlives the command that submitted it: slurm_sweep.sh records its job id in
/// SWEEP_DIR/slurm/array. While `squeue` lists that array as pending or running, the directory is
/// held by it; once it has ended, the record is taken over (and removed) like a stale lock.
#include <string>

namespace dmpc {

class SweepLock {
 public:
  /// Takes the lock of `sweep_dir` (creating the directory) for `command` ("sweep",
  /// "summarize"), or throws InputError "<dir>: another writer holds it: <holder>" and changes
  /// nothing. The lock is inherited, not taken again, when DROPOUT_MPC_SWEEP_LOCK_FD names an open
  /// descriptor of this very lock file that a parent (slurm_sweep.sh) holds.
  SweepLock(const std::string& sweep_dir, const std::string& command);
  /// Clears the record and releases the lock.
  ~SweepLock();
  SweepLock(const SweepLock&) = delete;
  SweepLock& operator=(const SweepLock&) = delete;

  /// What a holder that is gone left behind ("" when the last one released the lock cleanly),
  /// for the caller to report: "sweep, pid 123 on host h since ..." or "Slurm array job 45 (ended)".
  const std::string& taken_over() const { return taken_over_; }

 private:
  void release();
  int fd_ = -1;
  bool inherited_ = false;
  std::string taken_over_;
};

/// SWEEP_DIR/.lock and SWEEP_DIR/slurm/array.
std::string sweep_lock_path(const std::string& sweep_dir);
std::string slurm_array_record_path(const std::string& sweep_dir);

}  // namespace dmpc
