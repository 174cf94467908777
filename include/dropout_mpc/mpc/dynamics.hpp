#pragma once
/// @file dynamics.hpp
/// The MPC's prediction model xdot = f(x, u) (a small "dynamics" interface): the
/// learned field of one ensemble member (a network and its dropout mask), or the plant's own
/// noise-free kinematics (the oracle); and the one-step discretisations with their Jacobians,
/// the same for both.
///
/// Euler: x+ = x + dt f(x, u),  A = I + dt Fx,  B = dt Fu.
/// RK4:   k1 = f(x,u), k2 = f(x + dt/2 k1, u), k3 = f(x + dt/2 k2, u), k4 = f(x + dt k3, u),
///        x+ = x + dt/6 (k1 + 2 k2 + 2 k3 + k4), A and B by the chain rule through the stages.
#include <Eigen/Core>
#include <algorithm>
#include <memory>
#include <string>
#include <vector>

#include "dropout_mpc/model/kinematics_map.hpp"
#include "dropout_mpc/model/mlp.hpp"

namespace dmpc {

using Vec3 = Eigen::Vector3d;
using Vec2 = Eigen::Vector2d;
using Mat3 = Eigen::Matrix3d;
using Mat32 = Eigen::Matrix<double, 3, 2>;
using Mat23 = Eigen::Matrix<double, 2, 3>;
using Mat5 = Eigen::Matrix<double, 5, 5>;
/// The MPC's state layouts: NX = 3, (x, y, theta), for a kinematic model; NX = 5, (x, y, theta,
/// v_b, omega_b), for a velocity-state model (the weights file decides: KinematicsMap::has_velocity).
/// Fixed-size types per layout, so the 3-state path computes exactly what it did before the
/// velocity state existed and neither allocates.
template <int NX>
using VecN = Eigen::Matrix<double, NX, 1>;
template <int R, int C>
using MatN = Eigen::Matrix<double, R, C>;
using Vec5 = VecN<5>;

enum class Integrator { Euler, RK4 };

/// The network's input and output frame come from one map, model/kinematics_map.hpp (raw theta
/// for older files, (sin theta, cos theta), or a body-frame model); its derivatives go through it.
/// A prediction model over NX states: f with its Jacobians and its costate-contracted Hessian;
/// step() integrates any of them the same way.
template <int NX>
class DynamicsT {
 public:
  using VecX = VecN<NX>;
  using MatX = MatN<NX, NX>;
  using MatXU = MatN<NX, 2>;
  using MatZ = MatN<NX + 2, NX + 2>;  ///< over (x, u), state first
  static constexpr int nx = NX;

  virtual ~DynamicsT() = default;
  /// f(x, u).
  virtual VecX f(const VecX& x, const Vec2& u) = 0;
  /// f(x, u), Fx = df/dx, Fu = df/du.
  virtual VecX f(const VecX& x, const Vec2& u, MatX& Fx, MatXU& Fu) = 0;
  /// f(x, u) and H = d^2 (c' f) / d(x, u)^2 ((NX+2)^2, state first), for second-order DDP.
  virtual VecX f_hessian(const VecX& x, const Vec2& u, const VecX& c, MatZ& H) = 0;
  /// The dropout mask of a network realization (nullptr: the full network); other models have none.
  /// The mask is read at every evaluation: after changing its contents, set it again (this also
  /// clears the memo below).
  virtual void set_mask(const DropoutMask* /*mask*/) {}
  /// Evaluation memo. After reserve_memo(n), an evaluation made while memo_slot(s) is set
  /// (0 <= s < n) keeps the model's intermediate values in slot s; a later evaluation in slot s at
  /// bitwise the same (x, u) reuses them instead of recomputing, with bitwise the same results. So a
  /// derivative pass over a trajectory that a forward pass just evaluated skips the forward part,
  /// and a Hessian after a Jacobian at the same point skips the Jacobian it needs.
  /// memo_slot(-1) (the default) keeps and reuses nothing. Models with nothing to keep ignore both.
  virtual void reserve_memo(int /*n*/) {}
  virtual void memo_slot(int /*s*/) {}
  /// Memo slots one step of `integ` uses per knot (one per stage): slot = knot * stages + stage.
  static int memo_stages(Integrator integ) { return integ == Integrator::Euler ? 1 : 4; }
  /// One step of the integrator: x+ and, when A, B are non-null, A = dx+/dx, B = dx+/du.
  /// knot >= 0 evaluates the stages in memo slots knot * memo_stages(integ) + stage.
  VecX step(Integrator integ, double dt, const VecX& x, const Vec2& u, MatX* A, MatXU* B, int knot = -1);
};
extern template class DynamicsT<3>;
extern template class DynamicsT<5>;
using Dynamics = DynamicsT<3>;

/// A network's evaluations for a prediction model: the shared read-only network, the mask, the
/// owned workspace and the memo of Dynamics::reserve_memo (one implementation for both layouts).
class NetworkEval {
 public:
  explicit NetworkEval(const Mlp& mlp);
  void set_mask(const DropoutMask* mask) {
    mask_ = mask;
    std::fill(memo_valid_.begin(), memo_valid_.end(), false);
    std::fill(memo_jacobian_.begin(), memo_jacobian_.end(), false);
  }
  void reserve_memo(int n);
  void memo_slot(int s) { slot_ = s < static_cast<int>(memo_valid_.size()) ? s : -1; }
  long long memo_hits() const { return memo_hits_; }
  long long memo_jacobian_hits() const { return memo_jacobian_hits_; }
  const DropoutMask* mask() const { return mask_; }
  const Mlp& mlp() const { return mlp_; }
  const KinematicsMap& map() const { return map_; }
  /// The network input, set before forward().
  Eigen::VectorXd& in() { return in_; }
  /// The network's output at in(): computed into the workspace, or restored from the memo slot.
  const Eigen::VectorXd& forward();
  /// J = dg/dphi at the point forward() just evaluated: computed, or restored from the memo slot.
  const Eigen::MatrixXd& jacobian();
  /// H_g(c) = d^2 (c' g)/dphi^2 at that point.
  const Eigen::MatrixXd& contracted_hessian(const Eigen::Vector3d& c);

 private:
  const Mlp& mlp_;
  KinematicsMap map_;
  const DropoutMask* mask_ = nullptr;
  MlpWorkspace ws_;
  Eigen::VectorXd in_, out_;
  Eigen::MatrixXd J_, H_;  ///< the network's, over its own inputs
  Eigen::VectorXd c_;
  // Memo: per slot, the network input, the hidden layers' outputs z_1 .. z_{L-1}, the output and
  // the network Jacobian (n_out x n_in; valid once computed at the slot's point).
  int slot_ = -1;
  int stride_ = 0;
  std::vector<double> memo_;
  std::vector<bool> memo_valid_, memo_jacobian_;
  long long memo_hits_ = 0, memo_jacobian_hits_ = 0;
};

/// One member's dynamics of a kinematic model (NX = 3): a shared read-only network, an optional
/// mask, an owned workspace.
class NetworkDynamics final : public Dynamics {
 public:
  explicit NetworkDynamics(const Mlp& mlp);
  void set_mask(const DropoutMask* mask) override { net_.set_mask(mask); }
  void reserve_memo(int n) override { net_.reserve_memo(n); }
  void memo_slot(int s) override { net_.memo_slot(s); }
  /// Evaluations that reused a memo slot's forward pass since construction (a diagnostic).
  long long memo_hits() const { return net_.memo_hits(); }
  /// Of those, the ones that also reused the slot's network Jacobian (a Hessian after a Jacobian at
  /// the same point, for a map whose Hessian needs the Jacobian: not a plain one).
  long long memo_jacobian_hits() const { return net_.memo_jacobian_hits(); }
  const DropoutMask* mask() const { return net_.mask(); }
  const Mlp& mlp() const { return net_.mlp(); }
  const KinematicsMap& map() const { return net_.map(); }

  Vec3 f(const Vec3& x, const Vec2& u) override;
  Vec3 f(const Vec3& x, const Vec2& u, Mat3& Fx, Mat32& Fu) override;
  Vec3 f_hessian(const Vec3& x, const Vec2& u, const Vec3& c, Mat5& H) override;
  /// The world-frame rates at (x, u) and body velocity state vel = (v_b, omega_b): f(x, u) for a
  /// kinematic model, which ignores vel; the one evaluation of a velocity-state model (predict,
  /// evaluate, calibrate), whose MPC dynamics are VelocityNetworkDynamics (for such a model, f and
  /// its derivatives above throw std::logic_error).
  Vec3 rates(const Vec3& x, const Vec2& u, const Vec2& vel);

 private:
  NetworkEval net_;
  Vec3 g_;  ///< the network's output (body-frame rates for a body-frame model)
};

/// One member's dynamics of a velocity-state model (NX = 5, state (x, y, theta, v_b, omega_b)).
/// The network g(u, v_b, omega_b, ...) predicts the body rates over the next sample period T
/// (forward, lateral, heading: the dataset's target, with the previous step's rates as v_b,
/// omega_b); the state integrates them and relaxes the velocity state towards them:
///   (xdot, ydot) = R(theta) (g_1, g_2),  thetadot = g_3,
///   v_b dot = (g_1 - v_b) / T,            omega_b dot = (g_3 - omega_b) / T,
/// so one Euler step of length T is exactly the network's map (x_{k+1} = x_k + T R g, and the
/// velocity state becomes the rates just predicted), and other steps interpolate it in time.
/// T is the weights file's training.sample_period. A velocity-state MPC needs a body-frame model.
class VelocityNetworkDynamics final : public DynamicsT<5> {
 public:
  /// Throws InputError naming `origin` when the model is not a body-frame velocity-state model
  /// with a positive training.sample_period.
  explicit VelocityNetworkDynamics(const Mlp& mlp, const std::string& origin = "network");
  /// The same checks without building the model; returns the sample period.
  static double require(const Mlp& mlp, const std::string& origin);
  void set_mask(const DropoutMask* mask) override { net_.set_mask(mask); }
  void reserve_memo(int n) override { net_.reserve_memo(n); }
  void memo_slot(int s) override { net_.memo_slot(s); }
  long long memo_hits() const { return net_.memo_hits(); }
  const Mlp& mlp() const { return net_.mlp(); }
  double period() const { return T_; }

  Vec5 f(const Vec5& x, const Vec2& u) override;
  Vec5 f(const Vec5& x, const Vec2& u, MatX& Fx, MatXU& Fu) override;
  Vec5 f_hessian(const Vec5& x, const Vec2& u, const Vec5& c, MatZ& H) override;

 private:
  NetworkEval net_;
  double T_;
  Vec5 rates(const Vec5& x, const Eigen::Vector3d& g, const HeadingTrig& t) const;
};

/// The prediction model of a network in layout NX: NetworkDynamics (3), VelocityNetworkDynamics (5).
template <int NX>
std::unique_ptr<DynamicsT<NX>> network_dynamics(const Mlp& mlp);

/// The sample period T [s] of a velocity-state model (training.sample_period); throws InputError
/// naming `origin` when it is missing or not positive.
double velocity_sample_period(const Mlp& mlp, const std::string& origin);

/// The plant's noise-free kinematics (plant/plant.hpp without noise; the MPC's input box lies
/// inside the plant's saturation): xdot = s_v v cos(theta), ydot = s_v v sin(theta),
/// thetadot = s_w omega + b_w (the plant's omega_bias). The prediction model of oracle_mpc.
class UnicycleDynamics final : public Dynamics {
 public:
  UnicycleDynamics(double slip_v, double slip_omega, double omega_bias = 0.0)
      : sv_(slip_v), sw_(slip_omega), bw_(omega_bias) {}
  Vec3 f(const Vec3& x, const Vec2& u) override;
  Vec3 f(const Vec3& x, const Vec2& u, Mat3& Fx, Mat32& Fu) override;
  Vec3 f_hessian(const Vec3& x, const Vec2& u, const Vec3& c, Mat5& H) override;

 private:
  double turn(double omega) const { return bw_ != 0.0 ? sw_ * omega + bw_ : sw_ * omega; }
  double sv_, sw_, bw_;
};

/// The plant's noise-free kinematics with its actuator lag (plant/plant.hpp: a first-order lag
/// per channel after the saturation, then the unicycle with slip), over the velocity state
/// (v_b, omega_b) = (s_v r_v, s_w r_w), r the lag's output:
///   xdot = v_b cos(theta), ydot = v_b sin(theta), thetadot = omega_b,
///   v_b dot = (s_v v - v_b) / tau_v,  omega_b dot = (s_w omega + b_w - omega_b) / tau_w
/// (with the plant's omega_bias b_w, omega_b is the heading rate s_w r_w + b_w).
/// A channel without a lag (tau = 0) acts at once, as the plant's does: the pose reads s_v v (or
/// s_w omega) itself, and its velocity state follows the command with tau_free (the MPC's step),
/// without acting on the pose. The prediction model of oracle_mpc beside a velocity-state network.
class LagUnicycleDynamics final : public DynamicsT<5> {
 public:
  LagUnicycleDynamics(double slip_v, double slip_omega, const Vec2& time_constant, double tau_free,
                      double omega_bias = 0.0);
  Vec5 f(const Vec5& x, const Vec2& u) override;
  Vec5 f(const Vec5& x, const Vec2& u, MatX& Fx, MatXU& Fu) override;
  Vec5 f_hessian(const Vec5& x, const Vec2& u, const Vec5& c, MatZ& H) override;

 private:
  double turn(double omega) const { return bw_ != 0.0 ? sw_ * omega + bw_ : sw_ * omega; }
  double sv_, sw_, bw_;
  Vec2 tau_;
  bool lag_[2];
};

}  // namespace dmpc
