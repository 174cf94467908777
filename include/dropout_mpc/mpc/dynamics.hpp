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

enum class Integrator { Euler, RK4 };

/// The network's input and output frame come from one map, model/kinematics_map.hpp (raw theta
/// for older files, (sin theta, cos theta), or a body-frame model); its derivatives go through it.
/// A prediction model: f with its Jacobians and its costate-contracted Hessian; step() integrates
/// any of them the same way.
class Dynamics {
 public:
  virtual ~Dynamics() = default;
  /// f(x, u).
  virtual Vec3 f(const Vec3& x, const Vec2& u) = 0;
  /// f(x, u), Fx = df/dx, Fu = df/du.
  virtual Vec3 f(const Vec3& x, const Vec2& u, Mat3& Fx, Mat32& Fu) = 0;
  /// f(x, u) and H = d^2 (c' f) / d(x, u)^2 (5x5, state first), for second-order DDP.
  virtual Vec3 f_hessian(const Vec3& x, const Vec2& u, const Vec3& c, Mat5& H) = 0;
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
  Vec3 step(Integrator integ, double dt, const Vec3& x, const Vec2& u, Mat3* A, Mat32* B, int knot = -1);
};

/// One member's dynamics: a shared read-only network, an optional mask, an owned workspace.
class NetworkDynamics final : public Dynamics {
 public:
  explicit NetworkDynamics(const Mlp& mlp);
  void set_mask(const DropoutMask* mask) override {
    mask_ = mask;
    std::fill(memo_valid_.begin(), memo_valid_.end(), false);
    std::fill(memo_jacobian_.begin(), memo_jacobian_.end(), false);
  }
  void reserve_memo(int n) override;
  void memo_slot(int s) override { slot_ = s < static_cast<int>(memo_valid_.size()) ? s : -1; }
  /// Evaluations that reused a memo slot's forward pass since construction (a diagnostic).
  long long memo_hits() const { return memo_hits_; }
  /// Of those, the ones that also reused the slot's network Jacobian (a Hessian after a Jacobian at
  /// the same point, for a map whose Hessian needs the Jacobian: not a plain one).
  long long memo_jacobian_hits() const { return memo_jacobian_hits_; }
  const DropoutMask* mask() const { return mask_; }
  const Mlp& mlp() const { return mlp_; }
  const KinematicsMap& map() const { return map_; }

  Vec3 f(const Vec3& x, const Vec2& u) override;
  Vec3 f(const Vec3& x, const Vec2& u, Mat3& Fx, Mat32& Fu) override;
  Vec3 f_hessian(const Vec3& x, const Vec2& u, const Vec3& c, Mat5& H) override;
  /// The world-frame rates at (x, u) and body velocity state vel = (v_b, omega_b): f(x, u) for a
  /// kinematic model, which ignores vel; the one evaluation of a velocity-state model (predict,
  /// evaluate), whose f and derivatives the MPC cannot ask for yet (they throw std::logic_error).
  Vec3 rates(const Vec3& x, const Vec2& u, const Vec2& vel);

 private:
  const Mlp& mlp_;
  KinematicsMap map_;
  const DropoutMask* mask_ = nullptr;
  MlpWorkspace ws_;
  Eigen::VectorXd in_, out_;
  Vec3 g_;  ///< the network's output (body-frame rates for a body-frame model)
  Eigen::MatrixXd J_, H_;  ///< the network's, over its own inputs
  Eigen::VectorXd c_;
  /// Runs the network's forward pass at in_ into ws_ and out_, or restores it from the memo slot.
  void forward();
  /// J_ at the point forward() just evaluated: computed, or restored from the memo slot.
  void jacobian();
  // Memo: per slot, the network input, the hidden layers' outputs z_1 .. z_{L-1}, the output and
  // the network Jacobian (n_out x n_in; valid once computed at the slot's point).
  int slot_ = -1;
  int stride_ = 0;
  std::vector<double> memo_;
  std::vector<bool> memo_valid_, memo_jacobian_;
  long long memo_hits_ = 0, memo_jacobian_hits_ = 0;
};

/// The plant's noise-free kinematics (plant/jackal.hpp without noise; the MPC's input box lies
/// inside the plant's saturation): xdot = s_v v cos(theta), ydot = s_v v sin(theta),
/// thetadot = s_w omega. The prediction model of oracle_mpc.
class UnicycleDynamics final : public Dynamics {
 public:
  UnicycleDynamics(double slip_v, double slip_omega) : sv_(slip_v), sw_(slip_omega) {}
  Vec3 f(const Vec3& x, const Vec2& u) override;
  Vec3 f(const Vec3& x, const Vec2& u, Mat3& Fx, Mat32& Fu) override;
  Vec3 f_hessian(const Vec3& x, const Vec2& u, const Vec3& c, Mat5& H) override;

 private:
  double sv_, sw_;
};

}  // namespace dmpc
