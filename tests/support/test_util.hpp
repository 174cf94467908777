#pragma once
// Shared test helpers: random networks, finite differences, running the executable.
#include <Eigen/Core>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>

#include "dropout_mpc/model/mlp.hpp"
#include "dropout_mpc/mpc/solver_options.hpp"
#include "dropout_mpc/plant/plant.hpp"
#include "dropout_mpc/util/rng.hpp"

namespace dmpc::test {

inline std::string exe() { return DMPC_EXE; }
inline std::string source_dir() { return DMPC_SOURCE_DIR; }

/// A fresh, empty directory under the system temp dir, named after the running test.
std::string temp_dir(const std::string& tag);

struct CommandResult {
  int exit_code = -1;
  std::string output;  ///< stdout and stderr together
};

/// Runs a shell command, capturing stdout+stderr.
CommandResult run_command(const std::string& cmd);

/// Runs `dropout_mpc <args>` from the source tree (the configs name data/ relative to it).
CommandResult run_dmpc(const std::string& args);

std::string slurp(const std::string& path);

/// The message of the InputError that f throws ("no error" when it throws none).
std::string error_of(const std::function<void()>& f);

/// A CSV as text fields (for files with string columns such as members.csv's status).
struct TextCsv {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::size_t col(const std::string& name) const;
};
TextCsv read_text_csv(const std::string& path);
void write_text(const std::string& path, const std::string& text);

/// The shipped model data/jackal_mlp.json (loaded once).
const Mlp& shipped_model();

/// The NLP the solver tests are written for: SLSQP on the unblocked NLP with a budget of 200
/// evaluations and no obstacle margin (the run config's defaults are box_ddp, and SLSQP's budget
/// 15 with tail blocking: MpcSettings{}).
MpcSettings unblocked_slsqp_nlp();
/// A plant without slip or noise (PlantParams{} is the run config's, with both).
PlantParams ideal_plant();

/// 2N inputs: (v, w) at every knot.
std::vector<double> constant_guess(int N, double v, double w);

/// A random MLP with the given layer widths (widths[0] inputs ... widths.back() outputs),
/// non-trivial scaling, dropout sites on every layer.
Mlp random_mlp(const std::vector<int>& widths, Activation act, double p, std::uint64_t seed);

/// The first-order lag line as an exact velocity-state network (ReLU: z = relu(z + 10) - 10):
/// inputs (v, omega, v_b, omega_b), body-frame outputs forward = a_v v_b + b_v v, lateral 0,
/// heading rate = a_w omega_b + b_w omega, sample period T; dropout p at the input (a dropped
/// input's term vanishes, the kept ones scale by 1 / (1 - p)).
Mlp lag_line_mlp(double a_v, double b_v, double a_w, double b_w, double T, double p = 0.1);

/// Central finite-difference Jacobian of f: R^n -> R^m at x with step h.
Eigen::MatrixXd fd_jacobian(const std::function<Eigen::VectorXd(const Eigen::VectorXd&)>& f, const Eigen::VectorXd& x,
                            double h = 1e-6);

/// max |J - J_fd| / max(1, max |J_fd|): the figure every derivative test bounds.
double jacobian_error(const Eigen::MatrixXd& J, const Eigen::MatrixXd& J_fd);

}  // namespace dmpc::test
