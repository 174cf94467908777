#include "dropout_mpc/model/trainer.hpp"

#include <algorithm>
#include <chrono>
#include <climits>
#include <cmath>
#include <numeric>

#include "dropout_mpc/util/config_json.hpp"
#include "dropout_mpc/util/config_keys.hpp"
#include "dropout_mpc/util/error.hpp"
#include "dropout_mpc/util/interrupt.hpp"
#include "dropout_mpc/util/rng.hpp"

namespace dmpc {

using nlohmann::json;

const EnumNames<TrainOptions::SplitKind>& split_names() {
  using S = TrainOptions::SplitKind;
  static const EnumNames<S> n = {{"random", S::Random}, {"time", S::Time}, {"session", S::Session}};
  return n;
}

const EnumNames<OutputFrame>& frame_names() {
  static const EnumNames<OutputFrame> n = {{"world", OutputFrame::World}, {"body", OutputFrame::Body}};
  return n;
}

const EnumNames<TrainOptions::Prior>& prior_names() {
  static const EnumNames<TrainOptions::Prior> n = {{"none", TrainOptions::Prior::None},
                                                   {"lag_line", TrainOptions::Prior::LagLine}};
  return n;
}

namespace {

using T = TrainOptions;

// The one table of train's keys, each bound to the TrainOptions member it fills (the dropout
// sites and the test sessions are read by the parser: their checks need other keys).
BoundSchema<T> build_train_keys() {
  using namespace keys;
  BoundSchema<T> v;
  auto add = [&](ConfigKey k, auto get) { v.push_back(bind<T>(std::move(k), get)); };
  add(integer_list("hidden", "[30]", 1, "hidden layer widths, input to output"), DMPC_MEMBER(hidden));
  v.push_back(bind_enum<T>(choice("activation", "\"sigmoid\"", {}, "the hidden layers' activation"), activation_names(),
                           DMPC_MEMBER(activation)));
  add(number("dropout.p", "0.2", 0.0, false, "dropout probability at the dropout sites (MC dropout's p)", 1.0, true),
      DMPC_MEMBER(dropout_p));
  v.push_back(unbound<T>(integer_list("dropout.sites", "null", 0,
                                      "layers whose inputs drop out (0: the network's inputs, l: hidden layer l's "
                                      "outputs; at most the number of hidden layers); null: every layer",
                                      true)));
  add(positive("learning_rate", "0.001", "Adam's step size"), DMPC_MEMBER(learning_rate));
  add(integer("batch_size", "64", 1, 1 << 24, "minibatch size"), DMPC_MEMBER(batch_size));
  add(integer("epochs", "600", 1, 1000000, "passes over the training split"), DMPC_MEMBER(epochs));
  add(number("test_fraction", "0.2", 0.0, true, "the held-out fraction of the rows (split random or time)", 1.0, true),
      DMPC_MEMBER(test_fraction));
  v.push_back(bind_enum<T>(choice("split", "\"random\"", {},
                                  "random: a seeded permutation; time: the last rows in file order (the recipe for a "
                                  "one-session log); session: whole logging sessions"),
                           split_names(), DMPC_MEMBER(split)));
  v.push_back(unbound<T>(
      integer_list("test_sessions", "null", 0, "split session: the held-out sessions; null: the last one", true)));
  add(strings("inputs", "[\"x\", \"y\", \"theta\", \"v\", \"omega\"]",
              "the network's input features, any subset of x, y, theta, sin_theta, cos_theta, v, omega, v_b, "
              "omega_b (model/kinematics_map.hpp; v_b, omega_b: a velocity-state model, trained on a dataset with "
              "the previous rates); the body frame takes no pose input"),
      DMPC_MEMBER(inputs));
  v.push_back(bind_enum<T>(choice("frame", "\"world\"", {}, "the output frame: world-frame or body-frame rates"),
                           frame_names(), DMPC_MEMBER(frame)));
  add(integer("rotations", "0", 0, 1000,
              "K > 0: K rotated copies of every training row (world-frame models with the pose inputs only)"),
      DMPC_MEMBER(rotations));
  add(number("subsample", "1.0", 0.0, true, "train and test on a seeded subset of this fraction of the rows", 1.0),
      DMPC_MEMBER(subsample));
  add(nonnegative("weight_decay", "0.0", "L2 weight decay added to Adam's gradient"), DMPC_MEMBER(weight_decay));
  v.push_back(bind_enum<T>(
      added_later(choice("prior", "\"none\"", {},
                         "lag_line: the network learns what the first-order lag line (fitted on the training split) "
                         "misses, and the weights file keeps the line as its prior (a velocity-state model: inputs "
                         "v, omega, v_b, omega_b, body frame)")),
      prior_names(), DMPC_MEMBER(prior)));
  add(integer("seed", "0", 0, static_cast<double>(INT64_MAX), "seed of the split, initialization, batches and masks"),
      DMPC_MEMBER(seed));
  add(text("robot", "\"\"", false,
           "the robot the data come from (\"\": not named), recorded in the weights file; `run` warns when "
           "plant.robot names another"),
      DMPC_MEMBER(robot));
  return v;
}

}  // namespace

const BoundSchema<TrainOptions>& train_bound_keys() {
  static const BoundSchema<TrainOptions> b = build_train_keys();
  return b;
}

const ConfigSchema& train_config_keys() {
  static const ConfigSchema k = declarations(train_bound_keys());
  return k;
}

const json& train_defaults() {
  static const json d = defaults_of(train_config_keys());
  return d;
}

TrainOptions train_options_from_json(const json& config, const std::string& origin) {
  const ConfigReader r(config, origin);
  const KeyedReader k(r, train_config_keys());  // types and ranges as declared above
  TrainOptions o;
  for (const BoundKey<TrainOptions>& b : train_bound_keys())
    if (b.read) b.read(k, o);
  for (long long s : k.integer_list("dropout.sites")) {  // null: every layer (empty)
    if (s > static_cast<long long>(o.hidden.size()))
      r.fail("dropout.sites",
             "layer index " + std::to_string(s) + " out of range [0, " + std::to_string(o.hidden.size()) + "]");
    o.dropout_sites.push_back(static_cast<int>(s));
  }
  if (!k.is_null("test_sessions")) {
    if (o.split != TrainOptions::SplitKind::Session) r.fail("test_sessions", "only with split: \"session\"");
    for (long long s : k.integer_list("test_sessions")) o.test_sessions.push_back(static_cast<int>(s));
  }
  try {
    KinematicsMap::of(o.inputs, o.frame, "");
  } catch (const InputError& e) {
    const std::string why = e.what();  // ": inputs: <reason>" (the map's empty origin)
    r.fail("inputs", why.substr(why.find("inputs: ") + 8));
  }
  return o;
}

TrainOptions model_train_options(const Mlp& mlp, const std::string& origin) {
  if (!mlp.training.contains("config") || !mlp.training["config"].is_object())
    throw InputError(origin + ": training.config: missing (the file does not say how it was trained)");
  const std::string where = origin + ": training.config";
  return train_options_from_json(merge_strict(train_defaults(), mlp.training["config"], where), where);
}

namespace {

struct AdamState {
  std::vector<Eigen::MatrixXd> mW, vW;
  std::vector<Eigen::VectorXd> mb, vb;
  long long t = 0;
};

void activate(Activation a, Eigen::MatrixXd& H) {
  switch (a) {
    case Activation::Sigmoid:
      H = (1.0 + (-H.array()).exp()).inverse().matrix();
      break;
    case Activation::Tanh:
      H = H.array().tanh().matrix();
      break;
    case Activation::Relu:
      H = H.cwiseMax(0.0);
      break;
    case Activation::Softplus:
      H = (H.array().max(0.0) + (-H.array().abs()).exp().log1p()).matrix();
      break;
  }
}

}  // namespace

Eigen::VectorXd evaluate_mse(const Mlp& mlp, const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y) {
  MlpWorkspace ws(mlp);
  Eigen::VectorXd out(mlp.n_out()), sum = Eigen::VectorXd::Zero(mlp.n_out());
  for (Eigen::Index i = 0; i < X.rows(); ++i) {
    mlp_forward(mlp, nullptr, X.row(i).transpose(), ws, out);
    sum += (out - Y.row(i).transpose()).cwiseAbs2();
  }
  return sum / std::max<Eigen::Index>(1, X.rows());
}

namespace {
Split holdout_split(Rng& rng, Eigen::Index n, double test_fraction, TrainOptions::SplitKind kind) {
  std::vector<Eigen::Index> perm(n);
  std::iota(perm.begin(), perm.end(), 0);
  if (kind == TrainOptions::SplitKind::Random)
    for (Eigen::Index i = n - 1; i > 0; --i) std::swap(perm[i], perm[rng.below(static_cast<std::uint64_t>(i + 1))]);
  const Eigen::Index n_test = std::max<Eigen::Index>(1, static_cast<Eigen::Index>(std::llround(test_fraction * n)));
  const Eigen::Index n_train = n - n_test;
  if (n_train < 1) throw InputError("training data: too few examples for the split");
  Split s;
  s.train.assign(perm.begin(), perm.begin() + n_train);
  s.test.assign(perm.begin() + n_train, perm.end());
  return s;
}
}  // namespace

Split holdout_split(Eigen::Index n, double test_fraction, std::uint64_t seed, TrainOptions::SplitKind kind) {
  Rng rng(seed, static_cast<std::uint64_t>(Stream::Training));
  return holdout_split(rng, n, test_fraction, kind);
}

Split session_split(const std::vector<int>& sessions, const std::vector<int>& test) {
  if (sessions.empty() || *std::min_element(sessions.begin(), sessions.end()) < 0)
    throw InputError(
        "training data: split \"session\" needs a session per row (`dataset --session-gap`, or several "
        "--log); a log of one session: \"split\": \"time\" holds out its last test_fraction");
  std::vector<int> held = test;
  if (held.empty()) held.push_back(*std::max_element(sessions.begin(), sessions.end()));
  Split s;
  for (std::size_t i = 0; i < sessions.size(); ++i)
    (std::find(held.begin(), held.end(), sessions[i]) != held.end() ? s.test : s.train)
        .push_back(static_cast<Eigen::Index>(i));
  if (s.train.empty() || s.test.empty())
    throw InputError("training data: the session split leaves " +
                     std::string(s.train.empty() ? "no training" : "no test") + " rows (test_sessions" +
                     (s.train.empty() ? "; a log of one session: \"split\": \"time\"" : "") + ")");
  return s;
}

Split model_holdout_split(const TrainOptions& o, Eigen::Index n, const std::vector<int>& sessions) {
  if (o.split == TrainOptions::SplitKind::Session) return session_split(sessions, o.test_sessions);
  return holdout_split(n, o.test_fraction, o.seed, o.split);
}

namespace {

/// The network before training: the scaling fitted on the training rows only (population std; a
/// constant column gets std 1), then every layer drawn from rng (PyTorch's uniform(-k, k),
/// k = 1/sqrt(fan_in)), and the dropout sites (default: every layer).
Mlp initial_network(const Eigen::MatrixXd& Xtr, const Eigen::MatrixXd& Ytr, const std::vector<std::string>& input_names,
                    const std::vector<std::string>& output_names, const TrainOptions& opt, Rng& rng) {
  Mlp m;
  m.input_names = input_names;
  m.output_names = output_names;
  m.activation = opt.activation;
  m.dropout_p = opt.dropout_p;
  auto fit = [](const Eigen::MatrixXd& A, Eigen::VectorXd& mean, Eigen::VectorXd& sd) {
    mean = A.colwise().mean().transpose();
    sd = ((A.rowwise() - mean.transpose()).cwiseAbs2().colwise().mean()).cwiseSqrt().transpose();
    for (Eigen::Index i = 0; i < sd.size(); ++i)
      if (!(sd[i] > 1e-12)) sd[i] = 1.0;
  };
  fit(Xtr, m.in_mean, m.in_std);
  fit(Ytr, m.out_mean, m.out_std);
  std::vector<int> widths = {static_cast<int>(Xtr.cols())};
  widths.insert(widths.end(), opt.hidden.begin(), opt.hidden.end());
  widths.push_back(static_cast<int>(Ytr.cols()));
  const int L = static_cast<int>(widths.size()) - 1;
  for (int l = 0; l < L; ++l) {
    Layer layer;
    const double k = 1.0 / std::sqrt(static_cast<double>(widths[l]));
    layer.W.resize(widths[l + 1], widths[l]);
    layer.b.resize(widths[l + 1]);
    for (Eigen::Index i = 0; i < layer.W.size(); ++i) layer.W.data()[i] = rng.uniform(-k, k);
    for (Eigen::Index i = 0; i < layer.b.size(); ++i) layer.b[i] = rng.uniform(-k, k);
    m.layers.push_back(std::move(layer));
  }
  if (opt.dropout_sites.empty()) {
    for (int l = 0; l < L; ++l) m.dropout_sites.push_back(l);
  } else {
    m.dropout_sites = opt.dropout_sites;
  }
  return m;
}

/// (A - mean) / std per column, stored column-major by example (columns x rows) for batching.
Eigen::MatrixXd standardized(const Eigen::MatrixXd& A, const Eigen::VectorXd& mean, const Eigen::VectorXd& sd) {
  return ((A.rowwise() - mean.transpose()).array().rowwise() / sd.transpose().array()).matrix().transpose();
}

/// One Adam step (bias-corrected moments); weight decay is L2, added to the gradient as PyTorch's
/// Adam adds it.
void adam_step(Mlp& m, AdamState& adam, std::vector<Eigen::MatrixXd>& dW, std::vector<Eigen::VectorXd>& db,
               const TrainOptions& opt) {
  const double b1 = 0.9, b2 = 0.999, eps = 1e-8;
  ++adam.t;
  const double c1 = 1.0 - std::pow(b1, static_cast<double>(adam.t));
  const double c2 = 1.0 - std::pow(b2, static_cast<double>(adam.t));
  for (std::size_t l = 0; l < m.layers.size(); ++l) {
    if (opt.weight_decay > 0.0) {
      dW[l] += opt.weight_decay * m.layers[l].W;
      db[l] += opt.weight_decay * m.layers[l].b;
    }
    adam.mW[l] = b1 * adam.mW[l] + (1 - b1) * dW[l];
    adam.vW[l] = b2 * adam.vW[l] + (1 - b2) * dW[l].cwiseAbs2();
    adam.mb[l] = b1 * adam.mb[l] + (1 - b1) * db[l];
    adam.vb[l] = b2 * adam.vb[l] + (1 - b2) * db[l].cwiseAbs2();
    m.layers[l].W.array() -= opt.learning_rate * (adam.mW[l].array() / c1) / ((adam.vW[l].array() / c2).sqrt() + eps);
    m.layers[l].b.array() -= opt.learning_rate * (adam.mb[l].array() / c1) / ((adam.vb[l].array() / c2).sqrt() + eps);
  }
}

/// One mini-batch's forward pass (a fresh mask per example and site, drawn from rng), MSE loss and
/// backward pass: the gradients dW, db. Returns the batch's loss.
struct BatchPass {
  std::vector<Eigen::MatrixXd> Z, A, M, dW;
  std::vector<Eigen::VectorXd> db;
  Eigen::MatrixXd dZ;
  explicit BatchPass(int L) : Z(L + 1), A(L), M(L), dW(L), db(L) {}

  double run(const Mlp& m, const TrainOptions& opt, const Eigen::MatrixXd& T, Rng& rng) {
    const int L = static_cast<int>(m.layers.size());
    const Eigen::Index B = T.cols(), n_out = T.rows();
    const double keep = 1.0 / (1.0 - opt.dropout_p);
    for (int l = 0; l < L; ++l) {
      if (m.is_site(l) && opt.dropout_p > 0.0) {
        M[l].resize(Z[l].rows(), B);
        for (Eigen::Index i = 0; i < M[l].size(); ++i) M[l].data()[i] = rng.uniform() < opt.dropout_p ? 0.0 : keep;
        A[l] = Z[l].cwiseProduct(M[l]);
      } else {
        M[l].resize(0, 0);
        A[l] = Z[l];
      }
      Z[l + 1] = (m.layers[l].W * A[l]).colwise() + m.layers[l].b;
      if (l + 1 < L) activate(m.activation, Z[l + 1]);
    }
    const Eigen::MatrixXd err = Z[L] - T;
    // Backward: dL/dZ_L = 2 (Z_L - T) / (B n_out).
    dZ = err * (2.0 / static_cast<double>(B * n_out));
    for (int l = L - 1; l >= 0; --l) {
      dW[l].noalias() = dZ * A[l].transpose();
      db[l] = dZ.rowwise().sum();
      if (l > 0) {
        Eigen::MatrixXd dA = m.layers[l].W.transpose() * dZ;
        if (M[l].size() > 0) dA = dA.cwiseProduct(M[l]);
        for (Eigen::Index i = 0; i < dA.size(); ++i) dA.data()[i] *= activation_slope(m.activation, Z[l].data()[i]);
        dZ = std::move(dA);
      }
    }
    return err.cwiseAbs2().mean();
  }
};

/// The full network's MSE on standardized data (Zx: inputs by example; Zy: targets).
double scaled_mse(const Mlp& m, const Eigen::MatrixXd& Zx, const Eigen::MatrixXd& Zy) {
  const int L = static_cast<int>(m.layers.size());
  Eigen::MatrixXd H = Zx;
  for (int l = 0; l < L; ++l) {
    Eigen::MatrixXd next = (m.layers[l].W * H).colwise() + m.layers[l].b;
    if (l + 1 < L) activate(m.activation, next);
    H = std::move(next);
  }
  return (H - Zy).cwiseAbs2().mean();
}

}  // namespace

TrainResult train_mlp(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y, const std::vector<std::string>& input_names,
                      const std::vector<std::string>& output_names, const TrainOptions& opt,
                      const std::function<void(const EpochReport&)>& progress, const Augment& augment,
                      const std::vector<int>& sessions) {
  const Eigen::Index n = X.rows(), n_in = X.cols(), n_out = Y.cols();
  if (n < 2) throw InputError("training data: need at least 2 examples, got " + std::to_string(n));
  Rng rng(opt.seed, static_cast<std::uint64_t>(Stream::Training));
  // The split draws from rng first; the initialisation and batches continue the same stream.
  const Split split = opt.split == TrainOptions::SplitKind::Session
                          ? session_split(sessions, opt.test_sessions)
                          : holdout_split(rng, n, opt.test_fraction, opt.split);
  const Eigen::Index n_train = static_cast<Eigen::Index>(split.train.size());
  const Eigen::Index n_test = static_cast<Eigen::Index>(split.test.size());
  Eigen::MatrixXd Xtr(n_train, n_in), Ytr(n_train, n_out), Xte(n_test, n_in), Yte(n_test, n_out);
  for (Eigen::Index i = 0; i < n_train; ++i) {
    Xtr.row(i) = X.row(split.train[i]);
    Ytr.row(i) = Y.row(split.train[i]);
  }
  for (Eigen::Index i = 0; i < n_test; ++i) {
    Xte.row(i) = X.row(split.test[i]);
    Yte.row(i) = Y.row(split.test[i]);
  }
  if (augment) augment(split.train, rng, Xtr, Ytr);
  const Eigen::Index n_fit = Xtr.rows();  // training rows, with the rotated copies

  Mlp m = initial_network(Xtr, Ytr, input_names, output_names, opt, rng);
  const Eigen::MatrixXd Zx = standardized(Xtr, m.in_mean, m.in_std), Zy = standardized(Ytr, m.out_mean, m.out_std);
  const Eigen::MatrixXd Zx_te = standardized(Xte, m.in_mean, m.in_std),
                        Zy_te = standardized(Yte, m.out_mean, m.out_std);
  AdamState adam;
  for (const auto& layer : m.layers) {
    adam.mW.push_back(Eigen::MatrixXd::Zero(layer.W.rows(), layer.W.cols()));
    adam.vW.push_back(Eigen::MatrixXd::Zero(layer.W.rows(), layer.W.cols()));
    adam.mb.push_back(Eigen::VectorXd::Zero(layer.b.size()));
    adam.vb.push_back(Eigen::VectorXd::Zero(layer.b.size()));
  }
  BatchPass pass(static_cast<int>(m.layers.size()));
  std::vector<Eigen::Index> order(n_fit);
  std::iota(order.begin(), order.end(), 0);
  const auto t0 = std::chrono::steady_clock::now();
  for (int epoch = 1; epoch <= opt.epochs; ++epoch) {
    throw_if_interrupted();  // Ctrl-C: stop before writing anything
    for (Eigen::Index i = n_fit - 1; i > 0; --i)
      std::swap(order[i], order[rng.below(static_cast<std::uint64_t>(i + 1))]);
    double loss_sum = 0.0;
    long long batches = 0;
    for (Eigen::Index start = 0; start < n_fit; start += opt.batch_size) {
      const Eigen::Index B = std::min<Eigen::Index>(opt.batch_size, n_fit - start);
      pass.Z[0].resize(n_in, B);
      Eigen::MatrixXd T(n_out, B);
      for (Eigen::Index c = 0; c < B; ++c) {
        pass.Z[0].col(c) = Zx.col(order[start + c]);
        T.col(c) = Zy.col(order[start + c]);
      }
      loss_sum += pass.run(m, opt, T, rng);
      ++batches;
      adam_step(m, adam, pass.dW, pass.db, opt);
    }
    if (progress) {
      const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      progress(EpochReport{epoch, loss_sum / static_cast<double>(batches), scaled_mse(m, Zx_te, Zy_te), secs});
    }
  }

  TrainResult res;
  res.train_mse = evaluate_mse(m, Xtr, Ytr);
  res.test_mse = evaluate_mse(m, Xte, Yte);
  res.n_train = static_cast<std::size_t>(n_train);
  res.n_test = static_cast<std::size_t>(n_test);
  res.split = split;
  res.mlp = std::move(m);
  return res;
}

}  // namespace dmpc
