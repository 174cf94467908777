// The sweep's summary: summary.csv and the headline table, every metric looked up by name.
#include <cmath>
#include <filesystem>
#include <functional>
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

const char* const kStdColumns[3] = {"mean_std_x", "mean_std_y", "mean_std_theta"};

/// "mean +- sd" of the finite values (sd over seeds, n - 1 in the denominator), "-" when none.
std::string mean_sd(const std::vector<double>& v, int precision) {
  std::vector<double> f;
  for (double x : v)
    if (std::isfinite(x)) f.push_back(x);
  if (f.empty()) return "-";
  double m = 0.0;
  for (double x : f) m += x;
  m /= static_cast<double>(f.size());
  std::ostringstream o;
  o << std::fixed << std::setprecision(precision) << m;
  if (f.size() > 1) {
    double ss = 0.0;
    for (double x : f) ss += (x - m) * (x - m);
    o << " +- " << std::sqrt(ss / static_cast<double>(f.size() - 1));
  }
  return o.str();
}

/// The headline: per scenario and parameter set, over its seeds, Dropout MPC's and neural MPC's
/// success and means +- sd, and the paired difference Dropout - neural over the seeds where both
/// ran (time to goal: where both reached). Read by column name (every controller's columns are in
/// r.value, NaN when the job did not run it).
std::string headline(const std::vector<SweepRow>& rows, const std::vector<std::string>& keys) {
  auto col = [](const char* ctrl, const char* metric) { return std::string(ctrl) + "_" + metric_field(metric).column; };
  struct Agg {
    int n = 0, dreach = 0, nreach = 0, dran = 0, nran = 0;
    std::vector<double> dtime, ntime, derr, dstep, dstd, dtv, ntv, dtime_paired, dtv_paired;
  };
  std::map<std::pair<std::string, std::vector<std::string>>, Agg> groups;
  std::vector<std::pair<std::string, std::vector<std::string>>> group_order;
  for (const auto& r : rows) {
    const auto key = std::make_pair(r.scenario, r.params);
    if (!groups.count(key)) group_order.push_back(key);
    Agg& a = groups[key];
    auto v = [&](const char* ctrl, const char* metric) { return r.value.at(col(ctrl, metric)); };
    auto tv = [&](const char* ctrl) { return v(ctrl, "input_tv_v") + v(ctrl, "input_tv_omega"); };
    ++a.n;
    const bool dran = !std::isnan(v("dropout_mpc", "reached")), nran = !std::isnan(v("neural_mpc", "reached"));
    const bool dr = v("dropout_mpc", "reached") == 1.0, nr = v("neural_mpc", "reached") == 1.0;
    a.dran += dran;
    a.nran += nran;
    a.dreach += dr;
    a.nreach += nr;
    if (dr) a.dtime.push_back(v("dropout_mpc", "time_to_goal"));
    if (nr) a.ntime.push_back(v("neural_mpc", "time_to_goal"));
    if (dr && nr) a.dtime_paired.push_back(v("dropout_mpc", "time_to_goal") - v("neural_mpc", "time_to_goal"));
    if (dran && nran) a.dtv_paired.push_back(tv("dropout_mpc") - tv("neural_mpc"));
    a.derr.push_back(v("dropout_mpc", "final_error_norm"));
    a.dstep.push_back(v("dropout_mpc", "step_median_ms"));
    a.dtv.push_back(tv("dropout_mpc"));
    a.ntv.push_back(tv("neural_mpc"));
    a.dstd.push_back(std::hypot(r.value.at(std::string("dropout_mpc_") + kStdColumns[0]),
                                r.value.at(std::string("dropout_mpc_") + kStdColumns[1])));
  }
  std::ostringstream o;
  o << "Means +- sd over each row's seeds; paired: Dropout MPC - neural MPC on the same seeds (time to goal: "
       "where both reached); input TV: v + omega.\n\n| scenario |";
  for (const auto& k : keys) o << " " << k << " |";
  o << " seeds | Dropout MPC reached | Dropout time to goal [s] | Dropout final error | Dropout input TV | Dropout "
       "step "
       "median [ms] | Dropout mean position std [m] | neural MPC reached | neural time to goal [s] | neural input TV | "
       "paired time difference [s] | paired input TV difference |\n|---|";
  for (std::size_t i = 0; i < keys.size(); ++i) o << "---|";
  o << "---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& key : group_order) {
    const Agg& a = groups[key];
    o << "| " << key.first << " |";
    for (const auto& p : key.second) o << " " << p << " |";
    o << " " << a.n << " | " << a.dreach << "/" << a.dran << " | " << mean_sd(a.dtime, 2) << " | " << mean_sd(a.derr, 4)
      << " | " << mean_sd(a.dtv, 2) << " | " << mean_sd(a.dstep, 2) << " | " << mean_sd(a.dstd, 4) << " | " << a.nreach
      << "/" << a.nran << " | " << mean_sd(a.ntime, 2) << " | " << mean_sd(a.ntv, 2) << " | "
      << mean_sd(a.dtime_paired, 2) << " (" << a.dtime_paired.size() << ") | " << mean_sd(a.dtv_paired, 2) << " ("
      << a.dtv_paired.size() << ") |\n";
  }
  return o.str();
}

}  // namespace

SweepTable gather_sweep(const std::string& dir) {
  if (!fs::is_directory(dir)) throw InputError(dir + ": not a sweep directory");
  SweepTable t;
  std::map<std::string, long long> order;
  const fs::path sj = fs::path(dir) / "sweep.json";
  if (fs::exists(sj)) {
    const json s = read_json_file(sj.string());
    for (const auto& k : s.value("grid_keys", json::array())) t.keys.push_back(k.get<std::string>());
    long long i = 0;
    for (const auto& j : s.value("jobs", json::array()))
      order[j["scenario"].get<std::string>() + "/" + j["name"].get<std::string>()] = i++;
  }
  // summary.csv's metric columns, each with how a controller's summary gives its value: the
  // metric fields it lists, then the mean uncertainty std per component.
  struct Column {
    std::string name;
    std::function<double(const json&)> value;
  };
  std::vector<Column> columns;
  for (const MetricField& f : metric_fields())
    if (f.in_csv) columns.push_back({f.column, [&f](const json& m) { return metric_value(m, f); }});
  for (int i = 0; i < 3; ++i)
    columns.push_back({kStdColumns[i], [i](const json& m) {
                         const json* u = json_at(m, "mean_uncertainty_std");
                         return u && u->is_array() ? as_number((*u)[static_cast<std::size_t>(i)]) : NAN;
                       }});
  for (const Column& col : columns) t.metrics.push_back(col.name);
  std::set<std::string> present;
  for (const auto& scen : fs::directory_iterator(dir)) {
    if (!scen.is_directory() || scen.path().filename() == "logs") continue;
    for (const auto& job : fs::directory_iterator(scen.path())) {
      if (!job.is_directory() || !run_dir::is_complete(job.path().string())) continue;  // unfinished jobs are left out
      const json s = read_json_file(run_dir::file(job.path().string(), run_dir::kSummary));
      const json c = read_json_file(run_dir::file(job.path().string(), run_dir::kConfig));
      SweepRow r;
      r.scenario = scen.path().filename().string();
      r.job = job.path().filename().string();
      const auto it = order.find(r.scenario + "/" + r.job);
      r.order = it == order.end() ? static_cast<long long>(order.size() + t.rows.size()) : it->second;
      r.seed = static_cast<long long>(as_number(c["plant"]["seed"]));
      r.warnings = s.contains("warnings") ? static_cast<long long>(s["warnings"].size()) : 0;
      for (const auto& k : t.keys) {
        const json* v = json_at(c, k);
        r.params.push_back(v ? value_text(*v) : "");
      }
      static const json kAbsent;  // a controller the job did not run: every metric NaN
      for (const std::string& ctrl : controller_names()) {
        const bool ran = s["controllers"].contains(ctrl);
        if (ran) {
          present.insert(ctrl);
          r.ran.push_back(ctrl);
        }
        const json& m = ran ? s["controllers"][ctrl] : kAbsent;
        for (const Column& col : columns) r.value[ctrl + "_" + col.name] = col.value(m);
      }
      t.rows.push_back(std::move(r));
    }
  }
  std::sort(t.rows.begin(), t.rows.end(), [](const SweepRow& a, const SweepRow& b) {
    return std::tie(a.order, a.scenario, a.job) < std::tie(b.order, b.scenario, b.job);
  });
  // The controllers that some job ran (oracle_mpc only when asked for), in the registry's order.
  for (const std::string& ctrl : controller_names())
    if (present.count(ctrl)) t.controllers.push_back(ctrl);
  return t;
}

std::string summarize_sweep(const std::string& dir) {
  const SweepTable t = gather_sweep(dir);
  std::vector<std::string> header = {"scenario", "job", "seed"};
  header.insert(header.end(), t.keys.begin(), t.keys.end());
  header.push_back("warnings");
  std::vector<std::string> metric_columns;
  for (const std::string& ctrl : t.controllers)
    for (const std::string& m : t.metrics) metric_columns.push_back(ctrl + "_" + m);
  header.insert(header.end(), metric_columns.begin(), metric_columns.end());
  CsvWriter w(header);
  for (const auto& r : t.rows) {
    w.field(r.scenario).field(r.job).field(r.seed);
    for (const auto& p : r.params) w.field(p);
    w.field(r.warnings);
    for (const auto& col : metric_columns) w.field(r.value.at(col));
    w.end_row();
  }
  write_file_atomic((fs::path(dir) / "summary.csv").string(), w.text());
  return headline(t.rows, t.keys);
}

}  // namespace dmpc
