#include "support/test_util.hpp"

#include "dropout_mpc/model/mlp_io.hpp"
#include "dropout_mpc/util/error.hpp"

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>

namespace dmpc::test {

std::string temp_dir(const std::string& tag) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = tag;
  if (info) name = std::string(info->test_suite_name()) + "." + info->name() + "." + tag;
  const auto dir = std::filesystem::temp_directory_path() / ("dmpc_test_" + name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir.string();
}

CommandResult run_command(const std::string& cmd) {
  CommandResult r;
  FILE* pipe = ::popen((cmd + " 2>&1").c_str(), "r");
  if (!pipe) return r;
  std::array<char, 4096> buf;
  std::size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), pipe)) > 0) r.output.append(buf.data(), n);
  const int status = ::pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return r;
}

CommandResult run_dmpc(const std::string& args) {
  return run_command("cd " + source_dir() + " && " + exe() + " " + args);
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::size_t TextCsv::col(const std::string& name) const {
  for (std::size_t i = 0; i < header.size(); ++i)
    if (header[i] == name) return i;
  ADD_FAILURE() << "no column " << name;
  return 0;
}

TextCsv read_text_csv(const std::string& path) {
  TextCsv t;
  std::ifstream in(path);
  std::string line;
  bool first = true;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) f.push_back(cell);
    if (!line.empty() && line.back() == ',') f.push_back("");
    if (first)
      t.header = f;
    else
      t.rows.push_back(f);
    first = false;
  }
  return t;
}

void write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

MpcSettings unblocked_slsqp_nlp() {
  MpcSettings s;
  s.solver.method = SolverMethod::Slsqp;
  s.solver.slsqp.maxeval = 200;
  s.solver.slsqp.blocking = MoveBlocking{};
  s.obstacle_margin = 0.0;
  return s;
}

PlantParams ideal_plant() {
  PlantParams p;
  p.slip_v = p.slip_omega = 1.0;
  p.noise_std.setZero();
  return p;
}

const Mlp& shipped_model() {
  static const Mlp m = load_mlp(source_dir() + "/data/jackal_mlp.json");
  return m;
}

std::vector<double> constant_guess(int N, double v, double w) {
  std::vector<double> g(2 * N);
  for (int k = 0; k < N; ++k) {
    g[2 * k] = v;
    g[2 * k + 1] = w;
  }
  return g;
}

Mlp random_mlp(const std::vector<int>& widths, Activation act, double p, std::uint64_t seed) {
  Rng rng(seed);
  Mlp m;
  for (int i = 0; i < widths.front(); ++i) m.input_names.push_back("in" + std::to_string(i));
  for (int i = 0; i < widths.back(); ++i) m.output_names.push_back("out" + std::to_string(i));
  m.activation = act;
  m.dropout_p = p;
  for (std::size_t l = 0; l + 1 < widths.size(); ++l) {
    Layer L;
    L.W.resize(widths[l + 1], widths[l]);
    L.b.resize(widths[l + 1]);
    for (Eigen::Index i = 0; i < L.W.size(); ++i) L.W.data()[i] = rng.normal() / std::sqrt(widths[l]);
    for (Eigen::Index i = 0; i < L.b.size(); ++i) L.b[i] = 0.3 * rng.normal();
    m.layers.push_back(L);
    m.dropout_sites.push_back(static_cast<int>(l));
  }
  m.in_mean = Eigen::VectorXd(widths.front());
  m.in_std = Eigen::VectorXd(widths.front());
  for (int i = 0; i < widths.front(); ++i) {
    m.in_mean[i] = 0.5 * rng.normal();
    m.in_std[i] = rng.uniform(0.5, 2.0);
  }
  m.out_mean = Eigen::VectorXd(widths.back());
  m.out_std = Eigen::VectorXd(widths.back());
  for (int i = 0; i < widths.back(); ++i) {
    m.out_mean[i] = 0.1 * rng.normal();
    m.out_std[i] = rng.uniform(0.5, 2.0);
  }
  return m;
}

Eigen::MatrixXd fd_jacobian(const std::function<Eigen::VectorXd(const Eigen::VectorXd&)>& f, const Eigen::VectorXd& x,
                            double h) {
  const Eigen::VectorXd f0 = f(x);
  Eigen::MatrixXd J(f0.size(), x.size());
  for (Eigen::Index j = 0; j < x.size(); ++j) {
    Eigen::VectorXd xp = x, xm = x;
    xp[j] += h;
    xm[j] -= h;
    J.col(j) = (f(xp) - f(xm)) / (2.0 * h);
  }
  return J;
}

Mlp lag_line_mlp(double a_v, double b_v, double a_w, double b_w, double T, double p) {
  // Hidden unit i is relu(z_i + 10), so z_i = h_i - 10 exactly for z_i > -10 (the kink is far from
  // every input the tests use, so the derivatives at rest are the line's).
  constexpr double kShift = 10.0;
  Mlp m;
  m.input_names = {"v", "omega", "v_b", "omega_b"};
  m.output_names = {"xdot_body", "ydot_body", "thetadot"};
  m.activation = Activation::Relu;
  m.dropout_p = p;
  m.dropout_sites = {0};  // an input dropped is an input at 0: its channel's term vanishes
  Layer h, o;
  h.W = Eigen::MatrixXd::Identity(4, 4);
  h.b = Eigen::VectorXd::Constant(4, kShift);
  o.W = Eigen::MatrixXd::Zero(3, 4);
  const double w[4] = {b_v, b_w, a_v, a_w};  // of v, omega, v_b, omega_b
  const int row[4] = {0, 2, 0, 2};
  for (int i = 0; i < 4; ++i) o.W(row[i], i) = w[i];
  o.b = -kShift * o.W.rowwise().sum();
  m.layers = {h, o};
  m.in_mean = Eigen::VectorXd::Zero(4);
  m.in_std = Eigen::VectorXd::Ones(4);
  m.out_mean = Eigen::VectorXd::Zero(3);
  m.out_std = Eigen::VectorXd::Ones(3);
  m.training = {{"sample_period", T}};
  return m;
}

double jacobian_error(const Eigen::MatrixXd& J, const Eigen::MatrixXd& J_fd) {
  const double scale = std::max(1.0, J_fd.cwiseAbs().maxCoeff());
  return (J - J_fd).cwiseAbs().maxCoeff() / scale;
}

}  // namespace dmpc::test
