#include "dropout_mpc/model/mlp.hpp"

#include <algorithm>
#include <cmath>

namespace dmpc {

const EnumNames<Activation>& activation_names() {
  static const EnumNames<Activation> n = {{"sigmoid", Activation::Sigmoid},
                                          {"tanh", Activation::Tanh},
                                          {"relu", Activation::Relu},
                                          {"softplus", Activation::Softplus}};
  return n;
}

bool parse_activation(const std::string& s, Activation& out) {
  for (const auto& [name, a] : activation_names())
    if (name == s) {
      out = a;
      return true;
    }
  return false;
}

std::string activation_name(Activation a) { return enum_name(activation_names(), a); }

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
  gz.resize(L + 1);
  zdot.resize(L + 1);
  gzdot.resize(L + 1);
  for (int l = 0; l <= L; ++l) {
    gz[l].resize(z[l].size());
    zdot[l].resize(z[l].size());
    gzdot[l].resize(z[l].size());
  }
  V.resize(mlp.layers[0].W.rows(), mlp.layers[0].W.cols());
  DV.resize(V.rows(), V.cols());
  d.resize(V.rows());
  hdot.resize(L);
  gh.resize(L);
  ghdot.resize(L);
  for (int l = 0; l < L; ++l) {
    hdot[l].resize(mlp.layers[l].W.rows());
    gh[l].resize(mlp.layers[l].W.rows());
    ghdot[l].resize(mlp.layers[l].W.rows());
  }
}

namespace {

inline void activate(Activation act, Eigen::VectorXd& v) {
  switch (act) {
    case Activation::Sigmoid:
      // 1 / (1 + e^-h), written so that large |h| neither overflows nor loses precision. Scalar
      // libm exp: without AVX, Eigen's vectorized exp (logistic()) is slower than this (measured:
      // 170 against 117 ns for 30 units).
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
    case Activation::Tanh:
      v = v.array().tanh().matrix();
      break;
    case Activation::Relu:
      v = v.cwiseMax(0.0);
      break;
    case Activation::Softplus:
      // log(1 + e^h) = max(h, 0) + log1p(e^-|h|): no overflow, full precision at both ends.
      for (Eigen::Index i = 0; i < v.size(); ++i) v[i] = std::max(v[i], 0.0) + std::log1p(std::exp(-std::abs(v[i])));
      break;
  }
}

// s = act'(h) from y = act(h), elementwise: activation_slope's arithmetic written once more as array
// expressions, which vectorize. Calling activation_slope per element (unaryExpr) made a box_ddp
// solve 7 % slower (BM_BoxDdpSolve/20/0, 0.38 against 0.355 ms, three interleaved runs).
inline void activation_slopes(Activation act, const Eigen::VectorXd& y, Eigen::VectorXd& s) {
  switch (act) {
    case Activation::Sigmoid:
      s = (y.array() * (1.0 - y.array())).matrix();
      break;
    case Activation::Tanh:
      s = (1.0 - y.array().square()).matrix();
      break;
    case Activation::Relu:
      s = (y.array() > 0.0).cast<double>().matrix();
      break;
    case Activation::Softplus:
      s = (-(-y.array()).expm1()).matrix();
      break;
  }
}

// c = act''(h) from y = act(h), elementwise (activation_curvature's arithmetic, likewise).
inline void activation_curvatures(Activation act, const Eigen::VectorXd& y, Eigen::VectorXd& c) {
  switch (act) {
    case Activation::Sigmoid:
      c = (y.array() * (1.0 - y.array()) * (1.0 - 2.0 * y.array())).matrix();
      break;
    case Activation::Tanh:
      c = (-2.0 * y.array() * (1.0 - y.array().square())).matrix();
      break;
    case Activation::Relu:
      c.setZero(y.size());
      break;
    case Activation::Softplus: {
      const Eigen::ArrayXd s = -(-y.array()).expm1();
      c = (s * (1.0 - s)).matrix();
      break;
    }
  }
}

// One hidden layer: the last layer's transpose W_1' (each output's weights contiguous), kept per
// workspace for the network it was made from.
const Eigen::MatrixXd& one_hidden_W1t(const Mlp& mlp, MlpWorkspace& ws) {
  if (ws.W1t_of != &mlp) {
    ws.W1t = mlp.layers[1].W.transpose();
    ws.W1t_of = &mlp;
  }
  return ws.W1t;
}

// One hidden layer: V = W_0 diag(m_0 / sigma_in), the first layer seen from the raw input. Without
// dropout at the input it is the network's constant, computed once per workspace.
void one_hidden_V(const Mlp& mlp, const DropoutMask* mask, MlpWorkspace& ws) {
  const bool site0 = mask != nullptr && !mask->empty() && mask->scale[0].size() > 0;
  if (!site0 && ws.V_of == &mlp) return;
  ws.V = mlp.layers[0].W;
  for (int i = 0; i < mlp.n_in(); ++i) ws.V.col(i) *= (site0 ? mask->scale[0][i] : 1.0) / mlp.in_std[i];
  ws.V_of = site0 ? nullptr : &mlp;
}

}  // namespace

double activation_slope(Activation act, double y) {
  switch (act) {
    case Activation::Sigmoid:
      return y * (1.0 - y);
    case Activation::Tanh:
      return 1.0 - y * y;
    case Activation::Relu:
      return y > 0.0 ? 1.0 : 0.0;
    case Activation::Softplus:
      return -std::expm1(-y);
  }
  return 0.0;
}

double activation_curvature(Activation act, double y) {
  switch (act) {
    case Activation::Sigmoid:
      return y * (1.0 - y) * (1.0 - 2.0 * y);
    case Activation::Tanh:
      return -2.0 * y * (1.0 - y * y);
    case Activation::Relu:
      return 0.0;
    case Activation::Softplus: {
      const double s = -std::expm1(-y);
      return s * (1.0 - s);
    }
  }
  return 0.0;
}

namespace {
/// out += W raw + b, the network's linear prior (none: nothing).
void add_prior(const Mlp& mlp, const Eigen::Ref<const Eigen::VectorXd>& raw, Eigen::Ref<Eigen::VectorXd> out) {
  if (mlp.prior.empty()) return;
  out.noalias() += mlp.prior.W * raw;
  out += mlp.prior.b;
}
}  // namespace

void mlp_forward(const Mlp& mlp, const DropoutMask* mask, const Eigen::Ref<const Eigen::VectorXd>& raw,
                 MlpWorkspace& ws, Eigen::Ref<Eigen::VectorXd> out) {
  const int L = mlp.n_layers();
  const bool masked = mask != nullptr && !mask->empty();
  ws.z[0] = (raw - mlp.in_mean).cwiseQuotient(mlp.in_std);
  if (L == 2) {
    // One hidden layer, the shipped shape: h = W_0 a_0 + b_0 as one column update per input (a
    // handful), z_1 = act(h), and each output a contiguous dot product with the last layer's row.
    const bool m0 = masked && mask->scale[0].size() > 0, m1 = masked && mask->scale[1].size() > 0;
    ws.a[0] = m0 ? ws.z[0].cwiseProduct(mask->scale[0]) : ws.z[0];
    const Eigen::MatrixXd& W0 = mlp.layers[0].W;
    ws.z[1] = mlp.layers[0].b;
    for (Eigen::Index c = 0; c < W0.cols(); ++c) ws.z[1] += W0.col(c) * ws.a[0][c];
    activate(mlp.activation, ws.z[1]);
    ws.a[1] = m1 ? ws.z[1].cwiseProduct(mask->scale[1]) : ws.z[1];
    const Eigen::MatrixXd& W1t = one_hidden_W1t(mlp, ws);
    for (Eigen::Index i = 0; i < W1t.cols(); ++i) ws.z[2][i] = W1t.col(i).dot(ws.a[1]) + mlp.layers[1].b[i];
    out = mlp.out_mean + mlp.out_std.cwiseProduct(ws.z[2]);
    add_prior(mlp, raw, out);
    return;
  }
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
  add_prior(mlp, raw, out);
}

void mlp_jacobian(const Mlp& mlp, const DropoutMask* mask, const Eigen::Ref<const Eigen::VectorXd>& raw,
                  MlpWorkspace& ws, Eigen::Ref<Eigen::VectorXd> out, Eigen::Ref<Eigen::MatrixXd> J) {
  mlp_forward(mlp, mask, raw, ws, out);
  mlp_jacobian_backward(mlp, mask, ws, J);
}

void mlp_jacobian_backward(const Mlp& mlp, const DropoutMask* mask, MlpWorkspace& ws, Eigen::Ref<Eigen::MatrixXd> J) {
  const int L = mlp.n_layers();
  const bool masked = mask != nullptr && !mask->empty();
  if (L == 2) {
    // J = diag(sigma_out) W_1 diag(t) V with t = m_1 .* act'(z_1) and V = W_0 diag(m_0 / sigma_in):
    // DV = diag(t) V, then each entry one dot product over the hidden units.
    one_hidden_V(mlp, mask, ws);
    activation_slopes(mlp.activation, ws.z[1], ws.d);
    if (masked && mask->scale[1].size() > 0) ws.d.array() *= mask->scale[1].array();
    ws.DV.noalias() = ws.d.asDiagonal() * ws.V;
    const Eigen::MatrixXd& W1t = one_hidden_W1t(mlp, ws);
    for (Eigen::Index c = 0; c < J.cols(); ++c)
      for (Eigen::Index i = 0; i < J.rows(); ++i) J(i, c) = mlp.out_std[i] * W1t.col(i).dot(ws.DV.col(c));
    if (!mlp.prior.empty()) J += mlp.prior.W;
    return;
  }
  // G_{L-1} = diag(sigma_out) W_{L-1}; then, going down, multiply by the mask of the layer's input
  // and by the activation slope of the layer below.
  for (int l = L - 1; l >= 0; --l) {
    auto& G = ws.G[l];
    const bool site = masked && mask->scale[l].size() > 0;
    if (l == L - 1) {
      // One pass per column: G_ij = ((sigma_i W_ij) m_j) act'(z_j) (factors 1 where absent: exact).
      const Eigen::MatrixXd& W = mlp.layers[l].W;
      for (Eigen::Index j = 0; j < G.cols(); ++j) {
        const double m = site ? mask->scale[l][j] : 1.0;
        const double slope = l > 0 ? activation_slope(mlp.activation, ws.z[l][j]) : 1.0;
        for (Eigen::Index i = 0; i < G.rows(); ++i) G(i, j) = mlp.out_std[i] * W(i, j) * m * slope;
      }
      continue;
    }
    // lazyProduct: a few output rows times a small matrix; the blocked GEMM path (packing)
    // costs more than the arithmetic at these sizes.
    G.noalias() = ws.G[l + 1].lazyProduct(mlp.layers[l].W);
    if (site) G.array().rowwise() *= mask->scale[l].transpose().array();
    if (l > 0) {
      for (Eigen::Index j = 0; j < G.cols(); ++j) G.col(j) *= activation_slope(mlp.activation, ws.z[l][j]);
    }
  }
  J = ws.G[0];
  J.array().rowwise() /= mlp.in_std.transpose().array();
  if (!mlp.prior.empty()) J += mlp.prior.W;
}

void mlp_contracted_hessian(const Mlp& mlp, const DropoutMask* mask, const Eigen::Ref<const Eigen::VectorXd>& raw,
                            const Eigen::Ref<const Eigen::VectorXd>& c, MlpWorkspace& ws,
                            Eigen::Ref<Eigen::VectorXd> out, Eigen::Ref<Eigen::MatrixXd> H) {
  mlp_forward(mlp, mask, raw, ws, out);
  mlp_contracted_hessian_backward(mlp, mask, c, ws, H);
}

void mlp_contracted_hessian_backward(const Mlp& mlp, const DropoutMask* mask,
                                     const Eigen::Ref<const Eigen::VectorXd>& c, MlpWorkspace& ws,
                                     Eigen::Ref<Eigen::MatrixXd> H) {
  const int L = mlp.n_layers();
  const bool masked = mask != nullptr && !mask->empty();
  auto masked_site = [&](int l) { return masked && mask->scale[l].size() > 0; };
  if (L == 2) {
    // One hidden layer: c' out = const + sum_h gz_1h act(h_h) with gz_1 = m_1 .* W_1' (c .* sigma_out)
    // and h = V raw + const, V = W_0 diag(m_0 / sigma_in); so H = V' diag(gz_1 .* act''(h)) V.
    ws.gz[2] = c.cwiseProduct(mlp.out_std);
    ws.gz[1].noalias() = one_hidden_W1t(mlp, ws).lazyProduct(ws.gz[2]);
    if (masked_site(1)) ws.gz[1].array() *= mask->scale[1].array();
    one_hidden_V(mlp, mask, ws);
    activation_curvatures(mlp.activation, ws.z[1], ws.d);
    ws.d.array() *= ws.gz[1].array();
    ws.DV.noalias() = ws.d.asDiagonal() * ws.V;  // row h of V times d_h
    H.noalias() = ws.V.transpose().lazyProduct(ws.DV);
    return;
  }
  // Reverse sweep of c' out: gz_l = d(c' out)/dz_l, gh_l = gz_{l+1} .* act'(h_l) (the last layer is
  // linear); down to gz_1, as nothing below reads gz_0.
  ws.gz[L] = c.cwiseProduct(mlp.out_std);
  for (int l = L - 1; l >= 1; --l) {
    ws.gh[l] = ws.gz[l + 1];
    if (l + 1 < L)
      for (Eigen::Index j = 0; j < ws.gh[l].size(); ++j)
        ws.gh[l][j] *= activation_slope(mlp.activation, ws.z[l + 1][j]);
    ws.gz[l].noalias() = mlp.layers[l].W.transpose() * ws.gh[l];
    if (masked_site(l)) ws.gz[l].array() *= mask->scale[l].array();
  }
  const int n = mlp.n_in();
  for (int d = 0; d < n; ++d) {
    // Forward tangent along the raw input direction e_d.
    ws.zdot[0].setZero();
    ws.zdot[0][d] = 1.0 / mlp.in_std[d];
    for (int l = 0; l < L; ++l) {
      if (masked_site(l)) ws.zdot[l].array() *= mask->scale[l].array();
      ws.hdot[l].noalias() = mlp.layers[l].W * ws.zdot[l];
      ws.zdot[l + 1] = ws.hdot[l];
      if (l + 1 < L)
        for (Eigen::Index j = 0; j < ws.hdot[l].size(); ++j)
          ws.zdot[l + 1][j] *= activation_slope(mlp.activation, ws.z[l + 1][j]);
    }
    // Tangent of the reverse sweep: ghdot_l = gzdot_{l+1} .* act' + gz_{l+1} .* act'' .* hdot_l.
    ws.gzdot[L].setZero();
    for (int l = L - 1; l >= 0; --l) {
      if (l + 1 < L) {
        for (Eigen::Index j = 0; j < ws.ghdot[l].size(); ++j) {
          const double y = ws.z[l + 1][j];
          ws.ghdot[l][j] = ws.gzdot[l + 1][j] * activation_slope(mlp.activation, y) +
                           ws.gz[l + 1][j] * activation_curvature(mlp.activation, y) * ws.hdot[l][j];
        }
      } else {
        ws.ghdot[l].setZero();  // gh of the linear last layer does not depend on the input
      }
      ws.gzdot[l].noalias() = mlp.layers[l].W.transpose() * ws.ghdot[l];
      if (masked_site(l)) ws.gzdot[l].array() *= mask->scale[l].array();
    }
    H.col(d) = ws.gzdot[0].cwiseQuotient(mlp.in_std);
  }
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) H(i, j) = H(j, i) = 0.5 * (H(i, j) + H(j, i));
}

}  // namespace dmpc
