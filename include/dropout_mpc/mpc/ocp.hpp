#pragma once
/// @file ocp.hpp
/// The optimal control problem of one member (design.md §1), apart from any solver's options
/// (solver_options.hpp), as acados separates its OCP from its solver_options:
///
///   min_u  J = sum_{k=0}^{N-1} [ e_k' Q e_k + u_k' R u_k + (u_k - u_{k-1})' D (u_k - u_{k-1}) ] + e_N' P e_N,
///          e_k = x_k - x_ref, u_{-1} the input applied at the previous control step, D = diag(R_delta)
///   s.t.   x_{k+1} = F(x_k, u_k) (Euler or RK4 at dt), u_min <= u_k <= u_max,
///          |u_k - u_{k-1}| <= du_max dt (per input, optional: the robot's acceleration limits),
///          x_min <= x_k <= x_max (k = 1..N, optional), terminal: none | e_N = 0 | ||e_N||^2 <= r^2,
///          obstacles: r_j + r_robot + m_0 + margin_k - |p_k - c_j| <= 0 (k = 1..N).
#include <Eigen/Core>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "dropout_mpc/mpc/dynamics.hpp"
#include "dropout_mpc/plant/obstacles.hpp"

namespace dmpc {

enum class TerminalConstraint { None, Equality, Ball };
/// mpc.terminal_constraint.type's names.
const std::vector<std::pair<std::string, TerminalConstraint>>& terminal_constraint_names();
/// mpc.integrator's names.
const std::vector<std::pair<std::string, Integrator>>& integrator_names();

/// The OCP's parts that do not depend on the state's layout. The defaults are the run config's
/// (experiment/config_keys.cpp; a test holds them to it).
struct OcpBase {
  int N = 20;
  double dt = 0.1;
  Integrator integrator = Integrator::Euler;
  Vec2 R = Vec2(0.1, 0.1);  ///< diagonal
  TerminalConstraint terminal = TerminalConstraint::None;
  double ball_radius = 0.05;
  double terminal_tol = 1e-4;  ///< constraint tolerance given to the solver and used to judge "met"
  Vec2 u_min = Vec2(-1.0, -1.5), u_max = Vec2(1.0, 1.5);
  /// The input-rate penalty's diagonal D (0: none) and the rate limits [m/s^2, rad/s^2] (inf: none).
  Vec2 R_delta = Vec2::Zero();
  Vec2 du_max = Vec2::Constant(INFINITY);
  /// Whether the OCP has an input-rate term or limit (the solvers then carry u_{k-1}).
  bool has_rate_terms() const { return (R_delta.array() != 0.0).any() || du_max.array().isFinite().any(); }
  /// The velocity state's diagonal weight (v_b, omega_b), used when the model has a velocity state
  /// (its OCP's Q is (Q, Q_velocity)); 0: the velocity is free, as the kinematic OCP leaves it.
  Vec2 Q_velocity = Vec2::Zero();
  /// Circular obstacles that every predicted position p_1..p_N keeps clear of, with the robot's
  /// radius; a solve is feasible when every g_kj <= obstacle_tol [m].
  std::vector<Obstacle> obstacles;
  double robot_radius = 0.0;
  double obstacle_margin = 0.05;  ///< m_0 [m]
  double obstacle_tol = 1e-3;
};

/// The OCP over NX states (dynamics.hpp): Q, P and the state box are the layout's.
template <int NX>
struct OcpT : OcpBase {
  using VecX = VecN<NX>;
  using MatX = MatN<NX, NX>;
  VecX Q = VecX(padded(Vec3(10.0, 10.0, 1.0)));  ///< diagonal
  MatX P = MatX::Identity() * 10.0;
  VecX x_min = VecX::Constant(-INFINITY), x_max = VecX::Constant(INFINITY);
  /// A pose vector with the velocity state's entries appended (v for NX = 5; none for NX = 3).
  static VecX padded(const Vec3& pose, const Vec2& v = Vec2::Zero()) {
    VecX x;
    x.template head<3>() = pose;
    if constexpr (NX == 5) x.template tail<2>() = v;
    return x;
  }
};
using Ocp = OcpT<3>;

/// The velocity-state OCP of a kinematic one: Q = (Q, Q_velocity), the pose box with a free
/// velocity state, and the terminal weight P (5x5, its own DARE's or a scaled Q).
OcpT<5> velocity_ocp(const Ocp& pose, const MatN<5, 5>& P);

}  // namespace dmpc
