#include "dropout_mpc/mpc/kkt.hpp"

#include <Eigen/QR>
#include <algorithm>
#include <cmath>

namespace dmpc {

Eigen::VectorXd nnls(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, int max_iter, const std::vector<bool>* start) {
  const Eigen::Index m = A.cols();
  Eigen::VectorXd x = Eigen::VectorXd::Zero(m);
  if (m == 0) return x;
  std::vector<bool> passive(static_cast<std::size_t>(m), false);
  const double tol = 1e-12 * std::max(1.0, A.cwiseAbs().maxCoeff()) * std::max(1.0, b.cwiseAbs().maxCoeff());
  // The least-squares solution on the passive set, zero elsewhere.
  auto solve_passive = [&](Eigen::VectorXd& s) {
    std::vector<Eigen::Index> idx;
    for (Eigen::Index j = 0; j < m; ++j)
      if (passive[static_cast<std::size_t>(j)]) idx.push_back(j);
    s.setZero(m);
    if (idx.empty()) return;  // (Eigen's decompositions of an empty matrix are not defined)
    Eigen::MatrixXd Ap(A.rows(), static_cast<Eigen::Index>(idx.size()));
    for (std::size_t c = 0; c < idx.size(); ++c) Ap.col(static_cast<Eigen::Index>(c)) = A.col(idx[c]);
    const Eigen::VectorXd sp = Ap.completeOrthogonalDecomposition().solve(b);
    for (std::size_t c = 0; c < idx.size(); ++c) s[idx[c]] = sp[static_cast<Eigen::Index>(c)];
  };
  Eigen::VectorXd s(m);
  if (start) {
    // Warm start: the guessed passive set, less each column whose least-squares value is not
    // positive, until the rest are (then x is a feasible point of the method); else cold.
    bool ok = false;
    for (Eigen::Index j = 0; j < m; ++j) passive[static_cast<std::size_t>(j)] = (*start)[static_cast<std::size_t>(j)];
    for (Eigen::Index round = 0; round <= m && !ok; ++round) {
      solve_passive(s);
      ok = true;
      for (Eigen::Index j = 0; j < m; ++j)
        if (passive[static_cast<std::size_t>(j)] && s[j] <= tol)
          passive[static_cast<std::size_t>(j)] = false, ok = false;
    }
    if (ok) {
      x = s;
    } else {
      std::fill(passive.begin(), passive.end(), false);
    }
  }
  for (int it = 0; it < max_iter; ++it) {
    const Eigen::VectorXd w = A.transpose() * (b - A * x);
    Eigen::Index j = -1;
    double best = tol;
    for (Eigen::Index i = 0; i < m; ++i)
      if (!passive[static_cast<std::size_t>(i)] && w[i] > best) best = w[i], j = i;
    if (j < 0) break;  // the KKT conditions of the NNLS hold
    passive[static_cast<std::size_t>(j)] = true;
    bool stuck = false;
    for (int inner = 0; inner < max_iter; ++inner) {
      solve_passive(s);
      if (inner == 0 && s[j] <= 0.0) {  // rounding: the column that w chose does not enter; x is optimal
        passive[static_cast<std::size_t>(j)] = false;
        stuck = true;
        break;
      }
      double alpha = 1.0;
      bool feasible = true;
      for (Eigen::Index i = 0; i < m; ++i)
        if (passive[static_cast<std::size_t>(i)] && s[i] <= 0.0) {
          feasible = false;
          alpha = std::min(alpha, x[i] / (x[i] - s[i]));
        }
      if (feasible) {
        x = s;
        break;
      }
      x += alpha * (s - x);
      for (Eigen::Index i = 0; i < m; ++i)
        if (passive[static_cast<std::size_t>(i)] && x[i] <= tol)
          passive[static_cast<std::size_t>(i)] = false, x[i] = 0.0;
    }
    if (stuck) break;
  }
  return x;
}

double box_rate_kkt_residual(const double* u, const double* grad, int N, const Vec2& u_min, const Vec2& u_max,
                             const Vec2& p, const Vec2& w, double active_tol) {
  double r = 0.0;
  auto near = [active_tol](double slack, double bound) { return slack <= active_tol * (1.0 + std::abs(bound)); };
  for (int c = 0; c < 2; ++c) {
    // The outward normals of the active constraints on this channel, as columns.
    std::vector<std::pair<int, double>> box;   // (knot, +1 upper / -1 lower)
    std::vector<std::pair<int, double>> rate;  // (knot k: u_k - u_{k-1}, +1 upper / -1 lower)
    Eigen::VectorXd g(N);
    for (int k = 0; k < N; ++k) {
      const double uk = u[2 * k + c];
      g[k] = grad[2 * k + c];
      if (near(u_max[c] - uk, u_max[c])) box.push_back({k, 1.0});
      if (near(uk - u_min[c], u_min[c])) box.push_back({k, -1.0});
      if (std::isfinite(w[c])) {
        const double d = uk - (k == 0 ? p[c] : u[2 * (k - 1) + c]);
        if (near(w[c] - d, w[c])) rate.push_back({k, 1.0});
        if (near(d + w[c], w[c])) rate.push_back({k, -1.0});
      }
    }
    if (box.empty() && rate.empty()) {
      r = std::max(r, g.cwiseAbs().maxCoeff());
      continue;
    }
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(N, static_cast<Eigen::Index>(box.size() + rate.size()));
    Eigen::Index col = 0;
    for (const auto& [k, s] : box) A(k, col++) = s;
    for (const auto& [k, s] : rate) {
      A(k, col) = s;
      if (k > 0) A(k - 1, col) = -s;
      ++col;
    }
    const Eigen::VectorXd lambda = nnls(A, -g);
    r = std::max(r, (g + A * lambda).cwiseAbs().maxCoeff());
  }
  return r;
}

}  // namespace dmpc
