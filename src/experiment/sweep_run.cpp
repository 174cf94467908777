// The sweep's runner: the pending jobs on local worker processes, or emitted as a job list.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <thread>

#include "dropout_mpc/experiment/sweep.hpp"
#include "dropout_mpc/experiment/sweep_status.hpp"
#include "dropout_mpc/util/error.hpp"
#include "dropout_mpc/util/fileio.hpp"
#include "dropout_mpc/util/interrupt.hpp"

extern char** environ;

namespace dmpc {

namespace fs = std::filesystem;

namespace {

void append_line(const std::string& path, const std::string& line) {
  std::ofstream out(path, std::ios::app);
  out << line << "\n";
}

pid_t spawn_job(const SweepJob& job, const std::string& exe, const std::string& log) {
  std::vector<std::string> args = {exe, "run", "--config", job.config, "--out", job.dir, "--force"};
  for (const auto& o : job.overrides) {
    args.push_back("--set");
    args.push_back(o);
  }
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, exe.c_str(), &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) throw RuntimeFailure(exe + ": cannot start a job (" + std::strerror(rc) + ")");
  return pid;
}

}  // namespace

SweepResult run_sweep(const SweepSpec& spec, const std::vector<SweepJob>& jobs, const std::string& exe, int workers,
                      const std::function<void(const SweepProgress&)>& progress) {
  if (workers <= 0) workers = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  write_sweep_json(spec, jobs);
  const std::string logs = (fs::path(spec.out) / "logs").string();
  make_directories(logs);
  SweepResult res;
  SweepProgress& p = res.progress;
  p.total = jobs.size();
  std::vector<const SweepJob*> pending;
  for (const auto& j : jobs) {
    if (job_done(j))
      ++p.skipped;
    else
      pending.push_back(&j);
  }
  const auto t0 = std::chrono::steady_clock::now();
  auto report = [&] {
    p.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (progress) progress(p);
  };
  std::map<pid_t, const SweepJob*> running;
  std::size_t next = 0;
  report();
  auto stop_all = [&] {
    for (const auto& [pid, job] : running) ::kill(pid, SIGTERM);
    for (const auto& [pid, job] : running) {
      int st;
      while (::waitpid(pid, &st, 0) < 0 && errno == EINTR) {
      }
      append_line(job_log_path(spec.out, job->scenario, job->name), exit_line(st));
      std::error_code ec;
      fs::remove_all(job->dir, ec);  // the partial job: lost, and redone by a rerun
    }
    running.clear();
  };
  while (next < pending.size() || !running.empty()) {
    if (interrupt_signal()) {
      stop_all();
      throw Interrupted();
    }
    while (next < pending.size() && static_cast<int>(running.size()) < workers) {
      const SweepJob* job = pending[next++];
      running[spawn_job(*job, exe, job_log_path(spec.out, job->scenario, job->name))] = job;
      p.running = running.size();
    }
    if (next == 1 || next == pending.size()) report();  // show the workers as started
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, 0);
    if (pid < 0) {
      if (errno == EINTR) continue;  // a signal: handled at the top of the loop
      throw RuntimeFailure(std::string("sweep: waitpid failed (") + std::strerror(errno) + ")");
    }
    const auto it = running.find(pid);
    if (it == running.end()) continue;
    const SweepJob* job = it->second;
    running.erase(it);
    p.running = running.size();
    append_line(job_log_path(spec.out, job->scenario, job->name), exit_line(status));
    const bool ok = WIFEXITED(status) && WEXITSTATUS(status) == 0 && job_done(*job);
    if (ok) {
      ++p.done;
    } else {
      ++p.failed;
      res.failed_jobs.push_back(job->dir);
      std::error_code ec;
      fs::remove_all(job->dir, ec);
    }
    report();
  }
  summarize_sweep(spec.out);
  return res;
}

std::size_t emit_jobs(const SweepSpec& spec, const std::vector<SweepJob>& jobs, const std::string& exe,
                      const std::string& path) {
  write_sweep_json(spec, jobs);
  const std::string cwd = fs::current_path().string();
  std::string text;
  std::size_t n = 0;
  for (const auto& j : jobs) {
    if (job_done(j)) continue;
    text += job_command(j, exe, cwd) + "\n";
    ++n;
  }
  write_file_atomic(path, text);
  return n;
}

}  // namespace dmpc
