#include "dropout_mpc/mpc/dare.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <cmath>
#include <nlohmann/json.hpp>

namespace dmpc {

Eigen::MatrixXd dare_residual(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q,
                              const Eigen::MatrixXd& R, const Eigen::MatrixXd& P) {
  const Eigen::MatrixXd BtPA = B.transpose() * P * A;
  const Eigen::MatrixXd S = R + B.transpose() * P * B;
  return A.transpose() * P * A - P - BtPA.transpose() * S.ldlt().solve(BtPA) + Q;
}

DareResult solve_dare(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q,
                      const Eigen::MatrixXd& R, int max_iter, double tol) {
  const Eigen::Index n = A.rows();
  DareResult res;
  Eigen::MatrixXd Ak = A;
  Eigen::MatrixXd Gk = B * R.ldlt().solve(B.transpose());
  Eigen::MatrixXd Hk = Q;
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(n, n);
  for (int k = 1; k <= max_iter; ++k) {
    const Eigen::PartialPivLU<Eigen::MatrixXd> W(I + Gk * Hk);
    const Eigen::MatrixXd WinvA = W.solve(Ak);
    const Eigen::MatrixXd WinvG = W.solve(Gk);
    const Eigen::MatrixXd Hn = Hk + Ak.transpose() * Hk * WinvA;
    const Eigen::MatrixXd Gn = Gk + Ak * WinvG * Ak.transpose();
    const Eigen::MatrixXd An = Ak * WinvA;
    res.iterations = k;
    if (!Hn.allFinite() || !Gn.allFinite() || !An.allFinite()) {
      res.P = Hn;
      return res;
    }
    const double change = (Hn - Hk).cwiseAbs().maxCoeff() / std::max(1.0, Hn.cwiseAbs().maxCoeff());
    Hk = 0.5 * (Hn + Hn.transpose());
    Gk = 0.5 * (Gn + Gn.transpose());
    Ak = An;
    if (change < tol) {
      res.converged = true;
      break;
    }
  }
  res.P = Hk;
  if (!res.P.allFinite()) {
    res.converged = false;
    return res;
  }
  res.residual = dare_residual(A, B, Q, R, res.P).cwiseAbs().maxCoeff() / std::max(1.0, res.P.cwiseAbs().maxCoeff());
  // Positive semidefinite: P + tol I has a Cholesky factor (cheaper to build than an eigensolver).
  const double psd_tol = 1e-9 * std::max(1.0, res.P.cwiseAbs().maxCoeff());
  const Eigen::LLT<Eigen::MatrixXd> llt(res.P + psd_tol * Eigen::MatrixXd::Identity(n, n));
  if (!(res.residual < 1e-8) || llt.info() != Eigen::Success) res.converged = false;
  return res;
}

namespace {
/// The largest eigenvalue of a symmetric P (closed form for 3x3).
double max_eigenvalue(const Mat3& P) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
  eig.computeDirect(P);
  return eig.eigenvalues().maxCoeff();
}
double max_eigenvalue(const Eigen::MatrixXd& P) {
  return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(P, Eigen::EigenvaluesOnly).eigenvalues().maxCoeff();
}
}  // namespace

template <int NX>
TerminalCostT<NX> terminal_cost(DynamicsT<NX>& full, Integrator integ, double dt, const VecN<NX>& x_ref,
                                const VecN<NX>& Q, const Vec2& R, const TerminalCostSettings& settings) {
  using MatX = MatN<NX, NX>;
  TerminalCostT<NX> tc;
  full.step(integ, dt, x_ref, Vec2::Zero(), &tc.Ad, &tc.Bd);
  const MatX Qm = Q.asDiagonal();
  if (settings.type == TerminalCostSettings::Type::ScaledQ) {
    tc.P = settings.scale * Qm;
    tc.source = "scaled_Q";
    return tc;
  }
  tc.dare = solve_dare(tc.Ad, tc.Bd, Qm, Eigen::Matrix2d(R.asDiagonal()));
  if (!tc.dare.converged) {
    tc.reason = "DARE did not converge in " + std::to_string(tc.dare.iterations) +
                " doubling steps (the linearization is not stabilizable)";
  } else {
    double max_eig;
    if constexpr (NX == 3)
      max_eig = max_eigenvalue(Mat3(tc.dare.P));
    else
      max_eig = max_eigenvalue(tc.dare.P);
    if (max_eig > settings.max_ratio * Q.maxCoeff())
      tc.reason = "DARE solution has max eigenvalue " + std::to_string(max_eig) +
                  " > max_ratio * max(Q) (nearly "
                  "unstabilizable linearization)";
  }
  if (tc.reason.empty()) {
    tc.P = tc.dare.P;
    tc.source = "dare";
  } else {
    tc.P = settings.scale * Qm;
    tc.source = "fallback_scaled_Q";
  }
  return tc;
}

template <int NX>
nlohmann::json terminal_cost_json(const TerminalCostT<NX>& tc) {
  auto mat = [](const Eigen::MatrixXd& M) {
    nlohmann::json j = nlohmann::json::array();
    for (Eigen::Index r = 0; r < M.rows(); ++r) {
      std::vector<double> row(M.cols());
      for (Eigen::Index c = 0; c < M.cols(); ++c) row[c] = M(r, c);
      j.push_back(row);
    }
    return j;
  };
  nlohmann::json j = {{"A", mat(tc.Ad)}, {"B", mat(tc.Bd)}, {"P", mat(tc.P)}, {"P_source", tc.source}};
  if (!tc.reason.empty()) j["fallback_reason"] = tc.reason;
  if (tc.source != "scaled_Q") {
    j["dare_iterations"] = tc.dare.iterations;
    j["dare_converged"] = tc.dare.converged;
    if (std::isfinite(tc.dare.residual)) j["dare_residual"] = tc.dare.residual;
  }
  return j;
}

#define DMPC_INSTANTIATE(NX)                                                                                         \
  template TerminalCostT<NX> terminal_cost<NX>(DynamicsT<NX>&, Integrator, double, const VecN<NX>&, const VecN<NX>&, \
                                               const Vec2&, const TerminalCostSettings&);                            \
  template nlohmann::json terminal_cost_json<NX>(const TerminalCostT<NX>&);
DMPC_INSTANTIATE(3)
DMPC_INSTANTIATE(5)
#undef DMPC_INSTANTIATE

}  // namespace dmpc

namespace dmpc {

const std::vector<std::pair<std::string, TerminalCostSettings::Type>>& terminal_cost_names() {
  static const std::vector<std::pair<std::string, TerminalCostSettings::Type>> n = {
      {"dare", TerminalCostSettings::Type::Dare}, {"scaled_Q", TerminalCostSettings::Type::ScaledQ}};
  return n;
}

}  // namespace dmpc
