#pragma once
/// @file box_ddp.hpp
/// Control-limited DDP (Tassa, Mansard & Todorov, ICRA 2014; crocoddyl's SolverBoxDDP) for the
/// same single-shooting NLP as SLSQP (shooting.hpp, unblocked, no terminal or state constraints):
///
///   min_u  J = sum_{k<N} [ e_k' Q e_k + u_k' R u_k ] + e_N' P e_N,  x_{k+1} = F(x_k, u_k),
///          u_min <= u_k <= u_max.
///
/// Stage Hessians. Exact (Newton, Euler only): W_k = diag(2Q, 2R) + dt d^2(lambda_{k+1}' f)/d(x,u)^2,
/// weighted by the open-loop costate lambda_N = (P + P') e_N, lambda_k = 2 Q e_k + A_k' lambda_{k+1},
/// so that the model is J's second-order Taylor expansion (stagewise Newton, Pantoja 1988).
/// Gauss-Newton: W_k = diag(2Q, 2R). Where the exact model is not usable at a knot (Q_uu not
/// positive definite along a free input), that knot's W_k is projected onto the PSD cone
/// (eigenvalues clipped at 0); if the step is still no descent direction, every W_k is projected
/// for that iteration, which makes the model convex.
///
/// Backward pass, from V_x = (P + P') e_N, V_xx = P + P':
///   Q_x  = 2 Q e_k + A_k' V_x,          Q_u  = 2 R u_k + B_k' V_x,
///   Q_xx = W_xx + A_k' V_xx A_k,        Q_uu = W_uu + B_k' V_xx B_k + mu I,   Q_ux = W_ux + B_k' V_xx A_k,
///   k_k  = argmin_{u_min - u_k <= du <= u_max - u_k} 1/2 du' Q_uu du + Q_u' du   (exact 2-D box QP),
///   K_k  = -(Q_uu)_ff^-1 (Q_ux)_f on the free inputs f, zero rows on the clamped ones,
///   V_x  = Q_x + K' Q_uu k + K' Q_u + Q_ux' k,   V_xx = Q_xx + K' Q_uu K + K' Q_ux + Q_ux' K.
/// Forward pass: x'_0 = x_0, u'_k = clamp(u_k + alpha k_k + K_k (x'_k - x_k)), x'_{k+1} = F(x'_k, u'_k),
/// alpha = 1, 1/2, ..., accepted by the Armijo test of ddp_accept on the exact slope ddp_slope.
/// When no alpha is accepted, mu grows tenfold (Levenberg-Marquardt); it shrinks fourfold after a
/// full step and grows fourfold after an accepted alpha < 1/4. Once mu exceeds reg_max the solve
/// stops with status Roundoff (stalled: near a discontinuity of the model, e.g. the network's
/// heading input wrapping at +-pi, only ever shorter steps are accepted), unless the iterate passes
/// the first-order test there; with the input-rate terms a stall is polished by SQP steps over all
/// inputs at once (polish, rate_qp_step), which end it converged at a KKT point: at the first
/// failed step with mu >= polish_mu (then DDP goes on if the polish does not converge), and at the
/// stall. Converged (status Ok):
/// ||P_box(dJ/du)||_inf <= grad_tol max(1, J) (with rate limits the KKT residual of kkt.hpp instead: the per-knot
/// projection is no first-order test when neighbouring knots are coupled), or a slope whose full-step gain -slope <=
/// ftol_rel max(1, J).
#include <Eigen/Core>
#include <string>
#include <vector>

#include "dropout_mpc/mpc/solver.hpp"

namespace dmpc {

/// (src/mpc/box_qp.cpp) Solution of min 1/2 du' H du + g' du over lo <= du <= hi (lo <= 0 <= hi) for a symmetric 2x2 H:
/// the stationary point if H is positive definite and it lies inside the box, else the best point
/// over the box's four edges (exact: the minimum of a quadratic over a box is interior or on an edge).
struct BoxQp2 {
  Vec2 du = Vec2::Zero();
  bool free[2] = {true, true};  ///< false: the input sits at a bound (its gain row is zero)
};
BoxQp2 solve_box_qp2(const Eigen::Matrix2d& H, const Vec2& g, const Vec2& lo, const Vec2& hi);

/// Projects a symmetric W (NZ = NX + 2: 5 or 7) onto the positive semidefinite cone (eigenvalues
/// clipped at 0); returns whether it changed W.
template <int NZ>
bool project_psd(MatN<NZ, NZ>& W);

/// Gains of one backward pass; d1 = sum k' Q_u and d2 = sum 1/2 k' Q_uu k are the model's
/// (box-clamping makes d1 differ from the slope: see ddp_slope).
template <int NX>
struct DdpGainsT {
  using MatUX = MatN<2, NX>;
  std::vector<Vec2> k;
  std::vector<MatUX> K;
  /// With the input-rate terms (rate): the gains on p_k = u_{k-1}, du_k = k_k + K_k dx_k + Kp_k dp_k.
  std::vector<Eigen::Matrix2d> Kp;
  bool rate = false;
  double d1 = 0.0, d2 = 0.0;
  void resize(int N) {
    k.assign(N, Vec2::Zero());
    K.assign(N, MatUX::Zero());
    Kp.assign(N, Eigen::Matrix2d::Zero());
  }
};
using DdpGains = DdpGainsT<3>;

/// The state cost's derivatives at a rollout's knots 0..N (ShootingProblem::state_cost: 2 Q e_k
/// and diag(2Q), the terminal (P + P') e_N and P + P', plus the obstacle penalty when it is on).
template <int NX>
struct DdpStateCostT {
  std::vector<VecN<NX>> lx;
  std::vector<MatN<NX, NX>> lxx;
};
using DdpStateCost = DdpStateCostT<3>;
/// Fills c at problem's cached rollout (states()).
template <int NX>
void ddp_state_cost(const ShootingProblemT<NX>& problem, DdpStateCostT<NX>& c);

/// The backward pass above, with Q_x = l_x + A' V_x and Q_xx = l_xx + A' V_xx A (V at N: l_x, l_xx
/// of knot N). u: 2N inputs; A, B: step Jacobians; W: stage Hessians W_0..W_{N-1} (5x5, state
/// first, including diag(l_xx, 2R); (NX+2)^2 in general), nullptr for Gauss-Newton. A knot's model is usable when its
/// Q_uu is positive definite, or when the inputs along which it is not stay at the bound their
/// gradient pushes against. W_projected (size N, optional): where W_k is not usable, its PSD
/// projection is stored there and used at that knot only (counted in n_projected). Returns false
/// when a knot stays unusable.
template <int NX>
bool ddp_backward_pass(const DdpStateCostT<NX>& c, const double* u, const std::vector<MatN<NX, NX>>& A,
                       const std::vector<MatN<NX, 2>>& B, const Vec2& R, const Vec2& u_min, const Vec2& u_max,
                       double mu, DdpGainsT<NX>& gains, const std::vector<MatN<NX + 2, NX + 2>>* W = nullptr,
                       std::vector<MatN<NX + 2, NX + 2>>* W_projected = nullptr, int* n_projected = nullptr);

/// The backward pass of the OCP with input-rate terms (ocp.hpp: R_delta, du_max), over the state
/// z_k = (x_k, p_k), p_k = u_{k-1} (p_0 = the problem's previous input), the standard way to put a
/// rate cost into DDP: z_{k+1} = (F(x_k, u_k), u_k), stage cost l(x) + u'Ru + (u - p)'D(u - p).
/// With D2 = 2 D and V over z:
///   Q_x = l_x + A' V_x,  Q_p = -D2 (u - p),  Q_u = 2Ru + D2 (u - p) + B' V_x + V_p,
///   Q_uu = W_uu + D2 + B' V_xx B + B' V_xp + V_px B + V_pp,  Q_ux = W_ux + (V_xx B + V_xp)' A,
///   Q_up = -D2,  Q_xx = W_xx + A' V_xx A,  Q_pp = D2,  Q_xp = 0,
/// then the box QP, gains (K on x, Kp on p) and V update of ddp_backward_pass over NX + 2 states. The
/// rate limit makes knot k's box [max(u_min, p_k - w), min(u_max, p_k + w)], at the nominal p_k;
/// an input the QP leaves at a rate bound follows it (gain row du_i = dp_i, and the free input's
/// gains through the Schur complement), where an input at u_min/u_max has a zero row.
/// u: the 2N inputs at the problem's cached rollout (A, B).
template <int NX>
bool ddp_backward_pass_rate(const DdpStateCostT<NX>& c, const double* u, const ShootingProblemT<NX>& problem, double mu,
                            DdpGainsT<NX>& gains, const std::vector<MatN<NX + 2, NX + 2>>* W = nullptr,
                            std::vector<MatN<NX + 2, NX + 2>>* W_projected = nullptr, int* n_projected = nullptr);

/// (src/mpc/rate_qp.cpp) The Hessian of J over the 2N inputs at the problem's cached rollout:
/// sum_k Z_k' W_k Z_k + S_N' l_xx,N S_N with Z_k = d(x_k, u_k)/du and S_k = dx_k/du
/// (S_{k+1} = A_k S_k + B_k E_k), plus the rate cost's 2 R_delta on neighbouring knots: with the
/// exact stage Hessians W (weighted by the costate) the exact Hessian of the single-shooting J;
/// W = nullptr: Gauss-Newton, W_k = diag(l_xx,k, 2R).
template <int NX>
Eigen::MatrixXd condensed_hessian(const ShootingProblemT<NX>& problem, const DdpStateCostT<NX>& c,
                                  const std::vector<MatN<NX + 2, NX + 2>>* W);

/// (src/mpc/rate_qp.cpp) The step of box_ddp's polish with the input-rate terms (issue 47). DDP's
/// per-knot box QP cannot hold a chain of rate limits: where a knot is on a rate bound and on a box
/// bound at once, or a run of knots moves at the rate limit into a bound, the constraint on one
/// knot is a bound on the knots before it, which the backward pass does not see; its step then
/// departs from the model at first order and the line search stalls at a point that is not a KKT
/// point. This step solves the quadratic model over all 2N inputs instead:
///   min_d  grad' d + 1/2 d' H d   s.t.  u + d in the box and in every rate window (u_{-1} fixed),
/// H = condensed_hessian at u, its eigenvalues taken in absolute value and kept at least
/// 1e-8 of the largest; as a least-distance program by non-negative least squares (Lawson &
/// Hanson 1974, ch. 23; SLSQP solves its subproblems so), over a working set: the rows at their
/// bound, then each row the step would cross, up to five solves; a row the last one still crosses
/// shortens the step. So u + alpha d, alpha in [0, 1], is feasible to the QP's accuracy (about
/// 1e-10; the caller clamps into the windows). Needs the problem's cached rollout at u with its
/// Jacobians, and c at it. Writes d (2N); returns the slope grad' d, NaN when the QP failed.
template <int NX>
double rate_qp_step(const ShootingProblemT<NX>& problem, const DdpStateCostT<NX>& c,
                    const std::vector<MatN<NX + 2, NX + 2>>* W, const double* u, const double* grad,
                    std::vector<double>& d);

/// The exact slope dJ/dalpha at alpha = 0 of the forward pass (before clamping):
/// sum_k grad_k' du_k with du_k = k_k + K_k dx_k, dx_{k+1} = A_k dx_k + B_k du_k, dx_0 = 0, where
/// grad is the adjoint gradient dJ/du.
template <int NX>
double ddp_slope(const DdpGainsT<NX>& gains, const double* grad, const std::vector<MatN<NX, NX>>& A,
                 const std::vector<MatN<NX, 2>>& B);

/// Line-search acceptance (Armijo): a finite J_new < J with J - J_new >= c * predicted_reduction,
/// where predicted_reduction = -alpha * slope >= 0.
bool ddp_accept(double J, double J_new, double predicted_reduction, double c);

/// DDP's forward pass at alpha = 0 as an initial guess: from problem's initial state, on its own
/// (masked) model, u_k = clamp(u_ref_k + K_k (x_k - x_ref_k)), x_{k+1} = F(x_k, u_k), k < N.
/// u_ref: 2N inputs, x_ref: at least N states, K: N gains (empty: open loop, u = clamp(u_ref)).
/// Writes the 2N inputs to u.
template <int NX>
void feedback_rollout(ShootingProblemT<NX>& problem, const std::vector<double>& u_ref,
                      const std::vector<VecN<NX>>& x_ref, const std::vector<MatN<2, NX>>& K, std::vector<double>& u);

/// One iteration of a box_ddp solve, for tests and diagnostics.
struct DdpIteration {
  double cost = 0.0;       ///< J before the iteration
  double alpha = 0.0;      ///< accepted step, 0 when rejected
  double mu = 0.0;         ///< regularization used
  double predicted = 0.0;  ///< first-order reduction -alpha * slope at the accepted alpha
  double actual = 0.0;     ///< J - J_new at the accepted alpha
  bool projected = false;  ///< the stage Hessians were projected onto the PSD cone
};

/// Why box_ddp cannot solve the OCP `s` with options `o` (a terminal constraint, a state box,
/// exact second-order terms with RK4), or "" when it can (solver_unsupported asks it). Obstacles it takes by the
/// augmented Lagrangian (PHR, as crocoddyl's and ALTRO's constrained solvers do): multipliers mu = 0 and rho = al_rho,
/// the inner box_ddp solve to convergence, then mu <- max(0, mu + rho g); rho grows by al_growth (up to al_rho_max)
/// when the violation did not fall to a quarter; until max g <= obstacle_tol, or al_max_outer outer iterations (still
/// infeasible: status MaxEval), or an outer iteration at rho = al_rho_max that does not lower the violation by 10 %
/// (infeasible here: status Roundoff, stalled); then restart_at_corners, which ends Ok or Infeasible.
template <int NX>
std::string box_ddp_unsupported(const OcpT<NX>& s, const BoxDdpOptions& o);

/// The multiplier update of the augmented Lagrangian: mu <- max(0, mu + rho g) at the rollout of
/// z, row by row.
template <int NX>
void update_multipliers(ShootingProblemT<NX>& problem, ObstaclePenalty& penalty, const double* z);

template <int NX>
class BoxDdpSolverT final : public MemberSolverT<NX> {
 public:
  using VecX = VecN<NX>;
  using MatX = MatN<NX, NX>;
  using MatUX = MatN<2, NX>;
  using MatZ = MatN<NX + 2, NX + 2>;
  /// Throws std::invalid_argument with box_ddp_unsupported's reason when there is one.
  BoxDdpSolverT(const OcpT<NX>& s, const BoxDdpOptions& o, const Mlp& mlp);
  BoxDdpSolverT(const OcpT<NX>& s, const BoxDdpOptions& o, std::unique_ptr<DynamicsT<NX>> dynamics);
  ShootingProblemT<NX>& problem() override { return problem_; }
  SolveResult solve(const std::vector<double>& warm, const std::vector<double>& fallback) override;
  const std::vector<MatUX>* feedback_gains() const override { return &gains_.K; }
  void set_infeasible_restarts(bool on) override { restarts_ = on; }
  /// The iterations of the last solve (storage reserved once: recording allocates nothing).
  const std::vector<DdpIteration>& trace() const { return trace_; }

 private:
  /// Closed-loop forward pass at step alpha into u_new_; returns J(u_new_) (inf if non-finite).
  double forward(double alpha);
  /// Clamps u (2N) into the box, and with rate limits each knot into its window after the
  /// (clamped) knot before it: the warm start's load and the polish's steps.
  void clamp_to_windows(std::vector<double>& u) const;
  /// ||P_box(grad)||_inf at u_ (per knot: with rate limits, each knot's window after the one before).
  double projected_gradient() const;
  /// First-order test at u_ with cost J: the projected gradient, or with rate limits the KKT
  /// residual (kkt.hpp; inside the loop only where the projected gradient passes too; at_end:
  /// whatever it reads), <= grad_tol max(1, J).
  bool stationary(double J, bool at_end) const;
  /// W_k at the current iterate (exact model), from the open-loop costate.
  void stage_hessians();
  /// One backward pass at regularization mu (exact model, projected where it is not usable,
  /// every knot projected when it gives no descent; or Gauss-Newton): the gains, and the slope of
  /// their forward pass (NaN when the pass fails). projected: a stage Hessian was projected.
  double direction(double mu, bool& projected);
  /// The unconstrained solve (the inner loop of the augmented Lagrangian) from u_ with cost J;
  /// sets r.status and adds to r.iterations.
  double minimize(double J, SolveResult& r);
  /// With the rate terms, after a stall (status Roundoff) at u_ with cost J: up to kPolishSteps
  /// steps of rate_qp_step, each line-searched on J as DDP's are, until the KKT test passes
  /// (status Ok) or a step finds no decrease (Roundoff stays). Adds its steps to r.iterations.
  double polish(double J, SolveResult& r);
  static constexpr int kPolishSteps = 20;
  /// Obstacles: the multipliers at 0 and rho at al_rho, set on the problem.
  void reset_penalty();
  /// u_ <- src (non-finite entries 0) clamped into the windows, and its cost with grad_ (NaN when
  /// either is not finite).
  double load(const std::vector<double>& src);
  /// The augmented Lagrangian's outer loop (box_ddp_unsupported's note) from u_ with its
  /// augmented cost J; sets r.status and r.outer_iterations.
  double augmented_lagrangian(double J, SolveResult& r);
  /// After an augmented Lagrangian that ended infeasible: the same from the corners of the input
  /// box (each held over the horizon) whose knot 1 clears the margins, least violating first,
  /// until one ends converged and feasible (status Ok); else u_ as it was, status Infeasible.
  void restart_at_corners(SolveResult& r);

  OcpT<NX> s_;
  BoxDdpOptions o_;
  ShootingProblemT<NX> problem_;
  DdpGainsT<NX> gains_;
  std::vector<double> u_, u_new_, grad_, d_;
  DdpStateCostT<NX> lc_;
  std::vector<MatZ> W_, W_psd_;
  std::vector<DdpIteration> trace_;
  bool restarts_ = true;  ///< restart_at_corners after an infeasible end (set_infeasible_restarts)
  ObstaclePenalty al_;    ///< the augmented Lagrangian's penalty and multipliers, with obstacles
  int rollouts_ = 0;
  bool rate_ = false;  ///< the OCP has input-rate terms: the pass over (x, u_{k-1}) (ddp_backward_pass_rate)
};

extern template class BoxDdpSolverT<3>;
extern template class BoxDdpSolverT<5>;
using BoxDdpSolver = BoxDdpSolverT<3>;

}  // namespace dmpc
