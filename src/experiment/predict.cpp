#include "dropout_mpc/experiment/predict.hpp"

#include <cmath>

#include "dropout_mpc/model/mlp.hpp"
#include "dropout_mpc/model/mlp_io.hpp"
#include "dropout_mpc/mpc/dynamics.hpp"
#include "dropout_mpc/util/csv.hpp"
#include "dropout_mpc/util/error.hpp"
#include "dropout_mpc/util/fileio.hpp"
#include "dropout_mpc/util/interrupt.hpp"

namespace dmpc {

std::size_t run_predict(const PredictOptions& opt) {
  if (opt.samples < 0) throw InputError("--samples: expected K >= 0, got " + std::to_string(opt.samples));
  const Mlp mlp = load_mlp(opt.weights);
  const CsvTable in = read_csv(opt.input);
  std::vector<std::size_t> cols;
  for (const auto& name : mlp.input_names) {
    if (!in.has_column(name))
      throw InputError(opt.input + ": missing column '" + name + "' (the model's inputs are " + [&] {
        std::string s;
        for (const auto& n : mlp.input_names) s += (s.empty() ? "" : ",") + n;
        return s;
      }() + ")");
    cols.push_back(in.column(name));
  }
  std::vector<std::string> header = mlp.output_names;
  if (opt.samples > 0) {
    for (const auto& n : mlp.output_names) header.push_back("mean_" + n);
    for (const auto& n : mlp.output_names) header.push_back("std_" + n);
  }
  CsvWriter w(header);
  // A kinematics model gets its input exactly as the controller builds it (mpc/dynamics.hpp).
  const bool kinematics = is_kinematics_model(mlp);
  const std::vector<int> map = kinematics ? kinematics_input_map(mlp, opt.weights) : std::vector<int>{};
  MlpWorkspace ws(mlp);
  DropoutMask mask;
  init_mask(mlp, mask);
  const int n_in = mlp.n_in(), n_out = mlp.n_out();
  Eigen::VectorXd raw(n_in), y(n_out), sum(n_out), sumsq(n_out), mean(n_out);
  std::vector<Eigen::VectorXd> draws(opt.samples, Eigen::VectorXd(n_out));
  for (std::size_t r = 0; r < in.rows.size(); ++r) {
    throw_if_interrupted();
    if (kinematics) {
      // The controller's input: the named state and command components, the heading wrapped.
      Vec3 x = Vec3::Zero();
      Vec2 u = Vec2::Zero();
      for (int i = 0; i < n_in; ++i) {
        const int j = map[static_cast<std::size_t>(i)];
        (j < 3 ? x[j] : u[j - 3]) = in.rows[r][cols[i]];
      }
      kinematics_input(map, x, u, raw);
    } else {
      for (int i = 0; i < n_in; ++i) raw[i] = in.rows[r][cols[i]];
    }
    mlp_forward(mlp, nullptr, raw, ws, y);
    for (int i = 0; i < n_out; ++i) w.field(y[i]);
    if (opt.samples > 0) {
      // Two passes (mean, then squared deviations) for an accurate population std.
      sum.setZero();
      for (int k = 0; k < opt.samples; ++k) {
        Rng rng(opt.seed, static_cast<std::uint64_t>(Stream::Predict), r, static_cast<std::uint64_t>(k));
        draw_mask(mlp, mlp.dropout_p, rng, mask);
        mlp_forward(mlp, &mask, raw, ws, draws[k]);
        sum += draws[k];
      }
      mean = sum / opt.samples;
      sumsq.setZero();
      for (const auto& d : draws) sumsq += (d - mean).cwiseAbs2();
      for (int i = 0; i < n_out; ++i) w.field(mean[i]);
      for (int i = 0; i < n_out; ++i) w.field(std::sqrt(sumsq[i] / opt.samples));
    }
    w.end_row();
  }
  write_file_atomic(opt.out, w.text());
  return in.rows.size();
}

}  // namespace dmpc
