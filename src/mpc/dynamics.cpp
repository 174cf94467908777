#include "dropout_mpc/mpc/dynamics.hpp"

#include "dropout_mpc/util/angles.hpp"
#include "dropout_mpc/util/error.hpp"

namespace dmpc {

void check_kinematics_model(const Mlp& mlp, const std::string& origin) {
  const std::vector<std::string> in = {"x", "y", "theta", "v", "omega"};
  const std::vector<std::string> out = {"xdot", "ydot", "thetadot"};
  auto join = [](const std::vector<std::string>& v) {
    std::string s;
    for (const auto& n : v) s += (s.empty() ? "" : ",") + n;
    return s;
  };
  if (mlp.input_names != in)
    throw InputError(origin + ": inputs: the controller needs [" + join(in) + "], got [" + join(mlp.input_names) + "]");
  if (mlp.output_names != out)
    throw InputError(origin + ": outputs: the controller needs [" + join(out) + "], got [" + join(mlp.output_names) + "]");
}

NetworkDynamics::NetworkDynamics(const Mlp& mlp) : mlp_(mlp), ws_(mlp), in_(5), out_(3), J_(3, 5), H_(5, 5), c_(3) {}

Vec3 NetworkDynamics::f_hessian(const Vec3& x, const Vec2& u, const Vec3& c, Mat5& H) {
  // The heading is wrapped as in f(); the wrap has derivative 1 and second derivative 0.
  in_ << x[0], x[1], wrap_angle(x[2]), u[0], u[1];
  c_ = c;
  mlp_contracted_hessian(mlp_, mask_, in_, c_, ws_, out_, H_);
  H = H_;
  return out_;
}

Vec3 NetworkDynamics::f(const Vec3& x, const Vec2& u) {
  in_ << x[0], x[1], wrap_angle(x[2]), u[0], u[1];
  mlp_forward(mlp_, mask_, in_, ws_, out_);
  return out_;
}

Vec3 NetworkDynamics::f(const Vec3& x, const Vec2& u, Mat3& Fx, Mat32& Fu) {
  in_ << x[0], x[1], wrap_angle(x[2]), u[0], u[1];
  mlp_jacobian(mlp_, mask_, in_, ws_, out_, J_);
  Fx = J_.leftCols<3>();
  Fu = J_.rightCols<2>();
  return out_;
}

Vec3 NetworkDynamics::step(Integrator integ, double dt, const Vec3& x, const Vec2& u, Mat3* A, Mat32* B) {
  if (integ == Integrator::Euler) {
    if (!A) return x + dt * f(x, u);
    Mat3 Fx;
    Mat32 Fu;
    const Vec3 fx = f(x, u, Fx, Fu);
    *A = Mat3::Identity() + dt * Fx;
    *B = dt * Fu;
    return x + dt * fx;
  }
  if (!A) {
    const Vec3 k1 = f(x, u);
    const Vec3 k2 = f(x + 0.5 * dt * k1, u);
    const Vec3 k3 = f(x + 0.5 * dt * k2, u);
    const Vec3 k4 = f(x + dt * k3, u);
    return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  }
  // Stage derivatives: dk_i/dx = Fx_i (I + c dk_{i-1}/dx), dk_i/du = Fx_i c dk_{i-1}/du + Fu_i.
  Mat3 F1, F2, F3, F4;
  Mat32 G1, G2, G3, G4;
  const Vec3 k1 = f(x, u, F1, G1);
  const Mat3 K1x = F1;
  const Mat32 K1u = G1;
  const Vec3 k2 = f(x + 0.5 * dt * k1, u, F2, G2);
  const Mat3 K2x = F2 * (Mat3::Identity() + 0.5 * dt * K1x);
  const Mat32 K2u = F2 * (0.5 * dt * K1u) + G2;
  const Vec3 k3 = f(x + 0.5 * dt * k2, u, F3, G3);
  const Mat3 K3x = F3 * (Mat3::Identity() + 0.5 * dt * K2x);
  const Mat32 K3u = F3 * (0.5 * dt * K2u) + G3;
  const Vec3 k4 = f(x + dt * k3, u, F4, G4);
  const Mat3 K4x = F4 * (Mat3::Identity() + dt * K3x);
  const Mat32 K4u = F4 * (dt * K3u) + G4;
  *A = Mat3::Identity() + (dt / 6.0) * (K1x + 2.0 * K2x + 2.0 * K3x + K4x);
  *B = (dt / 6.0) * (K1u + 2.0 * K2u + 2.0 * K3u + K4u);
  return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

}  // namespace dmpc
