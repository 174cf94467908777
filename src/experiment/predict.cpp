#include "dropout_mpc/experiment/predict.hpp"

#include <cmath>
#include <optional>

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
  // A kinematics model reads the state and command columns its map needs and gives world-frame
  // rates, exactly as the controller's dynamics (model/kinematics_map.hpp); any other network
  // reads its named inputs as they are and gives its named outputs.
  const std::optional<KinematicsMap> map = KinematicsMap::try_of(mlp);
  const std::vector<std::string> names = map ? map->raw_columns() : mlp.input_names;
  std::vector<std::size_t> cols;
  for (const auto& name : names) {
    if (!in.has_column(name))
      throw InputError(opt.input + ": missing column '" + name + "' (the model reads " + [&] {
        std::string s;
        for (const auto& n : names) s += (s.empty() ? "" : ",") + n;
        return s;
      }() + ")");
    cols.push_back(in.column(name));
  }
  const std::vector<std::string>& out_names = map ? world_output_names() : mlp.output_names;
  std::vector<std::string> header = out_names;
  if (opt.samples > 0) {
    for (const auto& n : out_names) header.push_back("mean_" + n);
    for (const auto& n : out_names) header.push_back("std_" + n);
  }
  CsvWriter w(header);
  std::optional<NetworkDynamics> net;
  if (map) net.emplace(mlp);
  MlpWorkspace ws(mlp);
  DropoutMask mask;
  init_mask(mlp, mask);
  const int n_in = mlp.n_in(), n_out = mlp.n_out();
  Eigen::VectorXd raw(n_in), y(n_out), sum(n_out), sumsq(n_out), mean(n_out);
  Vec3 x = Vec3::Zero();
  Vec2 u = Vec2::Zero(), vel = Vec2::Zero();
  auto evaluate = [&](const DropoutMask* mk, Eigen::VectorXd& out) {
    if (map) {
      net->set_mask(mk);
      out = net->rates(x, u, vel);
    } else {
      mlp_forward(mlp, mk, raw, ws, out);
    }
  };
  std::vector<Eigen::VectorXd> draws(opt.samples, Eigen::VectorXd(n_out));
  for (std::size_t r = 0; r < in.rows.size(); ++r) {
    throw_if_interrupted();
    if (map) {
      x.setZero();
      u.setZero();
      vel.setZero();
      for (std::size_t i = 0; i < names.size(); ++i) {
        const double v = in.rows[r][cols[i]];
        const std::string& n = names[i];
        (n == "x"                ? x[0]
         : n == "y"              ? x[1]
         : n == "theta"          ? x[2]
         : n == "v"              ? u[0]
         : n == "omega"          ? u[1]
         : n == "prev_xdot_body" ? vel[0]
                                 : vel[1]) = v;
      }
    } else {
      for (int i = 0; i < n_in; ++i) raw[i] = in.rows[r][cols[i]];
    }
    evaluate(nullptr, y);
    for (int i = 0; i < n_out; ++i) w.field(y[i]);
    if (opt.samples > 0) {
      // Two passes (mean, then squared deviations) for an accurate population std.
      sum.setZero();
      for (int k = 0; k < opt.samples; ++k) {
        Rng rng(opt.seed, static_cast<std::uint64_t>(Stream::Predict), r, static_cast<std::uint64_t>(k));
        draw_mask(mlp, mlp.dropout_p, rng, mask);
        evaluate(&mask, draws[k]);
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
