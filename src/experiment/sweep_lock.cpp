#include "dropout_mpc/experiment/sweep_lock.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>

#include "dropout_mpc/util/error.hpp"
#include "dropout_mpc/util/fileio.hpp"

namespace dmpc {

namespace fs = std::filesystem;

std::string sweep_lock_path(const std::string& sweep_dir) { return (fs::path(sweep_dir) / ".lock").string(); }
std::string slurm_array_record_path(const std::string& sweep_dir) {
  return (fs::path(sweep_dir) / "slurm" / "array").string();
}

namespace {

std::string trim(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s;
}

std::string read_all(int fd) {
  std::string text;
  char buf[512];
  off_t at = 0;
  for (ssize_t n; (n = ::pread(fd, buf, sizeof buf, at)) > 0; at += n) text.append(buf, static_cast<std::size_t>(n));
  return trim(text);
}

std::string holder_text(const std::string& command) {
  char host[256] = "?";
  ::gethostname(host, sizeof host - 1);
  char when[32] = "?";
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  if (::gmtime_r(&now, &tm)) std::strftime(when, sizeof when, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return command + ", pid " + std::to_string(::getpid()) + " on host " + host + " since " + when;
}

/// True when the environment says a parent holds this very lock file open and locked.
bool inherited_lock(const std::string& path) {
  const char* v = std::getenv("DROPOUT_MPC_SWEEP_LOCK_FD");
  if (!v || !*v) return false;
  char* end = nullptr;
  const long fd = std::strtol(v, &end, 10);
  if (*end != '\0' || fd < 0) return false;
  struct stat a {
  }, b{};
  return ::fstat(static_cast<int>(fd), &a) == 0 && ::stat(path.c_str(), &b) == 0 && a.st_dev == b.st_dev &&
         a.st_ino == b.st_ino;
}

/// The Slurm array recorded in SWEEP_DIR/slurm/array: "" when there is none or it has ended (the
/// record is then removed and `ended` names it); else its job id. squeue decides.
std::string live_slurm_array(const std::string& sweep_dir, std::string& ended) {
  const std::string rec = slurm_array_record_path(sweep_dir);
  std::error_code ec;
  if (!fs::exists(rec, ec)) return "";
  const std::string id = trim(read_file(rec));
  if (id.empty() || id.find_first_not_of("0123456789") != std::string::npos)
    throw InputError(rec + ": expected a Slurm job id, got \"" + id + "\"");
  // Pending, running, suspended or configuring: the tasks may still write. An ended array is no
  // longer listed (or its id is no longer known).
  FILE* p = ::popen(("squeue -h -j " + id + " -t PD,R,S,CF -o %i 2>&1").c_str(), "r");
  if (!p) throw RuntimeFailure(rec + ": cannot run squeue (" + std::strerror(errno) + ")");
  std::string out;
  char buf[256];
  while (std::fgets(buf, sizeof buf, p)) out += buf;
  const int st = ::pclose(p);
  const int rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  const std::string cmd = "Slurm array job " + id + " (recorded in " + rec + ")";
  if (rc == 127)
    throw InputError(sweep_dir + ": held by " + cmd +
                     ", and squeue is not on PATH to tell whether it has ended: "
                     "run this where Slurm's client is, or remove the record once the array has ended");
  const bool unknown = out.find("Invalid job id") != std::string::npos;
  if (rc != 0 && !unknown)
    throw InputError(sweep_dir + ": held by " + cmd + "; squeue cannot tell whether it has ended: " + trim(out));
  if (rc == 0 && !trim(out).empty()) return id;
  fs::remove(rec, ec);
  ended = "Slurm array job " + id + " (ended)";
  return "";
}

}  // namespace

SweepLock::SweepLock(const std::string& sweep_dir, const std::string& command) {
  make_directories(sweep_dir);
  const std::string path = sweep_lock_path(sweep_dir);
  inherited_ = inherited_lock(path);
  if (!inherited_) {
    // Inheritable on purpose: the sweep's own jobs keep the lock held while they run, even if
    // the sweep itself is killed.
    fd_ = ::open(path.c_str(), O_RDWR | O_CREAT, 0644);
    if (fd_ < 0) throw RuntimeFailure(path + ": cannot open the sweep's lock file (" + std::strerror(errno) + ")");
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      const int err = errno;
      const std::string holder = read_all(fd_);
      ::close(fd_);
      fd_ = -1;
      if (err != EWOULDBLOCK) throw RuntimeFailure(path + ": cannot lock (" + std::strerror(err) + ")");
      throw InputError(sweep_dir + ": another writer holds it: " +
                       (holder.empty() ? std::string("a process that is starting") : holder) +
                       " (or the jobs it started); wait for it to end");
    }
    taken_over_ = read_all(fd_);
  }
  std::string ended;
  std::string array;
  try {
    array = live_slurm_array(sweep_dir, ended);
  } catch (...) {
    release();
    throw;
  }
  if (!array.empty()) {
    release();
    throw InputError(sweep_dir + ": another writer holds it: Slurm array job " + array +
                     " is still pending or running (wait for it, or scancel " + array + ")");
  }
  if (!ended.empty()) taken_over_ = taken_over_.empty() ? ended : taken_over_ + "; " + ended;
  if (!inherited_) {
    const std::string me = holder_text(command) + "\n";
    if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, me.data(), me.size(), 0) != static_cast<ssize_t>(me.size())) {
      const int err = errno;
      release();
      throw RuntimeFailure(path + ": cannot write the lock's holder (" + std::strerror(err) + ")");
    }
  }
}

SweepLock::~SweepLock() { release(); }

void SweepLock::release() {
  if (fd_ < 0) return;
  // Cleared first: a record left behind means its holder did not end cleanly.
  [[maybe_unused]] const int rc = ::ftruncate(fd_, 0);
  ::close(fd_);
  fd_ = -1;
}

}  // namespace dmpc
