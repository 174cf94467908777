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
#include "dropout_mpc/util/text.hpp"

namespace dmpc {

struct Predictor::Impl {
  const Mlp& mlp;
  std::optional<KinematicsMap> map;
  std::vector<std::string> names;
  std::optional<NetworkDynamics> net;
  MlpWorkspace ws;
  DropoutMask mask;
  Eigen::VectorXd raw, y, sum, sumsq, mean;
  std::vector<Eigen::VectorXd> draws;
  Vec3 x = Vec3::Zero();
  Vec2 u = Vec2::Zero(), vel = Vec2::Zero();
  std::vector<double*> slot;  ///< a kinematics model: where column i of a row goes (x, u or vel)

  explicit Impl(const Mlp& m)
      : mlp(m),
        map(KinematicsMap::try_of(m)),
        ws(m),
        raw(m.n_in()),
        y(m.n_out()),
        sum(m.n_out()),
        sumsq(m.n_out()),
        mean(m.n_out()) {
    names = map ? map->raw_columns() : m.input_names;
    if (map) net.emplace(m);
    init_mask(m, mask);
    if (map)
      for (const std::string& n : names)
        slot.push_back(n == "x"                ? &x[0]
                       : n == "y"              ? &x[1]
                       : n == "theta"          ? &x[2]
                       : n == "v"              ? &u[0]
                       : n == "omega"          ? &u[1]
                       : n == "prev_xdot_body" ? &vel[0]
                                               : &vel[1]);
  }
  Impl(const Impl&) = delete;  // slot points into this object
  void evaluate(const DropoutMask* mk, Eigen::VectorXd& out) {
    if (map) {
      net->set_mask(mk);
      out = net->rates(x, u, vel);
    } else {
      mlp_forward(mlp, mk, raw, ws, out);
    }
  }
  void load(const double* row) {
    if (!map) {
      for (int i = 0; i < mlp.n_in(); ++i) raw[i] = row[i];
      return;
    }
    x.setZero();
    u.setZero();
    vel.setZero();
    for (std::size_t i = 0; i < slot.size(); ++i) *slot[i] = row[i];
  }
};

Predictor::Predictor(const Mlp& mlp) : impl_(std::make_unique<Impl>(mlp)) {}
Predictor::~Predictor() = default;
const std::vector<std::string>& Predictor::columns() const { return impl_->names; }
const std::vector<std::string>& Predictor::outputs() const {
  return impl_->map ? world_output_names() : impl_->mlp.output_names;
}

void Predictor::predict(const double* row, std::uint64_t r, int samples, std::uint64_t seed, double* full, double* mean,
                        double* std) {
  Impl& m = *impl_;
  const int n_out = m.mlp.n_out();
  m.load(row);
  m.evaluate(nullptr, m.y);
  for (int i = 0; i < n_out; ++i) full[i] = m.y[i];
  if (samples <= 0) return;
  if (m.draws.size() < static_cast<std::size_t>(samples)) m.draws.resize(samples, Eigen::VectorXd(n_out));
  // Two passes (mean, then squared deviations) for an accurate population std.
  m.sum.setZero();
  for (int k = 0; k < samples; ++k) {
    Rng rng(seed, static_cast<std::uint64_t>(Stream::Predict), r, static_cast<std::uint64_t>(k));
    draw_mask(m.mlp, m.mlp.dropout_p, rng, m.mask);
    m.evaluate(&m.mask, m.draws[k]);
    m.sum += m.draws[k];
  }
  m.mean = m.sum / samples;
  m.sumsq.setZero();
  for (int k = 0; k < samples; ++k) m.sumsq += (m.draws[k] - m.mean).cwiseAbs2();
  for (int i = 0; i < n_out; ++i) {
    mean[i] = m.mean[i];
    std[i] = std::sqrt(m.sumsq[i] / samples);
  }
}

std::size_t run_predict(const PredictOptions& opt) {
  if (opt.samples < 0) throw InputError("--samples: expected K >= 0, got " + std::to_string(opt.samples));
  const Mlp mlp = load_mlp(opt.weights);
  const CsvTable in = read_csv(opt.input);
  Predictor predictor(mlp);
  const std::vector<std::string>& names = predictor.columns();
  std::vector<std::size_t> cols;
  for (const auto& name : names) {
    if (!in.has_column(name))
      throw InputError(opt.input + ": missing column '" + name + "' (the model reads " + join(names, ",") + ")");
    cols.push_back(in.column(name));
  }
  const std::vector<std::string>& out_names = predictor.outputs();
  std::vector<std::string> header = out_names;
  if (opt.samples > 0) {
    for (const auto& n : out_names) header.push_back("mean_" + n);
    for (const auto& n : out_names) header.push_back("std_" + n);
  }
  CsvWriter w(header);
  const std::size_t n_out = out_names.size();
  std::vector<double> row(names.size()), full(n_out), mean(n_out), sd(n_out);
  for (std::size_t r = 0; r < in.rows.size(); ++r) {
    throw_if_interrupted();
    for (std::size_t i = 0; i < names.size(); ++i) row[i] = in.rows[r][cols[i]];
    predictor.predict(row.data(), r, opt.samples, opt.seed, full.data(), mean.data(), sd.data());
    for (double v : full) w.field(v);
    if (opt.samples > 0) {
      for (double v : mean) w.field(v);
      for (double v : sd) w.field(v);
    }
    w.end_row();
  }
  write_file_atomic(opt.out, w.text());
  return in.rows.size();
}

}  // namespace dmpc
