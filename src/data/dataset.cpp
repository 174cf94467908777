#include "dropout_mpc/data/dataset.hpp"

#include "dropout_mpc/util/angles.hpp"
#include "dropout_mpc/util/csv.hpp"
#include "dropout_mpc/util/error.hpp"
#include "dropout_mpc/util/fileio.hpp"

namespace dmpc {

DifferenceStats difference_quotients(const std::vector<PoseSample>& log, double max_gap, std::vector<Example>& out) {
  DifferenceStats st;
  bool in_segment = false;
  for (std::size_t i = 0; i + 1 < log.size(); ++i) {
    const PoseSample& a = log[i];
    const PoseSample& b = log[i + 1];
    const double h = b.t - a.t;
    if (h > max_gap) {
      if (in_segment) ++st.gaps;
      in_segment = false;
      continue;
    }
    if (!in_segment) {
      ++st.segments;
      in_segment = true;
    }
    out.push_back(Example{a.x, a.y, wrap_angle(a.theta), a.v, a.omega, (b.x - a.x) / h, (b.y - a.y) / h,
                          wrap_angle(b.theta - a.theta) / h});
  }
  return st;
}

std::vector<PoseSample> read_pose_log(const std::string& path) { return pose_log_from_table(read_csv(path)); }

std::vector<PoseSample> pose_log_from_table(const CsvTable& t) {
  const std::string& path = t.path;
  const std::size_t ct = t.column("t"), cx = t.column("x"), cy = t.column("y"), ch = t.column("theta"),
                    cv = t.column("v"), cw = t.column("omega");
  std::vector<PoseSample> log;
  log.reserve(t.rows.size());
  for (std::size_t i = 0; i < t.rows.size(); ++i) {
    const auto& r = t.rows[i];
    if (!log.empty() && !(r[ct] > log.back().t))
      throw InputError(path + ":" + std::to_string(t.line_numbers[i]) + ": column 't': time " + format_double(r[ct]) +
                       " does not increase (previous " + format_double(log.back().t) + ")");
    log.push_back(PoseSample{r[ct], r[cx], r[cy], r[ch], r[cv], r[cw]});
  }
  return log;
}

void write_dataset(const std::vector<Example>& data, const std::string& path) {
  CsvWriter w(kDatasetColumns);
  for (const auto& e : data) w.row({e.x, e.y, e.theta, e.v, e.omega, e.xdot, e.ydot, e.thetadot});
  write_file_atomic(path, w.text());
}

std::vector<Example> read_dataset(const std::string& path) { return dataset_from_table(read_csv(path)); }

std::vector<Example> dataset_from_table(const CsvTable& t) {
  const std::string& path = t.path;
  std::size_t c[8];
  for (int i = 0; i < 8; ++i) c[i] = t.column(kDatasetColumns[i]);
  std::vector<Example> out;
  out.reserve(t.rows.size());
  for (const auto& r : t.rows) out.push_back(Example{r[c[0]], r[c[1]], r[c[2]], r[c[3]], r[c[4]], r[c[5]], r[c[6]], r[c[7]]});
  if (out.empty()) throw InputError(path + ": no examples (only a header)");
  return out;
}

}  // namespace dmpc
