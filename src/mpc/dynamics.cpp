#include "dropout_mpc/mpc/dynamics.hpp"

#include <algorithm>
#include <bit>
#include <cstdint>
#include <cmath>

#include "dropout_mpc/util/angles.hpp"
#include "dropout_mpc/util/error.hpp"
#include <nlohmann/json.hpp>

namespace dmpc {

NetworkEval::NetworkEval(const Mlp& mlp)
    : mlp_(mlp),
      map_(KinematicsMap::of(mlp, "network")),
      ws_(mlp),
      in_(mlp.n_in()),
      out_(3),
      J_(3, mlp.n_in()),
      H_(mlp.n_in(), mlp.n_in()),
      c_(3) {}

void NetworkEval::reserve_memo(int n) {
  stride_ = static_cast<int>(mlp_.n_in() + mlp_.n_out() + mlp_.n_out() * mlp_.n_in());
  for (int l = 1; l < mlp_.n_layers(); ++l) stride_ += static_cast<int>(ws_.z[l].size());
  memo_.assign(static_cast<std::size_t>(std::max(0, n)) * stride_, 0.0);
  memo_valid_.assign(static_cast<std::size_t>(std::max(0, n)), false);
  memo_jacobian_.assign(static_cast<std::size_t>(std::max(0, n)), false);
  slot_ = -1;
}

const Eigen::VectorXd& NetworkEval::forward() {
  if (slot_ < 0) {
    mlp_forward(mlp_, mask_, in_, ws_, out_);
    return out_;
  }
  double* m = memo_.data() + static_cast<std::size_t>(slot_) * stride_;
  const Eigen::Index n_in = in_.size(), n_out = out_.size();
  // Bitwise equality of the input: the stored values are exactly what the forward pass gives.
  const bool hit = memo_valid_[slot_] && std::equal(in_.data(), in_.data() + n_in, m, [](double a, double b) {
                     return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
                   });
  double* p = m + n_in;
  if (hit) {
    for (int l = 1; l < mlp_.n_layers(); ++l) {
      ws_.z[l] = Eigen::Map<const Eigen::VectorXd>(p, ws_.z[l].size());
      p += ws_.z[l].size();
    }
    out_ = Eigen::Map<const Eigen::VectorXd>(p, n_out);
    ++memo_hits_;
    return out_;
  }
  mlp_forward(mlp_, mask_, in_, ws_, out_);
  std::copy(in_.data(), in_.data() + n_in, m);
  for (int l = 1; l < mlp_.n_layers(); ++l) {
    Eigen::Map<Eigen::VectorXd>(p, ws_.z[l].size()) = ws_.z[l];
    p += ws_.z[l].size();
  }
  Eigen::Map<Eigen::VectorXd>(p, n_out) = out_;
  memo_valid_[slot_] = true;
  memo_jacobian_[slot_] = false;
  return out_;
}

const Eigen::MatrixXd& NetworkEval::jacobian() {
  if (slot_ < 0) {
    mlp_jacobian_backward(mlp_, mask_, ws_, J_);
    return J_;
  }
  // The slot holds this point's forward pass (forward() just ran), and J_ is column-major.
  double* m = memo_.data() + static_cast<std::size_t>(slot_ + 1) * stride_ - J_.size();
  if (memo_jacobian_[slot_]) {
    J_ = Eigen::Map<const Eigen::MatrixXd>(m, J_.rows(), J_.cols());
    ++memo_jacobian_hits_;
    return J_;
  }
  mlp_jacobian_backward(mlp_, mask_, ws_, J_);
  Eigen::Map<Eigen::MatrixXd>(m, J_.rows(), J_.cols()) = J_;
  memo_jacobian_[slot_] = true;
  return J_;
}

const Eigen::MatrixXd& NetworkEval::contracted_hessian(const Eigen::Vector3d& c) {
  c_ = c;
  mlp_contracted_hessian_backward(mlp_, mask_, c_, ws_, H_);
  return H_;
}

NetworkDynamics::NetworkDynamics(const Mlp& mlp) : net_(mlp) {}

Vec3 NetworkDynamics::f_hessian(const Vec3& x, const Vec2& u, const Vec3& c, Mat5& H) {
  const KinematicsMap& map = net_.map();
  map.input(x, u, net_.in());
  const Eigen::VectorXd& out = net_.forward();
  const HeadingTrig t = map.heading(x[2]);
  static const Eigen::MatrixXd kNoJacobian;
  const Eigen::MatrixXd& J = map.hessian_needs_jacobian() ? net_.jacobian() : kNoJacobian;
  const Eigen::MatrixXd& Hg = net_.contracted_hessian(map.network_costate(c, t));
  g_ = out;
  map.hessian<5>(t, c, g_, J, Hg, H);
  return map.to_world(g_, t);
}

Vec3 NetworkDynamics::f(const Vec3& x, const Vec2& u) {
  net_.map().input(x, u, net_.in());
  return net_.map().to_world(Vec3(net_.forward()), x[2]);
}

Vec3 NetworkDynamics::rates(const Vec3& x, const Vec2& u, const Vec2& vel) {
  net_.map().input(x, u, vel, net_.in());
  return net_.map().to_world(Vec3(net_.forward()), x[2]);
}

Vec3 NetworkDynamics::f(const Vec3& x, const Vec2& u, Mat3& Fx, Mat32& Fu) {
  const KinematicsMap& map = net_.map();
  map.input(x, u, net_.in());
  g_ = net_.forward();
  const HeadingTrig t = map.heading(x[2]);
  map.jacobian(t, g_, net_.jacobian(), Fx, Fu);
  return map.to_world(g_, t);
}

template <>
std::unique_ptr<DynamicsT<3>> network_dynamics<3>(const Mlp& mlp) {
  return std::make_unique<NetworkDynamics>(mlp);
}

template <>
std::unique_ptr<DynamicsT<5>> network_dynamics<5>(const Mlp& mlp) {
  return std::make_unique<VelocityNetworkDynamics>(mlp);
}

double velocity_sample_period(const Mlp& mlp, const std::string& origin) {
  const nlohmann::json& t = mlp.training;
  const bool ok = t.is_object() && t.contains("sample_period") && t["sample_period"].is_number() &&
                  t["sample_period"].get<double>() > 0.0 && std::isfinite(t["sample_period"].get<double>());
  if (!ok)
    throw InputError(origin +
                     ": training.sample_period: a velocity-state model needs the sample period [s] > 0 that "
                     "its v_b, omega_b were measured over (train writes it)");
  return t["sample_period"].get<double>();
}

VelocityNetworkDynamics::VelocityNetworkDynamics(const Mlp& mlp, const std::string& origin)
    : net_(mlp), T_(require(mlp, origin)) {}

double VelocityNetworkDynamics::require(const Mlp& mlp, const std::string& origin) {
  const KinematicsMap m = KinematicsMap::of(mlp, origin);
  if (!m.has_velocity())
    throw InputError(origin + ": inputs: not a velocity-state model (no v_b, omega_b): its MPC state is (x, y, theta)");
  if (m.frame() != OutputFrame::Body)
    throw InputError(origin +
                     ": outputs: a velocity-state model needs body-frame outputs [xdot_body, ydot_body, "
                     "thetadot] (its velocity state is the body forward and heading rate)");
  return velocity_sample_period(mlp, origin);
}

Vec5 VelocityNetworkDynamics::rates(const Vec5& x, const Vec3& g, const HeadingTrig& t) const {
  const Vec3 w = net_.map().to_world(g, t);
  Vec5 f;
  f << w, (g[0] - x[3]) / T_, (g[2] - x[4]) / T_;
  return f;
}

Vec5 VelocityNetworkDynamics::f(const Vec5& x, const Vec2& u) {
  net_.map().input(x.head<3>(), u, x.tail<2>(), net_.in());
  return rates(x, Vec3(net_.forward()), net_.map().heading(x[2]));
}

Vec5 VelocityNetworkDynamics::f(const Vec5& x, const Vec2& u, MatX& Fx, MatXU& Fu) {
  // G = dg/d(pose, u, vel), the body rates' own Jacobian; the pose rows are its world form
  // R G + dR g, the velocity rows (G_i - e_j') / T for v_b <- g_1 and omega_b <- g_3.
  const KinematicsMap& map = net_.map();
  map.input(x.head<3>(), u, x.tail<2>(), net_.in());
  const Vec3 g = net_.forward();
  const HeadingTrig t = map.heading(x[2]);
  Mat3 Gx;
  Mat32 Gu, Gv;
  map.network_jacobian(t, net_.jacobian(), Gx, Gu, &Gv);
  Fx.setZero();
  Fu.setZero();
  for (int r = 0; r < 2; ++r) {
    const int i = r == 0 ? 0 : 2;
    Fx.row(3 + r).head<3>() = Gx.row(i) / T_;
    Fx.row(3 + r).tail<2>() = Gv.row(i) / T_;
    Fx(3 + r, 3 + r) -= 1.0 / T_;
    Fu.row(3 + r) = Gu.row(i) / T_;
  }
  map.to_world_jacobian(t, g, Gx, Gu, &Gv);
  Fx.topLeftCorner<3, 3>() = Gx;
  Fx.topRightCorner<3, 2>() = Gv;
  Fu.topRows<3>() = Gu;
  return rates(x, g, t);
}

Vec5 VelocityNetworkDynamics::f_hessian(const Vec5& x, const Vec2& u, const Vec5& c, MatZ& H) {
  // c' f = c_pose' R g + (c_4 g_1 + c_5 g_3) / T - (c_4 v_b + c_5 omega_b) / T: the map's Hessian
  // of the pose rows with the network-side weight c_net = (c_4, 0, c_5) / T added; the last term
  // is linear.
  const KinematicsMap& map = net_.map();
  map.input(x.head<3>(), u, x.tail<2>(), net_.in());
  const Vec3 g = net_.forward();
  const HeadingTrig t = map.heading(x[2]);
  const Eigen::MatrixXd& J = net_.jacobian();
  const Vec3 cp = c.head<3>();
  const Vec3 c_net(c[3] / T_, 0.0, c[4] / T_);
  const Eigen::MatrixXd& Hg = net_.contracted_hessian(map.network_costate(cp, t) + c_net);
  map.hessian<7>(t, cp, g, J, Hg, H, &c_net);
  return rates(x, g, t);
}

Vec3 UnicycleDynamics::f(const Vec3& x, const Vec2& u) {
  return Vec3(sv_ * u[0] * std::cos(x[2]), sv_ * u[0] * std::sin(x[2]), turn(u[1]));
}

Vec3 UnicycleDynamics::f(const Vec3& x, const Vec2& u, Mat3& Fx, Mat32& Fu) {
  const double c = std::cos(x[2]), s = std::sin(x[2]);
  Fx.setZero();
  Fx(0, 2) = -sv_ * u[0] * s;
  Fx(1, 2) = sv_ * u[0] * c;
  Fu.setZero();
  Fu(0, 0) = sv_ * c;
  Fu(1, 0) = sv_ * s;
  Fu(2, 1) = sw_;
  return Vec3(sv_ * u[0] * c, sv_ * u[0] * s, turn(u[1]));
}

Vec3 UnicycleDynamics::f_hessian(const Vec3& x, const Vec2& u, const Vec3& cv, Mat5& H) {
  // c' f = s_v v (c1 cos + c2 sin) + c3 s_w omega: second derivatives in (theta, v) only.
  const double c = std::cos(x[2]), s = std::sin(x[2]);
  H.setZero();
  H(2, 2) = -sv_ * u[0] * (cv[0] * c + cv[1] * s);
  H(2, 3) = H(3, 2) = sv_ * (-cv[0] * s + cv[1] * c);
  return Vec3(sv_ * u[0] * c, sv_ * u[0] * s, turn(u[1]));
}

LagUnicycleDynamics::LagUnicycleDynamics(double slip_v, double slip_omega, const Vec2& time_constant, double tau_free,
                                         double omega_bias)
    : sv_(slip_v),
      sw_(slip_omega),
      bw_(omega_bias),
      tau_(time_constant),
      lag_{time_constant[0] > 0.0, time_constant[1] > 0.0} {
  for (int i = 0; i < 2; ++i)
    if (!lag_[i]) tau_[i] = tau_free;
}

Vec5 LagUnicycleDynamics::f(const Vec5& x, const Vec2& u) {
  const double vb = lag_[0] ? x[3] : sv_ * u[0], wb = lag_[1] ? x[4] : turn(u[1]);
  Vec5 f;
  f << vb * std::cos(x[2]), vb * std::sin(x[2]), wb, (sv_ * u[0] - x[3]) / tau_[0], (turn(u[1]) - x[4]) / tau_[1];
  return f;
}

Vec5 LagUnicycleDynamics::f(const Vec5& x, const Vec2& u, MatX& Fx, MatXU& Fu) {
  const double c = std::cos(x[2]), s = std::sin(x[2]);
  const double vb = lag_[0] ? x[3] : sv_ * u[0];
  Fx.setZero();
  Fu.setZero();
  Fx(0, 2) = -vb * s;
  Fx(1, 2) = vb * c;
  if (lag_[0]) {
    Fx(0, 3) = c;
    Fx(1, 3) = s;
  } else {
    Fu(0, 0) = sv_ * c;
    Fu(1, 0) = sv_ * s;
  }
  if (lag_[1])
    Fx(2, 4) = 1.0;
  else
    Fu(2, 1) = sw_;
  Fx(3, 3) = -1.0 / tau_[0];
  Fx(4, 4) = -1.0 / tau_[1];
  Fu(3, 0) = sv_ / tau_[0];
  Fu(4, 1) = sw_ / tau_[1];
  return f(x, u);
}

Vec5 LagUnicycleDynamics::f_hessian(const Vec5& x, const Vec2& u, const Vec5& cv, MatZ& H) {
  // c' f = vb (c1 cos + c2 sin) + linear terms, vb = v_b (lagged) or s_v v: second derivatives in
  // (theta, vb's variable) only.
  const double c = std::cos(x[2]), s = std::sin(x[2]);
  const double vb = lag_[0] ? x[3] : sv_ * u[0];
  H.setZero();
  H(2, 2) = -vb * (cv[0] * c + cv[1] * s);
  const int j = lag_[0] ? 3 : 5;  // z = (x, y, theta, v_b, omega_b, v, omega)
  const double d = lag_[0] ? 1.0 : sv_;
  H(2, j) = H(j, 2) = d * (-cv[0] * s + cv[1] * c);
  return f(x, u);
}

template <int NX>
VecN<NX> DynamicsT<NX>::step(Integrator integ, double dt, const VecX& x, const Vec2& u, MatX* A, MatXU* B, int knot) {
  // Stage i evaluates in memo slot knot * stages + i; no slot stays set after the step.
  struct Tagger {
    DynamicsT& d;
    int base;
    void operator()(int stage) const {
      if (base >= 0) d.memo_slot(base + stage);
    }
    ~Tagger() {
      if (base >= 0) d.memo_slot(-1);
    }
  } const at{*this, knot >= 0 ? knot * memo_stages(integ) : -1};
  if (integ == Integrator::Euler) {
    at(0);
    if (!A) return x + dt * f(x, u);
    MatX Fx;
    MatXU Fu;
    const VecX fx = f(x, u, Fx, Fu);
    *A = MatX::Identity() + dt * Fx;
    *B = dt * Fu;
    return x + dt * fx;
  }
  if (!A) {
    at(0);
    const VecX k1 = f(x, u);
    at(1);
    const VecX k2 = f(x + 0.5 * dt * k1, u);
    at(2);
    const VecX k3 = f(x + 0.5 * dt * k2, u);
    at(3);
    const VecX k4 = f(x + dt * k3, u);
    return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  }
  // Stage derivatives: dk_i/dx = Fx_i (I + c dk_{i-1}/dx), dk_i/du = Fx_i c dk_{i-1}/du + Fu_i.
  MatX F1, F2, F3, F4;
  MatXU G1, G2, G3, G4;
  at(0);
  const VecX k1 = f(x, u, F1, G1);
  const MatX K1x = F1;
  const MatXU K1u = G1;
  at(1);
  const VecX k2 = f(x + 0.5 * dt * k1, u, F2, G2);
  const MatX K2x = F2 * (MatX::Identity() + 0.5 * dt * K1x);
  const MatXU K2u = F2 * (0.5 * dt * K1u) + G2;
  at(2);
  const VecX k3 = f(x + 0.5 * dt * k2, u, F3, G3);
  const MatX K3x = F3 * (MatX::Identity() + 0.5 * dt * K2x);
  const MatXU K3u = F3 * (0.5 * dt * K2u) + G3;
  at(3);
  const VecX k4 = f(x + dt * k3, u, F4, G4);
  const MatX K4x = F4 * (MatX::Identity() + dt * K3x);
  const MatXU K4u = F4 * (dt * K3u) + G4;
  *A = MatX::Identity() + (dt / 6.0) * (K1x + 2.0 * K2x + 2.0 * K3x + K4x);
  *B = (dt / 6.0) * (K1u + 2.0 * K2u + 2.0 * K3u + K4u);
  return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

template class DynamicsT<3>;
template class DynamicsT<5>;

}  // namespace dmpc
