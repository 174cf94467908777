#include "dropout_mpc/experiment/run_series.hpp"

#include "dropout_mpc/experiment/run_directory.hpp"
#include "dropout_mpc/util/csv.hpp"
#include "dropout_mpc/util/error.hpp"

namespace dmpc::run_dir {

namespace {

/// Refuses (InputError) a header that does not start with the file's declared columns, in order.
void check_header(const std::string& path, const std::vector<std::string>& header,
                  const std::vector<std::string>& columns) {
  for (std::size_t c = 0; c < columns.size(); ++c)
    if (c >= header.size() || header[c] != columns[c])
      throw InputError(path + ":1: expected column " + std::to_string(c + 1) + " to be " + columns[c] +
                       (c < header.size() ? ", found " + header[c] : ", found none"));
}

CsvTable read_declared(const std::string& path, const std::vector<std::string>& columns) {
  CsvTable t = read_csv(path, true);
  check_header(path, t.header, columns);
  return t;
}

/// Fills the step and time of every series from columns 0 and 1 (every series starts "step,t").
void read_head(const CsvTable& t, Series& s) {
  s.path = t.path;
  s.line = t.line_numbers;
  for (const auto& row : t.rows) {
    s.step.push_back(static_cast<long long>(row[0]));
    s.t.push_back(row[1]);
  }
}

/// Columns first..first+n-1 of each row as fixed-size vectors.
template <int N>
std::vector<Eigen::Matrix<double, N, 1>> block(const CsvTable& t, std::size_t first) {
  std::vector<Eigen::Matrix<double, N, 1>> v;
  v.reserve(t.rows.size());
  for (const auto& row : t.rows) v.push_back(Eigen::Map<const Eigen::Matrix<double, N, 1>>(row.data() + first));
  return v;
}

}  // namespace

std::string Series::where(std::size_t i) const { return path + ":" + std::to_string(line.at(i)); }

// Each file's column list (run_directory.cpp) fixes the positions used here: step, t, then the
// blocks in the order the list gives them.
Trajectory read_trajectory(const std::string& path) {
  const CsvTable t = read_declared(path, trajectory_columns());  // step, t, x, y, theta
  Trajectory s;
  read_head(t, s);
  s.x = block<3>(t, 2);
  return s;
}

Inputs read_inputs(const std::string& path) {
  const CsvTable t = read_declared(path, inputs_columns());  // step, t, v, omega, v_nn, omega_nn, v_ens, omega_ens
  Inputs s;
  read_head(t, s);
  s.u = block<2>(t, 2);
  s.u_nn = block<2>(t, 4);
  s.u_ens = block<2>(t, 6);
  return s;
}

CalibrationSeries read_calibration_series(const std::string& path) {
  const CsvTable t = read_declared(path, calibration_columns());  // step, t, err_*, z_*
  CalibrationSeries s;
  read_head(t, s);
  s.err = block<3>(t, 2);
  s.z = block<3>(t, 5);
  return s;
}

UncertaintySeries read_uncertainty(const std::string& path) {
  const CsvTable t = read_declared(path, uncertainty_fixed_columns());  // step, t, mean_*, std_*, epistemic_std_*
  UncertaintySeries s;
  read_head(t, s);
  s.mean = block<3>(t, 2);
  s.std = block<3>(t, 5);
  s.epistemic_std = block<3>(t, 8);
  return s;
}

std::map<std::pair<long long, std::string>, double> read_solve_costs(const std::string& path) {
  const TextCsvTable t = read_text_csv(path);
  check_header(path, t.header, solves_columns());  // step, t, member, status, evaluations, cost, ...
  std::map<std::pair<long long, std::string>, double> costs;
  for (std::size_t r = 0; r < t.rows.size(); ++r) costs[{t.integer(r, 0), t.rows[r][2]}] = t.number(r, 5);
  return costs;
}

}  // namespace dmpc::run_dir
