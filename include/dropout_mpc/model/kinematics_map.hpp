#pragma once
/// @file kinematics_map.hpp
/// The one map between the robot's state and command z = (x, y, theta, v, omega) and a kinematics
/// network (docs/formats.md, "The network's inputs"). Everything that builds a network input or reads a
/// network output goes through it: the controller's dynamics, train (and its rotation
/// augmentation), predict, evaluate, calibrate, and the PyTorch scripts (python/dropout_mpc/
/// kinematics_map.py mirrors it, tested against it).
///
/// The weights file's names decide the map:
/// - inputs: any subset, in any order, of the features
///     x, y, v, omega       the raw component,
///     theta                the heading wrapped to (-pi, pi] (files written before the periodic
///                          features; the network is discontinuous at the wrap),
///     sin_theta, cos_theta sin(theta), cos(theta): continuous and 2pi-periodic;
///     v_b, omega_b         the body velocity state: the forward and heading rates measured over
///                          the step before (a dataset's prev_xdot_body, prev_thetadot); a
///                          velocity-state model (has_velocity()), whose MPC state is
///                          (x, y, theta, v_b, omega_b) (mpc/dynamics.hpp, VelocityNetworkDynamics);
///   with v and omega among them (else nothing could be controlled).
/// - outputs: world frame  (xdot, ydot, thetadot): f = g(phi(z));
///            body frame   (xdot_body, ydot_body, thetadot): f = R(theta) g(phi(z)), where
///            R(theta) rotates the first two components by theta (along-track, cross-track
///            rates into the world frame). With inputs (v, omega) only, the model is rotation-
///            and translation-equivariant by construction, as the kinematics are.
///
/// Derivatives are exact, with D = dphi/dz (n_in x 5) and J = dg/dphi:
///   df/dz = R J D + [dR/dtheta g] e_theta'
///   d^2(c'f)/dz^2 = D' H_g(ct) D + sum_k (ct' J)_k d^2 phi_k/dz^2 + e_theta a' + a e_theta'
///                   + (ct_thth' g) e_theta e_theta',
/// where ct = R(theta)' c, a = J D ' ct_th, ct_th, ct_thth its theta-derivatives, and
/// H_g(ct) = d^2(ct' g)/dphi^2 the network's contracted Hessian.
#include <Eigen/Core>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "dropout_mpc/model/mlp.hpp"

namespace dmpc {

/// cos and sin of a heading, computed once for the map's calls at one point (identity: theta 0).
struct HeadingTrig {
  double c = 1.0, s = 0.0;
  HeadingTrig() = default;
  explicit HeadingTrig(double theta) : c(std::cos(theta)), s(std::sin(theta)) {}
};

/// One network input feature of z = (x, y, theta, v, omega).
enum class Feature { X, Y, Theta, V, Omega, SinTheta, CosTheta, VB, OmegaB };
/// The frame of a kinematics network's first two outputs.
enum class OutputFrame { World, Body };

class KinematicsMap {
 public:
  /// The map a network's names state; throws InputError naming `origin` for names that are not
  /// a kinematics model's.
  static KinematicsMap of(const Mlp& mlp, const std::string& origin);
  /// The map of a list of input names and an output frame (train builds a network with it).
  static KinematicsMap of(const std::vector<std::string>& inputs, OutputFrame frame, const std::string& origin);
  /// The map, or nothing when the network is not a kinematics model.
  static std::optional<KinematicsMap> try_of(const Mlp& mlp);
  /// Whether the network is a velocity-state model (its MPC state is (x, y, theta, v_b, omega_b));
  /// throws as of() for names that are not a kinematics model's. The one place that asks.
  static bool velocity_state(const Mlp& mlp, const std::string& origin) { return of(mlp, origin).has_velocity(); }

  int n_in() const { return static_cast<int>(features_.size()); }
  const std::vector<Feature>& features() const { return features_; }
  OutputFrame frame() const { return frame_; }
  const std::vector<std::string>& input_names() const { return input_names_; }
  const std::vector<std::string>& output_names() const;
  /// The components of z that the features read, in z's order ("x", "y", "theta", "v", "omega"),
  /// then the velocity state's dataset columns ("prev_xdot_body", "prev_thetadot"): the columns
  /// `predict` needs in its input CSV. theta is among them for a body-frame model.
  std::vector<std::string> raw_columns() const;
  /// Whether the network reads the body velocity state (v_b, omega_b).
  bool has_velocity() const { return velocity_; }
  /// True when every feature is a raw component and the outputs are world-frame: the map of every
  /// file written before the periodic features, whose derivatives are scattered as they were.
  bool is_plain() const { return plain_; }

  /// in = phi(x, u) (n_in); a velocity-state map needs the overload below (std::logic_error here).
  void input(const Eigen::Vector3d& x, const Eigen::Vector2d& u,
             Eigen::Ref<Eigen::VectorXd, 0, Eigen::InnerStride<>> in) const;
  /// in = phi(x, u, vel), vel = (v_b, omega_b) the body velocity state (ignored by a map without it).
  void input(const Eigen::Vector3d& x, const Eigen::Vector2d& u, const Eigen::Vector2d& vel,
             Eigen::Ref<Eigen::VectorXd, 0, Eigen::InnerStride<>> in) const;
  /// World-frame rates from the network's output g at heading theta: R(theta) g (World: g).
  Eigen::Vector3d to_world(const Eigen::Vector3d& g, double theta) const;
  /// The network's target for world-frame rates r: R(theta)' r (World: r).
  Eigen::Vector3d to_network(const Eigen::Vector3d& r, double theta) const;

  /// The heading's cos and sin as this map's calls at one point read them: computed once per point
  /// by the derivative passes; a plain map reads none of it (then the identity, uncomputed).
  HeadingTrig heading(double theta) const { return plain_ ? HeadingTrig() : HeadingTrig(theta); }
  /// to_world at t = heading(theta).
  Eigen::Vector3d to_world(const Eigen::Vector3d& g, const HeadingTrig& t) const;
  /// Fx = df/dx (3x3), Fu = df/du (3x2) from the network's output g and its Jacobian J = dg/dphi
  /// (3 x n_in) at phi(x, u); t = heading(x[2]). With Fv (a velocity-state map), also
  /// Fv = df/d(v_b, omega_b) (3x2).
  void jacobian(const HeadingTrig& t, const Eigen::Vector3d& g, const Eigen::MatrixXd& J, Eigen::Matrix3d& Fx,
                Eigen::Matrix<double, 3, 2>& Fu, Eigen::Matrix<double, 3, 2>* Fv = nullptr) const;
  /// jacobian()'s first half: the network output's own derivatives G = dg/d(x, u[, vel]) = J D,
  /// before the rotation into the world frame (for a body-frame map: the body rates' Jacobian).
  void network_jacobian(const HeadingTrig& t, const Eigen::MatrixXd& J, Eigen::Matrix3d& Gx,
                        Eigen::Matrix<double, 3, 2>& Gu, Eigen::Matrix<double, 3, 2>* Gv = nullptr) const;
  /// jacobian()'s second half, in place: G -> R G + [dR/dtheta g] e_theta' (World: unchanged).
  void to_world_jacobian(const HeadingTrig& t, const Eigen::Vector3d& g, Eigen::Matrix3d& Fx,
                         Eigen::Matrix<double, 3, 2>& Fu, Eigen::Matrix<double, 3, 2>* Fv = nullptr) const;
  /// The network-side weight ct = R(theta)' c whose contracted Hessian H_g(ct) hessian() needs.
  Eigen::Vector3d network_costate(const Eigen::Vector3d& c, const HeadingTrig& t) const;
  /// Whether hessian() reads J (periodic features or a body frame); else J may be empty.
  bool hessian_needs_jacobian() const { return !plain_; }
  /// H = d^2 (c' f)/dz^2 from g, J and Hg = H_g(network_costate(c, t)) at heading
  /// t = heading(x[2]), over z = (x, y, theta, v, omega) (NZ = 5), or for a velocity-state map over
  /// z = (x, y, theta, v_b, omega_b, v, omega) (NZ = 7); state first. c_net (optional) is a weight
  /// on the network's own outputs added to c's: H is then d^2 (c' f + c_net' g)/dz^2, and Hg must
  /// be H_g(network_costate(c, t) + c_net).
  template <int NZ>
  void hessian(const HeadingTrig& t, const Eigen::Vector3d& c, const Eigen::Vector3d& g, const Eigen::MatrixXd& J,
               const Eigen::MatrixXd& Hg, Eigen::Matrix<double, NZ, NZ>& H,
               const Eigen::Vector3d* c_net = nullptr) const;

 private:
  std::vector<Feature> features_;
  std::vector<std::string> input_names_;
  OutputFrame frame_ = OutputFrame::World;
  bool plain_ = true;
  bool velocity_ = false;
};

/// The output names of each frame.
const std::vector<std::string>& world_output_names();
const std::vector<std::string>& body_output_names();

/// A planar rotation of a state and its world-frame rates by phi about the origin: the heading
/// turns by phi (wrapped), the position and the world-frame velocity rotate; v, omega and
/// thetadot are invariant. The unicycle's kinematics are equivariant under it, so a rotated
/// training row is as true as the row (train's `rotations`).
void rotate_example(double phi, Eigen::Vector3d& x, Eigen::Vector3d& rates);

}  // namespace dmpc
