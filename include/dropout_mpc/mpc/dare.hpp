#pragma once
/// @file dare.hpp
/// The discrete algebraic Riccati equation and the terminal cost P of the MPC.
///
///   P = A' P A - A' P B (R + B' P B)^{-1} B' P A + Q
///
/// solved by the structure-preserving doubling algorithm (SDA; Chu, Fan, Lin 2005):
///   A_0 = A, G_0 = B R^{-1} B', H_0 = Q, W_k = I + G_k H_k,
///   A_{k+1} = A_k W_k^{-1} A_k,  G_{k+1} = G_k + A_k W_k^{-1} G_k A_k',
///   H_{k+1} = H_k + A_k' H_k W_k^{-1} A_k,  H_k -> P (quadratically when (A, B) is stabilizable
///   and (A, Q^{1/2}) detectable). It diverges when (A, B) is not stabilizable, as for the
///   unicycle linearized at rest.
#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <utility>
#include <vector>

#include "dropout_mpc/mpc/dynamics.hpp"

namespace dmpc {

struct DareResult {
  Eigen::MatrixXd P;
  bool converged = false;
  int iterations = 0;
  double residual = NAN;  ///< max |R(P)| / max(1, max |P|) of the Riccati residual R(P)
};

/// Solves the DARE; converged = relative change < tol within max_iter and P finite, symmetric
/// positive semidefinite with a small residual.
DareResult solve_dare(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q,
                      const Eigen::MatrixXd& R, int max_iter = 100, double tol = 1e-12);

/// The Riccati residual A'PA - P - A'PB (R + B'PB)^{-1} B'PA + Q.
Eigen::MatrixXd dare_residual(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q,
                              const Eigen::MatrixXd& R, const Eigen::MatrixXd& P);

/// How the terminal weight is chosen.
struct TerminalCostSettings {
  enum class Type { Dare, ScaledQ } type = Type::Dare;
  double scale = 50.0;       ///< ScaledQ, and the DARE fallback: P = scale * Q
  double max_ratio = 100.0;  ///< a DARE P with max eigenvalue > max_ratio * max(Q) is rejected
};

/// mpc.terminal_cost.type's names.
const std::vector<std::pair<std::string, TerminalCostSettings::Type>>& terminal_cost_names();

/// The terminal weight actually used, with its provenance (written to metrics.json).
template <int NX>
struct TerminalCostT {
  MatN<NX, NX> Ad;
  MatN<NX, 2> Bd;
  MatN<NX, NX> P;
  std::string source;  ///< "dare" | "fallback_scaled_Q" | "scaled_Q"
  std::string reason;  ///< why the fallback was taken
  DareResult dare;
};
using TerminalCost = TerminalCostT<3>;

/// Linearizes the full network at (x_ref, u = 0) with the MPC's integrator and step
/// (A = I + dt df/dx, B = dt df/du for Euler), then picks P per `settings`.
template <int NX>
TerminalCostT<NX> terminal_cost(DynamicsT<NX>& full, Integrator integ, double dt, const VecN<NX>& x_ref,
                                const VecN<NX>& Q, const Vec2& R, const TerminalCostSettings& settings);

template <int NX>
nlohmann::json terminal_cost_json(const TerminalCostT<NX>& tc);

}  // namespace dmpc
