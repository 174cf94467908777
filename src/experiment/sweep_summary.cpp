// The sweep's summary: summary.csv and the headline table, every metric looked up by name.
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <map>
#include <set>
#include <sstream>
#include <tuple>

#include "dropout_mpc/control/controller.hpp"
#include "dropout_mpc/experiment/config.hpp"
#include "dropout_mpc/experiment/metrics.hpp"
#include "dropout_mpc/experiment/run_directory.hpp"
#include "dropout_mpc/experiment/sweep.hpp"
#include "dropout_mpc/util/csv.hpp"
#include "dropout_mpc/util/error.hpp"
#include "dropout_mpc/util/fileio.hpp"

namespace dmpc {

using nlohmann::json;
namespace fs = std::filesystem;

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

/// The headline: means over seeds per scenario and parameter set, Dropout MPC and neural MPC,
/// read by column name (every controller's columns are in r.value, NaN when the job did not run it).
std::string headline(const std::vector<Row>& rows, const std::vector<std::string>& keys) {
  auto col = [](const char* ctrl, const char* metric) { return std::string(ctrl) + "_" + metric_field(metric).column; };
  const std::string n_reached = col("neural_mpc", "reached"), n_time = col("neural_mpc", "time_to_goal"),
                    d_reached = col("dropout_mpc", "reached"), d_time = col("dropout_mpc", "time_to_goal"),
                    d_err = col("dropout_mpc", "final_error_norm"), d_step = col("dropout_mpc", "step_median_ms"),
                    d_std_x = std::string("dropout_mpc_") + kStdColumns[0], d_std_y = std::string("dropout_mpc_") + kStdColumns[1];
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
    if (v(n_reached) == 1.0) {
      ++a.nreach;
      a.ntime += v(n_time);
    }
    if (v(d_reached) == 1.0) {
      ++a.dreach;
      a.dtime += v(d_time);
    }
    a.derr += v(d_err);
    a.dstep += v(d_step);
    a.dstd += std::hypot(v(d_std_x), v(d_std_y));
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
      if (!job.is_directory() || !run_dir::is_complete(job.path().string())) continue;  // unfinished jobs are left out
      const json s = read_json_file(run_dir::file(job.path().string(), run_dir::kSummary));
      const json c = read_json_file(run_dir::file(job.path().string(), run_dir::kConfig));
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
      for (const std::string& ctrl : controller_names()) {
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
  for (const std::string& ctrl : controller_names()) {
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

  return headline(rows, keys);
}

}  // namespace dmpc
