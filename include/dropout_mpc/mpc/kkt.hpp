#pragma once
/// @file kkt.hpp
/// First-order optimality of the inputs of min J(u) over the input box and the rate windows
/// (ocp.hpp): u_min <= u_k <= u_max and |u_k - u_{k-1}| <= w (w = du_max dt, u_{-1} = p, the
/// previous applied input), per input channel. With the outward normals n_i of the constraints
/// active at u (within active_tol), the KKT residual is
///
///   r(u) = || grad J(u) + sum_i lambda*_i n_i ||_inf,  lambda* = argmin_{lambda >= 0} || ... ||_2,
///
/// the max norm of the steepest descent direction projected on the tangent cone of the active
/// constraints (Moreau): the part of the gradient that no admissible multipliers explain; r = 0
/// exactly at a KKT point. For a
/// box alone it is the projected gradient ||P_box(grad)||_inf. Rate limits couple neighbouring
/// knots (a rate multiplier enters two gradient entries with opposite signs), so there the
/// per-knot projected gradient is no first-order test: the residual takes the multipliers
/// jointly, by non-negative least squares on each channel.
#include <Eigen/Core>
#include <vector>

namespace dmpc {

using Vec2 = Eigen::Vector2d;

/// Lawson & Hanson's active-set non-negative least squares: argmin_{x >= 0} ||A x - b||_2
/// (A: n x m, any rank; exact after finitely many passive-set changes, at most max_iter).
/// start (m entries, optional): the columns guessed positive at the solution, a warm start that
/// saves the passive-set changes it guesses right (the result is the same minimum).
Eigen::VectorXd nnls(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, int max_iter = 200,
                     const std::vector<bool>* start = nullptr);

/// r(u) above for N knots of 2 inputs: u and grad of size 2N (knot-major, as the solvers' u),
/// box [u_min, u_max], rate half-widths w (inf: no limit) after p. A constraint is active when
/// its slack is at most active_tol (1 + |bound|).
double box_rate_kkt_residual(const double* u, const double* grad, int N, const Vec2& u_min, const Vec2& u_max,
                             const Vec2& p, const Vec2& w, double active_tol = 1e-9);

}  // namespace dmpc
