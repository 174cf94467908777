#include "dropout_mpc/mpc/dynamics.hpp"

#include <algorithm>
#include <bit>
#include <cstdint>
#include <cmath>

#include "dropout_mpc/util/angles.hpp"
#include "dropout_mpc/util/error.hpp"

namespace dmpc {

NetworkDynamics::NetworkDynamics(const Mlp& mlp)
    : mlp_(mlp),
      map_(KinematicsMap::of(mlp, "network")),
      ws_(mlp),
      in_(mlp.n_in()),
      out_(3),
      J_(3, mlp.n_in()),
      H_(mlp.n_in(), mlp.n_in()),
      c_(3) {}

void NetworkDynamics::reserve_memo(int n) {
  stride_ = static_cast<int>(mlp_.n_in() + mlp_.n_out() + mlp_.n_out() * mlp_.n_in());
  for (int l = 1; l < mlp_.n_layers(); ++l) stride_ += static_cast<int>(ws_.z[l].size());
  memo_.assign(static_cast<std::size_t>(std::max(0, n)) * stride_, 0.0);
  memo_valid_.assign(static_cast<std::size_t>(std::max(0, n)), false);
  memo_jacobian_.assign(static_cast<std::size_t>(std::max(0, n)), false);
  slot_ = -1;
}

void NetworkDynamics::forward() {
  if (slot_ < 0) {
    mlp_forward(mlp_, mask_, in_, ws_, out_);
    return;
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
    return;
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
}

void NetworkDynamics::jacobian() {
  if (slot_ < 0) {
    mlp_jacobian_backward(mlp_, mask_, ws_, J_);
    return;
  }
  // The slot holds this point's forward pass (forward() just ran), and J_ is column-major.
  double* m = memo_.data() + static_cast<std::size_t>(slot_ + 1) * stride_ - J_.size();
  if (memo_jacobian_[slot_]) {
    J_ = Eigen::Map<const Eigen::MatrixXd>(m, J_.rows(), J_.cols());
    ++memo_jacobian_hits_;
    return;
  }
  mlp_jacobian_backward(mlp_, mask_, ws_, J_);
  Eigen::Map<Eigen::MatrixXd>(m, J_.rows(), J_.cols()) = J_;
  memo_jacobian_[slot_] = true;
}

Vec3 NetworkDynamics::f_hessian(const Vec3& x, const Vec2& u, const Vec3& c, Mat5& H) {
  map_.input(x, u, in_);
  forward();
  const HeadingTrig t = map_.heading(x[2]);
  if (map_.hessian_needs_jacobian()) jacobian();
  c_ = map_.network_costate(c, t);
  mlp_contracted_hessian_backward(mlp_, mask_, c_, ws_, H_);
  g_ = out_;
  map_.hessian(t, c, g_, J_, H_, H);
  return map_.to_world(g_, t);
}

Vec3 NetworkDynamics::f(const Vec3& x, const Vec2& u) {
  map_.input(x, u, in_);
  forward();
  return map_.to_world(out_, x[2]);
}

Vec3 NetworkDynamics::rates(const Vec3& x, const Vec2& u, const Vec2& vel) {
  map_.input(x, u, vel, in_);
  forward();
  return map_.to_world(out_, x[2]);
}

Vec3 NetworkDynamics::f(const Vec3& x, const Vec2& u, Mat3& Fx, Mat32& Fu) {
  map_.input(x, u, in_);
  forward();
  const HeadingTrig t = map_.heading(x[2]);
  jacobian();
  g_ = out_;
  map_.jacobian(t, g_, J_, Fx, Fu);
  return map_.to_world(g_, t);
}

Vec3 UnicycleDynamics::f(const Vec3& x, const Vec2& u) {
  return Vec3(sv_ * u[0] * std::cos(x[2]), sv_ * u[0] * std::sin(x[2]), sw_ * u[1]);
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
  return Vec3(sv_ * u[0] * c, sv_ * u[0] * s, sw_ * u[1]);
}

Vec3 UnicycleDynamics::f_hessian(const Vec3& x, const Vec2& u, const Vec3& cv, Mat5& H) {
  // c' f = s_v v (c1 cos + c2 sin) + c3 s_w omega: second derivatives in (theta, v) only.
  const double c = std::cos(x[2]), s = std::sin(x[2]);
  H.setZero();
  H(2, 2) = -sv_ * u[0] * (cv[0] * c + cv[1] * s);
  H(2, 3) = H(3, 2) = sv_ * (-cv[0] * s + cv[1] * c);
  return Vec3(sv_ * u[0] * c, sv_ * u[0] * s, sw_ * u[1]);
}

Vec3 Dynamics::step(Integrator integ, double dt, const Vec3& x, const Vec2& u, Mat3* A, Mat32* B, int knot) {
  // Stage i evaluates in memo slot knot * stages + i; no slot stays set after the step.
  struct Tagger {
    Dynamics& d;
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
    Mat3 Fx;
    Mat32 Fu;
    const Vec3 fx = f(x, u, Fx, Fu);
    *A = Mat3::Identity() + dt * Fx;
    *B = dt * Fu;
    return x + dt * fx;
  }
  if (!A) {
    at(0);
    const Vec3 k1 = f(x, u);
    at(1);
    const Vec3 k2 = f(x + 0.5 * dt * k1, u);
    at(2);
    const Vec3 k3 = f(x + 0.5 * dt * k2, u);
    at(3);
    const Vec3 k4 = f(x + dt * k3, u);
    return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  }
  // Stage derivatives: dk_i/dx = Fx_i (I + c dk_{i-1}/dx), dk_i/du = Fx_i c dk_{i-1}/du + Fu_i.
  Mat3 F1, F2, F3, F4;
  Mat32 G1, G2, G3, G4;
  at(0);
  const Vec3 k1 = f(x, u, F1, G1);
  const Mat3 K1x = F1;
  const Mat32 K1u = G1;
  at(1);
  const Vec3 k2 = f(x + 0.5 * dt * k1, u, F2, G2);
  const Mat3 K2x = F2 * (Mat3::Identity() + 0.5 * dt * K1x);
  const Mat32 K2u = F2 * (0.5 * dt * K1u) + G2;
  at(2);
  const Vec3 k3 = f(x + 0.5 * dt * k2, u, F3, G3);
  const Mat3 K3x = F3 * (Mat3::Identity() + 0.5 * dt * K2x);
  const Mat32 K3u = F3 * (0.5 * dt * K2u) + G3;
  at(3);
  const Vec3 k4 = f(x + dt * k3, u, F4, G4);
  const Mat3 K4x = F4 * (Mat3::Identity() + dt * K3x);
  const Mat32 K4u = F4 * (dt * K3u) + G4;
  *A = Mat3::Identity() + (dt / 6.0) * (K1x + 2.0 * K2x + 2.0 * K3x + K4x);
  *B = (dt / 6.0) * (K1u + 2.0 * K2u + 2.0 * K3u + K4u);
  return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

}  // namespace dmpc
