#pragma once
/// @file shooting.hpp
/// The single-shooting NLP of one ensemble member (design.md §1):
///
///   min_u  J = sum_{k=0}^{N-1} [ e_k' Q e_k + u_k' R u_k ] + e_N' P e_N,  e_k = x_k - x_ref
///   s.t.   x_0 = measured state, x_{k+1} = F(x_k, u_k) (Euler or RK4 on the member's network),
///          u_min <= u_k <= u_max, x_min <= x_k <= x_max (k = 1..N, optional),
///          terminal: none | e_N = 0 (eq. 7) | ||e_N||^2 <= r^2,
///          obstacles: g_kj = r_j + r_robot + m_0 + margin_k - |p_k - c_j| <= 0 (k = 1..N, p = (x, y)),
///          m_0 the fixed safety margin of every controller, margin_k the cautious one's k sigma_k.
///
/// The obstacle rows are inequality constraints for SLSQP. box_ddp, which has no constraints but
/// the input box, minimizes the augmented Lagrangian instead (set_penalty): the state cost of knot
/// k >= 1 gains sum_j psi(g_kj), psi(g) = (max(0, mu_kj + rho g)^2 - mu_kj^2) / (2 rho), with the
/// multipliers mu updated outside (update_multipliers). Its gradient is exact; its Hessian is the
/// Gauss-Newton rho [mu + rho g > 0] n n' (n = (p - c)/|p - c|), positive semidefinite.
///
/// With move blocking the decision vector holds one input per block of knots and every gradient
/// is the sum of its knots' gradients. The heading error is wrapped to (-pi, pi]. Gradients come
/// from the adjoint of the rollout:
///   lambda_N = 2 P e_N,  lambda_k = 2 Q e_k + A_k' lambda_{k+1},
///   dJ/du_k = 2 R u_k + B_k' lambda_{k+1},
/// and constraint Jacobians from the sensitivities dx_N/du_k = A_{N-1} ... A_{k+1} B_k.
/// One rollout is cached per point, shared by the objective and constraint callbacks.
#include <Eigen/Core>
#include <memory>
#include <vector>

#include "dropout_mpc/mpc/ocp.hpp"
#include "dropout_mpc/mpc/solver_options.hpp"  // MoveBlocking

namespace dmpc {

/// An augmented-Lagrangian penalty on the obstacle rows: the penalty rho > 0 and the multipliers
/// mu_kj >= 0, index k * n_obstacles + j (k = 0..N; row k = 0 is unused). box_ddp owns it (it is
/// that solver's state); a problem only evaluates the penalty it is given.
struct ObstaclePenalty {
  double rho = 0.0;
  std::vector<double> mu;
};

/// The NLP of one member at one control step; owns its rollout workspace.
template <int NX>
class ShootingProblemT {
 public:
  using VecX = VecN<NX>;
  using MatX = MatN<NX, NX>;
  using MatXU = MatN<NX, 2>;
  using OcpX = OcpT<NX>;
  using DynamicsX = DynamicsT<NX>;
  /// The NLP of a network member (NetworkDynamics of mlp, VelocityNetworkDynamics for NX = 5); `blocking` is SLSQP's
  /// (the decision vector), the unblocked NLP by default.
  ShootingProblemT(const OcpX& s, const Mlp& mlp, const MoveBlocking& blocking = {});
  /// The NLP of any prediction model.
  ShootingProblemT(const OcpX& s, std::unique_ptr<DynamicsX> dynamics, const MoveBlocking& blocking = {});

  void set_mask(const DropoutMask* mask);
  void set_initial_state(const VecX& x0) {
    x0_ = x0;
    invalidate();
  }
  void set_reference(const VecX& x_ref) {
    x_ref_ = x_ref;
    invalidate();
  }
  /// u_{-1}, the input applied at the previous control step (zero before the first: at rest).
  void set_previous_input(const Vec2& u) {
    u_prev_ = u;
    invalidate();
  }
  const Vec2& previous_input() const { return u_prev_; }
  /// The rate term (u - p)' D (u - p) of a knot with input u after input p, with its gradient in u
  /// (its gradient in p is the negative) when asked.
  double rate_cost(const Vec2& u, const Vec2& p, Vec2* grad_u) const;
  /// The rate limit's half-width du_max dt per input (inf: none), and knot inputs' window after p:
  /// [max(u_min, p - w), min(u_max, p + w)].
  Vec2 rate_width() const { return s_.du_max * s_.dt; }
  void rate_window(const Vec2& p, Vec2& lo, Vec2& hi) const;
  /// Rate-limit rows: for each decision block b and each input i with a finite limit, the two rows
  /// +(z_b,i - z_{b-1},i) - w_i <= 0 and -(z_b,i - z_{b-1},i) - w_i <= 0, z_{-1} = u_{-1}, in that
  /// order. Linear in z.
  int n_rate_rows() const;
  void rate_constraints(const double* z, double* c, double* jac) const;
  const OcpX& settings() const { return s_; }
  /// Number of decision variables: 2 per input block (2N without move blocking).
  int n() const { return 2 * blocking_.n_blocks(s_.N); }
  /// Block of knot k.
  int block(int k) const { return block_[k]; }
  /// Per-knot inputs u (2N) -> decision z (n): the mean of each block's knots.
  void to_decision(const double* u, double* z) const;
  /// Decision z (n) -> per-knot inputs u (2N).
  void to_knots(const double* z, double* u) const;
  /// Number of terminal constraint rows (0, NX or 1).
  int n_terminal() const;
  /// Number of state-box rows (two per finite bound per knot).
  int n_state_box() const { return static_cast<int>(box_rows_.size()) * s_.N; }
  /// Number of obstacle rows: one per obstacle per knot 1..N, row (k - 1) * n_obstacles + j.
  int n_obstacle_rows() const { return static_cast<int>(s_.obstacles.size()) * s_.N; }
  /// The extra clearance margin_k of knots 0..N (size N + 1; zero unless set: the cautious
  /// controller's tightening). Invalidates the cached cost.
  void set_margins(const std::vector<double>& margins);
  const std::vector<double>& margins() const { return margins_; }

  /// Rolls out from x0 under z, with the step Jacobians A_k, B_k when asked (cached per point).
  void rollout(const double* z, bool jacobians = true);
  /// J(z); grad (size 2N) if non-null.
  double cost(const double* z, double* grad);
  /// Terminal constraint values c (n_terminal) and Jacobian jac (row-major n_terminal x 2N).
  void terminal(const double* z, double* c, double* jac);
  /// State-box constraint values (<= 0 feasible) and Jacobian (row-major).
  void state_box(const double* z, double* c, double* jac);
  /// Largest terminal constraint violation at z (0 = satisfied).
  double terminal_violation(const double* z);
  /// Obstacle constraint values g (n_obstacle_rows, <= 0 feasible) and Jacobian (row-major).
  void obstacle_constraints(const double* z, double* c, double* jac);
  /// max(0, max_kj g_kj) at z [m]: how far the rollout enters an obstacle's margin.
  double obstacle_violation(const double* z);

  /// The state part of the stage cost at knot k (k = N: the terminal cost e_N' P e_N), with its
  /// gradient and Hessian in x when asked; with the penalty on, plus the obstacle penalty of knot
  /// k >= 1. cost(), box_ddp's forward and backward passes all evaluate the cost through it.
  double state_cost(int k, const VecX& x, VecX* grad, MatX* hess) const;
  /// The augmented Lagrangian's penalty that the state cost adds (null: off, the plain J); the
  /// caller keeps it alive while it is set.
  void set_penalty(const ObstaclePenalty* penalty);
  const ObstaclePenalty* penalty() const { return penalty_; }

  const std::vector<VecX>& states() const { return xs_; }
  /// Step Jacobians A_k = dx_{k+1}/dx_k, B_k = dx_{k+1}/du_k of the cached rollout (valid after a
  /// rollout with jacobians, e.g. cost() with a gradient).
  const std::vector<MatX>& A() const { return A_; }
  const std::vector<MatXU>& B() const { return B_; }
  const VecX& initial_state() const { return x0_; }
  VecX error(const VecX& x) const;
  DynamicsX& dynamics() { return *dyn_; }
  long long rollouts() const { return rollouts_; }

 private:
  void invalidate() { cached_ = false; }
  /// S_k = dx_N/du_k for every k (for the terminal constraint).
  void terminal_sensitivities();

  OcpX s_;
  MoveBlocking blocking_;
  std::unique_ptr<DynamicsX> dyn_;
  VecX x0_ = VecX::Zero(), x_ref_ = VecX::Zero();
  Vec2 u_prev_ = Vec2::Zero();
  std::vector<VecX> xs_;
  std::vector<MatX> A_;
  std::vector<MatXU> B_;
  std::vector<MatXU> S_;                        ///< terminal sensitivities
  std::vector<std::pair<int, bool>> box_rows_;  ///< (state index, is upper bound)
  std::vector<int> block_;                      ///< knot -> block
  std::vector<double> margins_;                 ///< knots 0..N
  const ObstaclePenalty* penalty_ = nullptr;    ///< box_ddp's augmented Lagrangian (null: off)
  std::vector<double> z_cache_;
  bool cached_ = false;
  bool have_jac_ = false;
  long long rollouts_ = 0;
};

extern template class ShootingProblemT<3>;
extern template class ShootingProblemT<5>;
using ShootingProblem = ShootingProblemT<3>;

/// The error x - x_ref with the heading wrapped to (-pi, pi] (the velocity state as it is).
template <int NX>
VecN<NX> state_error(const VecN<NX>& x, const VecN<NX>& x_ref);

}  // namespace dmpc
