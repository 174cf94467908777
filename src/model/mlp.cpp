#include "dropout_mpc/model/mlp.hpp"

#include <algorithm>
#include <cmath>

namespace dmpc {

bool parse_activation(const std::string& s, Activation& out) {
  if (s == "sigmoid") out = Activation::Sigmoid;
  else if (s == "tanh") out = Activation::Tanh;
  else if (s == "relu") out = Activation::Relu;
  else return false;
  return true;
}

std::string activation_name(Activation a) {
  switch (a) {
    case Activation::Sigmoid: return "sigmoid";
    case Activation::Tanh: return "tanh";
    case Activation::Relu: return "relu";
  }
  return "?";
}

bool Mlp::is_site(int l) const {
  return std::find(dropout_sites.begin(), dropout_sites.end(), l) != dropout_sites.end();
}

void init_mask(const Mlp& mlp, DropoutMask& mask) {
  mask.scale.assign(mlp.layers.size(), Eigen::VectorXd());
  for (int l = 0; l < mlp.n_layers(); ++l)
    if (mlp.is_site(l)) mask.scale[l] = Eigen::VectorXd::Ones(mlp.layers[l].W.cols());
}

void draw_mask(const Mlp& mlp, double p, Rng& rng, DropoutMask& mask) {
  if (mask.scale.size() != mlp.layers.size()) init_mask(mlp, mask);
  const double keep_scale = 1.0 / (1.0 - p);
  for (int l = 0; l < mlp.n_layers(); ++l) {
    auto& s = mask.scale[l];
    if (s.size() == 0) continue;
    for (Eigen::Index i = 0; i < s.size(); ++i) s[i] = (rng.uniform() < p) ? 0.0 : keep_scale;
  }
}

MlpWorkspace::MlpWorkspace(const Mlp& mlp) {
  const int L = mlp.n_layers();
  a.resize(L);
  z.resize(L + 1);
  G.resize(L);
  for (int l = 0; l < L; ++l) {
    a[l].resize(mlp.layers[l].W.cols());
    z[l].resize(mlp.layers[l].W.cols());
    G[l].resize(mlp.n_out(), mlp.layers[l].W.cols());
  }
  z[L].resize(mlp.n_out());
  out.resize(mlp.n_out());
}

namespace {

inline void activate(Activation act, Eigen::VectorXd& v) {
  switch (act) {
    case Activation::Sigmoid:
      // 1 / (1 + e^-h), written so that large |h| neither overflows nor loses precision.
      for (Eigen::Index i = 0; i < v.size(); ++i) {
        const double h = v[i];
        if (h >= 0) {
          v[i] = 1.0 / (1.0 + std::exp(-h));
        } else {
          const double e = std::exp(h);
          v[i] = e / (1.0 + e);
        }
      }
      break;
    case Activation::Tanh: v = v.array().tanh().matrix(); break;
    case Activation::Relu: v = v.cwiseMax(0.0); break;
  }
}

}  // namespace

double activation_slope(Activation act, double y) {
  switch (act) {
    case Activation::Sigmoid: return y * (1.0 - y);
    case Activation::Tanh: return 1.0 - y * y;
    case Activation::Relu: return y > 0.0 ? 1.0 : 0.0;
  }
  return 0.0;
}

void mlp_forward(const Mlp& mlp, const DropoutMask* mask, const Eigen::Ref<const Eigen::VectorXd>& raw,
                 MlpWorkspace& ws, Eigen::Ref<Eigen::VectorXd> out) {
  const int L = mlp.n_layers();
  const bool masked = mask != nullptr && !mask->empty();
  ws.z[0] = (raw - mlp.in_mean).cwiseQuotient(mlp.in_std);
  for (int l = 0; l < L; ++l) {
    if (masked && mask->scale[l].size() > 0)
      ws.a[l] = ws.z[l].cwiseProduct(mask->scale[l]);
    else
      ws.a[l] = ws.z[l];
    ws.z[l + 1].noalias() = mlp.layers[l].W * ws.a[l];
    ws.z[l + 1] += mlp.layers[l].b;
    if (l + 1 < L) activate(mlp.activation, ws.z[l + 1]);
  }
  out = mlp.out_mean + mlp.out_std.cwiseProduct(ws.z[L]);
}

void mlp_jacobian(const Mlp& mlp, const DropoutMask* mask, const Eigen::Ref<const Eigen::VectorXd>& raw,
                  MlpWorkspace& ws, Eigen::Ref<Eigen::VectorXd> out, Eigen::Ref<Eigen::MatrixXd> J) {
  mlp_forward(mlp, mask, raw, ws, out);
  const int L = mlp.n_layers();
  const bool masked = mask != nullptr && !mask->empty();
  // G_{L-1} = diag(sigma_out) W_{L-1}; then, going down, multiply by the mask of the layer's input
  // and by the activation slope of the layer below.
  for (int l = L - 1; l >= 0; --l) {
    auto& G = ws.G[l];
    // lazyProduct: a few output rows times a small matrix; the blocked GEMM path (packing)
    // costs more than the arithmetic at these sizes.
    if (l == L - 1)
      G.noalias() = mlp.out_std.asDiagonal() * mlp.layers[l].W;
    else
      G.noalias() = ws.G[l + 1].lazyProduct(mlp.layers[l].W);
    if (masked && mask->scale[l].size() > 0) G.array().rowwise() *= mask->scale[l].transpose().array();
    if (l > 0) {
      for (Eigen::Index j = 0; j < G.cols(); ++j) G.col(j) *= activation_slope(mlp.activation, ws.z[l][j]);
    }
  }
  J = ws.G[0];
  J.array().rowwise() /= mlp.in_std.transpose().array();
}

}  // namespace dmpc
