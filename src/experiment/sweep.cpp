#include "dropout_mpc/experiment/sweep.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include "dropout_mpc/experiment/config.hpp"
#include "dropout_mpc/experiment/metrics.hpp"
#include "dropout_mpc/experiment/sweep_status.hpp"
#include "dropout_mpc/util/config_json.hpp"
#include "dropout_mpc/util/csv.hpp"
#include "dropout_mpc/util/error.hpp"
#include "dropout_mpc/util/fileio.hpp"
#include "dropout_mpc/util/interrupt.hpp"

extern char** environ;

namespace dmpc {

using nlohmann::json;
namespace fs = std::filesystem;

std::vector<long long> parse_seeds(const std::string& text, const std::string& origin) {
  std::vector<long long> out;
  std::stringstream ss(text);
  std::string part;
  auto bad = [&] { throw InputError(origin + ": expected seeds like 0-19 or 0,3,7, got '" + text + "'"); };
  while (std::getline(ss, part, ',')) {
    if (part.empty()) bad();
    const auto dash = part.find('-', 1);
    try {
      std::size_t pos = 0;
      if (dash == std::string::npos) {
        out.push_back(std::stoll(part, &pos));
        if (pos != part.size()) bad();
      } else {
        const long long a = std::stoll(part.substr(0, dash), &pos);
        if (pos != dash) bad();
        const std::string rest = part.substr(dash + 1);
        const long long b = std::stoll(rest, &pos);
        if (pos != rest.size() || b < a || b - a > 100000) bad();
        for (long long s = a; s <= b; ++s) out.push_back(s);
      }
    } catch (const std::logic_error&) {
      bad();
    }
  }
  if (out.empty()) bad();
  for (long long s : out)
    if (s < 0) throw InputError(origin + ": seeds must be >= 0, got " + std::to_string(s));
  std::set<long long> uniq(out.begin(), out.end());
  if (uniq.size() != out.size()) throw InputError(origin + ": duplicate seed in '" + text + "'");
  return out;
}

std::pair<std::string, std::vector<json>> parse_grid_arg(const std::string& arg) {
  require_utf8(arg, "--grid");
  const auto eq = arg.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == arg.size())
    throw InputError("--grid " + arg + ": expected key=v1,v2,... e.g. ensemble.M=1,5,10");
  std::vector<json> values;
  std::stringstream ss(arg.substr(eq + 1));
  std::string v;
  while (std::getline(ss, v, ',')) {
    if (v.empty()) throw InputError("--grid " + arg + ": empty value");
    try {
      values.push_back(json::parse(v));
    } catch (const json::exception&) {  // not JSON, or a number out of range: a string, checked per job
      values.push_back(v);
    }
  }
  return {arg.substr(0, eq), values};
}

namespace {
/// A --set value: JSON, a string as its bare text.
std::string value_text(const json& v) { return v.is_string() ? v.get<std::string>() : v.dump(); }
}  // namespace

SweepSpec load_sweep_spec(const std::string& path) {
  const json j = read_json_file(path);
  if (!j.is_object()) throw InputError(path + ": expected a JSON object");
  static const std::set<std::string> known = {"scenarios", "grid", "seeds", "set", "out", "jobs"};
  for (auto it = j.begin(); it != j.end(); ++it)
    if (!known.count(it.key())) throw InputError(path + ": " + it.key() + ": unknown key");
  SweepSpec s;
  s.scenarios.clear();
  if (!j.contains("scenarios") || !j["scenarios"].is_array() || j["scenarios"].empty())
    throw InputError(path + ": scenarios: expected a non-empty array of config files");
  for (std::size_t i = 0; i < j["scenarios"].size(); ++i) {
    const json& c = j["scenarios"][i];
    const std::string where = path + ": scenarios[" + std::to_string(i) + "]";
    std::vector<std::string> sets;
    if (c.is_object()) {
      for (auto it = c.begin(); it != c.end(); ++it)
        if (it.key() != "config" && it.key() != "set") throw InputError(where + "." + it.key() + ": unknown key");
      if (!c.contains("config") || !c["config"].is_string())
        throw InputError(where + ".config: expected a config file path");
      if (c.contains("set")) {
        if (!c["set"].is_object()) throw InputError(where + ".set: expected an object {\"dotted.key\": value}");
        for (auto it = c["set"].begin(); it != c["set"].end(); ++it) sets.push_back(it.key() + "=" + value_text(*it));
      }
      s.scenarios.push_back(c["config"].get<std::string>());
    } else if (c.is_string()) {
      s.scenarios.push_back(c.get<std::string>());
    } else {
      throw InputError(where + ": expected a config file path or {\"config\": path, \"set\": {...}}");
    }
    s.scenario_sets.push_back(sets);
  }
  if (j.contains("grid")) {
    if (!j["grid"].is_object()) throw InputError(path + ": grid: expected an object {\"dotted.key\": [values]}");
    for (auto it = j["grid"].begin(); it != j["grid"].end(); ++it) {
      if (!it->is_array() || it->empty())
        throw InputError(path + ": grid." + it.key() + ": expected a non-empty array of values");
      s.grid.emplace_back(it.key(), std::vector<json>(it->begin(), it->end()));
    }
  }
  if (j.contains("seeds")) {
    const json& sd = j["seeds"];
    if (sd.is_string()) {
      s.seeds = parse_seeds(sd.get<std::string>(), path + ": seeds");
    } else if (sd.is_array() && !sd.empty()) {
      s.seeds.clear();
      for (const auto& v : sd) {
        if (!v.is_number_integer() || v.get<long long>() < 0)
          throw InputError(path + ": seeds: expected non-negative integers or a range string like \"0-9\"");
        s.seeds.push_back(v.get<long long>());
      }
    } else {
      throw InputError(path + ": seeds: expected an array of integers or a range string like \"0-9\"");
    }
  }
  if (j.contains("set")) {
    if (!j["set"].is_array()) throw InputError(path + ": set: expected an array of \"key=value\" strings");
    for (const auto& v : j["set"]) {
      if (!v.is_string()) throw InputError(path + ": set: expected \"key=value\" strings");
      s.sets.push_back(v.get<std::string>());
    }
  }
  if (j.contains("out")) {
    if (!j["out"].is_string() || j["out"].get<std::string>().empty())
      throw InputError(path + ": out: expected a directory path");
    s.out = j["out"].get<std::string>();
  }
  if (j.contains("jobs")) {
    if (!j["jobs"].is_number_integer() || j["jobs"].get<int>() < 0)
      throw InputError(path + ": jobs: expected an integer >= 0 (0 = all cores)");
    s.jobs = j["jobs"].get<int>();
  }
  return s;
}

namespace {

std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') out += "'\\''";
    else out += c;
  }
  return out + "'";
}

std::string absolute(const std::string& p) { return fs::absolute(p).lexically_normal().string(); }

}  // namespace

std::string job_name(const std::vector<std::pair<std::string, json>>& params, long long seed) {
  std::string n;
  for (const auto& [k, v] : params) {
    std::string t = value_text(v);
    std::replace(t.begin(), t.end(), '/', '-');
    std::replace(t.begin(), t.end(), ' ', '-');
    n += k + "=" + t + "_";
  }
  return n + "seed=" + std::to_string(seed);
}

std::vector<SweepJob> expand_jobs(const SweepSpec& spec) {
  std::vector<SweepJob> jobs;
  std::set<std::string> dirs;
  for (std::size_t sc = 0; sc < spec.scenarios.size(); ++sc) {
    const std::string& cfg = spec.scenarios[sc];
    std::vector<std::size_t> idx(spec.grid.size(), 0);
    for (;;) {
      std::vector<std::pair<std::string, json>> params;
      for (std::size_t g = 0; g < spec.grid.size(); ++g) params.emplace_back(spec.grid[g].first, spec.grid[g].second[idx[g]]);
      for (long long seed : spec.seeds) {
        SweepJob job;
        job.config = cfg;
        job.seed = seed;
        job.params = params;
        job.overrides.push_back("ensemble.threads=1");  // parallelism comes from the jobs
        job.overrides.insert(job.overrides.end(), spec.sets.begin(), spec.sets.end());
        if (sc < spec.scenario_sets.size())
          job.overrides.insert(job.overrides.end(), spec.scenario_sets[sc].begin(), spec.scenario_sets[sc].end());
        for (const auto& [k, v] : params) job.overrides.push_back(k + "=" + value_text(v));
        job.overrides.push_back("plant.seed=" + std::to_string(seed));
        job.overrides.push_back("ensemble.seed=" + std::to_string(seed));
        const ExperimentConfig c = load_experiment_config(cfg, job.overrides);  // validates the job
        job.scenario = c.scenario;
        job.name = job_name(params, seed);
        job.dir = (fs::path(spec.out) / job.scenario / job.name).string();
        if (!dirs.insert(job.dir).second)
          throw InputError("sweep: two jobs map to " + job.dir + " (scenarios need distinct scenario.name)");
        jobs.push_back(std::move(job));
      }
      std::size_t g = 0;
      for (; g < idx.size(); ++g) {
        if (++idx[g] < spec.grid[g].second.size()) break;
        idx[g] = 0;
      }
      if (g == idx.size()) break;
    }
  }
  return jobs;
}

bool job_done(const SweepJob& job) { return fs::exists(fs::path(job.dir) / "summary.json"); }

std::string job_command(const SweepJob& job, const std::string& exe, const std::string& cwd) {
  std::string run = shell_quote(exe) + " run --config " + shell_quote(job.config) + " --out " +
                    shell_quote(absolute(job.dir)) + " --force";
  for (const auto& o : job.overrides) run += " --set " + shell_quote(o);
  // The run's output goes to the job's log, which ends with its exit status (sweep_status.hpp).
  const fs::path log = absolute(job_log_path(fs::path(job.dir).parent_path().parent_path().string(), job.scenario, job.name));
  return "cd " + shell_quote(cwd) + " && mkdir -p " + shell_quote(log.parent_path().string()) + " && { " + run +
         "; rc=$?; echo \"exit: $rc\"; exit $rc; } > " + shell_quote(log.string()) + " 2>&1";
}

namespace {

json sweep_json(const SweepSpec& spec, const std::vector<SweepJob>& jobs) {
  json j;
  j["scenarios"] = spec.scenarios;
  j["scenario_sets"] = spec.scenario_sets;
  json grid = json::object();
  json keys = json::array();
  for (const auto& [k, v] : spec.grid) {
    grid[k] = v;
    keys.push_back(k);
  }
  j["grid"] = grid;
  j["grid_keys"] = keys;
  j["seeds"] = spec.seeds;
  j["set"] = spec.sets;
  json js = json::array();
  for (const auto& job : jobs) js.push_back({{"scenario", job.scenario}, {"name", job.name}, {"seed", job.seed}});
  j["jobs"] = js;
  return j;
}

void write_sweep_json(const SweepSpec& spec, const std::vector<SweepJob>& jobs) {
  make_directories(spec.out);
  write_file_atomic((fs::path(spec.out) / "sweep.json").string(), sweep_json(spec, jobs).dump(2) + "\n");
}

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
    if (job_done(j)) ++p.skipped;
    else pending.push_back(&j);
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

namespace {

double as_number(const json& v) {
  if (v.is_boolean()) return v.get<bool>() ? 1.0 : 0.0;
  if (v.is_number()) return v.get<double>();
  return NAN;
}

struct Row {
  std::string scenario, job;
  long long order;
  long long seed = 0;
  std::vector<std::string> params;     // text of each grid value
  std::map<std::string, double> value;  // summary.csv column -> value (NaN: the job did not run it)
};

const char* const kStdColumns[3] = {"mean_std_x", "mean_std_y", "mean_std_theta"};

}  // namespace

std::string summarize_sweep(const std::string& dir) {
  if (!fs::is_directory(dir)) throw InputError(dir + ": not a sweep directory");
  std::vector<std::string> keys;
  std::map<std::string, long long> order;
  const fs::path sj = fs::path(dir) / "sweep.json";
  if (fs::exists(sj)) {
    const json s = read_json_file(sj.string());
    for (const auto& k : s.value("grid_keys", json::array())) keys.push_back(k.get<std::string>());
    long long i = 0;
    for (const auto& j : s.value("jobs", json::array()))
      order[j["scenario"].get<std::string>() + "/" + j["name"].get<std::string>()] = i++;
  }
  std::vector<Row> rows;
  std::set<std::string> present;
  for (const auto& scen : fs::directory_iterator(dir)) {
    if (!scen.is_directory() || scen.path().filename() == "logs") continue;
    for (const auto& job : fs::directory_iterator(scen.path())) {
      const fs::path summary = job.path() / "summary.json";
      if (!job.is_directory() || !fs::exists(summary)) continue;  // unfinished jobs are left out
      const json s = read_json_file(summary.string());
      const json c = read_json_file((job.path() / "config.json").string());
      Row r;
      r.scenario = scen.path().filename().string();
      r.job = job.path().filename().string();
      const auto it = order.find(r.scenario + "/" + r.job);
      r.order = it == order.end() ? static_cast<long long>(order.size() + rows.size()) : it->second;
      r.seed = static_cast<long long>(as_number(c["plant"]["seed"]));
      for (const auto& k : keys) {
        const json* v = json_at(c, k);
        r.params.push_back(v ? value_text(*v) : "");
      }
      static const json kAbsent;  // a controller the job did not run: every metric NaN
      for (const std::string& ctrl : kControllerNames) {
        const bool ran = s["controllers"].contains(ctrl);
        if (ran) present.insert(ctrl);
        const json& m = ran ? s["controllers"][ctrl] : kAbsent;
        for (const MetricField& f : metric_fields())
          if (f.in_csv) r.value[ctrl + "_" + f.column] = metric_value(m, f);
        const json* u = json_at(m, "mean_uncertainty_std");
        for (int i = 0; i < 3; ++i)
          r.value[ctrl + "_" + kStdColumns[i]] = u && u->is_array() ? as_number((*u)[i]) : NAN;
      }
      rows.push_back(std::move(r));
    }
  }
  std::sort(rows.begin(), rows.end(), [](const Row& a, const Row& b) {
    return std::tie(a.order, a.scenario, a.job) < std::tie(b.order, b.scenario, b.job);
  });
  std::vector<std::string> header = {"scenario", "job", "seed"};
  header.insert(header.end(), keys.begin(), keys.end());
  // Columns of the controllers that some job ran (oracle_mpc only when asked for).
  std::vector<std::string> metric_columns;
  for (const std::string& ctrl : kControllerNames) {
    if (!present.count(ctrl)) continue;
    for (const MetricField& f : metric_fields())
      if (f.in_csv) metric_columns.push_back(ctrl + "_" + f.column);
    for (const char* sc : kStdColumns) metric_columns.push_back(ctrl + "_" + sc);
  }
  header.insert(header.end(), metric_columns.begin(), metric_columns.end());
  CsvWriter w(header);
  for (const auto& r : rows) {
    w.field(r.scenario).field(r.job).field(r.seed);
    for (const auto& p : r.params) w.field(p);
    for (const auto& col : metric_columns) w.field(r.value.at(col));
    w.end_row();
  }
  write_file_atomic((fs::path(dir) / "summary.csv").string(), w.text());

  // Headline: means over seeds per scenario and parameter set, Dropout MPC and neural MPC, read
  // by column name (every controller's columns are in r.value, NaN when the job did not run it).
  struct Agg {
    int n = 0, dreach = 0, nreach = 0;
    double dtime = 0, ntime = 0, derr = 0, dstep = 0, dstd = 0;
  };
  std::map<std::pair<std::string, std::vector<std::string>>, Agg> groups;
  std::vector<std::pair<std::string, std::vector<std::string>>> group_order;
  for (const auto& r : rows) {
    const auto key = std::make_pair(r.scenario, r.params);
    if (!groups.count(key)) group_order.push_back(key);
    Agg& a = groups[key];
    auto v = [&](const std::string& col) { return r.value.at(col); };
    ++a.n;
    if (v("neural_mpc_reached") == 1.0) {
      ++a.nreach;
      a.ntime += v("neural_mpc_time_to_goal");
    }
    if (v("dropout_mpc_reached") == 1.0) {
      ++a.dreach;
      a.dtime += v("dropout_mpc_time_to_goal");
    }
    a.derr += v("dropout_mpc_final_error_norm");
    a.dstep += v("dropout_mpc_step_median_ms");
    a.dstd += std::hypot(v("dropout_mpc_mean_std_x"), v("dropout_mpc_mean_std_y"));
  }
  std::ostringstream o;
  o << "| scenario |";
  for (const auto& k : keys) o << " " << k << " |";
  o << " seeds | Dropout MPC reached | Dropout time to goal [s] | Dropout final error | Dropout step median [ms] | "
       "Dropout mean position std [m] | neural MPC reached | neural time to goal [s] |\n|---|";
  for (std::size_t i = 0; i < keys.size(); ++i) o << "---|";
  o << "---|---|---|---|---|---|---|---|\n";
  o << std::fixed;
  for (const auto& key : group_order) {
    const Agg& a = groups[key];
    o << "| " << key.first << " |";
    for (const auto& p : key.second) o << " " << p << " |";
    o << " " << a.n << " | " << a.dreach << "/" << a.n << " | ";
    if (a.dreach) o << std::setprecision(2) << a.dtime / a.dreach; else o << "-";
    o << " | " << std::setprecision(4) << a.derr / a.n << " | " << std::setprecision(2) << a.dstep / a.n << " | "
      << std::setprecision(4) << a.dstd / a.n << " | " << a.nreach << "/" << a.n << " | ";
    if (a.nreach) o << std::setprecision(2) << a.ntime / a.nreach; else o << "-";
    o << " |\n";
  }
  return o.str();
}

}  // namespace dmpc
