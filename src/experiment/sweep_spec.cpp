// The sweep's spec: its config file and flags, the expansion into jobs, each job's name,
// directory and command, and sweep.json.
#include "dropout_mpc/experiment/sweep.hpp"

#include <algorithm>
#include <filesystem>
#include <set>
#include <sstream>

#include "dropout_mpc/experiment/config.hpp"
#include "dropout_mpc/experiment/run_directory.hpp"
#include "dropout_mpc/experiment/sweep_status.hpp"
#include "dropout_mpc/util/config_json.hpp"
#include "dropout_mpc/util/error.hpp"
#include "dropout_mpc/util/fileio.hpp"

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
    throw InputError("--grid " + arg + ": expected key=v1,v2,... e.g. ensemble.M=1,5,10 or mpc.R=[0.1,0.1],[1,1]");
  std::vector<json> values;
  // Commas inside brackets or braces belong to a value: R_delta=[0.5,0.5],[1,1] is two values.
  std::vector<std::string> parts(1);
  int depth = 0;
  for (const char ch : arg.substr(eq + 1)) {
    if (ch == '[' || ch == '{') ++depth;
    if (ch == ']' || ch == '}') --depth;
    if (ch == ',' && depth == 0)
      parts.emplace_back();
    else
      parts.back() += ch;
  }
  for (const std::string& v : parts) {
    if (v.empty()) throw InputError("--grid " + arg + ": empty value");
    try {
      values.push_back(json::parse(v));
    } catch (const json::exception&) {  // not JSON, or a number out of range: a string, checked per job
      values.push_back(v);
    }
  }
  return {arg.substr(0, eq), values};
}

/// A --set value: JSON, a string as its bare text.
std::string value_text(const json& v) { return v.is_string() ? v.get<std::string>() : v.dump(); }

namespace {

using S = SweepSpec;

void read_scenarios(const ConfigReader& r, S& s) {
  const std::string& path = r.origin();
  const nlohmann::json& list = r.at("scenarios");
  if (!list.is_array() || list.empty()) r.fail("scenarios", "expected a non-empty array of config files");
  s.scenarios.clear();
  for (std::size_t i = 0; i < list.size(); ++i) {
    const json& c = list[i];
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
}

void read_grid(const ConfigReader& r, S& s) {
  const json& g = r.at("grid");
  if (!g.is_object()) r.fail("grid", "expected an object {\"dotted.key\": [values]}");
  for (auto it = g.begin(); it != g.end(); ++it) {
    if (!it->is_array() || it->empty()) r.fail("grid." + it.key(), "expected a non-empty array of values");
    s.grid.emplace_back(it.key(), std::vector<json>(it->begin(), it->end()));
  }
  s.grid_origin = r.origin() + ": grid";
}

void read_seeds(const ConfigReader& r, S& s) {
  const json& sd = r.at("seeds");
  if (sd.is_string()) {
    s.seeds = parse_seeds(sd.get<std::string>(), r.origin() + ": seeds");
  } else if (sd.is_array() && !sd.empty()) {
    s.seeds.clear();
    for (const auto& v : sd) {
      if (!v.is_number_integer() || v.get<long long>() < 0)
        r.fail("seeds", "expected non-negative integers or a range string like \"0-9\"");
      s.seeds.push_back(v.get<long long>());
    }
  } else {
    r.fail("seeds", "expected an array of integers or a range string like \"0-9\"");
  }
}

void read_sets(const ConfigReader& r, S& s) {
  const json& st = r.at("set");
  if (!st.is_array()) r.fail("set", "expected an array of \"key=value\" strings");
  for (const auto& v : st) {
    if (!v.is_string()) r.fail("set", "expected \"key=value\" strings");
    s.sets.push_back(v.get<std::string>());
  }
}

BoundKey<S> custom_key(ConfigKey k, void (*read)(const ConfigReader&, S&)) {
  BoundKey<S> b = keys::unbound<S>(std::move(k));
  b.read = [read](const KeyedReader& kr, S& s) { read(kr.reader(), s); };
  return b;
}

// The sweep file's keys, each bound to the SweepSpec member it fills; the structures that no
// declared kind describes are read by the functions above.
BoundSchema<S> build_sweep_keys() {
  using namespace keys;
  return {
      custom_key(
          custom("scenarios", "(required)",
                 "non-empty list of config paths or {config: path, set: {dotted.key: value}}",
                 "the base configs, one scenario each; an object gives one its own overrides (a goal set's goals)"),
          read_scenarios),
      custom_key(custom("grid", "{}", "object {dotted.key: non-empty list of values}",
                        "the axes: every combination of the values is one job per scenario and seed"),
                 read_grid),
      custom_key(custom("seeds", "[0]", "list of integers >= 0, or a range string like \"0-19\" or \"0,3,7\"",
                        "each job runs with plant.seed = ensemble.seed = the seed"),
                 read_seeds),
      custom_key(custom("set", "[]", "list of \"dotted.key=value\" strings", "overrides for every job (as run --set)"),
                 read_sets),
      bind<S>(text("out", "\"results/sweep\"", true, "the sweep directory (--out replaces it)"), DMPC_MEMBER(out)),
      bind<S>(integer("jobs", "0", 0, 100000, "local worker processes (0: all cores; --jobs replaces it)"),
              DMPC_MEMBER(jobs)),
  };
}

}  // namespace

const BoundSchema<SweepSpec>& sweep_bound_keys() {
  static const BoundSchema<SweepSpec> b = build_sweep_keys();
  return b;
}

const ConfigSchema& sweep_file_keys() {
  static const ConfigSchema k = declarations(sweep_bound_keys());
  return k;
}

SweepSpec load_sweep_spec(const std::string& path) {
  const json j = read_json_file(path);
  if (!j.is_object()) throw InputError(path + ": expected a JSON object");
  const ConfigSchema& known = sweep_file_keys();
  for (auto it = j.begin(); it != j.end(); ++it)
    if (std::none_of(known.begin(), known.end(), [&](const ConfigKey& k) { return k.key == it.key(); }))
      throw InputError(path + ": " + it.key() + ": unknown key" + did_you_mean(it.key(), key_names(known)));
  if (!j.contains("scenarios")) throw InputError(path + ": scenarios: expected a non-empty array of config files");
  const ConfigReader r(j, path);
  const KeyedReader k(r, known);
  SweepSpec s;
  // A key that the file leaves out keeps the struct's default, which is the declared one.
  for (const BoundKey<SweepSpec>& b : sweep_bound_keys())
    if (j.contains(b.key.key)) b.read(k, s);
  return s;
}

namespace {

std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'')
      out += "'\\''";
    else
      out += c;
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
  // Each axis's key and values on their own first, so that an error names the grid (a job's
  // config below applies them with the --set overrides).
  for (const auto& [key, values] : spec.grid)
    for (const json& v : values) {
      json doc = run_defaults();
      apply_override(doc, run_defaults(), key + "=" + value_text(v), spec.grid_origin);
    }
  std::vector<SweepJob> jobs;
  std::set<std::string> dirs;
  for (std::size_t sc = 0; sc < spec.scenarios.size(); ++sc) {
    const std::string& cfg = spec.scenarios[sc];
    std::vector<std::size_t> idx(spec.grid.size(), 0);
    for (;;) {
      std::vector<std::pair<std::string, json>> params;
      for (std::size_t g = 0; g < spec.grid.size(); ++g)
        params.emplace_back(spec.grid[g].first, spec.grid[g].second[idx[g]]);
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
        // Both become path components under --out (and the job's log name): checked before
        // anything is written.
        run_dir::check_path_component(job.scenario, cfg + ": scenario.name");
        run_dir::check_path_component(job.name, "sweep: job name");
        job.dir = (fs::path(spec.out) / job.scenario / job.name).string();
        run_dir::check_inside(spec.out, job.dir, "sweep: job " + job.name);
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

bool job_done(const SweepJob& job) { return run_dir::is_complete(job.dir); }

std::string job_command(const SweepJob& job, const std::string& exe, const std::string& cwd) {
  std::string run = shell_quote(exe) + " run --config " + shell_quote(job.config) + " --out " +
                    shell_quote(absolute(job.dir)) + " --force";
  for (const auto& o : job.overrides) run += " --set " + shell_quote(o);
  // The run's output goes to the job's log, which ends with its exit status (sweep_status.hpp).
  const fs::path log =
      absolute(job_log_path(fs::path(job.dir).parent_path().parent_path().string(), job.scenario, job.name));
  return "cd " + shell_quote(cwd) + " && mkdir -p " + shell_quote(log.parent_path().string()) + " && { " + run +
         "; rc=$?; echo \"exit: $rc\"; exit $rc; } > " + shell_quote(log.string()) + " 2>&1";
}

static json sweep_json(const SweepSpec& spec, const std::vector<SweepJob>& jobs) {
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

SweepSpec resolve_sweep_spec(const SweepArgs& a) {
  SweepSpec spec;
  if (!a.config.empty()) {
    spec = load_sweep_spec(a.config);
  } else {
    if (a.bases.empty()) throw InputError("sweep: give --config FILE or --base CONFIG with --grid");
    spec.scenarios = a.bases;
  }
  for (const auto& g : a.grids) {  // with --config: axes added to the file's grid
    auto axis = parse_grid_arg(g);
    for (const auto& [key, values] : spec.grid)
      if (key == axis.first)
        throw InputError("--grid " + key + ": " +
                         (a.config.empty() ? "given twice" : "already a grid axis of " + a.config));
    spec.grid.push_back(std::move(axis));
  }
  if (!a.seeds.empty()) spec.seeds = parse_seeds(a.seeds, "--seeds");
  spec.sets.insert(spec.sets.end(), a.sets.begin(), a.sets.end());
  if (!a.out.empty()) spec.out = a.out;
  if (a.jobs >= 0) spec.jobs = a.jobs;
  return spec;
}

}  // namespace dmpc
