#include "dropout_mpc/experiment/sweep_status.hpp"

#include <sys/wait.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "dropout_mpc/experiment/run_directory.hpp"
#include "dropout_mpc/util/error.hpp"
#include "dropout_mpc/util/fileio.hpp"

namespace dmpc {

namespace fs = std::filesystem;
using nlohmann::json;

std::string job_log_path(const std::string& sweep_dir, const std::string& scenario, const std::string& name) {
  return (fs::path(sweep_dir) / "logs" / (scenario + "__" + name + ".log")).string();
}

std::string exit_line(int wait_status) {
  if (WIFSIGNALED(wait_status)) return "exit: signal " + std::to_string(WTERMSIG(wait_status));
  return "exit: " + std::to_string(WIFEXITED(wait_status) ? WEXITSTATUS(wait_status) : -1);
}

std::string SweepStatus::counts() const {
  return std::to_string(jobs.size()) + " jobs: " + std::to_string(done) + " done, " + std::to_string(failed) +
         " failed, " + std::to_string(incomplete) + " incomplete, " + std::to_string(not_run) + " not run";
}

namespace {

/// A job's state from its log: "failed" with the reason, "incomplete", or "done" when the log says
/// exit 0 although the run directory is not complete (treated as failed by the caller).
void read_log(const std::string& path, JobStatus& s) {
  std::ifstream in(path);
  std::string line, last, exit;
  while (std::getline(in, line)) {
    if (line.rfind("exit: ", 0) == 0) {
      exit = line;
    } else if (!line.empty()) {
      last = line;
      exit.clear();  // an exit line counts only as the log's last line
    }
  }
  if (exit.empty()) {
    s.state = "incomplete";
    s.reason = "the log has no exit line: the job is running, or its task was cancelled or hit its time limit";
  } else {
    s.state = "failed";
    s.reason = (exit == "exit: 0" ? "exited 0, but its run directory is not complete" : exit.substr(6)) +
               (last.empty() ? std::string() : ": " + last);
  }
}

}  // namespace

SweepStatus write_sweep_status(const std::string& sweep_dir) {
  const fs::path sj = fs::path(sweep_dir) / "sweep.json";
  if (!fs::exists(sj)) throw InputError(sj.string() + ": missing (not a sweep directory written by this version)");
  const json spec = read_json_file(sj.string());
  SweepStatus st;
  json list = json::array();
  for (const auto& j : spec.value("jobs", json::array())) {
    JobStatus s;
    s.scenario = j.at("scenario").get<std::string>();
    s.job = j.at("name").get<std::string>();
    s.log = job_log_path(sweep_dir, s.scenario, s.job);
    const run_dir::Completeness c = run_dir::check_complete((fs::path(sweep_dir) / s.scenario / s.job).string());
    if (c.complete) {
      s.state = "done";
      ++st.done;
    } else if (c.reason.rfind("summary.json ", 0) == 0) {
      // A summary.json without the files it names (two writers raced on the directory): the
      // sweep reruns it.
      s.state = "incomplete";
      s.reason = c.reason;
      ++st.incomplete;
    } else if (fs::exists(s.log)) {
      read_log(s.log, s);
      ++(s.state == "failed" ? st.failed : st.incomplete);
    } else {
      s.state = "not run";
      ++st.not_run;
    }
    json entry = {{"scenario", s.scenario}, {"job", s.job}, {"state", s.state}, {"log", s.log}, {"reason", s.reason}};
    if (s.state == "done") {
      // What the run itself says: its warnings and each controller's converged share.
      const json sum =
          read_json_file(run_dir::file((fs::path(sweep_dir) / s.scenario / s.job).string(), run_dir::kSummary));
      entry["warnings"] = sum.contains("warnings") ? sum["warnings"].size() : 0;
      entry["converged_share"] = json::object();
      for (const auto& [name, c] : sum["controllers"].items())
        entry["converged_share"][name] = c.contains("converged_share") ? c["converged_share"] : json(nullptr);
      st.with_warnings += entry["warnings"].get<std::size_t>() > 0;
    }
    list.push_back(entry);
    st.jobs.push_back(std::move(s));
  }
  const json out = {{"total", st.jobs.size()},
                    {"done", st.done},
                    {"failed", st.failed},
                    {"incomplete", st.incomplete},
                    {"not_run", st.not_run},
                    {"done_with_warnings", st.with_warnings},
                    {"jobs", list}};
  write_file_atomic((fs::path(sweep_dir) / "status.json").string(), out.dump(2) + "\n");
  return st;
}

}  // namespace dmpc
