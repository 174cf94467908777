#pragma once
/// @file dynamics.hpp
/// The learned vector field xdot = f(x, u) of one ensemble member (a network and its dropout
/// mask) and its one-step discretisations with their Jacobians.
///
/// Euler: x+ = x + dt f(x, u),  A = I + dt Fx,  B = dt Fu.
/// RK4:   k1 = f(x,u), k2 = f(x + dt/2 k1, u), k3 = f(x + dt/2 k2, u), k4 = f(x + dt k3, u),
///        x+ = x + dt/6 (k1 + 2 k2 + 2 k3 + k4), A and B by the chain rule through the stages.
/// The heading fed to the network is wrapped to (-pi, pi] (the training data's range; the true
/// field is 2pi-periodic in theta and the wrap has derivative 1).
#include <Eigen/Core>

#include "dropout_mpc/model/mlp.hpp"

namespace dmpc {

using Vec3 = Eigen::Vector3d;
using Vec2 = Eigen::Vector2d;
using Mat3 = Eigen::Matrix3d;
using Mat32 = Eigen::Matrix<double, 3, 2>;
using Mat5 = Eigen::Matrix<double, 5, 5>;

enum class Integrator { Euler, RK4 };

/// The network input is built from the state by name, here and nowhere else (DESIGN.md §5): a
/// kinematics model's inputs are any subset of z = (x, y, theta, v, omega) in any order, with v
/// and omega among them (else nothing could be controlled), and its outputs (xdot, ydot,
/// thetadot). Returns, per network input k, its index in z; throws InputError naming `origin`.
std::vector<int> kinematics_input_map(const Mlp& mlp, const std::string& origin);

/// Checks that a network is a kinematics model (kinematics_input_map); throws InputError
/// naming `origin` otherwise.
void check_kinematics_model(const Mlp& mlp, const std::string& origin);
bool is_kinematics_model(const Mlp& mlp);

/// The network input at state x under command u: in[k] = z[map[k]], the heading wrapped to
/// (-pi, pi] (the range of the training data; the wrap has derivative 1 almost everywhere).
void kinematics_input(const std::vector<int>& map, const Vec3& x, const Vec2& u, Eigen::VectorXd& in);

/// One member's dynamics: a shared read-only network, an optional mask, an owned workspace.
class NetworkDynamics {
 public:
  explicit NetworkDynamics(const Mlp& mlp);
  void set_mask(const DropoutMask* mask) { mask_ = mask; }
  const DropoutMask* mask() const { return mask_; }
  const Mlp& mlp() const { return mlp_; }

  /// f(x, u).
  Vec3 f(const Vec3& x, const Vec2& u);
  /// f(x, u), Fx = df/dx, Fu = df/du.
  Vec3 f(const Vec3& x, const Vec2& u, Mat3& Fx, Mat32& Fu);
  /// f(x, u) and H = d^2 (c' f) / d(x, u)^2 (5x5, state first), for second-order DDP.
  Vec3 f_hessian(const Vec3& x, const Vec2& u, const Vec3& c, Mat5& H);
  /// One step of the integrator: x+ and, when A, B are non-null, A = dx+/dx, B = dx+/du.
  Vec3 step(Integrator integ, double dt, const Vec3& x, const Vec2& u, Mat3* A, Mat32* B);

 private:
  const Mlp& mlp_;
  std::vector<int> map_;  ///< kinematics_input_map
  const DropoutMask* mask_ = nullptr;
  MlpWorkspace ws_;
  Eigen::VectorXd in_, out_;
  Eigen::MatrixXd J_, H_;  ///< the network's, over its own inputs
  Eigen::VectorXd c_;
};

}  // namespace dmpc
