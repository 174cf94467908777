#include "dropout_mpc/experiment/run_directory.hpp"

#include <filesystem>
#include <nlohmann/json.hpp>

#include "dropout_mpc/util/error.hpp"
#include "dropout_mpc/util/fileio.hpp"

namespace dmpc::run_dir {

namespace fs = std::filesystem;
using nlohmann::json;

const std::vector<std::string>& trajectory_columns() {
  static const std::vector<std::string> c = {"step", "t", "x", "y", "theta"};
  return c;
}
const std::vector<std::string>& inputs_columns() {
  static const std::vector<std::string> c = {"step", "t", "v", "omega", "v_nn", "omega_nn", "v_ens", "omega_ens"};
  return c;
}
const std::vector<std::string>& members_columns() {
  static const std::vector<std::string> c = {"step", "t", "member", "cost", "weight", "v", "omega", "status"};
  return c;
}
const std::vector<std::string>& solves_columns() {
  static const std::vector<std::string> c = {"step",
                                             "t",
                                             "member",
                                             "status",
                                             "evaluations",
                                             "cost",
                                             "terminal_violation",
                                             "terminal_met",
                                             "obstacle_violation",
                                             "margin_scale"};
  return c;
}
const std::vector<std::string>& horizons_columns() {
  static const std::vector<std::string> c = {"step", "member", "k", "x", "y", "theta"};
  return c;
}
std::vector<std::string> solves_from_columns(SolvedFrom f) {
  if (f == SolvedFrom::Measured) return {};
  std::vector<std::string> c = {"from_x", "from_y", "from_theta"};
  if (f == SolvedFrom::Velocity) c.insert(c.end(), {"from_v_b", "from_omega_b"});
  return c;
}
const std::vector<std::string>& horizons_velocity_columns() {
  static const std::vector<std::string> c = {"v_b", "omega_b"};
  return c;
}
const std::vector<std::string>& calibration_columns() {
  static const std::vector<std::string> c = {"step", "t", "err_x", "err_y", "err_theta", "z_x", "z_y", "z_theta"};
  return c;
}
const std::vector<std::string>& uncertainty_velocity_columns() {
  static const std::vector<std::string> c = {"mean_v_b", "mean_omega_b", "epistemic_std_v_b", "epistemic_std_omega_b"};
  return c;
}
const std::vector<std::string>& uncertainty_fixed_columns() {
  static const std::vector<std::string> c = {
      "step",  "t",         "mean_x",          "mean_y",          "mean_theta",         "std_x",
      "std_y", "std_theta", "epistemic_std_x", "epistemic_std_y", "epistemic_std_theta"};
  return c;
}

const std::vector<RunFile>& run_files() {
  static const std::vector<RunFile> t = {
      {"config", kConfig, Scope::Run, 0, "run", nullptr},
      {"trajectory", kTrajectory, Scope::Controller, 0, "run", &trajectory_columns},
      {"inputs", kInputs, Scope::Controller, 0, "run", &inputs_columns},
      {"members", kMembers, Scope::Controller, 0, "run", &members_columns},
      {"uncertainty", kUncertainty, Scope::Controller, 0, "run", &uncertainty_fixed_columns},
      {"calibration", kCalibration, Scope::Controller, 0, "run", &calibration_columns},
      {"solves", kSolves, Scope::Controller, 0, "run", &solves_columns},
      {"horizons", kHorizons, Scope::Controller, kNotRequired, "run with output.horizons", &horizons_columns},
      {"metrics", kMetrics, Scope::Controller, 0, "run", nullptr},
      {"summary", kSummary, Scope::Run, 0, "run", nullptr},
      {"audit_csv", kAuditCsv, Scope::Controller, kNotRequired, "audit", nullptr},
      {"audit", kAudit, Scope::Run, kNotRequired, "audit", nullptr},
  };
  return t;
}

namespace {
bool required_at(const RunFile& f, int version) { return f.required_since >= 0 && f.required_since <= version; }
}  // namespace

std::vector<std::string> controller_files(int version) {
  std::vector<std::string> out;
  for (const RunFile& f : run_files())
    if (f.scope == Scope::Controller && required_at(f, version)) out.emplace_back(f.name);
  return out;
}

std::string file(const std::string& run, const char* name) { return (fs::path(run) / name).string(); }

std::string controller_file(const std::string& run, const std::string& controller, const char* name) {
  return (fs::path(run) / controller / name).string();
}

Completeness check_complete(const std::string& run) {
  std::error_code ec;
  if (!fs::is_directory(run, ec)) return {false, fs::exists(run, ec) ? "not a directory" : "does not exist"};
  const std::string summary = file(run, kSummary);
  if (!fs::exists(summary, ec)) return {false, "no summary.json"};
  json s;
  try {
    s = read_json_file(summary);
  } catch (const InputError& e) {
    return {false, std::string("summary.json does not parse: ") + e.what()};
  }
  int version = 0;
  if (s.is_object() && s.contains("format_version")) {
    const json& v = s["format_version"];
    if (!v.is_number_integer() || v.get<int>() < 1)
      return {false, "summary.json's format_version " + v.dump() + " is not a version (an integer from 1)"};
    version = v.get<int>();
    if (version > kFormatVersion)
      return {false, "summary.json's format_version " + std::to_string(version) + " is newer than this build reads (" +
                         std::to_string(kFormatVersion) + "): read it with the dropout_mpc that wrote it"};
  }
  for (const RunFile& f : run_files())
    if (f.scope == Scope::Run && required_at(f, version) && !fs::exists(file(run, f.name), ec))
      return {false, std::string("summary.json stands without ") + f.name};
  if (!s.is_object() || !s.contains("controllers") || !s["controllers"].is_object() || s["controllers"].empty())
    return {false, "summary.json names no controllers"};
  const std::vector<std::string> required = controller_files(version);
  for (const auto& [name, entry] : s["controllers"].items())
    for (const std::string& f : required)
      if (!fs::exists(controller_file(run, name, f.c_str()), ec))
        return {false, "summary.json stands without " + name + "/" + f};
  return {true, ""};
}

bool is_complete(const std::string& run) { return check_complete(run).complete; }

void require_complete(const std::string& run) {
  const Completeness c = check_complete(run);
  if (c.complete) return;
  if (c.reason == "does not exist")
    throw InputError(run + ": does not exist" +
                     (run.find_first_of("*?[") != std::string::npos ? " (a glob pattern that matched nothing?)" : ""));
  throw InputError(run + ": not a complete run directory (" + c.reason + ")");
}

void check_path_component(const std::string& value, const std::string& what) {
  auto refuse = [&](const std::string& why) {
    throw InputError(what + ": \"" + value + "\" cannot name a directory (" + why + ")");
  };
  if (value.empty()) refuse("empty");
  if (value == "." || value == "..") refuse("it is " + value);
  for (const char ch : value) {
    const auto c = static_cast<unsigned char>(ch);
    if (c == '/' || c == '\\') refuse("it holds a slash");
    if (c < 0x20 || c == 0x7f) refuse("it holds a control character");
  }
}

void check_inside(const std::string& root, const std::string& path, const std::string& what) {
  std::error_code ec;
  const fs::path r = fs::weakly_canonical(fs::absolute(root), ec);
  const fs::path p = fs::weakly_canonical(fs::absolute(path), ec);
  const auto rel = p.lexically_relative(r);
  if (ec || rel.empty() || rel == "." || *rel.begin() == "..")
    throw InputError(what + ": " + path + " resolves outside " + root);
}

}  // namespace dmpc::run_dir
